#include "graspml/sim/plan_world.hpp"

#if GRASPML_SIM_HAS_PLAN
#include <algorithm>
#include <cmath>
#include <sstream>

#include "graspml/util/error.hpp"

namespace graspml::sim {
namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;
}

SimWorld::SimWorld(SimWorldOptions opt) : opt_(std::move(opt)) {
  opt_.sim.strategy = "grid";  // the GP models are fitted on grid grasps (thesis 5.3.2)
  if (opt_.sim.grid.empty()) opt_.sim.grid = {1, 1, 1};  // unused: poses come from the planner
  driver_ = std::make_unique<SimDriver>(opt_.sim);
  const auto& joints = driver_->hand().joints;
  for (const auto& c : opt_.channels) {
    auto it = std::find_if(joints.begin(), joints.end(), [&](const data::JointSpec& j) { return j.name == c; });
    if (it == joints.end()) {
      std::string all;
      for (const auto& j : joints) all += (all.empty() ? "" : ", ") + j.name;
      throw UsageError("world sim:" + opt_.sim.hand + ": the object model's measurement '" + c +
                       "' is not a joint of the simulated hand (joints: " + all +
                       "); fit the model on a grid recorded with this hand (gp fit --outputs joints,stability)");
    }
    joint_index_.push_back(static_cast<std::size_t>(it - joints.begin()));
  }
}

SimWorld::~SimWorld() = default;

std::string SimWorld::describe() const {
  std::ostringstream s;
  s << "sim:" << opt_.sim.hand << " " << driver_->object().name;
  if (driver_->object().scale != 1.0) s << " x" << driver_->object().scale;
  s << " true pose (" << opt_.true_pose[0] << ", " << opt_.true_pose[1] << ", " << opt_.true_pose[2] << ")";
  return s.str();
}

plan::Pose SimWorld::relative_pose(const plan::Pose& g) const {
  const plan::Pose& o = opt_.true_pose;
  const double c = std::cos(o[2] * kDeg), s = std::sin(o[2] * kDeg);
  const double dx = g[0] - o[0], dy = g[1] - o[1];
  return {c * dx + s * dy, -s * dx + c * dy, g[2] - o[2]};
}

SimWorld::Run SimWorld::simulate(SimDriver& driver, std::size_t index, const plan::Pose& g) const {
  const plan::Pose rel = relative_pose(g);
  Run r;
  r.trial = driver.run(index, driver.grid_params(rel[0], rel[1], rel[2]));
  if (r.trial.result.status != hw::GraspStatus::Recorded)
    throw IoError("world " + describe() + ": grasp " + std::to_string(index + 1) + " at relative pose (" +
                  std::to_string(rel[0]) + ", " + std::to_string(rel[1]) + ", " + std::to_string(rel[2]) +
                  "): " + r.trial.result.error);
  const auto& seq = r.trial.result.sequence;
  const std::size_t J = driver.hand().joints.size();
  const auto last = seq.joint_vector(J, seq.length() - 1);
  r.outcome.measurement.resize(static_cast<Eigen::Index>(joint_index_.size()));
  for (std::size_t k = 0; k < joint_index_.size(); ++k)
    r.outcome.measurement[static_cast<Eigen::Index>(k)] = last[joint_index_[k]];
  r.outcome.stable = seq.label == data::Label::Stable;
  r.outcome.quality = r.trial.quality;
  return r;
}

plan::GraspOutcome SimWorld::execute(const plan::Pose& g) {
  Run r = simulate(*driver_, count_, g);
  ++count_;
  last_ = std::make_pair(g, r.outcome.stable);
  return r.outcome;
}

std::optional<bool> SimWorld::probe_stable(const plan::Pose& g) const {
  if (last_ && last_->first == g) return last_->second;
  if (!probe_) probe_.reset(static_cast<SimDriver*>(driver_->clone().release()));
  // The index only seeds the (unused) sensor noise; the label does not depend on it.
  return simulate(*probe_, count_, g).outcome.stable;
}

void register_plan_world() {
  plan::register_world("sim", [](const plan::WorldRequest& req) -> std::unique_ptr<plan::World> {
    if (!req.true_pose)
      throw UsageError("--world sim:" + req.spec + " places the object at its true pose and needs --true-pose x,y,theta "
                       "(m, m, degrees: the units of the GP object model)");
    SimWorldOptions o;
    o.sim.hand = req.spec;
    o.sim.seed = req.seed;
    o.true_pose = *req.true_pose;
    o.channels = req.model->measurement_names();
    const nlohmann::json s = req.options.value("sim", nlohmann::json::object());
    if (!s.is_object()) throw UsageError("world.sim must be an object");
    try {
      o.sim.object = s.value("object", o.sim.object);
      o.sim.scale = s.value("scale", 1.0);
      o.sim.sets = s.value("set", std::vector<std::string>{});
      if (s.contains("force")) o.sim.force = s["force"].get<double>();
      if (s.contains("mass")) o.sim.mass = s["mass"].get<double>();
      if (s.contains("friction")) o.sim.friction = s["friction"].get<double>();
    } catch (const nlohmann::json::exception& e) {
      throw UsageError(std::string("world.sim: ") + e.what() +
                       " (expected object: name, scale/force/mass/friction: numbers, set: [\"key=value\", ...])");
    }
    return std::make_unique<SimWorld>(std::move(o));
  });
}

}  // namespace graspml::sim
#endif
