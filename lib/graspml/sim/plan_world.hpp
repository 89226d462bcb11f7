#pragma once
/// plan's world on a MuJoCo simulated hand (`grasp-ml plan run --world sim:3f`):
/// the grasp G = (x, y, θ°) the planner chose is executed by the same driver
/// and grasp protocol as `grasp-ml record --hand sim:<hand> --strategy grid`
/// (approach, guarded close, hold, lift, ±90° rotations), so the world answers
/// in the units and channels the GP object model of thesis 5.3.2 was fitted on.
///
/// The object stands at its true pose O = (x0, y0, θ0°). Because the table is
/// a plane and the grid records the hand relative to an object at the origin,
/// the world executes the grid grasp at the relative pose
///   u = cos θ0 (x − x0) + sin θ0 (y − y0),  v = −sin θ0 (x − x0) + cos θ0 (y − y0),
///   φ = θ − θ0,
/// the same transform as plan::GpObjectModel::relative_inputs — a rigid motion
/// of hand and object together, which leaves the physics unchanged.
///
/// T* is the joint configuration at the end of closing (the last recorded
/// sample, what `gp fit --outputs joints` models), in the object model's
/// channel order, matched by joint name. The outcome is the lift test's label
/// (quality > 0.5); quality is the driver's quality in [0, 1].
#if GRASPML_SIM_HAS_PLAN
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "graspml/plan/world.hpp"
#include "graspml/sim/sim_driver.hpp"

namespace graspml::sim {

struct SimWorldOptions {
  SimOptions sim;                     ///< hand, object, scale, seed, --set overrides; strategy is forced to "grid"
  plan::Pose true_pose = plan::Pose::Zero();  ///< x0, y0 in m, θ0 in degrees
  std::vector<std::string> channels;  ///< the object model's measurement names (hand-spec joint names)
};

class SimWorld final : public plan::World {
 public:
  /// UsageError for an unknown hand/object or a channel that is not a joint
  /// of the simulated hand (naming the hand's joints).
  explicit SimWorld(SimWorldOptions opt);
  ~SimWorld() override;

  std::string describe() const override;
  /// Runs one simulated grasp. IoError when the simulation is invalid
  /// (contact buffers overflowed or the solver became unstable).
  plan::GraspOutcome execute(const plan::Pose& g) override;
  std::optional<plan::Pose> true_pose() const override { return opt_.true_pose; }
  /// Simulates `g` on a separate copy of the hand (no effect on execute);
  /// the grasp just executed is answered from its outcome.
  std::optional<bool> probe_stable(const plan::Pose& g) const override;

  /// The relative pose (u, v, φ°) at which grasp `g` meets the object.
  plan::Pose relative_pose(const plan::Pose& g) const;
  std::size_t executed() const { return count_; }

 private:
  struct Run {
    plan::GraspOutcome outcome;
    TrialOutcome trial;
  };
  Run simulate(SimDriver& driver, std::size_t index, const plan::Pose& g) const;

  SimWorldOptions opt_;
  std::unique_ptr<SimDriver> driver_;
  mutable std::unique_ptr<SimDriver> probe_;
  std::vector<std::size_t> joint_index_;  ///< channel -> hand-spec joint
  std::size_t count_ = 0;
  std::optional<std::pair<plan::Pose, bool>> last_;
};

/// Register "sim" with plan::register_world: `sim:<hand>` builds a SimWorld
/// from the request's true pose, model channels and options["sim"]
/// ({"object", "scale", "set": [...]}, configs/plan.json "world").
void register_plan_world();

}  // namespace graspml::sim
#endif
