// The pjg and 3f platforms: translation of one ASM for both (fall-backs) and
// end-to-end runs in the kinematic world, including 3.4.2's heavier object.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "graspml/action/platforms.hpp"
#include "graspml/util/atomic_file.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"

using namespace graspml;
using namespace graspml::action;

namespace {
const std::string kPickAndPlace = std::string(GRASPML_SOURCE_DIR) + "/configs/actions/pick_and_place.xml";
nlohmann::json config() { return util::load_json_file(std::string(GRASPML_SOURCE_DIR) + "/configs/actions/platforms.json"); }

struct Outcome {
  RunReport run;
  std::array<double, 3> object;
};

Outcome run_on(const std::string& platform, const AbstractStateMachine& m, nlohmann::json cfg = config()) {
  auto p = make_platform(platform, cfg);
  auto csm = translate(m, *p.factory);
  KinWorld w(p.spec, m.object, KinWorldConfig::from_json(cfg["kin_world"], "kin_world"));
  auto r = run_csm(csm, w);
  return {r, w.object_position()};
}

std::vector<std::string> names(const RunReport& r) {
  std::vector<std::string> v;
  for (const auto& s : r.visits) v.push_back(s.state);
  return v;
}

std::string cylindrical_asm() {
  auto text = util::read_text(kPickAndPlace);
  for (std::string::size_type p; (p = text.find("pinch_grasp")) != std::string::npos;) text.replace(p, 11, "cylindrical_grasp");
  return text;
}
}  // namespace

TEST(Translate, SameAsmBothPlatformsWithFallbacks) {
  const auto m = load_asm_file(kPickAndPlace);
  auto pjg = make_platform("kin:pjg", config());
  auto f3 = make_platform("kin:3f", config());
  const auto a = translate(m, *pjg.factory);
  const auto b = translate(m, *f3.factory);
  // Grip force from the declared 0.5 kg: safety 2 * m g / mu = 2 * 0.5 * 9.81 / 0.8.
  EXPECT_NEAR(a.report.grip_force, 12.2625, 1e-12);
  EXPECT_NEAR(b.report.grip_force, 12.2625, 1e-12);
  // The translator alone decides the structure: identical on both platforms.
  ASSERT_EQ(a.states.size(), b.states.size());
  for (std::size_t i = 0; i < a.states.size(); ++i) {
    EXPECT_EQ(a.states[i].name, b.states[i].name);
    EXPECT_EQ(a.states[i].controllers.size(), b.states[i].controllers.size());
    EXPECT_EQ(a.states[i].controllers.size(), is_end(a.states[i].type) ? 0u : 2u);
    ASSERT_EQ(a.states[i].transitions.size(), b.states[i].transitions.size());
    for (std::size_t k = 0; k < a.states[i].transitions.size(); ++k)
      EXPECT_EQ(a.states[i].transitions[k].conditions.size(), b.states[i].transitions[k].conditions.size());
  }
  const std::vector<std::string> expected_pjg = {
      "preshape_hand: guarded movement: no wrist force sensor, guarded = reduced speed only",
      "preshape_hand: hand_shape 'pinch_grasp_preshape' has no preshape on kin:pjg (1-DOF hand): open to 0.045000 m",
      "grasp_object: hand_shape 'pinch_grasp' not available on kin:pjg: default grasp 'parallel_grasp'",
      "lift_object: hand_shape 'pinch_grasp' not available on kin:pjg: default grasp 'parallel_grasp'",
      "put_object: guarded movement: no wrist force sensor, guarded = reduced speed only",
      "put_object: hand_shape 'pinch_grasp' not available on kin:pjg: default grasp 'parallel_grasp'",
      "move_from_object: guarded movement: no wrist force sensor, guarded = reduced speed only"};
  EXPECT_EQ(a.report.fallbacks, expected_pjg);
  EXPECT_TRUE(b.report.fallbacks.empty());  // the 3f hand has pinch shapes and a wrist sensor
  // Force per finger from the shape's shares.
  const auto ga = a.report.states[2]["controllers"][1];
  EXPECT_EQ(ga["hand_shape"], "parallel_grasp");
  EXPECT_NEAR(ga["finger_force_targets"][0].get<double>(), 12.2625 / 2, 1e-12);
  const auto gb = b.report.states[2]["controllers"][1];
  EXPECT_EQ(gb["hand_shape"], "pinch_grasp");
  EXPECT_NEAR(gb["finger_force_targets"][2].get<double>(), 12.2625 / 2, 1e-12);  // thumb opposes two fingers
  EXPECT_NEAR(gb["finger_force_targets"][0].get<double>(), 12.2625 / 4, 1e-12);
  EXPECT_NE(format_report(a.report).find("fall-backs (7)"), std::string::npos);
}

TEST(Translate, CylindricalOnOneDofGripperFallsBackToDefaultGrasp) {
  const auto m = load_asm_text(cylindrical_asm(), "cyl.xml");
  auto pjg = make_platform("kin:pjg", config());
  auto f3 = make_platform("kin:3f", config());
  const auto a = translate(m, *pjg.factory);
  const auto b = translate(m, *f3.factory);
  EXPECT_NE(std::find(a.report.fallbacks.begin(), a.report.fallbacks.end(),
                      "grasp_object: hand_shape 'cylindrical_grasp' not available on kin:pjg: default grasp 'parallel_grasp'"),
            a.report.fallbacks.end());
  EXPECT_TRUE(b.report.fallbacks.empty());
  EXPECT_EQ(b.report.states[2]["controllers"][1]["hand_shape"], "cylindrical_grasp");
  EXPECT_EQ(b.report.states[1]["controllers"][1]["controller"], "preshape:cylindrical_grasp_preshape");
}

