// sim:pjg and sim:3f (thesis 3.4 on MuJoCo): translation with the expected
// fall-backs, the simulated sensors, the arm port's speed limit, the guarded
// close reaching the grip force from the declared weight, the conditions'
// thresholds, and a whole pick and place (deterministic, object moved).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "graspml/action/sim_platform.hpp"
#include "graspml/util/atomic_file.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"

using namespace graspml;
using namespace graspml::action;

namespace {
const std::string kPickAndPlace = std::string(GRASPML_SOURCE_DIR) + "/configs/actions/pick_and_place.xml";
nlohmann::json config() { return util::load_json_file(std::string(GRASPML_SOURCE_DIR) + "/configs/actions/platforms.json"); }
// 2 * 0.5 kg * 9.81 / 0.8 (safety * m g / mu, 3.2.2)
constexpr double kGrip = 12.2625;

struct Setup {
  Platform p;
  std::unique_ptr<World> w;
  SensorBus bus;
  void sense() { w->sense(bus); }
};

Setup setup(const std::string& id, const AbstractStateMachine& m, nlohmann::json cfg = config()) {
  Setup s{make_platform(id, cfg), nullptr, {}};
  s.w = make_world(s.p, m.object);
  s.sense();
  return s;
}

std::vector<std::string> names(const RunReport& r) {
  std::vector<std::string> v;
  for (const auto& s : r.visits) v.push_back(s.state);
  return v;
}

const std::vector<std::string> kAllStates = {"approach",       "preshape_hand",    "grasp_object", "lift_object",
                                             "put_object",     "release_object",   "move_from_object",
                                             "success_end"};
}  // namespace

TEST(SimTranslate, SameStructureOnBothWithTheirFallbacks) {
  const auto m = load_asm_file(kPickAndPlace);
  auto pjg = make_platform("sim:pjg", config());
  auto f3 = make_platform("sim:3f", config());
  const auto a = translate(m, *pjg.factory);
  const auto b = translate(m, *f3.factory);
  EXPECT_NEAR(a.report.grip_force, kGrip, 1e-12);
  ASSERT_EQ(a.states.size(), b.states.size());
  for (std::size_t i = 0; i < a.states.size(); ++i) {
    EXPECT_EQ(a.states[i].controllers.size(), b.states[i].controllers.size());
    EXPECT_EQ(a.states[i].transitions.size(), b.states[i].transitions.size());
  }
  const std::vector<std::string> expected_pjg = {
      "preshape_hand: guarded movement: no wrist force sensor, guarded = reduced speed only",
      "preshape_hand: hand_shape 'pinch_grasp_preshape' has no preshape on sim:pjg (1-DOF hand): open to 0.045000",
      "grasp_object: hand_shape 'pinch_grasp' not available on sim:pjg: default grasp 'parallel_grasp'",
      "lift_object: hand_shape 'pinch_grasp' not available on sim:pjg: default grasp 'parallel_grasp'",
      "put_object: guarded movement: no wrist force sensor, guarded = reduced speed only",
      "put_object: hand_shape 'pinch_grasp' not available on sim:pjg: default grasp 'parallel_grasp'",
      "move_from_object: guarded movement: no wrist force sensor, guarded = reduced speed only"};
  EXPECT_EQ(a.report.fallbacks, expected_pjg);
  EXPECT_TRUE(b.report.fallbacks.empty());
  // Force limits per tactile array from the grasp shape's shares: pads half
  // each; the 3f pinch gives the thumb (array 1) what both fingers give.
  const auto ga = a.report.states[2]["controllers"][1];
  EXPECT_EQ(ga["controller"], "guarded_close");
  EXPECT_NEAR(ga["finger_force_limits"][0].get<double>(), kGrip / 2, 1e-12);
  const auto gb = b.report.states[2]["controllers"][1];
  EXPECT_NEAR(gb["finger_force_limits"][1].get<double>(), kGrip / 2, 1e-12);
  EXPECT_NEAR(gb["finger_force_limits"][0].get<double>(), kGrip / 4, 1e-12);
  // The lift path's headings: approach +y, then +x, then -y (the poses' z columns).
  const auto yaw = a.report.states[3]["controllers"][0]["yaw"];
  EXPECT_NEAR(yaw[0].get<double>(), M_PI / 2, 1e-12);
  EXPECT_NEAR(yaw[1].get<double>(), 0.0, 1e-12);
  EXPECT_NEAR(yaw[2].get<double>(), -M_PI / 2, 1e-12);
  // The grasp point: object pose + grasp_offset_z of the sim platform.
  const auto g = a.report.states[1]["controllers"][0]["waypoints"][0];
  EXPECT_NEAR(g[2].get<double>(), 0.20 + config()["sim_pjg"]["grasp_offset_z"].get<double>(), 1e-12);
}

