// sim:pjg and sim:3f (thesis 3.4 on the MuJoCo simulation): controllers,
// conditions and the simulated world.
#include "graspml/action/sim_platform.hpp"

#include "graspml/action/conditions.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <functional>
#include <limits>

#include "graspml/learn/model_bundle.hpp"
#include "graspml/temporal/stream.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"

namespace graspml::action {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
using Vec4 = std::array<double, 4>;  // x y z yaw

double num(const nlohmann::json& j, const char* key, double dflt, const std::string& where) {
  if (!j.contains(key) || j[key].is_null()) return dflt;
  if (!j[key].is_number()) throw DataError(where, std::string("'") + key + "' must be a number");
  return j[key].get<double>();
}

double wrap(double a) { return std::remainder(a, 2 * 3.14159265358979323846); }

/// Yaw of a pose's approach axis (its z column) about the vertical, or NaN
/// when the approach is vertical: a Cartesian arm with one yaw joint can only
/// turn the hand about the vertical (the hand's y axis stays up).
double pose_yaw(const Pose& p) {
  const double zx = p.m[2], zy = p.m[6];
  return std::hypot(zx, zy) > 0.5 ? std::atan2(zy, zx) : kNaN;
}

// ------------------------------------------------------------ arm

/// Cartesian waypoint follower with yaw for the simulated arm. Guarded: the
/// reduced speed and, with a wrist force/torque sensor, a stop on its force.
class SimPathController : public PrimitiveController {
 public:
  SimPathController(std::string kind, std::vector<Vec4> wp, double speed, double tol, double yaw_tol, double guard)
      : kind_(std::move(kind)), wp_(std::move(wp)), speed_(speed), tol_(tol), yaw_tol_(yaw_tol), guard_(guard) {}
  void enter(const SensorBus& bus) override {
    idx_ = 0;
    stopped_ = false;
    over_ = 0;
    const auto& p = bus.get("arm_position").data;
    double yaw = bus.scalar("arm_yaw");
    if (kind_ == "hold" || wp_.empty()) wp_ = {{p.at(0), p.at(1), p.at(2), yaw}};
    active_ = wp_;
    for (auto& w : active_) {  // unknown yaw: keep the current one; else the nearest equivalent turn
      w[3] = std::isnan(w[3]) ? yaw : yaw + wrap(w[3] - yaw);
      yaw = w[3];
    }
  }
  ControlOutput control(const SensorBus& bus) override {
    if (guard_ > 0)
      if (const auto* w = bus.find("wrist_force"); w && !stopped_ &&
                                                    (over_ = w->data.at(0) >= guard_ ? over_ + 1 : 0) >= kGuardSamples) {
        const auto& p = bus.get("arm_position").data;
        stopped_ = true;
        active_ = {{p.at(0), p.at(1), p.at(2), bus.scalar("arm_yaw")}};
        idx_ = 0;
      }
    while (idx_ + 1 < active_.size() && reached(bus, active_[idx_])) ++idx_;
    const auto& g = active_[idx_];
    return {ControlType::ArmCartesian, 1, 0x1F, {g[0], g[1], g[2], speed_, g[3]}};
  }
  bool success(const SensorBus& bus) const override {
    return stopped_ || (idx_ + 1 == active_.size() && reached(bus, active_.back()));
  }
  nlohmann::json describe() const override {
    nlohmann::json j = {{"controller", kind_}, {"speed", speed_}};
    if (kind_ != "hold") {
      nlohmann::json w = nlohmann::json::array();
      for (const auto& p : wp_) w.push_back({p[0], p[1], p[2]});
      j["waypoints"] = w;
      nlohmann::json y = nlohmann::json::array();
      for (const auto& p : wp_) y.push_back(std::isnan(p[3]) ? nlohmann::json(nullptr) : nlohmann::json(p[3]));
      j["yaw"] = y;
      if (guard_ > 0) j["stop_at_wrist_force"] = guard_;
    }
    return j;
  }

