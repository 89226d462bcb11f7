#pragma once
/// The concrete state machine (CSM) and the control architecture of thesis
/// 3.3 (Figs. 3.7-3.11): primitive controllers that return a control output
/// (values, priority, type, DOF mask) and answer success(); transition
/// conditions that answer true/false; typed sensors every controller and
/// condition may read; the control arbitrator; actuator interfaces for the
/// arm (Cartesian) and the hand; the platform as an abstract factory.
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "graspml/action/asm.hpp"

namespace graspml::action {

// ---------------------------------------------------------------- sensors

/// A typed sensor (3.3 SENSORS: "placing a type variable for each sensor", so
/// that a controller finds e.g. the clock among all sensors whatever its
/// implementation). Types used here: "clock" [s], "state_time" [s],
/// "arm_position" [x y z m], "hand_aperture" [m per hand DOF],
/// "finger_force" [N per finger], "tactile_total_force" [N],
/// "wrist_force" [N], "hardware_status" [0 ok, 1 failed].
struct Sensor {
  std::string type;
  std::string name;
  std::vector<double> data;
};

/// All sensors of a platform, read by every controller and condition.
class SensorBus {
 public:
  /// Sets (or adds) the sensor of `type`.
  void set(const std::string& type, const std::string& name, std::vector<double> data);
  /// The sensor of `type`, or nullptr.
  const Sensor* find(const std::string& type) const;
  /// The sensor of `type`; DataError naming the type if the platform lacks it.
  const Sensor& get(const std::string& type) const;
  double scalar(const std::string& type) const { return get(type).data.at(0); }
  const std::vector<Sensor>& all() const { return sensors_; }

