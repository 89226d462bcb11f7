#pragma once
/// Posterior particle files: CSV (x, y, theta per particle) and a PNG in the
/// style of Figs. 5.5 and 5.10 — particle positions as green dots, a quarter of
/// them with a blue line in their orientation θ0, the true pose as a red
/// cross, the executed grasp as a black circle with a piece of its closing axis. Drawn with OpenCV.
#include <optional>
#include <string>

#include "graspml/plan/object_model.hpp"

namespace graspml::plan {

/// "x,y,theta\n" then one row per particle, %.9g.
std::string particles_csv(const PoseMatrix& particles);

struct PlotView {
  double x_min = -1.5, x_max = 1.5, y_min = -1.5, y_max = 1.5;
  /// A square view around `center` wide enough for ±`half` on both axes.
  static PlotView around(const Pose& center, double half);
};

struct PlotItems {
  std::string title;
  std::optional<Pose> true_pose;
  std::optional<Pose> grasp;
  double orientation_length = 0.25;  ///< length of the θ0 lines, in plot units
};

/// Encode the plot as PNG bytes (width × height pixels).
std::string render_particles_png(const PoseMatrix& particles, const PlotView& view, const PlotItems& items,
                                 int width = 640, int height = 640);

/// Several panels side by side (e.g. Fig. 5.5(a)-(c)) in one PNG.
std::string render_panels_png(const std::vector<PoseMatrix>& particles, const std::vector<PlotItems>& items,
                              const PlotView& view, int panel = 480);

}  // namespace graspml::plan