 private:
  bool reached(const SensorBus& bus, const Vec4& w) const {
    const auto& p = bus.get("arm_position").data;
    const double d = std::hypot(p.at(0) - w[0], p.at(1) - w[1], p.at(2) - w[2]);
    return d <= tol_ && std::abs(wrap(bus.scalar("arm_yaw") - w[3])) <= yaw_tol_;
  }
  std::string kind_;
  std::vector<Vec4> wp_, active_;
  double speed_, tol_, yaw_tol_, guard_;
  std::size_t idx_ = 0;
  bool stopped_ = false;
  int over_ = 0;
  // A contact pushes for longer than the jerk of the fingers' own motion,
  // which the wrist sensor also feels: stop after this many control steps.
  static constexpr int kGuardSamples = 3;
};

// ------------------------------------------------------------ hand

/// Opening to per-DOF targets (open, release, preshape) at the free-motion
/// force limit; succeeds when the joint readings reach the targets, or when
/// the fingers have stopped short of them for settle_time (a finger held by
/// the object or a link: opening further would take more than the free force).
class SimOpeningController : public PrimitiveController {
 public:
  SimOpeningController(std::string kind, std::vector<double> target, double tol, const SimHandParams& hp)
      : kind_(std::move(kind)), target_(std::move(target)), tol_(tol), hp_(hp) {}
  void enter(const SensorBus&) override { history_.clear(); }
  ControlOutput control(const SensorBus& bus) override {
    const std::size_t n = target_.size();
    std::vector<double> v = target_;
    v.resize(2 * n, hp_.free_force);
    const double t = bus.scalar("state_time");
    history_.push_back({t, bus.get("hand_aperture").data});
    while (history_.size() > 1 && history_.front().first < t - hp_.settle_time - 1e-9) history_.pop_front();
    return {ControlType::Hand, 1, (1u << (2 * n)) - 1u, v};
  }
  bool success(const SensorBus& bus) const override {
    const auto& a = bus.get("hand_aperture").data;
    bool at = true;
    for (std::size_t d = 0; d < target_.size(); ++d) at = at && std::abs(a.at(d) - target_[d]) <= tol_;
    return at || stalled(history_, hp_);
  }
  nlohmann::json describe() const override {
    return {{"controller", kind_}, {"apertures", target_}, {"force_limit", hp_.free_force}};
  }

  /// No DOF moved more than settle_tolerance during the last settle_time.
  static bool stalled(const std::deque<std::pair<double, std::vector<double>>>& h, const SimHandParams& hp) {
    if (h.empty() || h.back().first - h.front().first < hp.settle_time - 1e-9) return false;
    for (std::size_t d = 0; d < h.front().second.size(); ++d) {
      double lo = 1e30, hi = -1e30;
      for (const auto& e : h) lo = std::min(lo, e.second[d]), hi = std::max(hi, e.second[d]);
      if (hi - lo > hp.settle_tolerance) return false;
    }
    return true;
  }

 private:
  std::string kind_;
  std::vector<double> target_;
  double tol_;
  SimHandParams hp_;
  std::deque<std::pair<double, std::vector<double>>> history_;
};

/// The guarded close of the simulated hands (as `record`'s protocol, thesis
/// 4.5.2): each DOF's target moves towards closed at close_speed until its
/// fingers touch, then goes to closed so that the actuator's force limit, set
/// to the finger's share of the grip force from the declared weight (3.2.2),
/// decides the squeeze. Success: every finger in contact and the joints still
/// for settle_time. Holding (transport) keeps the squeeze and always succeeds.
class SimGraspController : public PrimitiveController {
 public:
  SimGraspController(const PlatformSpec& s, const SimHandParams& h, std::string kind, std::string shape,
                     std::vector<double> finger_force, bool hold, std::shared_ptr<BundleStability> st)
      : spec_(s), hp_(h), kind_(std::move(kind)), shape_(std::move(shape)), force_(std::move(finger_force)),
        hold_(hold), stability_(std::move(st)) {}
  void enter(const SensorBus& bus) override {
    start_ = bus.get("hand_aperture").data;
    history_.clear();
    touched_.assign(spec_.hand_dofs, hold_);
    if (stability_ && !hold_) stability_->begin();  // a grasp's sequence starts before contact, as recorded
    if (stability_ && hold_) stability_->latch();
  }
  ControlOutput control(const SensorBus& bus) override {
    if (stability_) stability_->observe(bus);
    const auto& f = bus.get("finger_force").data;
    const double t = bus.scalar("state_time");
    const std::size_t n = static_cast<std::size_t>(spec_.hand_dofs);
    std::vector<double> v(2 * n, 0.0);
    for (std::size_t d = 0; d < n; ++d) {
      double fd = 0;
      for (std::size_t i = 0; i < spec_.fingers(); ++i)
        if (spec_.finger_dof[i] == static_cast<int>(d)) {
          if (f.at(i) >= spec_.contact_threshold) touched_[d] = true;
          fd = std::max(fd, force_[i]);
        }
      v[d] = touched_[d] ? 0.0 : std::max(0.0, start_.at(d) - hp_.close_speed * t);
      v[n + d] = fd;
    }
    history_.push_back({t, bus.get("hand_aperture").data});
    while (history_.size() > 1 && history_.front().first < t - hp_.settle_time - 1e-9) history_.pop_front();
    return {ControlType::Hand, 1, (1u << (2 * n)) - 1u, v};
  }
  bool success(const SensorBus& bus) const override {
    if (hold_) return true;  // holding goes on; grasp_stable / grasp_lost judge it
    const auto& f = bus.get("finger_force").data;
    for (std::size_t i = 0; i < spec_.fingers(); ++i)
      if (f.at(i) < spec_.contact_threshold) return false;
    return SimOpeningController::stalled(history_, hp_);
  }
  nlohmann::json describe() const override {
    nlohmann::json j = {{"controller", kind_}, {"hand_shape", shape_}, {"finger_force_limits", force_}};
    if (!hold_) j["close_speed"] = hp_.close_speed, j["settle_time"] = hp_.settle_time;
    return j;
  }

