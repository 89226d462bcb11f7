// ASM parser and validator (thesis 3.2.1, Fig. 3.5, Tables 3.1-3.2).
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>

#include "graspml/action/asm.hpp"
#include "graspml/util/error.hpp"

using namespace graspml;
using namespace graspml::action;

namespace {
const std::string kPickAndPlace = std::string(GRASPML_SOURCE_DIR) + "/configs/actions/pick_and_place.xml";
std::string fixture(const std::string& name) { return std::string(GRASPML_FIXTURES) + "/action/" + name; }

const char* kMinimal = R"(<statemachine>
  <object><pose>1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1</pose><weight>0.2</weight></object>
  <state name="a" type="move"/>
  <state name="ok" type="success"/>
  <transition origin="a" destination="ok"><success/></transition>
</statemachine>)";
}  // namespace

TEST(Asm, ParsesFigure35) {
  const auto m = load_asm_file(kPickAndPlace);
  ASSERT_TRUE(m.object.pose && m.object.weight);
  EXPECT_DOUBLE_EQ(*m.object.weight, 0.5);
  EXPECT_EQ(m.object.shape, "cup.mdl");
  EXPECT_EQ(m.object.object_class, "cylinder");
  const std::array<double, 16> pose = {-1, 0, 0, 0.2, 0, 0, 1, 0.7, 0, 1, 0, 0.20, 0, 0, 0, 1};
  EXPECT_EQ(m.object.pose->m, pose);
  ASSERT_EQ(m.states.size(), 9u);
  ASSERT_EQ(m.transitions.size(), 9u);
  EXPECT_EQ(m.start, "approach");
  const auto& lift = m.states[m.find("lift_object")];
  EXPECT_EQ(lift.type, StateType::Transport);
  EXPECT_EQ(lift.movement, "free");
  EXPECT_EQ(lift.hand_shape, "pinch_grasp");
  ASSERT_EQ(lift.path.size(), 3u);
  EXPECT_DOUBLE_EQ(lift.path[1].x(), 0.7);
  EXPECT_DOUBLE_EQ(lift.path[2].z(), 0.35);
  EXPECT_EQ(m.states[m.find("fail_end")].type, StateType::Failure);
  EXPECT_EQ(m.states[m.find("preshape_hand")].hand_shape, "pinch_grasp_preshape");
  const auto& t = m.transitions[2];
  EXPECT_EQ(t.origin, "grasp_object");
  EXPECT_EQ(t.destination, "lift_object");
  ASSERT_EQ(t.conditions.size(), 2u);
  EXPECT_EQ(t.conditions[0].kind, ConditionKind::Success);
  EXPECT_EQ(t.conditions[1].kind, ConditionKind::GraspStable);
  EXPECT_EQ(m.transitions[3].conditions[0].kind, ConditionKind::GraspLost);
  // Lines point at the elements (1-based, as an editor shows them).
  EXPECT_EQ(m.states[0].line, 14);
  EXPECT_EQ(m.object.line, 7);
}

TEST(Asm, NamesRoundTrip) {
  for (const auto& n : state_type_names()) EXPECT_EQ(to_string(*state_type_from_string(n)), n);
  for (const auto& n : condition_names()) EXPECT_EQ(to_string(*condition_from_string(n)), n);
  EXPECT_EQ(condition_names().size(), 8u);  // Table 3.2
  EXPECT_FALSE(condition_from_string("grasp_stabel"));
}

TEST(Asm, AllConditionsAndTimeoutSeconds) {
  const std::string text = R"(<statemachine start="b">
  <object><pose>1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1</pose><weight>1</weight></object>
  <state name="a" type="grasp"/>
  <state name="b" type="move"/>
  <state name="ok" type="success"/>
  <state name="bad" type="failure"/>
  <transition origin="b" destination="a"><success/><finger_contact/><timeout seconds="2.5"/></transition>
  <transition origin="a" destination="ok"><grasp_stable/><timeout>4</timeout></transition>
  <transition origin="a" destination="bad"><grasp_lost/><finger_contact_lost/><collision/><hardware_failure/></transition>
</statemachine>)";
  const auto m = load_asm_text(text, "t.xml");
  EXPECT_EQ(m.start, "b");
  ASSERT_EQ(m.transitions[0].conditions.size(), 3u);
  EXPECT_DOUBLE_EQ(*m.transitions[0].conditions[2].seconds, 2.5);
  EXPECT_DOUBLE_EQ(*m.transitions[1].conditions[1].seconds, 4.0);
  EXPECT_EQ(m.transitions[2].conditions.size(), 4u);
  EXPECT_EQ(m.transitions[2].conditions[3].kind, ConditionKind::HardwareFailure);
}

