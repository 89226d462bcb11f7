#pragma once
/// PNG plots in the style of Figs 4.6-4.7: for one grasp, the per-sample
/// classifier output, the mean and exponential filter outputs and their
/// threshold over time, with the stable decision marked. Drawn with OpenCV.
#include <string>

#include "graspml/temporal/continuous.hpp"
#include "graspml/temporal/filters.hpp"

namespace graspml::temporal {

/// Three panels stacked: (a) classifier label per sample (dots) and P(stable)
/// (grey line); (b) mean filter output with thr; (c) exponential filter output
/// with thr. A vertical line marks the stable decision. Returns PNG bytes.
std::string render_continuous_png(const SequenceOutputs& o, const FilterParams& mean, const FilterParams& exp,
                                  FilterInput input, int width = 900, int panel_height = 220);

}  // namespace graspml::temporal