 private:
  const PlatformSpec& spec_;
  SimHandParams hp_;
  std::string kind_, shape_;
  std::vector<double> force_;
  bool hold_;
  std::shared_ptr<BundleStability> stability_;
  std::vector<double> start_;
  std::vector<bool> touched_;
  std::deque<std::pair<double, std::vector<double>>> history_;
};

// ------------------------------------------------------------ conditions

}  // namespace

SimHandParams SimHandParams::from_json(const nlohmann::json& j, const std::string& where) {
  SimHandParams p;
  p.close_speed = num(j, "close_speed", p.close_speed, where);
  p.free_force = num(j, "free_force", p.free_force, where);
  p.settle_time = num(j, "settle_time", p.settle_time, where);
  p.settle_tolerance = num(j, "settle_tolerance", p.settle_tolerance, where);
  p.yaw_tolerance = num(j, "yaw_tolerance", p.yaw_tolerance, where);
  p.grasp_depth = num(j, "grasp_depth", p.grasp_depth, where);
  p.unstable_samples = static_cast<int>(num(j, "unstable_samples", p.unstable_samples, where));
  if (j.contains("proximal_range")) {
    try {
      const auto v = j["proximal_range"].get<std::vector<double>>();
      if (v.size() != 2) throw DataError(where, "sim.proximal_range must be [open, closed] in rad");
      p.proximal_range = std::array<double, 2>{v[0], v[1]};
    } catch (const nlohmann::json::exception&) {
      throw DataError(where, "sim.proximal_range must be [open, closed] in rad");
    }
  }
  p.distal_parallel = j.value("distal_parallel", false);
  if (!(p.close_speed > 0 && p.free_force > 0 && p.settle_time > 0 && p.settle_tolerance > 0 && p.yaw_tolerance > 0) ||
      p.unstable_samples < 1)
    throw DataError(where, "sim: close_speed, free_force, settle_time, settle_tolerance, yaw_tolerance must be "
                           "positive and unstable_samples at least 1");
  return p;
}

SimWorldConfig SimWorldConfig::from_json(const nlohmann::json& j, const std::string& where) {
  SimWorldConfig c;
  try {
    c.object = j.value("object", std::string());
    if (j.contains("object_mass") && !j["object_mass"].is_null()) c.object_mass = j["object_mass"].get<double>();
    if (j.contains("object_friction") && !j["object_friction"].is_null())
      c.object_friction = j["object_friction"].get<double>();
    if (j.contains("arm_start")) {
      const auto v = j["arm_start"].get<std::vector<double>>();
      if (v.size() != 4) throw DataError(where, "sim_world.arm_start needs x y z yaw");
      c.arm_start = {v[0], v[1], v[2], v[3]};
    }
    for (const auto& t : j.value("extra_tables", nlohmann::json::array())) {
      const auto v = t.get<std::vector<double>>();
      if (v.size() != 5) throw DataError(where, "sim_world.extra_tables: each table is [x, y, half_x, half_y, top]");
      c.extra_tables.push_back({v[0], v[1], v[2], v[3], v[4]});
    }
    if (j.contains("hardware_failure_at") && !j["hardware_failure_at"].is_null())
      c.hardware_failure_at = j["hardware_failure_at"].get<double>();
  } catch (const nlohmann::json::exception& e) {
    throw DataError(where, std::string("sim_world: ") + e.what());
  }
  c.timestep = num(j, "timestep", c.timestep, where);
  c.yaw_speed = num(j, "yaw_speed", c.yaw_speed, where);
  c.arm_accel = num(j, "arm_accel", c.arm_accel, where);
  c.pedestal_half = num(j, "pedestal_half", c.pedestal_half, where);
  c.arm_kp = num(j, "arm_kp", c.arm_kp, where);
  c.arm_damping = num(j, "arm_damping", c.arm_damping, where);
  c.yaw_kp = num(j, "yaw_kp", c.yaw_kp, where);
  c.yaw_damping = num(j, "yaw_damping", c.yaw_damping, where);
  if (c.object_mass && !(*c.object_mass > 0)) throw DataError(where, "sim_world.object_mass must be positive");
  if (!(c.yaw_speed > 0 && c.pedestal_half > 0 && c.arm_accel > 0))
    throw DataError(where, "sim_world: yaw_speed, arm_accel and pedestal_half must be positive");
  return c;
}

// ------------------------------------------------------------ bundle

struct BundleStability::Impl {
  std::shared_ptr<const learn::ModelBundle> bundle;
  std::unique_ptr<temporal::StreamProcessor> proc;
  nlohmann::json last;
  std::vector<float> taxels, joints;
  std::vector<std::size_t> offsets;
};

BundleStability::BundleStability(std::shared_ptr<const learn::ModelBundle> bundle, const data::HandSpec& hand,
                                 const std::string& where, int unstable_samples)
    : impl_(std::make_unique<Impl>()), unstable_samples_(unstable_samples) {
  // The bundle must have been trained for exactly this hand (sensors, sizes, joints).
  bundle->check_hand(hand, where);
  impl_->bundle = std::move(bundle);
  auto* I = impl_.get();
  impl_->proc = std::make_unique<temporal::StreamProcessor>(
      *impl_->bundle, temporal::FilterParams{}, temporal::FilterInput::Label,
      [I](std::string&& line, bool) {
        auto j = nlohmann::json::parse(line);
        if (!j.contains("event")) I->last = std::move(j);
      },
      where);
  std::size_t off = 0;
  for (const auto& s : hand.sensors) impl_->offsets.push_back(off), off += static_cast<std::size_t>(s.taxel_count());
  impl_->taxels.resize(off);
  impl_->joints.resize(hand.joints.size());
}