TEST(Asm, EachMalformedFixtureFailsAtItsLine) {
  std::ifstream in(fixture("expected_errors.json"));
  const auto expected = nlohmann::json::parse(in);
  ASSERT_GE(expected.size(), 10u);
  for (const auto& [name, e] : expected.items()) {
    SCOPED_TRACE(name);
    const std::string path = fixture(name);
    try {
      load_asm_file(path);
      ADD_FAILURE() << "accepted";
    } catch (const DataError& err) {
      EXPECT_EQ(err.where(), path + ":" + std::to_string(e["line"].get<int>())) << err.what();
      EXPECT_TRUE(std::regex_search(err.detail(), std::regex(e["pattern"].get<std::string>()))) << err.what();
    }
  }
}

TEST(Asm, CollectsEveryIssue) {
  std::string text = kMinimal;
  text.replace(text.find("type=\"move\""), 11, "type=\"mvoe\"");
  text.replace(text.find("<success/>"), 10, "<succes/><sucess/>");
  std::vector<AsmIssue> issues;
  auto m = parse_asm(text, "x.xml", issues);
  validate_asm(m, issues);
  ASSERT_EQ(issues.size(), 3u);  // unknown type, 2 unknown conditions (no extra "no condition")
  EXPECT_EQ(issues[0].line, 3);
  EXPECT_NE(issues[0].message.find("did you mean 'move'"), std::string::npos);
  EXPECT_EQ(issues[1].line, 5);
  EXPECT_EQ(issues[2].line, 5);
  std::vector<AsmIssue> none;
  auto m2 = parse_asm(std::string(kMinimal).replace(std::string(kMinimal).find("<success/>"), 10, ""), "y.xml", none);
  ASSERT_EQ(none.size(), 1u);
  EXPECT_NE(none[0].message.find("has no condition"), std::string::npos);
}

TEST(Asm, StructuralErrors) {
  auto fails = [](const std::string& text, const std::string& what) {
    try {
      load_asm_text(text, "s.xml");
      ADD_FAILURE() << "accepted: " << what;
    } catch (const DataError& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  std::string t = kMinimal;
  fails(std::string(t).replace(t.find("<weight>0.2"), 11, "<weight>-0.2"), "expected a positive mass");
  fails(std::string(t).replace(t.find("<weight>0.2</weight>"), 20, ""), "needs a <weight>");
  fails(std::string(t).replace(t.find("<pose>1 0 0 0"), 13, "<pose>1 0 0 x"), "is 'x', expected a finite number");
  fails(std::string(t).insert(t.find("</statemachine>"), "<state name=\"a\" type=\"move\"/>"), "defined twice");
  fails(std::string(t).insert(t.find("</statemachine>"), "<transition origin=\"ok\" destination=\"a\"><success/></transition>"),
        "transition out of end state 'ok'");
  fails(std::string(t).insert(t.find("</statemachine>"), "<state name=\"c\" type=\"grasp\"/>"),
        "state 'c' has no outgoing transition");
  fails(std::string(t).replace(t.find("<success/>"), 10, "<success>3</success>"), "<success> takes no value");
  fails(std::string(t).replace(t.find("<success/>"), 10, "<timeout seconds=\"-1\"/>"), "positive number of seconds");
  fails("<machine/>", "expected <statemachine>");
  fails("<statemachine><object><pose>1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1</pose><weight>1</weight></object></statemachine>",
        "no <state>");
  fails("", "malformed XML");
}

TEST(Asm, RigidTransformCheck) {
  Pose p;
  p.m = {1, 0, 0, 5, 0, 1, 0, -3, 0, 0, 1, 2, 0, 0, 0, 1};
  EXPECT_EQ(rigid_transform_problem(p), "");
  // Rotation by 30 degrees about z.
  const double c = std::cos(M_PI / 6), s = std::sin(M_PI / 6);
  p.m = {c, -s, 0, 0, s, c, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  EXPECT_EQ(rigid_transform_problem(p), "");
  p.m[0] = c * 1.01;  // a 1 % scale: not rigid
  EXPECT_NE(rigid_transform_problem(p), "");
  p.m = {1, 0.5, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};  // shear
  EXPECT_NE(rigid_transform_problem(p).find("orthonormal"), std::string::npos);
  p.m = {-1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};  // mirror
  EXPECT_NE(rigid_transform_problem(p).find("determinant"), std::string::npos);
}

TEST(Asm, UnreadableFileIsIoError) {
  EXPECT_THROW(load_asm_file("/nonexistent/x.xml"), IoError);
}
