// The pjg and 3f platforms (thesis 3.4) and the kinematic world that runs them.
#include "graspml/action/platforms.hpp"

#include "graspml/action/conditions.hpp"

#include <algorithm>
#include <cmath>
#include <functional>

#include "graspml/util/error.hpp"

namespace graspml::action {
namespace {

using Vec3 = std::array<double, 3>;
Vec3 xyz(const Pose& p) { return {p.x(), p.y(), p.z()}; }
double dist(const Vec3& a, const Vec3& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}
Vec3 vec3(const std::vector<double>& v) { return {v.at(0), v.at(1), v.at(2)}; }

// ------------------------------------------------------------ arm controllers

/// Cartesian waypoint follower, shared by both arms (3.4.1: "the same
/// controllers could be used for both arms"). Guarded: reduced speed and, on a
/// platform with a wrist force sensor, stop on contact force.
class CartesianPathController : public PrimitiveController {
 public:
  CartesianPathController(std::string kind, std::vector<Vec3> waypoints, double speed, double tol, double guard_force)
      : kind_(std::move(kind)), wp_(std::move(waypoints)), speed_(speed), tol_(tol), guard_(guard_force) {}
  void enter(const SensorBus& bus) override {
    idx_ = 0;
    stopped_ = false;
    if (wp_.empty() || kind_ == "hold") wp_ = {vec3(bus.get("arm_position").data)};  // hold: latch
  }
  ControlOutput control(const SensorBus& bus) override {
    const Vec3 pos = vec3(bus.get("arm_position").data);
    if (guard_ > 0)
      if (const auto* w = bus.find("wrist_force"); w && w->data.at(0) >= guard_) stopped_ = true, wp_ = {pos}, idx_ = 0;
    while (idx_ + 1 < wp_.size() && dist(pos, wp_[idx_]) <= tol_) ++idx_;
    const auto& g = wp_[idx_];
    return {ControlType::ArmCartesian, 1, 0xF, {g[0], g[1], g[2], speed_}};
  }
  bool success(const SensorBus& bus) const override {
    return stopped_ || (idx_ + 1 == wp_.size() && dist(vec3(bus.get("arm_position").data), wp_.back()) <= tol_);
  }
  nlohmann::json describe() const override {
    nlohmann::json j = {{"controller", kind_}, {"speed", speed_}};
    if (kind_ != "hold") {
      j["waypoints"] = wp_;
      if (guard_ > 0) j["stop_at_wrist_force"] = guard_;
    }
    return j;
  }

 private:
  std::string kind_;
  std::vector<Vec3> wp_;
  double speed_, tol_, guard_;
  std::size_t idx_ = 0;
  bool stopped_ = false;
};

// ------------------------------------------------------------ hand controllers

/// Aperture controller: open, release or preshape to per-DOF apertures.
class ApertureController : public PrimitiveController {
 public:
  ApertureController(std::string kind, std::vector<double> target, double tol)
      : kind_(std::move(kind)), target_(std::move(target)), tol_(tol) {}
  ControlOutput control(const SensorBus&) override {
    return {ControlType::Hand, 1, (1u << target_.size()) - 1u, target_};
  }
  bool success(const SensorBus& bus) const override {
    const auto& a = bus.get("hand_aperture").data;
    for (std::size_t d = 0; d < target_.size(); ++d)
      if (std::abs(a.at(d) - target_[d]) > tol_) return false;
    return true;
  }
  nlohmann::json describe() const override { return {{"controller", kind_}, {"apertures", target_}}; }