BundleStability::~BundleStability() = default;

void BundleStability::latch() {
  if (latched_ < 0) latched_ = label_ == 1 ? 1 : 0;
}

void BundleStability::begin() {
  impl_->proc->begin("action");
  label_ = -1;
  latched_ = -1;
  unstable_run_ = 0;
  probability_ = 0;
  last_clock_ = -1;
  samples_ = 0;
}

void BundleStability::observe(const SensorBus& bus) {
  const double clock = bus.scalar("clock");
  if (clock == last_clock_ || !impl_->proc->open()) return;
  last_clock_ = clock;
  const auto& img = bus.get("tactile_image").data;
  const auto& jv = bus.get("hand_joints").data;
  if (img.size() != impl_->taxels.size() || jv.size() != impl_->joints.size())
    throw DataError("stability", "the platform's tactile image does not match the bundle's hand");
  for (std::size_t k = 0; k < img.size(); ++k) impl_->taxels[k] = static_cast<float>(img[k]);
  for (std::size_t k = 0; k < jv.size(); ++k) impl_->joints[k] = static_cast<float>(jv[k]);
  std::vector<const float*> frames;
  for (auto o : impl_->offsets) frames.push_back(impl_->taxels.data() + o);
  impl_->proc->sample(clock, frames, impl_->joints.data());
  label_ = impl_->last.value("label", -1);
  probability_ = impl_->last.value("probability", 0.0);
  unstable_run_ = label_ == 1 ? 0 : unstable_run_ + 1;
  ++samples_;
  trace_t_.push_back(clock);
  trace_p_.push_back(probability_);
  trace_l_.push_back(label_);
}

std::string BundleStability::sample_mode() const {
  return impl_->bundle->extraction.value("samples", nlohmann::json::object()).value("mode", std::string("last"));
}

// "last" (grasp-ml train's default): one sample per grasp, the end of
// closing. Any other mode ("all", eval --continuous's "first_last", ...)
// trained on several samples per grasp, including ones before contact.
bool BundleStability::per_sample() const { return sample_mode() != "last"; }

nlohmann::json BundleStability::trace_json() const {
  return {{"model", describe()}, {"sample_mode", sample_mode()}, {"time", trace_t_}, {"probability", trace_p_},
          {"label", trace_l_}};
}

std::string BundleStability::describe() const {
  const auto& b = *impl_->bundle;
  return "model bundle (" + b.model->type() + ", " + std::to_string(b.feature_names.size()) + " features, hand " +
         b.hand.name + ")";
}

// ------------------------------------------------------------ factory

SimFactory::SimFactory(PlatformSpec spec, SimHandParams sim, std::string name, std::shared_ptr<BundleStability> st)
    : spec_(std::move(spec)), sim_(sim), name_(std::move(name)), stability_(std::move(st)) {}

std::unique_ptr<PrimitiveController> SimFactory::arm_controller(const ArmRequest& r, TranslationReport& rep) {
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
    std::vector<Vec4> wp;
    bool vertical = false;
    for (const auto& p : r.path) {
      wp.push_back({p.x(), p.y(), p.z(), pose_yaw(p)});
      vertical = vertical || std::isnan(wp.back()[3]);
    }
    if (vertical)
      rep.fallback(r.state, "a waypoint's approach axis is vertical: the Cartesian arm turns only about the "
                            "vertical, the hand keeps its yaw");
    return std::make_unique<SimPathController>("cartesian_path", wp, speed, spec_.position_tolerance,
                                               sim_.yaw_tolerance, guard);
  }
  if (r.approach_object) {
    // The object's frame does not prescribe the hand's heading: the approach
    // to the grasp point keeps the yaw the previous move ended with.
    return std::make_unique<SimPathController>(
        "approach_grasp_point",
        std::vector<Vec4>{{r.object_pose.x(), r.object_pose.y(), r.object_pose.z() + spec_.grasp_offset_z, kNaN}},
        speed, spec_.position_tolerance, sim_.yaw_tolerance, guard);
  }
  return std::make_unique<SimPathController>("hold", std::vector<Vec4>{}, speed, spec_.position_tolerance,
                                             sim_.yaw_tolerance, 0);
}

