#pragma once
/// Summaries of grasps.h5 files for `grasp-ml info`: hand, sensors, joints,
/// sequence and sample counts, label counts, objects / classes / strategies /
/// sessions with counts, and sequence-length statistics.
#include <nlohmann/json.hpp>
#include <string>

namespace graspml::data {

/// Machine-readable description (the `info --json` output for grasps.h5).
nlohmann::json describe_grasp_file(const std::string& path);
/// The same as text for people.
std::string format_grasp_description(const nlohmann::json& d);

}  // namespace graspml::data
