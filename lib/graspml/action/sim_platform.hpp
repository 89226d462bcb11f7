#pragma once
/// The two platforms of thesis 3.4 on the MuJoCo simulation ("sim:pjg",
/// "sim:3f"): the simulated hands of `grasp-ml record` (sim/sim_hands.hpp),
/// each carried by a Cartesian arm (sim/arm_sim.hpp) over a table with the
/// ASM's object. They differ in kinematics (one coupled opening DOF in m vs
/// three finger DOFs, each a proximal and a distal hinge, in a normalised
/// opening 1 = open .. 0 = closed) and sensors (two 14x6 pads vs three 13x6
/// distal arrays and a wrist force/torque sensor).
///
/// Their primitive controllers and conditions read only the platform's own
/// simulated sensors, published on the SensorBus with these types:
///   arm_position [x y z m], arm_yaw [rad], hand_aperture [per hand DOF],
///   finger_force [N per tactile array: sum of its taxels], tactile_total_force [N],
///   tactile_image [counts of every taxel, hand-spec order, as `record` writes them],
///   hand_joints [hand-spec joints], actuator_force [per closing actuator, N or N m],
///   collision_force [N, hand against table/floor contacts], wrist_force [N, 3f only,
///   tared at the start], hardware_status [1 after a simulation fault], object_height
///   [ground truth for logs; no controller or condition reads it].
/// grasp_stable / grasp_lost use the tactile total-force rule, or with a
/// model bundle (`--stability`) its classifier, fed on-line through
/// temporal::StreamProcessor with the samples `record` stores (taxel counts
/// and joints at 100 Hz from the start of the grasp state, i.e. before
/// contact). grasp_stable = the classifier says stable at the current sample;
/// together with success (the guarded close has settled) that is the end of
/// closing, the sample a `grasp-ml train` bundle was trained on; such a
/// one-shot verdict then stands while the object is transported. grasp_lost
/// uses the classifier (unstable for unstable_samples samples in a row) only
/// for a bundle trained on several samples per grasp (eval --continuous),
/// else the force rule (a listed fall-back).
/// Parameters: configs/actions/platforms.json sections sim_pjg, sim_3f, sim_world.
#include <array>
#include <memory>
#include <optional>
#include <string>

#include "graspml/action/platforms.hpp"
#include "graspml/sim/arm_sim.hpp"

namespace graspml::learn {
struct ModelBundle;
}