std::unique_ptr<PrimitiveController> SimFactory::hand_controller(const HandRequest& r, TranslationReport& rep) {
  const std::size_t nd = static_cast<std::size_t>(spec_.hand_dofs);
  switch (r.mode) {
    case HandMode::Open:
    case HandMode::Release:
      if (!r.hand_shape.empty() && r.hand_shape != "open")
        rep.fallback(r.state, "hand_shape '" + r.hand_shape + "' in a " + to_string(r.mode) + " state: the hand opens");
      return std::make_unique<SimOpeningController>(r.mode == HandMode::Open ? "open" : "release",
                                                    std::vector<double>(nd, spec_.max_aperture),
                                                    spec_.aperture_tolerance, sim_);
    case HandMode::Preshape: {
      if (auto it = spec_.preshapes.find(r.hand_shape); it != spec_.preshapes.end())
        return std::make_unique<SimOpeningController>("preshape:" + r.hand_shape, it->second, spec_.aperture_tolerance,
                                                      sim_);
      rep.fallback(r.state, "hand_shape '" + r.hand_shape + "' has no preshape on " + name_ + " (" +
                                std::to_string(nd) + "-DOF hand): open to " +
                                std::to_string(spec_.default_preshape_aperture));
      return std::make_unique<SimOpeningController>(
          "preshape:default", std::vector<double>(nd, spec_.default_preshape_aperture), spec_.aperture_tolerance, sim_);
    }
    case HandMode::Grasp:
    case HandMode::Hold: {
      auto g = spec_.choose_grasp(r, name_, rep);
      const bool hold = r.mode == HandMode::Hold;
      return std::make_unique<SimGraspController>(spec_, sim_, hold ? "hold_grasp_force" : "guarded_close", g.shape,
                                                  g.finger_forces, hold, stability_);
    }
  }
  throw DataError("", "unknown hand mode");
}

std::unique_ptr<TransitionCondition> SimFactory::condition(const ConditionRequest& r, TranslationReport& rep) {
  const auto s = spec_;
  const std::string sensors = std::to_string(s.fingers()) + " taxel arrays (" + name_ + ")";
  switch (r.kind) {
    case ConditionKind::GraspStable: {
      if (stability_) {
        auto st = stability_;
        return std::make_unique<RuleCondition>(
            nlohmann::json{{"condition", "grasp_stable"},
                           {"rule", st->per_sample() ? "classifier says stable at the current sample"
                                                     : "classifier says stable at the end of closing"},
                           {"model", st->describe()}},
            [st](const SensorBus& b) {
              st->observe(b);
              return st->stable();
            });
      }
      return tactile_condition(r.kind, s.stable_fraction * r.grip_force, s.contact_threshold, sensors);
    }
    case ConditionKind::GraspLost: {
      if (stability_ && !stability_->per_sample())
        rep.fallback(r.transition, "grasp_lost: the stability model was trained on the end of closing only (samples " +
                                       stability_->sample_mode() +
                                       "), not on held objects: tactile total-force rule");
      if (stability_ && stability_->per_sample()) {
        auto st = stability_;
        return std::make_unique<RuleCondition>(
            nlohmann::json{{"condition", "grasp_lost"},
                           {"rule", "classifier says unstable for " + std::to_string(sim_.unstable_samples) +
                                        " consecutive samples"},
                           {"model", st->describe()}},
            [st](const SensorBus& b) {
              st->observe(b);
              return st->lost();
            });
      }
      return tactile_condition(r.kind, s.lost_fraction * r.grip_force, s.contact_threshold, sensors);
    }
    case ConditionKind::FingerContact:
    case ConditionKind::FingerContactLost:
      return tactile_condition(r.kind, 0, s.contact_threshold, sensors);
    case ConditionKind::Collision:
      if (s.wrist_force_sensor)
        return std::make_unique<RuleCondition>(
            nlohmann::json{{"condition", "collision"}, {"rule", "wrist force (tared) >= threshold"},
                           {"threshold", s.collision_force}},
            [s](const SensorBus& b) { return b.scalar("wrist_force") >= s.collision_force; });
      rep.fallback(r.transition, "collision: no wrist force sensor on " + name_ +
                                     ", the hand's contact force with the table is used");
      return std::make_unique<RuleCondition>(
          nlohmann::json{{"condition", "collision"}, {"rule", "hand-table contact force >= threshold"},
                         {"threshold", s.collision_force}},
          [s](const SensorBus& b) { return b.scalar("collision_force") >= s.collision_force; });
    case ConditionKind::HardwareFailure:
      return std::make_unique<RuleCondition>(
          nlohmann::json{{"condition", "hardware_failure"}, {"rule", "simulation fault or injected failure"}},
          [](const SensorBus& b) { return b.scalar("hardware_status") >= 0.5; });
    default:
      break;
  }
  throw DataError("", std::string("condition '") + to_string(r.kind) + "' is built by the translator");
}

// ------------------------------------------------------------ world

struct SimWorld::Impl {
  PlatformSpec spec;
  SimHandParams hp;
  SimWorldConfig cfg;
  std::unique_ptr<sim::ArmSim> sim;
  std::vector<std::string> notes;
  double table_top = 0;
  // arm port: setpoint ramped towards the target at the commanded speed
  Vec4 sp{}, target{};
  double speed = 0, v = 0;
  Vec4 seg_start{}, seg_target{};  // the straight segment being followed
  double seg_length = 0;
  // hand port
  std::vector<double> open_target, force;
  std::vector<int> dof_of;          // per closing actuator
  std::vector<double> open_q, closed_q;  // per closing actuator: joint targets at opening 1 and 0
  std::vector<int> follows;         // per closing actuator: -1, or the actuator whose angle it mirrors
  std::vector<double> force_scale;  // per closing actuator: 1, or 1/thumb factor
  std::array<double, 3> wrist_tare{};
  double wrist_tare_norm = 0;
  std::vector<double> gain, full;  // taxel counts per sensor