 private:
  std::string kind_;
  std::vector<double> target_;
  double tol_;
};

/// Tactile force control of the grasp (3.4: "the grasping force is controlled
/// by the feedback from the tactile sensors"): close each DOF until its
/// fingers touch, then move it by gain * force error.
class ForceGraspController : public PrimitiveController {
 public:
  ForceGraspController(const PlatformSpec& s, std::string kind, std::string shape, std::vector<double> finger_targets, bool hold)
      : spec_(s), kind_(std::move(kind)), shape_(std::move(shape)), target_(std::move(finger_targets)), hold_(hold) {}
  ControlOutput control(const SensorBus& bus) override {
    const auto& a = bus.get("hand_aperture").data;
    const auto& f = bus.get("finger_force").data;
    std::vector<double> cmd(spec_.hand_dofs);
    for (int d = 0; d < spec_.hand_dofs; ++d) {
      double fm = 0, ft = 0;
      int n = 0;
      bool contact = false;
      for (std::size_t i = 0; i < spec_.fingers(); ++i) {
        if (spec_.finger_dof[i] != d) continue;
        fm += f.at(i), ft += target_[i], ++n;
        contact |= f.at(i) >= spec_.contact_threshold;
      }
      cmd[d] = contact ? std::max(0.0, a.at(d) - spec_.force_gain * (ft - fm) / std::max(n, 1)) : 0.0;
    }
    return {ControlType::Hand, 1, (1u << spec_.hand_dofs) - 1u, cmd};
  }
  bool success(const SensorBus& bus) const override {
    if (hold_) return true;  // holding goes on; grasp_stable / grasp_lost judge it
    const auto& f = bus.get("finger_force").data;
    for (std::size_t i = 0; i < spec_.fingers(); ++i)
      if (std::abs(f.at(i) - target_[i]) > spec_.force_tolerance * target_[i]) return false;
    return true;
  }
  nlohmann::json describe() const override {
    return {{"controller", kind_}, {"hand_shape", shape_}, {"finger_force_targets", target_}};
  }