namespace graspml::action {

/// Simulation-specific values of a sim platform ("sim" object of its section).
struct SimHandParams {
  double close_speed = 0.05;   ///< opening units/s while closing before contact
  double free_force = 20;      ///< contact force limit while opening or preshaping [N]
  double settle_time = 0.1;    ///< grasp success: fingers in contact and still for this long [s]
  double settle_tolerance = 5e-4;  ///< max opening change over settle_time
  double yaw_tolerance = 0.03;     ///< [rad]
  double grasp_depth = 0;          ///< object axis this far beyond the grasp frame origin along the approach [m]
  int unstable_samples = 10;       ///< bundle grasp_lost: this many consecutive unstable samples
  /// 3f: proximal joint targets at opening 1 and 0 (rad); unset: the record protocol's range.
  std::optional<std::array<double, 2>> proximal_range;
  bool distal_parallel = false;    ///< 3f: distal joints mirror the proximal ones (parallel pinch)
  static SimHandParams from_json(const nlohmann::json& j, const std::string& where);
};

/// "sim_world" of platforms.json.
struct SimWorldConfig {
  std::string object;                 ///< configs/sim/objects.json name; "" = the ASM object's class
  std::optional<double> object_mass;  ///< actual mass; unset = the declared weight (3.4.2)
  std::optional<double> object_friction;
  double timestep = 0.002;
  std::array<double, 4> arm_start{0.2, 0.5, 0.4, 1.5707963267948966};
  double yaw_speed = 1.5;  ///< [rad/s]
  double arm_accel = 1.0;  ///< setpoint acceleration limit [m/s^2]
  double pedestal_half = 0.045;
  std::vector<sim::TableBox> extra_tables;  ///< e.g. the place table
  std::optional<double> hardware_failure_at;
  double arm_kp = 20000, arm_damping = 400, yaw_kp = 300, yaw_damping = 40;
  static SimWorldConfig from_json(const nlohmann::json& j, const std::string& where);
};

/// The on-line classifier of a bundle shared by a run's controllers and
/// conditions: a new sequence begins when a grasp state is entered; each
/// control step's sample is fed once (deduplicated by the clock).
class BundleStability {
 public:
  /// Refuses (DataError, naming both) a bundle trained for another hand.
  BundleStability(std::shared_ptr<const learn::ModelBundle> bundle, const data::HandSpec& platform_hand,
                  const std::string& where, int unstable_samples);
  ~BundleStability();
  void begin();
  void observe(const SensorBus& bus);
  /// Called when the transport begins: a one-shot bundle's verdict at the end
  /// of closing (the last sample observed) stands for the rest of the grasp.
  void latch();
  /// Per-sample bundle: the current sample's label. One-shot bundle: the
  /// latched verdict once transporting, else the current sample's label.
  bool stable() const { return latched_ >= 0 && !per_sample() ? latched_ == 1 : label_ == 1; }
  bool lost() const { return unstable_run_ >= unstable_samples_; }
  double probability() const { return probability_; }
  std::size_t samples() const { return samples_; }
  std::string describe() const;
  /// The bundle's extraction sample mode: "last" (grasp-ml train, thesis
  /// 4.2) = trained on the end of closing only; any other ("first_last" from
  /// grasp-ml eval --continuous --save-model, 4.3; "all") = trained on several
  /// samples per grasp, so it may judge every sample of a held object.
  std::string sample_mode() const;
  bool per_sample() const;
  /// Every classified sample: time, probability, label (for the run log).
  nlohmann::json trace_json() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int label_ = -1, unstable_run_ = 0, unstable_samples_, latched_ = -1;
  double probability_ = 0, last_clock_ = -1;
  std::size_t samples_ = 0;
  std::vector<double> trace_t_, trace_p_;
  std::vector<int> trace_l_;
};

/// Factory of a sim platform (3.3 TRANSLATOR).
class SimFactory : public PlatformFactory {
 public:
  SimFactory(PlatformSpec spec, SimHandParams sim, std::string name, std::shared_ptr<BundleStability> stability);
  std::string name() const override { return name_; }
  double friction() const override { return spec_.friction; }
  double grip_safety() const override { return spec_.grip_safety; }
  std::unique_ptr<PrimitiveController> arm_controller(const ArmRequest& r, TranslationReport& rep) override;
  std::unique_ptr<PrimitiveController> hand_controller(const HandRequest& r, TranslationReport& rep) override;
  std::unique_ptr<TransitionCondition> condition(const ConditionRequest& r, TranslationReport& rep) override;
  const PlatformSpec& spec() const { return spec_; }

 private:
  PlatformSpec spec_;
  SimHandParams sim_;
  std::string name_;
  std::shared_ptr<BundleStability> stability_;
};

/// The simulated world of a sim platform: MuJoCo stepped `dt / timestep`
/// times per control step, actuator ports that ramp the arm setpoint at the
/// commanded speed and map hand DOFs to the closing actuators.
class SimWorld : public World {
 public:
  SimWorld(const PlatformSpec& spec, const SimHandParams& hp, const ObjectDef& object, const SimWorldConfig& cfg);
  ~SimWorld() override;
  void sense(SensorBus& bus) override;
  ArmActuator& arm() override;
  HandActuator& hand() override;
  void step(double dt) override;
  double actual_mass() const;
  nlohmann::json info() const override;
  const sim::ArmSim& sim() const;
  /// Names the object model used and any substitutions (for the report).
  const std::vector<std::string>& notes() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The world a platform runs in: KinWorld for kin:*, SimWorld for sim:*.
std::unique_ptr<World> make_world(const Platform& p, const ObjectDef& object);

/// The sim hand's spec (what a bundle must have been trained for): the hand
/// spec of configs/sim/<hand>.json. `hand` = "pjg" or "3f".
data::HandSpec sim_hand_spec(const std::string& hand);

}  // namespace graspml::action
