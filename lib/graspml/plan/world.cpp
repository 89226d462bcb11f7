#include "graspml/plan/world.hpp"

#include <map>
#include <mutex>
#include <sstream>

#include "graspml/util/error.hpp"
#include "graspml/util/rng.hpp"

namespace graspml::plan {
namespace {
std::mutex g_mu;
std::map<std::string, WorldFactory>& registry() {
  static std::map<std::string, WorldFactory> r;
  return r;
}
}  // namespace

ModelWorld::ModelWorld(std::shared_ptr<const ObjectModel> model, const Pose& true_pose, double outcome_threshold,
                       std::uint64_t seed, bool noise)
    : model_(std::move(model)), true_(true_pose), threshold_(outcome_threshold), noise_(noise), seed_(seed) {}

std::string ModelWorld::describe() const {
  std::ostringstream s;
  s << "model:" << model_->name() << " true pose (" << true_[0] << ", " << true_[1] << ", " << true_[2] << ")";
  return s.str();
}

GraspOutcome ModelWorld::execute(const Pose& g) {
  PoseMatrix o(1, 3);
  o.row(0) = true_.transpose();
  Eigen::MatrixXd mean, var;
  model_->predict_measurements(g, o, mean, var);
  Eigen::VectorXd s;
  model_->predict_stability(g, o, s);
  GraspOutcome r;
  r.measurement = mean.row(0).transpose();
  if (noise_) {
    // One stream per executed grasp, so a grasp's noise does not depend on
    // how many random numbers anything else consumed.
    util::Rng rng = util::Rng::stream(seed_, count_);
    const Eigen::VectorXd sigma = model_->measurement_sigma();
    for (Eigen::Index c = 0; c < r.measurement.size(); ++c)
      r.measurement[c] += rng.normal(0.0, std::sqrt(sigma[c] * sigma[c] + var(0, c)));
  }
  ++count_;
  r.quality = s[0];
  r.stable = s[0] >= threshold_;
  return r;
}

std::optional<bool> ModelWorld::probe_stable(const Pose& g) const {
  PoseMatrix o(1, 3);
  o.row(0) = true_.transpose();
  Eigen::VectorXd s;
  model_->predict_stability(g, o, s);
  return s[0] >= threshold_;
}

void register_world(const std::string& prefix, WorldFactory factory) {
  std::lock_guard<std::mutex> lock(g_mu);
  registry()[prefix] = std::move(factory);
}

std::unique_ptr<World> make_world(const std::string& world, WorldRequest req) {
  const auto colon = world.find(':');
  const std::string prefix = world.substr(0, colon);
  req.spec = colon == std::string::npos ? "" : world.substr(colon + 1);
  if (prefix == "model") {
    if (!req.true_pose)
      throw UsageError("--world model simulates the grasps from the object model and needs the true pose "
                       "(--true-pose x,y,theta)");
    return std::make_unique<ModelWorld>(req.model, *req.true_pose, req.outcome_threshold, req.seed);
  }
  WorldFactory f;
  {
    std::lock_guard<std::mutex> lock(g_mu);
    auto it = registry().find(prefix);
    if (it != registry().end()) f = it->second;
  }
  if (f) return f(req);
  if (prefix == "sim")
    throw UsageError("world '" + world + "': MuJoCo simulated hands (lib/graspml/sim) are not wired into plan "
                     "in this build; use --world model");
  if (prefix == "jsonl")
    throw UsageError("world '" + world + "': the JSON-Lines bridge (lib/graspml/hw) is not wired into plan in "
                     "this build; use --world model");
  throw UsageError("unknown world '" + world + "' (expected model, sim:<hand> or jsonl:<address>)");
}

}  // namespace graspml::plan