TEST(SimTranslate, CollisionDiffersBySensors) {
  std::string text = util::read_text(kPickAndPlace);
  text.replace(text.find("<grasp_lost/>"), 13,
               "<grasp_lost/>\n  </transition>\n  <transition origin=\"lift_object\" destination=\"fail_end\">\n    <collision/>");
  const auto m = load_asm_text(text, "c.xml");
  auto pjg = make_platform("sim:pjg", config());
  auto f3 = make_platform("sim:3f", config());
  const auto a = translate(m, *pjg.factory);
  const auto b = translate(m, *f3.factory);
  EXPECT_EQ(a.report.transitions[4]["conditions"][0]["rule"], "hand-table contact force >= threshold");
  EXPECT_EQ(b.report.transitions[4]["conditions"][0]["rule"], "wrist force (tared) >= threshold");
}

TEST(SimWorld, SensorsDifferBetweenPlatforms) {
  const auto m = load_asm_file(kPickAndPlace);
  auto pjg = setup("sim:pjg", m);
  auto f3 = setup("sim:3f", m);
  EXPECT_EQ(pjg.bus.get("tactile_image").data.size(), 2u * 14 * 6);
  EXPECT_EQ(f3.bus.get("tactile_image").data.size(), 3u * 13 * 6);
  EXPECT_EQ(pjg.bus.get("hand_joints").data.size(), 1u);
  EXPECT_EQ(f3.bus.get("hand_joints").data.size(), 7u);
  EXPECT_EQ(pjg.bus.find("wrist_force"), nullptr);
  ASSERT_NE(f3.bus.find("wrist_force"), nullptr);
  EXPECT_NEAR(f3.bus.scalar("wrist_force"), 0.0, 1e-9);  // tared at the start
  // The arm starts at sim_world.arm_start; the hands fully open, nothing touched.
  const auto start = config()["sim_world"]["arm_start"];
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(pjg.bus.get("arm_position").data[k], start[k].get<double>(), 1e-9);
  EXPECT_NEAR(pjg.bus.get("hand_aperture").data[0], 0.055, 1e-9);
  for (double a : f3.bus.get("hand_aperture").data) EXPECT_NEAR(a, 1.0, 1e-9);
  EXPECT_EQ(pjg.bus.scalar("tactile_total_force"), 0.0);
  // record's pjg opening joint = open width - both finger slides
  EXPECT_NEAR(pjg.bus.get("hand_joints").data[0], 0.11, 1e-9);
}

TEST(SimWorld, ArmSetpointRespectsTheSpeed) {
  const auto m = load_asm_file(kPickAndPlace);
  auto s = setup("sim:pjg", m);
  const auto p0 = s.bus.get("arm_position").data;
  ActuatorCommand c;
  c.values = {p0[0] + 0.1, p0[1], p0[2], 0.2, s.bus.scalar("arm_yaw")};
  c.mask = 0x1F;
  double t = 0;
  std::vector<double> xs;
  while (t < 1.5) {
    s.w->arm().command(c);
    s.w->step(0.01);
    t += 0.01;
    s.sense();
    xs.push_back(s.bus.get("arm_position").data[0] - p0[0]);
  }
  // 0.1 m at <= 0.2 m/s (with 1 m/s^2 ramps) takes at least 0.5 s, and it gets there.
  EXPECT_LT(xs[40], 0.1 - 0.005);
  EXPECT_NEAR(xs.back(), 0.1, 0.001);
  for (std::size_t i = 1; i < xs.size(); ++i) EXPECT_LE(xs[i] - xs[i - 1], 0.2 * 0.01 * 1.2 + 1e-4);
}