TEST(Translate, CollisionConditionAndForceCap) {
  std::string text = util::read_text(kPickAndPlace);
  text.replace(text.find("<grasp_lost/>"), 13, "<grasp_lost/>\n  </transition>\n  <transition origin=\"lift_object\" destination=\"fail_end\">\n    <collision/>");
  text.replace(text.find("<weight>0.5"), 11, "<weight>5.0");
  const auto m = load_asm_text(text, "c.xml");
  auto pjg = make_platform("kin:pjg", config());
  auto f3 = make_platform("kin:3f", config());
  const auto a = translate(m, *pjg.factory);
  const auto b = translate(m, *f3.factory);
  EXPECT_NE(std::find(a.report.fallbacks.begin(), a.report.fallbacks.end(),
                      "lift_object -> fail_end: collision: no wrist force sensor on kin:pjg, the condition never holds"),
            a.report.fallbacks.end());
  EXPECT_EQ(b.report.transitions[4]["conditions"][0]["rule"], "wrist force >= threshold");
  // 5 kg: 122.6 N total; the 3f thumb's half (61 N) exceeds its 30 N limit.
  EXPECT_NE(b.report.fallbacks.at(0).find("exceeds the finger force limit 30"), std::string::npos);
}

TEST(Platforms, BadIdsAndConfigs) {
  EXPECT_THROW(make_platform("kin:5f", config()), UsageError);
  EXPECT_THROW(make_platform("pjg", config()), UsageError);
  auto cfg = config();
  cfg["pjg"]["default_grasp"] = "hook";
  EXPECT_THROW(make_platform("kin:pjg", cfg), DataError);
  cfg = config();
  cfg["3f"]["finger_dof"] = nlohmann::json::array({0, 1, 7});
  EXPECT_THROW(make_platform("kin:3f", cfg), DataError);
  EXPECT_EQ(make_platform("kin:3f", config()).backend, "kin");
  EXPECT_EQ(make_platform("sim:3f", config()).backend, "sim");  // the MuJoCo platforms: test_sim_platform.cpp
}

class EndToEnd : public ::testing::TestWithParam<std::string> {};

TEST_P(EndToEnd, PickAndPlaceSucceeds) {
  const auto m = load_asm_file(kPickAndPlace);
  const auto o = run_on(GetParam(), m);
  EXPECT_EQ(o.run.outcome, "success");
  EXPECT_EQ(names(o.run), (std::vector<std::string>{"approach", "preshape_hand", "grasp_object", "lift_object",
                                                     "put_object", "release_object", "move_from_object", "success_end"}));
  // The object was carried to the put-down pose (x 0.2, y -0.8) and dropped on
  // the table (z 0.2): within two position tolerances (2 mm each: grasp
  // approach and put-down both end within it).
  EXPECT_NEAR(o.object[0], 0.2, 0.004);
  EXPECT_NEAR(o.object[1], -0.8, 0.004);
  EXPECT_GT(std::abs(o.object[1] - 0.7), 1.0);  // it really moved
  EXPECT_NEAR(o.object[2], 0.2, 1e-9);
  // Times increase; each state was left where the next was entered.
  for (std::size_t i = 1; i < o.run.visits.size(); ++i) {
    EXPECT_DOUBLE_EQ(o.run.visits[i].enter, o.run.visits[i - 1].leave);
    EXPECT_GT(o.run.visits[i].enter, o.run.visits[i - 1].enter);
  }
}

TEST_P(EndToEnd, HeavierThanDeclaredFailsDuringTransport) {
  const auto m = load_asm_file(kPickAndPlace);
  auto cfg = config();
  // Friction carries mu * grip = 0.8 * 12.2625 N = 9.81 N, i.e. 1.0 kg; 1.2 kg slips.
  cfg["kin_world"]["object_mass"] = 1.2;
  const auto o = run_on(GetParam(), m, cfg);
  EXPECT_EQ(o.run.outcome, "failure");
  EXPECT_EQ(names(o.run), (std::vector<std::string>{"approach", "preshape_hand", "grasp_object", "lift_object", "fail_end"}));
  EXPECT_EQ(o.run.visits[3].fired, (std::vector<std::string>{"grasp_lost"}));
  EXPECT_NEAR(o.object[1], 0.7, 1e-9);  // never left its place
  // Below the friction limit the same heavier-than-declared object is carried.
  cfg["kin_world"]["object_mass"] = 0.8;
  EXPECT_EQ(run_on(GetParam(), m, cfg).run.outcome, "success");
}

TEST_P(EndToEnd, HardwareFailureEndsInFailure) {
  std::string text = util::read_text(kPickAndPlace);
  text.replace(text.find("<grasp_lost/>"), 13, "<grasp_lost/>\n  </transition>\n  <transition origin=\"lift_object\" destination=\"fail_end\">\n    <hardware_failure/>");
  const auto m = load_asm_text(text, "hw.xml");
  auto cfg = config();
  cfg["kin_world"]["hardware_failure_at"] = 3.0;
  const auto o = run_on(GetParam(), m, cfg);
  EXPECT_EQ(o.run.outcome, "failure");
  EXPECT_EQ(o.run.visits[3].fired, (std::vector<std::string>{"hardware_failure"}));
  EXPECT_NEAR(o.run.visits[3].leave, 3.0, 1e-9);
}

INSTANTIATE_TEST_SUITE_P(Platforms, EndToEnd, ::testing::Values("kin:pjg", "kin:3f"),
                         [](const auto& i) { return i.param == "kin:pjg" ? std::string("pjg") : std::string("three_finger"); });