  struct ArmPort : ArmActuator {
    Impl* w;
    explicit ArmPort(Impl* i) : w(i) {}
    void command(const ActuatorCommand& c) override {
      if ((c.mask & 0x7u) == 0x7u) w->target = {c.values[0], c.values[1], c.values[2], w->target[3]};
      if (c.mask & 0x8u) w->speed = std::max(0.0, c.values[3]);
      if (c.values.size() > 4 && (c.mask & 0x10u)) w->target[3] = c.values[4];
    }
  } arm{this};
  struct HandPort : HandActuator {
    Impl* w;
    explicit HandPort(Impl* i) : w(i) {}
    std::size_t dofs() const override { return 2 * static_cast<std::size_t>(w->spec.hand_dofs); }
    void command(const ActuatorCommand& c) override {
      const std::size_t n = static_cast<std::size_t>(w->spec.hand_dofs);
      for (std::size_t d = 0; d < n; ++d) {
        if (c.mask >> d & 1u) w->open_target[d] = std::clamp(c.values[d], 0.0, w->spec.max_aperture);
        w->force[d] = (c.mask >> (n + d) & 1u) ? std::max(0.0, c.values[n + d]) : w->hp.free_force;
      }
    }
  } hand{this};

  std::vector<double> apertures() const {
    const auto q = sim->closing_q();
    std::vector<double> a(spec.hand_dofs, 0.0);
    std::vector<int> n(spec.hand_dofs, 0);
    for (std::size_t k = 0; k < q.size(); ++k) {
      if (follows[k] >= 0) continue;  // a mirroring joint says nothing about the opening
      a[dof_of[k]] += spec.max_aperture * (q[k] - closed_q[k]) / (open_q[k] - closed_q[k]);
      ++n[dof_of[k]];
    }
    for (int d = 0; d < spec.hand_dofs; ++d) a[d] /= std::max(1, n[d]);
    return a;
  }
};

SimWorld::SimWorld(const PlatformSpec& spec, const SimHandParams& hp, const ObjectDef& object, const SimWorldConfig& cfg)
    : impl_(std::make_unique<Impl>()) {
  Impl& I = *impl_;
  I.spec = spec;
  I.hp = hp;
  I.cfg = cfg;
  if (!object.pose || !object.weight) throw DataError("", "the ASM object needs a pose and a weight");
  sim::ArmSimOptions o;
  o.hand = spec.name == "sim_pjg" ? "pjg" : "3f";
  o.object = cfg.object;
  if (o.object.empty()) {
    const auto known = sim::ObjectSpec::known();
    if (std::find(known.begin(), known.end(), object.object_class) != known.end()) {
      o.object = object.object_class;
    } else {
      o.object = "cylinder";
      I.notes.push_back("object class '" + object.object_class + "' has no simulated model: a cylinder is used");
    }
  }
  // 3.4.2: the real mass may differ from the declared one.
  o.mass = cfg.object_mass.value_or(*object.weight);
  o.friction = cfg.object_friction;
  const Pose& p = *object.pose;
  o.object_pos = {p.x(), p.y(), p.z()};
  I.table_top = p.z();
  o.tables.push_back({p.x(), p.y(), cfg.pedestal_half, cfg.pedestal_half, p.z()});
  for (const auto& t : cfg.extra_tables) o.tables.push_back(t);
  o.arm_start = cfg.arm_start;
  o.timestep = cfg.timestep;
  o.arm_kp = cfg.arm_kp;
  o.arm_damping = cfg.arm_damping;
  o.yaw_kp = cfg.yaw_kp;
  o.yaw_damping = cfg.yaw_damping;
  o.grasp_depth = hp.grasp_depth;
  I.sim = std::make_unique<sim::ArmSim>(o);
  const auto& L = I.sim->layout();
  const double thumb = I.sim->hand_config().at("hand").value("thumb_force_factor", 1.0);
  for (std::size_t k = 0; k < L.closing.size(); ++k) {
    const auto& c = L.closing[k];
    I.dof_of.push_back(o.hand == "pjg" ? 0 : static_cast<int>(k / 2));
    // build_3f doubles the thumb's torque limits (it opposes two fingers); here
    // each finger's force comes from the grasp shape, so the factor is undone.
    double scale = c.actuator.find("thumb") != std::string::npos ? 1.0 / thumb : 1.0;
    const bool prox = c.actuator.rfind("a_jp_", 0) == 0, dist = c.actuator.rfind("a_jd_", 0) == 0;
    I.open_q.push_back(c.open);
    I.closed_q.push_back(c.closed);
    I.follows.push_back(-1);
    if (prox && hp.proximal_range) I.open_q.back() = (*hp.proximal_range)[0], I.closed_q.back() = (*hp.proximal_range)[1];
    // Parallel pinch (as the SDH's): the distal link mirrors the proximal angle,
    // so the distal taxel pads stay parallel to the approach and face the
    // object flat, as the parallel jaw's do; the proximal hinge squeezes. The
    // distal limit has headroom so that it holds the pad's attitude.
    if (dist && hp.distal_parallel && k > 0) I.follows.back() = static_cast<int>(k - 1), scale *= 2;
    I.force_scale.push_back(scale);
  }
  const int ndof = *std::max_element(I.dof_of.begin(), I.dof_of.end()) + 1;
  if (ndof != spec.hand_dofs)
    throw DataError("platforms.json:" + spec.name, "hand_dofs is " + std::to_string(spec.hand_dofs) +
                                                       " but the simulated hand has " + std::to_string(ndof));
  if (spec.fingers() != L.sensors.size())
    throw DataError("platforms.json:" + spec.name, "finger_names must name the hand's " +
                                                       std::to_string(L.sensors.size()) + " tactile arrays");
  I.open_target.assign(spec.hand_dofs, spec.max_aperture);
  I.force.assign(spec.hand_dofs, hp.free_force);
  const auto q = I.sim->arm_q();
  I.sp = I.target = I.seg_start = I.seg_target = {q[0], q[1], q[2], q[3]};
  const auto& sn = I.sim->hand_config().at("sensor");
  const double fs_force = sn.at("full_scale_force").get<double>();
  for (const auto& s : I.sim->hand_spec().sensors) {
    I.full.push_back(s.full_scale);
    I.gain.push_back(s.full_scale > 0 ? s.full_scale / fs_force : 1.0);
  }
  I.wrist_tare_norm = I.sim->wrist_force();
  I.notes.push_back("simulated object '" + o.object + "', mass " + std::to_string(*o.mass) + " kg");
}