TEST(SimControl, GuardedCloseReachesTheGripForceFromTheWeight) {
  const auto m = load_asm_file(kPickAndPlace);
  for (const std::string id : {"sim:pjg", "sim:3f"}) {
    SCOPED_TRACE(id);
    auto s = setup(id, m);
    TranslationReport rep;
    const auto& spec = s.p.spec;
    ArmRequest ar;
    ar.state = "go";
    ar.movement = "free";
    ar.approach_object = true;
    ar.object_pose = *m.object.pose;
    auto arm = s.p.factory->arm_controller(ar, rep);
    HandRequest pre{"go", HandMode::Preshape, "pinch_grasp_preshape", 0};
    auto hand = s.p.factory->hand_controller(pre, rep);
    // Approach: first to the approach waypoint of Fig. 3.5 (in front of the object), then the grasp point.
    ArmRequest first = ar;
    first.approach_object = false;
    first.path = {m.states[0].path[0]};
    std::vector<std::unique_ptr<PrimitiveController>> ctl;
    auto drive = [&](double seconds, bool until_success) {
      double t = 0;
      for (auto& c : ctl) c->enter(s.bus);
      for (; t < seconds; t += 0.01) {
        s.bus.set("state_time", "", {t});
        s.bus.set("clock", "", {t});
        bool ok = true;
        for (auto& c : ctl) ok = ok && c->success(s.bus);
        if (until_success && ok) return true;
        std::vector<ControlOutput> outs;
        for (auto& c : ctl) outs.push_back(c->control(s.bus));
        s.w->arm().command(arbitrate(outs, ControlType::ArmCartesian, 5));
        s.w->hand().command(arbitrate(outs, ControlType::Hand, s.w->hand().dofs()));
        s.w->step(0.01);
        s.sense();
      }
      return false;
    };
    ctl.push_back(s.p.factory->arm_controller(first, rep));
    ctl.push_back(std::move(hand));
    ASSERT_TRUE(drive(5, true));
    ctl.clear();
    ctl.push_back(std::move(arm));
    ctl.push_back(s.p.factory->hand_controller(pre, rep));
    ASSERT_TRUE(drive(5, true));
    EXPECT_EQ(s.bus.scalar("tactile_total_force"), 0.0);  // the preshape does not touch
    ctl.clear();
    ArmRequest hold{"g", {}, "guarded", false, *m.object.pose};
    ctl.push_back(s.p.factory->arm_controller(hold, rep));
    ctl.push_back(s.p.factory->hand_controller({"g", HandMode::Grasp, "pinch_grasp", kGrip}, rep));
    ASSERT_TRUE(drive(5, true));
    // The taxels read back the grip force the actuator limits were set to
    // (the pjg's coupled jaws share one limit, so only their sum is fixed: the
    // table's friction can hold the object slightly off centre); on the 3f
    // the thumb opposes both fingers with their summed force.
    const auto f = s.bus.get("finger_force").data;
    for (double v : f) EXPECT_GT(v, spec.contact_threshold);
    EXPECT_NEAR(s.bus.scalar("tactile_total_force"), kGrip, 0.1 * kGrip);
    if (f.size() == 3) {
      EXPECT_NEAR(f[1], f[0] + f[2], 0.15 * kGrip / 2);
      EXPECT_NEAR(f[0], kGrip / 4, 0.15 * kGrip / 4);
    }
    // The grasp_stable rule holds; grasp_lost does not.
    ConditionContext ctx{s.bus, ctl, 0};
    EXPECT_TRUE(s.p.factory->condition({"t", ConditionKind::GraspStable, kGrip}, rep)->holds(ctx));
    EXPECT_FALSE(s.p.factory->condition({"t", ConditionKind::GraspLost, kGrip}, rep)->holds(ctx));
    EXPECT_TRUE(s.p.factory->condition({"t", ConditionKind::FingerContact, kGrip}, rep)->holds(ctx));
    EXPECT_FALSE(s.p.factory->condition({"t", ConditionKind::FingerContactLost, kGrip}, rep)->holds(ctx));
  }
}

