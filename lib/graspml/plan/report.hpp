#pragma once
/// Reports of a plan run: the per-grasp line printed by `grasp-ml plan run`,
/// its JSON form, and the files written per grasp (posterior particles as CSV
/// and PNG, Figs. 5.5 / 5.10).
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "graspml/plan/planner.hpp"

namespace graspml::plan {

/// "grasp 2: G = (0.07, -0.32, -14.3)  P(S|G) = 0.503 (planned 0.41)  T* = (d1 1.02, d2 0.97)
///  -> stable (quality 0.81)  posterior mean (…) sd (…)"
std::string grasp_line(const GraspRecord& r, const std::vector<std::string>& measurement_names);

nlohmann::json episode_json(const EpisodeResult& e, const ObjectModel& model, const std::string& world,
                            std::uint64_t seed);

/// Write posterior_0.csv/.png (initial particles), posterior_<q>.csv/.png per
/// grasp, posterior_panels.png (all panels side by side) and run.json into
/// `dir` (created if missing). Every file is written atomically, and only after
/// all of them were rendered, so a failure leaves no partial file.
void write_episode_files(const std::string& dir, const EpisodeResult& e, const nlohmann::json& run_json,
                         std::optional<Pose> true_pose, bool png);

}  // namespace graspml::plan
