#pragma once
/// A simulated hand carried by a Cartesian arm (MuJoCo, headless), for the
/// grasp actions of thesis chapter 3 (`grasp-ml action run --platform sim:*`).
///
/// The world: a floor, box tables (pedestals), one free object standing on
/// the first table, and an arm of three slide joints (world x, y, z) and a
/// hinge about the vertical (yaw), all driven by position actuators with the
/// arm's weight compensated. The hand (sim_hands.hpp, the same MJCF as
/// `grasp-ml record --hand sim:*`) hangs from the yaw joint with its grasp
/// frame G at the joint's origin, so the arm's joint positions are the grasp
/// centre in the world; G's approach axis z is horizontal, at angle `yaw`
/// from world +x, G's y axis is world up and x = y × z the closing direction.
///
/// The class exposes only what a robot would see or command: arm setpoints,
/// finger position targets with force limits, joint positions, actuator
/// forces, taxel forces, a wrist force/torque sensor and the contact force of
/// the hand with the environment; the object pose is ground truth for logs
/// and tests. Deterministic: no randomness inside.
#include <array>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "graspml/data/hand_spec.hpp"
#include "graspml/sim/objects.hpp"
#include "graspml/sim/sim_hands.hpp"

namespace graspml::sim {

/// A static box whose top face is at `top` (m), centred at (x, y), half sizes hx, hy.
struct TableBox {
  double x = 0, y = 0, hx = 0.05, hy = 0.05, top = 0.2;
};

struct ArmSimOptions {
  std::string hand = "pjg";  ///< "pjg" or "3f": configs/sim/<hand>.json (hand, sim solver, sensor scale)
  std::vector<std::string> hand_sets;  ///< --set overrides on that config
  std::string object = "cylinder";     ///< configs/sim/objects.json
  double scale = 1.0;
  std::array<double, 3> object_pos{0, 0, 0};  ///< bottom centre of the object (m)
  double object_yaw = 0;                      ///< rad about z
  std::optional<double> mass, friction;       ///< default: the object's
  std::vector<TableBox> tables;
  std::array<double, 4> arm_start{0, 0, 0.3, 0};  ///< x y z (m) yaw (rad) of the grasp centre
  double timestep = 0.002;
  double arm_kp = 20000, arm_damping = 400, yaw_kp = 300, yaw_damping = 40, yaw_armature = 0.5;
  double arm_link_mass = 1.0;
  double table_friction = 0.5;
  /// The tool point (the arm's joint origin) lies this far beyond the hand's
  /// grasp centre along the approach axis: where the object's axis should be.
  double grasp_depth = 0;
};

class ArmSim {
 public:
  /// Builds and compiles the model (UsageError: unknown hand/object; DataError:
  /// a config the model cannot be built from). The hand spec is the one
  /// `record` writes for this hand (configs/hands/<hand_spec>.json).
  explicit ArmSim(const ArmSimOptions& opt);
  ~ArmSim();
  ArmSim(const ArmSim&) = delete;
  ArmSim& operator=(const ArmSim&) = delete;

  const data::HandSpec& hand_spec() const;
  const HandLayout& layout() const;
  const ObjectSpec& object() const;
  const nlohmann::json& hand_config() const;
  double timestep() const;
  double time() const;

  /// Position setpoints of the arm joints: x y z (m), yaw (rad).
  void set_arm(const std::array<double, 4>& setpoint);
  /// Position target of closing actuator k (layout().closing[k], joint units)
  /// and its force limit as a contact force in N (times force_per_newton: a
  /// torque for hinges).
  void set_closing(std::size_t k, double target, double contact_force_limit);
  /// Advance one MuJoCo step.
  void step();

  std::array<double, 4> arm_q() const;        ///< joint positions x y z yaw
  std::vector<double> closing_q() const;      ///< per closing actuator, its joint position
  std::vector<double> closing_force() const;  ///< per closing actuator, its force (N or N m)
  /// Taxel forces (N) per hand-spec sensor, row major.
  std::vector<std::vector<double>> taxel_forces() const;
  /// Hand-spec joint values (as `record` writes them).
  std::vector<double> hand_joints() const;
  /// Wrist force/torque sensor between the yaw link and the hand: |force| (N).
  double wrist_force() const;
  /// Normal force of all contacts between hand geoms and the floor or tables (N).
  double hand_environment_force() const;
  /// Ground truth: object bottom-centre position and whether it touches a hand geom.
  std::array<double, 3> object_position() const;
  bool object_touches_hand() const;
  /// Steps on which MuJoCo warned about a full contact buffer, bad
  /// accelerations or positions (a simulation fault; 0 when healthy).
  int fault_count() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace graspml::sim
