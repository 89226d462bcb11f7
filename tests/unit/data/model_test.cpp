#include <gtest/gtest.h>

#include <sstream>

#include "graspml/data/csv.hpp"
#include "graspml/data/dataset.hpp"
#include "graspml/data/hand_spec.hpp"
#include "graspml/util/error.hpp"

using namespace graspml;
using namespace graspml::data;

static HandSpec two_pad() {
  HandSpec h;
  h.name = "two";
  h.sensors = {{"left", 14, 6, 4095, "raw12", ""}, {"right", 14, 6, 4095, "raw12", ""}};
  h.joints = {{"opening", "mm", 0, 110}};
  return h;
}

TEST(HandSpec, JsonRoundTripAndCounts) {
  HandSpec h = two_pad();
  h.sensors[1].layout = {{0, 0}, {13, 5}, {7, 3}};
  HandSpec back = HandSpec::from_json(h.to_json(), "test");
  EXPECT_EQ(back.to_json(), h.to_json());
  EXPECT_EQ(back.taxel_count(), 168);
  EXPECT_EQ(back.sensors[1].reading_count(), 3);
  EXPECT_EQ(*back.sensor_index("right"), 1u);
  EXPECT_FALSE(back.sensor_index("thumb").has_value());
}

TEST(HandSpec, ValidationNamesTheProblem) {
  auto expect_error = [](HandSpec h, const std::string& part) {
    try {
      h.validate("spec.json");
      FAIL() << "no error for " << part;
    } catch (const DataError& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
      EXPECT_EQ(e.where(), "spec.json");
    }
  };
  HandSpec h = two_pad();
  h.sensors[1].name = "left";
  expect_error(h, "appears twice");
  h = two_pad();
  h.sensors[0].rows = 0;
  expect_error(h, "rows and cols must be in 1..4096");
  h = two_pad();
  h.sensors[0].layout = {{14, 0}};
  expect_error(h, "outside its 14x6 matrix");
  h = two_pad();
  h.sensors[0].layout = {{1, 1}, {1, 1}};
  expect_error(h, "two electrodes to cell (1, 1)");
  h = two_pad();
  h.joints[0].lower = 200;
  expect_error(h, "lower limit above upper limit");
  h = two_pad();
  h.sensors[0].name = "a b";
  expect_error(h, "must be 1-64 letters");
  EXPECT_THROW(HandSpec::from_json(nlohmann::json::parse(R"({"name": "x", "sensors": [{"name": "s", "rows": "3"}]})"), "f"),
               DataError);
}

TEST(HandSpec, ThesisHandsLoadWithTheirSizes) {
  HandSpec sdh = HandSpec::load("sdh");
  ASSERT_EQ(sdh.sensors.size(), 6u);
  EXPECT_EQ(sdh.joints.size(), 7u);
  EXPECT_EQ(sdh.sensors[1].rows, 13);  // distal 13x6
  EXPECT_EQ(sdh.sensors[0].rows, 14);  // proximal 14x6
  HandSpec sim = HandSpec::load("sdh_sim");
  EXPECT_EQ(sim.sensors.size(), 3u);
  EXPECT_EQ(sim.sensors[0].rows, 12);
  HandSpec wrt = HandSpec::load("wrt102");
  EXPECT_EQ(wrt.taxel_count(), 2 * 84);
  EXPECT_EQ(wrt.joints.size(), 1u);
  HandSpec armar = HandSpec::load("armar3b");
  EXPECT_EQ(armar.sensors.size(), 6u);
  EXPECT_EQ(armar.joints.size(), 8u);
  EXPECT_EQ(armar.sensors[0].rows * armar.sensors[0].cols, 28);
  EXPECT_EQ(armar.sensors[3].rows * armar.sensors[3].cols, 24);
  try {
    HandSpec::load("wrt120");
    FAIL();
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("did you mean 'wrt102'"), std::string::npos) << e.what();
  }
}