 private:
  const PlatformSpec& spec_;
  std::string kind_, shape_;
  std::vector<double> target_;
  bool hold_;
};

// ------------------------------------------------------------ conditions


double num(const nlohmann::json& j, const char* key, double dflt, const std::string& where) {
  if (!j.contains(key)) return dflt;
  if (!j[key].is_number()) throw DataError(where, std::string("'") + key + "' must be a number");
  return j[key].get<double>();
}

}  // namespace

PlatformSpec PlatformSpec::from_json(const std::string& name, const nlohmann::json& j, const std::string& where) {
  PlatformSpec s;
  s.name = name;
  try {
    s.description = j.value("description", "");
    s.hand_dofs = j.at("hand_dofs").get<int>();
    s.finger_dof = j.at("finger_dof").get<std::vector<int>>();
    s.finger_names = j.at("finger_names").get<std::vector<std::string>>();
    s.max_aperture = j.at("max_aperture").get<double>();
    s.grasp_shapes = j.at("grasp_shapes").get<std::map<std::string, std::vector<double>>>();
    s.default_grasp = j.at("default_grasp").get<std::string>();
    s.preshapes = j.at("preshapes").get<std::map<std::string, std::vector<double>>>();
    s.wrist_force_sensor = j.at("wrist_force_sensor").get<bool>();
    s.speed_free = j.at("arm_speed").at("free").get<double>();
    s.speed_guarded = j.at("arm_speed").at("guarded").get<double>();
  } catch (const nlohmann::json::exception& e) {
    throw DataError(where, std::string("platform '") + name + "': " + e.what());
  }
  s.default_preshape_aperture = num(j, "default_preshape_aperture", s.default_preshape_aperture, where);
  s.friction = num(j, "friction", s.friction, where);
  s.grip_safety = num(j, "grip_safety", s.grip_safety, where);
  s.max_finger_force = num(j, "max_finger_force", s.max_finger_force, where);
  s.position_tolerance = num(j, "position_tolerance", s.position_tolerance, where);
  s.aperture_tolerance = num(j, "aperture_tolerance", s.aperture_tolerance, where);
  s.force_tolerance = num(j, "force_tolerance", s.force_tolerance, where);
  s.force_gain = num(j, "force_gain", s.force_gain, where);
  s.grasp_offset_z = num(j, "grasp_offset_z", s.grasp_offset_z, where);
  s.stable_fraction = num(j, "stable_fraction", s.stable_fraction, where);
  s.lost_fraction = num(j, "lost_fraction", s.lost_fraction, where);
  s.contact_threshold = num(j, "contact_threshold", s.contact_threshold, where);
  s.collision_force = num(j, "collision_force", s.collision_force, where);
  const auto bad = [&](const std::string& w) { throw DataError(where, "platform '" + name + "': " + w); };
  if (s.hand_dofs < 1 || s.hand_dofs > 16) bad("hand_dofs must be 1..16");
  if (s.finger_dof.empty() || s.finger_dof.size() != s.finger_names.size()) bad("finger_dof and finger_names differ in length");
  for (int d : s.finger_dof)
    if (d < 0 || d >= s.hand_dofs) bad("finger_dof entries must be DOF indices");
  if (!s.grasp_shapes.count(s.default_grasp)) bad("default_grasp is not one of grasp_shapes");
  for (const auto& [k, v] : s.grasp_shapes)
    if (v.size() != s.fingers()) bad("grasp shape '" + k + "' needs one force share per finger");
  for (const auto& [k, v] : s.preshapes)
    if (v.size() != static_cast<std::size_t>(s.hand_dofs)) bad("preshape '" + k + "' needs one aperture per DOF");
  if (s.friction <= 0 || s.grip_safety <= 0) bad("friction and grip_safety must be positive");
  return s;
}

std::unique_ptr<PrimitiveController> HandArmFactory::arm_controller(const ArmRequest& r, TranslationReport& rep) {
  const bool guarded = r.movement == "guarded";
  if (r.movement != "free" && r.movement != "guarded")
    rep.fallback(r.state, "movement '" + r.movement + "' unknown to the arm: free movement");
  const double speed = guarded ? spec_.speed_guarded : spec_.speed_free;
  double guard = 0;
  if (guarded && (!r.path.empty() || r.approach_object)) {
    if (spec_.wrist_force_sensor)
      guard = spec_.collision_force;
    else
      rep.fallback(r.state, "guarded movement: no wrist force sensor, guarded = reduced speed only");
  }
  if (!r.path.empty()) {
    std::vector<Vec3> wp;
    for (const auto& p : r.path) wp.push_back(xyz(p));
    return std::make_unique<CartesianPathController>("cartesian_path", wp, speed, spec_.position_tolerance, guard);
  }
  if (r.approach_object) {
    Vec3 g = xyz(r.object_pose);
    g[2] += spec_.grasp_offset_z;
    return std::make_unique<CartesianPathController>("approach_grasp_point", std::vector<Vec3>{g}, speed,
                                                     spec_.position_tolerance, guard);
  }
  return std::make_unique<CartesianPathController>("hold", std::vector<Vec3>{}, speed, spec_.position_tolerance, 0);
}

PlatformSpec::GraspChoice PlatformSpec::choose_grasp(const HandRequest& r, const std::string& platform,
                                                    TranslationReport& rep) const {
  GraspChoice g{r.hand_shape, {}};
  if (!grasp_shapes.count(g.shape)) {
    rep.fallback(r.state, "hand_shape '" + g.shape + "' not available on " + platform + ": default grasp '" +
                              default_grasp + "'");
    g.shape = default_grasp;
  }
  bool capped = false;
  for (double share : grasp_shapes.at(g.shape)) {
    double f = share * r.grip_force;
    if (f > max_finger_force) f = max_finger_force, capped = true;
    g.finger_forces.push_back(f);
  }
  if (capped)
    rep.fallback(r.state, "grip force " + std::to_string(r.grip_force) + " N exceeds the finger force limit " +
                              std::to_string(max_finger_force) + " N: capped");
  return g;
}

std::unique_ptr<PrimitiveController> HandArmFactory::hand_controller(const HandRequest& r, TranslationReport& rep) {
  const std::size_t nd = static_cast<std::size_t>(spec_.hand_dofs);
  switch (r.mode) {
    case HandMode::Open:
    case HandMode::Release:
      if (!r.hand_shape.empty() && r.hand_shape != "open")
        rep.fallback(r.state, "hand_shape '" + r.hand_shape + "' in a " + to_string(r.mode) + " state: the hand opens");
      return std::make_unique<ApertureController>(r.mode == HandMode::Open ? "open" : "release",
                                                  std::vector<double>(nd, spec_.max_aperture), spec_.aperture_tolerance);
    case HandMode::Preshape: {
      if (auto it = spec_.preshapes.find(r.hand_shape); it != spec_.preshapes.end())
        return std::make_unique<ApertureController>("preshape:" + r.hand_shape, it->second, spec_.aperture_tolerance);
      rep.fallback(r.state, "hand_shape '" + r.hand_shape + "' has no preshape on " + name_ + " (" +
                                std::to_string(nd) + "-DOF hand): open to " +
                                std::to_string(spec_.default_preshape_aperture) + " m");
      return std::make_unique<ApertureController>("preshape:default", std::vector<double>(nd, spec_.default_preshape_aperture),
                                                  spec_.aperture_tolerance);
    }
    case HandMode::Grasp:
    case HandMode::Hold: {
      auto g = spec_.choose_grasp(r, name_, rep);
      const bool hold = r.mode == HandMode::Hold;
      return std::make_unique<ForceGraspController>(spec_, hold ? "hold_grasp_force" : "tactile_force_grasp", g.shape,
                                                    g.finger_forces, hold);
    }
  }
  throw DataError("", "unknown hand mode");
}

std::unique_ptr<TransitionCondition> HandArmFactory::condition(const ConditionRequest& r, TranslationReport& rep) {
  const auto s = spec_;
  const std::string sensors = name_.find("pjg") != std::string::npos ? "2 taxel pads" : "3 fingertip arrays";
  switch (r.kind) {
    case ConditionKind::GraspStable:
      return tactile_condition(r.kind, s.stable_fraction * r.grip_force, s.contact_threshold, sensors);
    case ConditionKind::GraspLost:
      return tactile_condition(r.kind, s.lost_fraction * r.grip_force, s.contact_threshold, sensors);
    case ConditionKind::FingerContact:
    case ConditionKind::FingerContactLost:
      return tactile_condition(r.kind, 0, s.contact_threshold, sensors);
    case ConditionKind::Collision:
      if (!s.wrist_force_sensor) {
        rep.fallback(r.transition, "collision: no wrist force sensor on " + name_ + ", the condition never holds");
        return std::make_unique<RuleCondition>(
            nlohmann::json{{"condition", "collision"}, {"rule", "never (not sensed on this platform)"}},
            [](const SensorBus&) { return false; });
      }
      return std::make_unique<RuleCondition>(
          nlohmann::json{{"condition", "collision"}, {"rule", "wrist force >= threshold"}, {"threshold", s.collision_force}},
          [s](const SensorBus& b) { return b.scalar("wrist_force") >= s.collision_force; });
    case ConditionKind::HardwareFailure:
      return std::make_unique<RuleCondition>(
          nlohmann::json{{"condition", "hardware_failure"}, {"rule", "driver status reports a failure"}},
          [](const SensorBus& b) { return b.scalar("hardware_status") >= 0.5; });
    default:
      break;
  }
  throw DataError("", std::string("condition '") + to_string(r.kind) + "' is built by the translator");
}

// ------------------------------------------------------------ kinematic world

KinWorldConfig KinWorldConfig::from_json(const nlohmann::json& j, const std::string& where) {
  KinWorldConfig c;
  c.object_radius = num(j, "object_radius", c.object_radius, where);
  c.object_height = num(j, "object_height", c.object_height, where);
  if (j.contains("object_mass") && !j["object_mass"].is_null()) {
    c.object_mass = num(j, "object_mass", 0, where);
    if (*c.object_mass <= 0) throw DataError(where, "kin_world.object_mass must be positive");
  }
  c.pad_stiffness = num(j, "pad_stiffness", c.pad_stiffness, where);
  c.pad_length = num(j, "pad_length", c.pad_length, where);
  c.finger_speed = num(j, "finger_speed", c.finger_speed, where);
  if (j.contains("arm_start")) {
    try {
      const auto v = j["arm_start"].get<std::vector<double>>();
      if (v.size() != 3) throw DataError(where, "kin_world.arm_start needs 3 numbers");
      c.arm_start = {v[0], v[1], v[2]};
    } catch (const nlohmann::json::exception&) {
      throw DataError(where, "kin_world.arm_start needs 3 numbers");
    }
  }
  c.xy_tolerance = num(j, "xy_tolerance", c.xy_tolerance, where);
  if (j.contains("hardware_failure_at") && !j["hardware_failure_at"].is_null())
    c.hardware_failure_at = num(j, "hardware_failure_at", 0, where);
  c.gravity = num(j, "gravity", c.gravity, where);
  if (c.object_radius <= 0 || c.pad_stiffness <= 0 || c.pad_length <= 0 || c.finger_speed <= 0)
    throw DataError(where, "kin_world: radius, stiffness, pad length and finger speed must be positive");
  return c;
}

KinWorld::KinWorld(const PlatformSpec& spec, const ObjectDef& object, const KinWorldConfig& cfg)
    : spec_(spec), cfg_(cfg) {
  if (!object.pose || !object.weight) throw DataError("", "the ASM object needs a pose and a weight");
  mass_ = cfg.object_mass.value_or(*object.weight);  // 3.4.2: the real mass may differ from the declared one
  obj_ = xyz(*object.pose);
  table_z_ = obj_[2];
  arm_ = arm_target_ = cfg.arm_start;
  aperture_.assign(spec.hand_dofs, spec.max_aperture);
  aperture_target_ = aperture_;
}

std::vector<double> KinWorld::finger_forces() const {
  std::vector<double> f(spec_.fingers(), 0.0);
  // The object is between the fingers when the tool point is over its axis
  // and at the grasp height; pad overlap shrinks as the fingers slide along it.
  const double dx = arm_[0] - obj_[0], dy = arm_[1] - obj_[1];
  if (std::sqrt(dx * dx + dy * dy) > cfg_.xy_tolerance) return f;
  const double dz = (arm_[2] - spec_.grasp_offset_z) - obj_[2];
  const double overlap = std::clamp(1.0 - std::abs(dz) / cfg_.pad_length, 0.0, 1.0);
  for (std::size_t i = 0; i < f.size(); ++i) {
    const double pen = cfg_.object_radius - aperture_[spec_.finger_dof[i]];
    if (pen > 0) f[i] = cfg_.pad_stiffness * pen * overlap;
  }
  return f;
}

void KinWorld::sense(SensorBus& bus) {
  const auto f = finger_forces();
  double tot = 0;
  for (double v : f) tot += v;
  bus.set("arm_position", "arm tool point", {arm_[0], arm_[1], arm_[2]});
  bus.set("hand_aperture", spec_.name + " apertures", aperture_);
  bus.set("finger_force", spec_.name + " tactile", f);
  bus.set("tactile_total_force", spec_.name + " tactile total", {tot});
  if (spec_.wrist_force_sensor) {
    // Pressing the hand into the table below the object's base.
    const double below = table_z_ + spec_.grasp_offset_z * 0.2 - arm_[2];
    bus.set("wrist_force", "wrist F/T", {below > 0 ? cfg_.pad_stiffness * below : 0.0});
  }
  const bool failed = cfg_.hardware_failure_at && t_ >= *cfg_.hardware_failure_at - 1e-12;
  bus.set("hardware_status", "driver status", {failed ? 1.0 : 0.0});
  bus.set("object_height", "ground truth object z (not used by controllers)", {obj_[2] - table_z_});
}

void KinWorld::ArmPort::command(const ActuatorCommand& c) {
  if ((c.mask & 0x7u) == 0x7u) w->arm_target_ = {c.values[0], c.values[1], c.values[2]};
  if (c.mask & 0x8u) w->arm_speed_ = std::max(0.0, c.values[3]);
}

void KinWorld::HandPort::command(const ActuatorCommand& c) {
  for (std::size_t d = 0; d < w->aperture_target_.size(); ++d)
    if (c.mask >> d & 1u) w->aperture_target_[d] = std::clamp(c.values[d], 0.0, w->spec_.max_aperture);
}

void KinWorld::step(double dt) {
  const Vec3 before = arm_;
  const double d = dist(arm_, arm_target_), maxd = arm_speed_ * dt;
  if (d <= maxd) {
    arm_ = arm_target_;
  } else {
    for (int k = 0; k < 3; ++k) arm_[k] += (arm_target_[k] - arm_[k]) * maxd / d;
  }
  for (std::size_t k = 0; k < aperture_.size(); ++k) {
    const double e = aperture_target_[k] - aperture_[k], m = cfg_.finger_speed * dt;
    aperture_[k] += std::clamp(e, -m, m);
  }
  // The object follows the hand while friction carries its weight; otherwise
  // it stays where it is (or drops to the table) and the fingers slide off.
  const auto f = finger_forces();
  double tot = 0;
  bool all = true;
  for (double v : f) tot += v, all = all && v >= spec_.contact_threshold;
  const bool can_carry = all && spec_.friction * tot >= mass_ * cfg_.gravity;
  if (can_carry) {
    for (int k = 0; k < 3; ++k) obj_[k] += arm_[k] - before[k];
    obj_[2] = std::max(obj_[2], table_z_);
  } else if (obj_[2] > table_z_) {
    obj_[2] = table_z_;  // dropped
  }
  t_ += dt;
}

}  // namespace graspml::action
