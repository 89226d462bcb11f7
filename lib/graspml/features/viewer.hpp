#pragma once
/// Tactile image viewer (thesis Fig. 4.8): every sensor of the hand as a
/// colour-mapped image, laid out as on the hand.
#include <opencv2/core.hpp>
#include <string>

#include "graspml/data/grasp_sequence.hpp"
#include "graspml/data/hand_spec.hpp"

namespace graspml::features {

struct ViewOptions {
  int taxel_px = 18;          ///< pixels per taxel side
  double max_value = 0;       ///< colour scale top; 0 = each sensor's full_scale, or the frame maximum if unknown
  std::string colormap = "viridis";  ///< viridis, jet, hot, gray
  bool grid = true;           ///< thin lines between taxels
};

/// Layout: when every sensor has a view position (hand spec "view": [row, col])
/// the sensors are drawn in that grid of cells, each cell as large as the
/// largest sensor; otherwise side by side in hand-spec order. Each sensor is
/// labelled with its name; a colour bar shows the scale. Sample t of `seq`.
/// UsageError for an unknown colormap or t out of range.
cv::Mat render_tactile(const data::HandSpec& hand, const data::GraspSequence& seq, std::size_t t,
                       const ViewOptions& opt = {});

/// Encode as PNG and write atomically ("-" = stdout).
void write_png(const std::string& path, const cv::Mat& img);

}  // namespace graspml::features