 private:
  std::vector<Sensor> sensors_;
};

// ---------------------------------------------------------------- control

enum class ControlType { ArmCartesian, Hand };
const char* to_string(ControlType t);

/// Control output of a primitive controller (3.3, Fig. 3.8): the values (one
/// per DOF of the actuator of `type`; only the masked ones count), the
/// priority for arbitration and the mask of controlled DOFs (bit i = DOF i).
struct ControlOutput {
  ControlType type = ControlType::ArmCartesian;
  int priority = 0;
  std::uint32_t dof_mask = 0;
  std::vector<double> values;
};

/// A primitive controller (one per primitive action, 3.2): control() from the
/// sensor data, success() when its target is reached, attributes for the
/// translation report.
class PrimitiveController {
 public:
  virtual ~PrimitiveController() = default;
  /// Called when its state is entered (e.g. to latch the current pose).
  virtual void enter(const SensorBus&) {}
  virtual ControlOutput control(const SensorBus& sensors) = 0;
  virtual bool success(const SensorBus& sensors) const = 0;
  /// Kind and attributes, e.g. {"controller":"cartesian_path","speed":0.3,...}.
  virtual nlohmann::json describe() const = 0;
};

/// What a transition condition sees: all sensors, the controllers of the
/// current state (the success condition asks them) and the time in state.
struct ConditionContext {
  const SensorBus& sensors;
  const std::vector<std::unique_ptr<PrimitiveController>>& controllers;
  double time_in_state = 0;
};

/// A transition condition (3.3, Fig. 3.9): true or false.
class TransitionCondition {
 public:
  virtual ~TransitionCondition() = default;
  virtual bool holds(const ConditionContext& ctx) const = 0;
  virtual nlohmann::json describe() const = 0;
};

/// Final command for one actuator after arbitration.
struct ActuatorCommand {
  std::vector<double> values;
  std::uint32_t mask = 0;  ///< DOFs that some controller drove this step
};

/// The control arbitrator (3.3): with one output per actuator it passes it
/// through; when several outputs drive the same DOF, the highest priority
/// wins that DOF (ties: the first output in state order). `dofs` = DOFs of
/// the actuator.
ActuatorCommand arbitrate(const std::vector<ControlOutput>& outputs, ControlType type, std::size_t dofs);

// ---------------------------------------------------------------- actuators

/// Arm actuator interface (Fig. 3.11): a Cartesian position target for the
/// tool point (x y z, m) at a speed limit (m/s), DOFs 0-3, and the hand's yaw
/// about the vertical (rad), DOF 4, on arms that have a yaw joint.
class ArmActuator {
 public:
  virtual ~ArmActuator() = default;
  virtual void command(const ActuatorCommand& target_xyz_speed) = 0;
};
/// Hand actuator interface: one aperture target per hand DOF (m from the
/// hand axis; 0 = closed). A simulated hand (sim_platform.hpp) has twice as
/// many: the openings, then each DOF's contact force limit in N.
class HandActuator {
 public:
  virtual ~HandActuator() = default;
  virtual std::size_t dofs() const = 0;
  virtual void command(const ActuatorCommand& apertures) = 0;
};

// ---------------------------------------------------------------- translation

/// Everything the translator records: per state the controllers and per
/// transition the conditions it asked the factory for, plus every fall-back
/// where the platform lacked a capability (3.3 TRANSLATOR).
struct TranslationReport {
  std::string platform;
  nlohmann::json states = nlohmann::json::array();
  nlohmann::json transitions = nlohmann::json::array();
  std::vector<std::string> fallbacks;
  double grip_force = 0;  ///< total normal force derived from the declared weight [N]
  void fallback(const std::string& where, const std::string& what) { fallbacks.push_back(where + ": " + what); }
};

/// A request for an arm controller: the state's path and movement.
struct ArmRequest {
  std::string state;
  std::vector<Pose> path;       ///< waypoints; empty: approach the grasp point (guarded) or hold
  std::string movement;         ///< free | guarded
  bool approach_object = false; ///< guarded move without a path before a grasp: go to the grasp point
  Pose object_pose;
};

/// The hand's task in a state, decided by the translator from the state type.
enum class HandMode { Open, Preshape, Grasp, Hold, Release };
const char* to_string(HandMode m);

struct HandRequest {
  std::string state;
  HandMode mode = HandMode::Open;
  std::string hand_shape;  ///< as written in the ASM
  double grip_force = 0;   ///< total normal force for Grasp/Hold [N]
};

/// A request for a platform condition (everything but success and timeout,
/// which the translator builds itself from the controllers and the clock).
struct ConditionRequest {
  std::string transition;  ///< "origin -> destination"
  ConditionKind kind = ConditionKind::GraspStable;
  double grip_force = 0;
};

/// A platform as an abstract factory (3.3): it supplies the platform-specific
/// primitive controllers and transition conditions, recording in the report
/// where it falls back. It never decides the CSM's structure.
class PlatformFactory {
 public:
  virtual ~PlatformFactory() = default;
  virtual std::string name() const = 0;
  /// Friction coefficient and safety factor the translator uses for the grip
  /// force (3.2.2: "estimate the required grasping force based on the object weight").
  virtual double friction() const = 0;
  virtual double grip_safety() const = 0;
  virtual std::unique_ptr<PrimitiveController> arm_controller(const ArmRequest& r, TranslationReport& rep) = 0;
  virtual std::unique_ptr<PrimitiveController> hand_controller(const HandRequest& r, TranslationReport& rep) = 0;
  virtual std::unique_ptr<TransitionCondition> condition(const ConditionRequest& r, TranslationReport& rep) = 0;
};

// ---------------------------------------------------------------- the CSM

struct CsmTransition {
  int destination = -1;
  std::vector<std::unique_ptr<TransitionCondition>> conditions;  ///< all must hold
  int asm_line = 0;
};

struct CsmState {
  std::string name;
  StateType type = StateType::Move;
  std::vector<std::unique_ptr<PrimitiveController>> controllers;
  std::vector<CsmTransition> transitions;  ///< tried in ASM order; the first whose conditions all hold fires
};

struct ConcreteStateMachine {
  std::vector<CsmState> states;
  int start = 0;
  TranslationReport report;
};

/// Default timeout for `<timeout/>` without seconds.
struct TranslateOptions {
  double default_timeout = 10.0;
  double gravity = 9.81;
};

/// The translator (3.2.2, 3.3): one CSM state per ASM state; arm controller
/// for move/transport (path, or a guarded approach to the grasp point when a
/// move without a path precedes a grasp, or hold), hand controller from the
/// state type and hand_shape (open, preshape, grasp with the force from the
/// declared weight, hold while transporting, release); success = every
/// controller of the state succeeded; timeout = time in state; the other
/// conditions from the factory. The ASM must be valid (load_asm_*).
ConcreteStateMachine translate(const AbstractStateMachine& asm_, PlatformFactory& platform,
                               const TranslateOptions& opt = {});

/// Human-readable CSM and fall-backs (what `grasp-ml action translate` prints).
std::string format_report(const TranslationReport& r);

}  // namespace graspml::action
