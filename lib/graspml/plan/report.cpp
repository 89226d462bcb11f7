#include "graspml/plan/report.hpp"

#include <cstdio>
#include <filesystem>

#include "graspml/plan/particles.hpp"
#include "graspml/plan/plot.hpp"
#include "graspml/util/atomic_file.hpp"
#include "graspml/util/error.hpp"

namespace graspml::plan {
namespace {
std::string triple(const Pose& p, const char* fmt = "%.3g") {
  char a[32], b[32], c[32], out[112];
  std::snprintf(a, sizeof a, fmt, p[0]);
  std::snprintf(b, sizeof b, fmt, p[1]);
  std::snprintf(c, sizeof c, fmt, p[2]);
  std::snprintf(out, sizeof out, "(%s, %s, %s)", a, b, c);
  return out;
}
nlohmann::json arr(const Eigen::VectorXd& v) {
  nlohmann::json j = nlohmann::json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) j.push_back(v[i]);
  return j;
}
}  // namespace

std::string grasp_line(const GraspRecord& r, const std::vector<std::string>& names) {
  std::string t;
  char buf[64];
  for (Eigen::Index c = 0; c < r.outcome.measurement.size(); ++c) {
    std::snprintf(buf, sizeof buf, "%s%s %.4g", c ? ", " : "", c < static_cast<Eigen::Index>(names.size()) ? names[c].c_str() : "t",
                  r.outcome.measurement[c]);
    t += buf;
  }
  char line[640];
  std::snprintf(line, sizeof line,
                "grasp %d: G = %s  P(S|G) = %.3f (planned %.3f)  T* = (%s)  -> %s (quality %.3f)  posterior mean %s "
                "sd %s",
                r.index, triple(r.grasp, "%.4g").c_str(), r.posterior_stability, r.planned_stability, t.c_str(),
                r.outcome.stable ? "stable" : "unstable", r.outcome.quality, triple(r.mean, "%.4g").c_str(),
                triple(r.std, "%.3g").c_str());
  return line;
}

nlohmann::json episode_json(const EpisodeResult& e, const ObjectModel& model, const std::string& world,
                            std::uint64_t seed) {
  nlohmann::json j;
  j["object"] = model.name();
  j["world"] = world;
  j["seed"] = seed;
  j["measurement_names"] = model.measurement_names();
  j["reached_threshold"] = e.reached_threshold;
  j["initial"] = {{"mean", arr(particle_mean(e.initial))}, {"sd", arr(particle_std(e.initial))}};
  j["grasps"] = nlohmann::json::array();
  for (const auto& r : e.grasps) {
    j["grasps"].push_back({{"grasp", r.index},
                           {"G", arr(r.grasp)},
                           {"planned_stability", r.planned_stability},
                           {"stability", r.posterior_stability},
                           {"objective_value", r.objective_value},
                           {"measurement", arr(r.outcome.measurement)},
                           {"stable", r.outcome.stable},
                           {"quality", r.outcome.quality},
                           {"posterior_mean", arr(r.mean)},
                           {"posterior_sd", arr(r.std)},
                           {"metropolis_acceptance", r.inference.acceptance},
                           {"plan_seconds", r.plan_seconds},
                           {"update_seconds", r.update_seconds}});
  }
  return j;
}

void write_episode_files(const std::string& dir, const EpisodeResult& e, const nlohmann::json& run_json,
                         std::optional<Pose> true_pose, bool png) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec)) throw IoError(dir + ": exists and is not a folder");
  // Render everything first, then write: an error while rendering leaves nothing.
  std::vector<std::pair<std::string, std::string>> files;
  std::vector<PoseMatrix> panels{e.initial};
  std::vector<PlotItems> items(1);
  items[0].title = "(a) initial distribution";
  items[0].true_pose = true_pose;
  for (const auto& r : e.grasps) {
    panels.push_back(r.particles);
    PlotItems it;
    char t[128];
    std::snprintf(t, sizeof t, "(%c) after grasp %d, P(S|G) = %.3f", static_cast<char>('a' + r.index), r.index,
                  r.posterior_stability);
    it.title = t;
    it.true_pose = true_pose;
    it.grasp = r.grasp;
    items.push_back(it);
  }
  const Pose c = particle_mean(e.initial), s = particle_std(e.initial);
  // One view for all panels: the initial cloud ± 4 σ (positions only).
  const PlotView view = PlotView::around(c, 4.0 * std::max(s[0], s[1]));
  for (std::size_t k = 0; k < panels.size(); ++k) {
    const std::string base = "posterior_" + std::to_string(k);
    files.emplace_back(base + ".csv", particles_csv(panels[k]));
    if (png) files.emplace_back(base + ".png", render_particles_png(panels[k], view, items[k]));
  }
  if (png) files.emplace_back("posterior_panels.png", render_panels_png(panels, items, view));
  files.emplace_back("run.json", run_json.dump(2) + "\n");
  fs::create_directories(dir, ec);
  if (ec) throw IoError(dir + ": cannot create folder: " + ec.message());
  for (const auto& [name, bytes] : files) util::write_text_atomic((fs::path(dir) / name).string(), bytes);
}

}  // namespace graspml::plan