TEST(HandSpec, CompatibilityReportsTheDifference) {
  HandSpec a = two_pad(), b = two_pad();
  std::string diff;
  EXPECT_TRUE(a.compatible_with(b, &diff));
  b.sensors[1].cols = 5;
  EXPECT_FALSE(a.compatible_with(b, &diff));
  EXPECT_EQ(diff, "sensor 'right' is 14x6 vs 14x5");
  b = two_pad();
  b.sensors[0].full_scale = 1;
  EXPECT_TRUE(a.compatible_with(b));
  EXPECT_FALSE(a.compatible_with(b, &diff, true));
}

TEST(Labels, ParseAndName) {
  EXPECT_EQ(parse_label("Stable"), Label::Stable);
  EXPECT_EQ(parse_label(" 0 "), Label::Unstable);
  EXPECT_EQ(parse_label("-1"), Label::Unlabelled);
  EXPECT_EQ(parse_label(""), Label::Unlabelled);
  EXPECT_FALSE(parse_label("wobbly").has_value());
  EXPECT_EQ(label_name(Label::Unstable), "unstable");
}

TEST(GraspSequence, FramesAreRowMajorAndValidateChecksEverything) {
  HandSpec h = two_pad();
  GraspSequence g = GraspSequence::for_hand(h);
  g.id = "g";
  std::vector<float> left(84), right(84, 1.f), joint{42.f};
  for (int i = 0; i < 84; ++i) left[i] = static_cast<float>(i);
  g.push_sample(0.0, {left, right}, joint);
  g.push_sample(0.1, {left, right}, joint);
  EXPECT_NO_THROW(g.validate(h, "x"));
  auto f = g.frame(h, 0, 1);
  EXPECT_EQ(f(2, 3), 2 * 6 + 3);  // row 2, column 3
  EXPECT_EQ(g.joint_vector(1, 1)[0], 42.f);
  GraspSequence bad = g;
  bad.time[1] = -0.1;
  EXPECT_THROW(bad.validate(h, "x"), DataError);
  bad = g;
  bad.joints.push_back(1);
  EXPECT_THROW(bad.validate(h, "x"), DataError);
  bad = g;
  bad.tactile[1][5] = std::numeric_limits<float>::infinity();
  EXPECT_THROW(bad.validate(h, "x"), DataError);
  bad = g;
  bad.pose = Pose{std::nan(""), 0, 0, 1, 0, 0, 0};
  EXPECT_THROW(bad.validate(h, "x"), DataError);
}

TEST(Csv, QuotesDelimitersLineNumbersAndNumbers) {
  std::istringstream in("a,b,c\r\n1,\"x, \"\"y\"\"\",3\n\n\"multi\nline\",5,6\n");
  CsvReader r(in, "t.csv");
  std::vector<std::string> f;
  ASSERT_TRUE(r.next(f));
  EXPECT_EQ(f, (std::vector<std::string>{"a", "b", "c"}));
  ASSERT_TRUE(r.next(f));
  EXPECT_EQ(f[1], "x, \"y\"");
  EXPECT_EQ(r.line(), 2u);
  ASSERT_TRUE(r.next(f));
  EXPECT_EQ(f[0], "multi\nline");
  EXPECT_EQ(r.where(), "t.csv:4");
  EXPECT_FALSE(r.next(f));
  std::istringstream bad("\"open,1\n");
  CsvReader rb(bad, "b.csv");
  EXPECT_THROW(rb.next(f), DataError);
  double v;
  EXPECT_TRUE(parse_finite(" 1e3 ", &v));
  EXPECT_EQ(v, 1000.0);
  EXPECT_TRUE(parse_finite("+2.5", &v));
  EXPECT_FALSE(parse_finite("nan", &v));
  EXPECT_FALSE(parse_finite("inf", &v));
  EXPECT_FALSE(parse_finite("1.5x", &v));
  EXPECT_FALSE(parse_finite("", &v));
}