SimWorld::~SimWorld() = default;
ArmActuator& SimWorld::arm() { return impl_->arm; }
HandActuator& SimWorld::hand() { return impl_->hand; }
double SimWorld::actual_mass() const { return impl_->sim->object().mass; }
const sim::ArmSim& SimWorld::sim() const { return *impl_->sim; }
const std::vector<std::string>& SimWorld::notes() const { return impl_->notes; }
nlohmann::json SimWorld::info() const {
  const auto o = impl_->sim->object_position();
  return {{"actual_mass", actual_mass()}, {"object", impl_->sim->object().name}, {"notes", impl_->notes},
          {"object_final_position", {o[0], o[1], o[2]}}, {"simulation_faults", impl_->sim->fault_count()},
          {"timestep", impl_->sim->timestep()}};
}

void SimWorld::sense(SensorBus& bus) {
  Impl& I = *impl_;
  const auto q = I.sim->arm_q();
  bus.set("arm_position", "arm joints x y z (grasp centre)", {q[0], q[1], q[2]});
  bus.set("arm_yaw", "arm yaw joint", {q[3]});
  bus.set("hand_aperture", I.spec.name + " opening from joint positions", I.apertures());
  const auto taxels = I.sim->taxel_forces();
  std::vector<double> per(I.spec.fingers(), 0.0), image;
  double total = 0;
  for (std::size_t s = 0; s < taxels.size(); ++s) {
    double sum = 0;
    for (double f : taxels[s]) {
      sum += f;
      // Counts as `record` stores them (no noise): what a bundle was trained on.
      const double v = I.full[s] > 0 ? std::round(std::clamp(I.gain[s] * f, 0.0, I.full[s])) : std::round(f * 1e4) / 1e4;
      image.push_back(v);
    }
    per[s] = sum;
    total += sum;
  }
  bus.set("finger_force", I.spec.name + " taxel sums", per);
  bus.set("tactile_total_force", I.spec.name + " tactile total", {total});
  bus.set("tactile_image", I.sim->hand_spec().name + " taxel counts", std::move(image));
  bus.set("hand_joints", I.sim->hand_spec().name + " joints", I.sim->hand_joints());
  bus.set("actuator_force", "closing actuators", I.sim->closing_force());
  bus.set("collision_force", "hand-table contacts", {I.sim->hand_environment_force()});
  if (I.spec.wrist_force_sensor)
    bus.set("wrist_force", "wrist F/T (tared)", {std::abs(I.sim->wrist_force() - I.wrist_tare_norm)});
  const bool failed = I.sim->fault_count() > 0 ||
                      (I.cfg.hardware_failure_at && I.sim->time() >= *I.cfg.hardware_failure_at - 1e-12);
  bus.set("hardware_status", "simulation status", {failed ? 1.0 : 0.0});
  bus.set("object_height", "ground truth object z above its table (not used by controllers)",
          {I.sim->object_position()[2] - I.table_top});
}

