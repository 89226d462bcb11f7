#pragma once
/// The Fig. 3.14 plot: total tactile force over time with the state changes
/// of the state machine as vertical lines.
#include <string>

#include "graspml/action/runtime.hpp"

namespace graspml::action {

/// Writes a PNG (atomically) of the "tactile_total_force" trace of `run` with
/// a labelled vertical line at every state entry. DataError if the trace has
/// no such sensor.
void write_force_plot(const RunReport& run, const std::string& path, const std::string& title);

}  // namespace graspml::action
