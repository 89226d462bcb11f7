#pragma once
/// The two platforms of thesis 3.4 as abstract factories (pjg: 1-DOF
/// parallel-jaw gripper with taxel pads; 3f: three-finger hand with fingertip
/// arrays and a wrist force sensor; both on a Cartesian arm), and the
/// deterministic kinematic world ("kin:pjg", "kin:3f") that executes their
/// CSMs. Capabilities and thresholds: configs/actions/platforms.json.
#include <array>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "graspml/action/runtime.hpp"

namespace graspml::learn {
struct ModelBundle;
}

namespace graspml::action {

class BundleStability;  // sim_platform.hpp

/// A hand+arm platform: capabilities and the thresholds of its conditions.
struct PlatformSpec {
  std::string name;  ///< "pjg" or "3f"
  std::string description;
  int hand_dofs = 1;
  std::vector<int> finger_dof;  ///< DOF that drives each finger / pad
  std::vector<std::string> finger_names;
  double max_aperture = 0.05;
  std::map<std::string, std::vector<double>> grasp_shapes;  ///< shape -> force share per finger
  std::string default_grasp;
  std::map<std::string, std::vector<double>> preshapes;  ///< shape -> aperture per DOF
  double default_preshape_aperture = 0.04;
  bool wrist_force_sensor = false;
  double friction = 0.8, grip_safety = 2, max_finger_force = 40;
  double speed_free = 0.3, speed_guarded = 0.1;
  double position_tolerance = 0.002, aperture_tolerance = 0.001, force_tolerance = 0.1, force_gain = 3e-4;
  double grasp_offset_z = 0.05;
  double stable_fraction = 0.8, lost_fraction = 0.3, contact_threshold = 0.2, collision_force = 20;

  /// From the platform's section of platforms.json (`where` for messages).
  static PlatformSpec from_json(const std::string& name, const nlohmann::json& j, const std::string& where);
  std::size_t fingers() const { return finger_dof.size(); }

  /// The grasp a Grasp/Hold request becomes on this platform, shared by every
  /// factory: the requested hand shape or, lacking it, the default grasp, and
  /// each finger's share of the grip force capped at max_finger_force; both
  /// fall-backs go to the report under `platform`.
  struct GraspChoice {
    std::string shape;
    std::vector<double> finger_forces;
  };
  GraspChoice choose_grasp(const HandRequest& r, const std::string& platform, TranslationReport& rep) const;
};

/// The factory of one platform (3.3 TRANSLATOR: "each platform is represented
/// by an abstract factory"). Shared arm controllers, hand controllers and
/// conditions specific to the platform's kinematics and sensors.
class HandArmFactory : public PlatformFactory {
 public:
  explicit HandArmFactory(PlatformSpec spec, std::string name) : spec_(std::move(spec)), name_(std::move(name)) {}
  std::string name() const override { return name_; }
  double friction() const override { return spec_.friction; }
  double grip_safety() const override { return spec_.grip_safety; }
  std::unique_ptr<PrimitiveController> arm_controller(const ArmRequest& r, TranslationReport& rep) override;
  std::unique_ptr<PrimitiveController> hand_controller(const HandRequest& r, TranslationReport& rep) override;
  std::unique_ptr<TransitionCondition> condition(const ConditionRequest& r, TranslationReport& rep) override;
  const PlatformSpec& spec() const { return spec_; }

 private:
  PlatformSpec spec_;
  std::string name_;
};

/// The kinematic world: see platforms.json "kin_world". Deterministic.
struct KinWorldConfig {
  double object_radius = 0.03, object_height = 0.12;
  std::optional<double> object_mass;  ///< actual mass; unset = the ASM's declared weight
  double pad_stiffness = 2000, pad_length = 0.03, finger_speed = 0.1;
  std::array<double, 3> arm_start{0.2, 0.5, 0.4};
  double xy_tolerance = 0.01;
  std::optional<double> hardware_failure_at;
  double gravity = 9.81;
  static KinWorldConfig from_json(const nlohmann::json& j, const std::string& where);
};

class KinWorld : public World {
 public:
  KinWorld(const PlatformSpec& spec, const ObjectDef& object, const KinWorldConfig& cfg);
  void sense(SensorBus& bus) override;
  ArmActuator& arm() override { return arm_port_; }
  HandActuator& hand() override { return hand_port_; }
  void step(double dt) override;
  /// Object base position (for tests).
  const std::array<double, 3>& object_position() const { return obj_; }
  double actual_mass() const { return mass_; }
  nlohmann::json info() const override { return {{"actual_mass", mass_}}; }

 private:
  struct ArmPort : ArmActuator {
    KinWorld* w;
    explicit ArmPort(KinWorld* k) : w(k) {}
    void command(const ActuatorCommand& c) override;
  };
  struct HandPort : HandActuator {
    KinWorld* w;
    explicit HandPort(KinWorld* k) : w(k) {}
    std::size_t dofs() const override { return static_cast<std::size_t>(w->spec_.hand_dofs); }
    void command(const ActuatorCommand& c) override;
  };
  std::vector<double> finger_forces() const;

  ArmPort arm_port_{this};
  HandPort hand_port_{this};

  PlatformSpec spec_;
  KinWorldConfig cfg_;
  double mass_;
  double table_z_;
  std::array<double, 3> arm_, arm_target_, obj_;
  double arm_speed_ = 0;
  std::vector<double> aperture_, aperture_target_;
  double t_ = 0;
};

/// A platform ready to translate and run: its factory, its spec and the
/// configuration its world is built from (make_world, sim_platform.hpp).
struct Platform {
  std::unique_ptr<PlatformFactory> factory;
  PlatformSpec spec;
  std::string id;       ///< e.g. "sim:3f"
  std::string backend;  ///< "kin" (kinematic world) or "sim" (MuJoCo)
  nlohmann::json config;
  /// With --stability: the on-line classifier its conditions share (sim_platform.hpp).
  std::shared_ptr<BundleStability> stability;
};

/// "kin:pjg", "kin:3f" (sections pjg, 3f and the kinematic world) or
/// "sim:pjg", "sim:3f" (sections sim_pjg, sim_3f and the MuJoCo world).
/// `config` = platforms.json content. UsageError for another id. With a
/// `stability` bundle, grasp_stable / grasp_lost use its classifier; the
/// bundle's hand must be the platform's (DataError naming both otherwise);
/// kin platforms have no taxel arrays to feed it (UsageError).
/// Defined in sim_platform.cpp, which knows both backends.
Platform make_platform(const std::string& id, const nlohmann::json& config,
                       std::shared_ptr<const learn::ModelBundle> stability = nullptr, const std::string& stability_path = "");

}  // namespace graspml::action
