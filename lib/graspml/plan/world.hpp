#pragma once
/// Worlds execute a chosen grasp and return what the hand measured and whether
/// the grasp held (Algorithm 5.1, lines 6-7). The planner talks only to this
/// interface and never knows whether the world is the object model itself
/// (pure simulation, here), a MuJoCo simulated hand (lib/graspml/sim) or a real
/// robot behind the JSON-Lines bridge (lib/graspml/hw).
///
/// Those modules come after plan in the module order, so they implement World
/// in their own folders and announce themselves with register_world(); the
/// executable does the registration (static-library self-registration would
/// be dropped by the linker).
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "graspml/plan/object_model.hpp"

namespace graspml::plan {

struct GraspOutcome {
  Eigen::VectorXd measurement;  ///< T*, in the object model's channel order
  bool stable = false;          ///< the grasp held (lift test, force closure, ...)
  double quality = 0.0;         ///< a world-specific quality value (here P(S|G,O_true))
};

class World {
 public:
  virtual ~World() = default;
  /// One line: what this world is (e.g. "model:rect6x2 true pose (0, -0.3, -15)").
  virtual std::string describe() const = 0;
  /// Move to grasp `g`, close, measure, test, release. May throw IoError (a
  /// disconnected robot) or DataError (a malformed reply).
  virtual GraspOutcome execute(const Pose& g) = 0;
  /// The true object pose, when the world knows it (simulations); used only for
  /// reports and plots, never by the planner.
  virtual std::optional<Pose> true_pose() const { return std::nullopt; }
  /// Whether `g` would be stable, without executing it and without side
  /// effects; only simulated worlds can answer (plan bench uses it to compare
  /// objectives). nullopt otherwise.
  virtual std::optional<bool> probe_stable(const Pose& g) const { return std::nullopt; }
};

/// The object model as its own world: T* = mean(G, O_true) + N(0, σ² + var)
/// (seeded) and stable iff P(S|G, O_true) ≥ outcome_threshold.
class ModelWorld final : public World {
 public:
  ModelWorld(std::shared_ptr<const ObjectModel> model, const Pose& true_pose, double outcome_threshold,
             std::uint64_t seed, bool noise = true);
  std::string describe() const override;
  GraspOutcome execute(const Pose& g) override;
  std::optional<Pose> true_pose() const override { return true_; }
  std::optional<bool> probe_stable(const Pose& g) const override;

 private:
  std::shared_ptr<const ObjectModel> model_;
  Pose true_;
  double threshold_;
  bool noise_;
  std::uint64_t seed_;
  std::uint64_t count_ = 0;
};

/// Arguments a world factory receives: the text after "prefix:" in --world,
/// the object model (for worlds that simulate from it), the true pose if
/// given, and a seed.
struct WorldRequest {
  std::string spec;  ///< e.g. "3f" for "sim:3f", "tcp://127.0.0.1:5000" for "jsonl:tcp://..."
  std::shared_ptr<const ObjectModel> model;
  std::optional<Pose> true_pose;
  double outcome_threshold = 0.5;
  std::uint64_t seed = 0;
  /// The "world" section of the planner configuration (configs/plan.json),
  /// after --set: each world kind reads its own key ("sim", "jsonl").
  nlohmann::json options = nlohmann::json::object();
};
using WorldFactory = std::function<std::unique_ptr<World>(const WorldRequest&)>;

/// Make another world kind available under "prefix:" (e.g. "sim", "jsonl").
void register_world(const std::string& prefix, WorldFactory factory);
/// "model" (or "model:") → ModelWorld (needs a true pose); "<prefix>:<spec>" →
/// the registered factory. UsageError for an unknown or not-built kind,
/// naming the module that would provide it.
std::unique_ptr<World> make_world(const std::string& world, WorldRequest req);

}  // namespace graspml::plan