void SimWorld::step(double dt) {
  Impl& I = *impl_;
  const double h = I.sim->timestep();
  const int n = std::max(1, static_cast<int>(std::lround(dt / h)));
  const auto& L = I.sim->layout();
  for (int i = 0; i < n; ++i) {
    const auto q = I.sim->closing_q();
    for (std::size_t k = 0; k < L.closing.size(); ++k) {
      const double o = I.open_target[I.dof_of[k]] / I.spec.max_aperture;
      const double target = I.follows[k] >= 0 ? -q[I.follows[k]] : I.closed_q[k] + o * (I.open_q[k] - I.closed_q[k]);
      I.sim->set_closing(k, target, I.force[I.dof_of[k]] * I.force_scale[k]);
    }
    // The arm's setpoint moves along the straight line to the target at the
    // commanded speed; the yaw at yaw_speed (the joint controllers track it).
    double d = std::hypot(I.target[0] - I.sp[0], I.target[1] - I.sp[1], I.target[2] - I.sp[2]);
    // Speed limited by the acceleration, up and down (stopping at the target):
    // a jerk-free profile, so that a held object is not shaken loose.
    I.v = std::min({I.speed, I.v + I.cfg.arm_accel * h, std::sqrt(2 * I.cfg.arm_accel * d)});
    const double step = I.v * h;
    if (d <= step) {
      for (int k = 0; k < 3; ++k) I.sp[k] = I.target[k];
    } else {
      for (int k = 0; k < 3; ++k) I.sp[k] += (I.target[k] - I.sp[k]) * step / d;
    }
    // The yaw turns in step with the translation (the hand arrives at the
    // waypoint's heading as it arrives at its position); alone at yaw_speed.
    if (I.target != I.seg_target) {
      I.seg_target = I.target;
      I.seg_start = I.sp;
      I.seg_length = std::hypot(I.target[0] - I.sp[0], I.target[1] - I.sp[1], I.target[2] - I.sp[2]);
    }
    const double m = I.cfg.yaw_speed * h;
    double yaw = I.target[3];
    if (I.seg_length > 1e-4) {
      const double left = std::hypot(I.target[0] - I.sp[0], I.target[1] - I.sp[1], I.target[2] - I.sp[2]);
      yaw = I.seg_start[3] + (I.target[3] - I.seg_start[3]) * (1 - left / I.seg_length);
    }
    I.sp[3] += std::clamp(yaw - I.sp[3], -m, m);
    I.sim->set_arm(I.sp);
    I.sim->step();
  }
}

data::HandSpec sim_hand_spec(const std::string& hand) {
  const auto cfg = util::load_json_file(util::config_path("sim/" + hand + ".json"));
  const bool proximal = cfg.at("hand").value("proximal_sensors", false);
  return data::HandSpec::load(cfg.at(proximal ? "hand_spec_proximal" : "hand_spec").get<std::string>());
}

}  // namespace graspml::action

namespace graspml::action {

Platform make_platform(const std::string& id, const nlohmann::json& config,
                       std::shared_ptr<const learn::ModelBundle> stability, const std::string& stability_path) {
  const auto colon = id.find(':');
  const std::string backend = colon == std::string::npos ? "" : id.substr(0, colon);
  const std::string hand = colon == std::string::npos ? id : id.substr(colon + 1);
  if ((backend != "kin" && backend != "sim") || (hand != "pjg" && hand != "3f"))
    throw UsageError("unknown platform '" + id + "'; expected kin:pjg, kin:3f, sim:pjg or sim:3f");
  const std::string section = backend == "sim" ? "sim_" + hand : hand;
  if (!config.contains(section)) throw DataError("platforms.json", "no section '" + section + "'");
  Platform p;
  p.id = id;
  p.backend = backend;
  p.config = config;
  p.spec = PlatformSpec::from_json(section, config[section], "platforms.json:" + section);
  if (backend == "kin") {
    if (stability)
      throw UsageError("--stability: platform '" + id + "' has no taxel arrays to feed a model bundle; use sim:" + hand);
    p.factory = std::make_unique<HandArmFactory>(p.spec, id);
    return p;
  }
  const auto hp = SimHandParams::from_json(config[section].value("sim", nlohmann::json::object()),
                                           "platforms.json:" + section + ".sim");
  std::shared_ptr<BundleStability> st;
  if (stability)
    st = std::make_shared<BundleStability>(std::move(stability), sim_hand_spec(hand),
                                           "--stability " + (stability_path.empty() ? std::string("model") : stability_path) +
                                               " (platform " + id + ")",
                                           hp.unstable_samples);
  p.factory = std::make_unique<SimFactory>(p.spec, hp, id, st);
  p.stability = st;
  return p;
}

std::unique_ptr<World> make_world(const Platform& p, const ObjectDef& object) {
  if (p.backend == "kin")
    return std::make_unique<KinWorld>(
        p.spec, object,
        KinWorldConfig::from_json(p.config.value("kin_world", nlohmann::json::object()), "platforms.json:kin_world"));
  const auto hp = SimHandParams::from_json(p.config[p.spec.name].value("sim", nlohmann::json::object()),
                                           "platforms.json:" + p.spec.name + ".sim");
  return std::make_unique<SimWorld>(
      p.spec, hp, object,
      SimWorldConfig::from_json(p.config.value("sim_world", nlohmann::json::object()), "platforms.json:sim_world"));
}

}  // namespace graspml::action