TEST(SimConditions, ThresholdsOnHandMadeSensors) {
  auto p = make_platform("sim:pjg", config());
  TranslationReport rep;
  SensorBus bus;
  std::vector<std::unique_ptr<PrimitiveController>> none;
  ConditionContext ctx{bus, none, 0};
  const double stable = 0.8 * kGrip, lost = 0.3 * kGrip;  // sim_pjg fractions
  auto st = p.factory->condition({"t", ConditionKind::GraspStable, kGrip}, rep);
  auto lo = p.factory->condition({"t", ConditionKind::GraspLost, kGrip}, rep);
  auto set = [&](double l, double r) {
    bus.set("finger_force", "", {l, r});
    bus.set("tactile_total_force", "", {l + r});
  };
  set(stable / 2 + 0.01, stable / 2 + 0.01);
  EXPECT_TRUE(st->holds(ctx));
  set(stable - 0.1, 0.2);  // one pad below the contact threshold (0.3 N)
  EXPECT_FALSE(st->holds(ctx));
  set(lost / 2 + 0.01, lost / 2);
  EXPECT_FALSE(lo->holds(ctx));
  set(lost / 2 - 0.01, lost / 2);
  EXPECT_TRUE(lo->holds(ctx));
  bus.set("collision_force", "", {19.9});
  auto col = p.factory->condition({"t", ConditionKind::Collision, kGrip}, rep);
  EXPECT_FALSE(col->holds(ctx));
  bus.set("collision_force", "", {20.0});
  EXPECT_TRUE(col->holds(ctx));
  bus.set("hardware_status", "", {1});
  EXPECT_TRUE(p.factory->condition({"t", ConditionKind::HardwareFailure, kGrip}, rep)->holds(ctx));
}

TEST(SimRun, PickAndPlaceMovesTheObjectDeterministically) {
  const auto m = load_asm_file(kPickAndPlace);
  auto once = [&] {
    auto p = make_platform("sim:pjg", config());
    auto csm = translate(m, *p.factory);
    auto w = make_world(p, m.object);
    auto r = run_csm(csm, *w, RunOptions{0.01, 30, 10});
    return std::make_pair(r, w->info());
  };
  const auto [a, ia] = once();
  EXPECT_EQ(a.outcome, "success");
  EXPECT_EQ(names(a), kAllStates);
  // Ground truth: the object stands on the place post (0.2, -0.8, top 0.315).
  const auto o = ia["object_final_position"];
  EXPECT_NEAR(o[0].get<double>(), 0.2, 0.01);
  EXPECT_NEAR(o[1].get<double>(), -0.8, 0.01);
  EXPECT_NEAR(o[2].get<double>(), 0.315, 0.003);
  EXPECT_EQ(ia["simulation_faults"], 0);
  const auto [b, ib] = once();
  ASSERT_EQ(a.visits.size(), b.visits.size());
  for (std::size_t i = 0; i < a.visits.size(); ++i) EXPECT_EQ(a.visits[i].enter, b.visits[i].enter);
  EXPECT_EQ(ia, ib);
}

TEST(SimRun, BadConfigs) {
  auto cfg = config();
  cfg["sim_pjg"]["finger_dof"] = nlohmann::json::array({0});
  cfg["sim_pjg"]["finger_names"] = nlohmann::json::array({"left"});
  cfg["sim_pjg"]["grasp_shapes"] = {{"parallel_grasp", {1.0}}};
  const auto m = load_asm_file(kPickAndPlace);
  auto p = make_platform("sim:pjg", cfg);
  EXPECT_THROW(make_world(p, m.object), DataError);  // the simulated gripper has two taxel pads
  cfg = config();
  cfg["sim_pjg"]["sim"]["close_speed"] = 0;
  EXPECT_THROW(make_platform("sim:pjg", cfg), DataError);
  cfg = config();
  cfg["sim_world"]["extra_tables"] = nlohmann::json::array({nlohmann::json::array({1, 2})});
  EXPECT_THROW(make_world(make_platform("sim:pjg", cfg), m.object), DataError);
}
