#include <gtest/gtest.h>

#include <filesystem>
#include <hdf5.h>

#include "graspml/features/spec.hpp"
#include "graspml/util/error.hpp"
#include "test_helpers.hpp"

using namespace graspml;
using namespace graspml::features;
using nlohmann::json;

namespace {
ExtractSpec spec_of(std::vector<std::string> reps, bool joints = true) {
  ExtractSpec s;
  s.representations = std::move(reps);
  s.joints = joints;
  return s;
}
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(Spec, CanonicalNamesAndDidYouMean) {
  EXPECT_EQ(canonical_representation("hist"), "histogram");
  EXPECT_EQ(canonical_representation("R&C"), "rowcol");
  EXPECT_EQ(canonical_representation("Moments"), "moments");
  const std::string msg = error_of([] { canonical_representation("momentz"); });
  EXPECT_NE(msg.find("unknown feature representation 'momentz'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("did you mean 'moments'"), std::string::npos) << msg;
  EXPECT_THROW(canonical_representation("wavelets"), UsageError);
}

TEST(Spec, JsonRoundTripAndUnknownKey) {
  json j = {{"representations", "moments,hist"}, {"samples", "every:3"}, {"histogram", {{"bins", 7}}}};
  const ExtractSpec s = ExtractSpec::from_json(j);
  EXPECT_EQ(s.representations, (std::vector<std::string>{"moments", "histogram"}));
  EXPECT_EQ(s.samples.mode, SampleMode::Every);
  EXPECT_EQ(s.samples.k, 3);
  EXPECT_EQ(s.hist_bins, 7);
  const ExtractSpec t = ExtractSpec::from_json(s.to_json());
  EXPECT_EQ(t.to_json(), s.to_json());
  const std::string msg = error_of([] { ExtractSpec::from_json({{"histgram", {{"bins", 3}}}}); });
  EXPECT_NE(msg.find("did you mean 'histogram'"), std::string::npos) << msg;
  EXPECT_THROW(ExtractSpec::from_json({{"representations", {"raw", "raw"}}}), UsageError);
  EXPECT_THROW(ExtractSpec::from_json({{"version", 2}}), FormatError);
  EXPECT_THROW(ExtractSpec::from_json({{"samples", "every:0"}}), UsageError);
}

TEST(Spec, DefaultConfigIsValidTableFourOne) {
  const ExtractSpec s = ExtractSpec::from_json(ExtractSpec::default_json());
  EXPECT_EQ(s.hist_bins, 10);
  EXPECT_EQ(s.part_rows, 2);
  EXPECT_EQ(s.part_cols, 2);
  EXPECT_EQ(s.lbp_points, 8);
  EXPECT_EQ(s.lbp_radius, 1.0);
  EXPECT_EQ(s.pca.components, 60);
  EXPECT_TRUE(s.joints);
}

TEST(Spec, RefusesRequestsThatDoNotFitTheHand) {
  data::HandSpec h = fixtures::small_hand();
  data::TactileSensorSpec tiny;
  tiny.name = "tiny";
  tiny.rows = tiny.cols = 1;
  tiny.full_scale = 1;
  h.sensors.push_back(tiny);
  std::string msg = error_of([&] { spec_of({"lbp"}).validate(h); });
  EXPECT_NE(msg.find("sensor 'tiny'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("1x1"), std::string::npos) << msg;
  EXPECT_THROW(spec_of({"partition"}).validate(h), UsageError);
  ExtractSpec only_big = spec_of({"lbp", "partition"});
  only_big.sensors = {"a", "b"};
  EXPECT_NO_THROW(only_big.validate(h));

  data::HandSpec h2 = fixtures::small_hand();
  h2.sensors[1].full_scale = 0;
  msg = error_of([&] { spec_of({"histogram"}).validate(h2); });
  EXPECT_NE(msg.find("full scale of sensor 'b'"), std::string::npos) << msg;
  ExtractSpec with_fs = spec_of({"histogram"});
  with_fs.hist_full_scale = 50;
  EXPECT_NO_THROW(with_fs.validate(h2));

  ExtractSpec pca = spec_of({"pca"});  // 12 + 15 = 27 taxels, 60 components requested
  msg = error_of([&] { pca.validate(h2); });
  EXPECT_NE(msg.find("60 components"), std::string::npos) << msg;
  EXPECT_NE(msg.find("27"), std::string::npos) << msg;
  pca.pca = PcaSize::count(27);
  EXPECT_NO_THROW(pca.validate(h2));

  ExtractSpec bad_sensor = spec_of({"moments"});
  bad_sensor.sensors = {"aa"};
  EXPECT_THROW(bad_sensor.validate(h), UsageError);
  EXPECT_THROW(spec_of({}, false).validate(h), UsageError);
}

TEST(Spec, FeatureNamesInColumnOrder) {
  const auto h = fixtures::small_hand();
  const auto names = spec_of({"moments", "lbp", "partition"}).feature_names(h);
  ASSERT_EQ(names.size(), 6u * 2 + 59 + 4 * 2 + 2);
  EXPECT_EQ(names[0], "moments/a/m00");
  EXPECT_EQ(names[4], "moments/a/m20");
  EXPECT_EQ(names[6], "moments/b/m00");
  EXPECT_EQ(names[12], "lbp/hand/b00");
  EXPECT_EQ(names[12 + 58], "lbp/hand/b58");
  EXPECT_EQ(names[71], "partition/a/p00");
  EXPECT_EQ(names[74], "partition/a/p11");
  EXPECT_EQ(names.back(), "joints/j1");
  EXPECT_EQ(spec_of({"raw"}, false).feature_names(h)[5], "raw/a/r1c1");
  EXPECT_EQ(spec_of({"rowcol"}, false).feature_names(h)[3], "rowcol/a/c0");
}

TEST(SampleSelection, ModesAndLabels) {
  const auto h = fixtures::small_hand();
  const auto q = fixtures::random_sequence(h, "q", 7, 1, data::Label::Stable);
  auto last = select_samples(q, SampleSelection::parse("last"));
  ASSERT_EQ(last.size(), 1u);
  EXPECT_EQ(last[0].t, 6);
  EXPECT_EQ(last[0].label, 1);
  auto fl = select_samples(q, SampleSelection::parse("first-last"));
  ASSERT_EQ(fl.size(), 2u);
  EXPECT_EQ(fl[0].t, 0);
  EXPECT_EQ(fl[0].label, 0);  // first sample: no contact yet -> unstable (thesis 4.3)
  EXPECT_EQ(fl[1].t, 6);
  EXPECT_EQ(fl[1].label, 1);
  EXPECT_EQ(select_samples(q, SampleSelection::parse("all")).size(), 7u);
  auto ev = select_samples(q, SampleSelection::parse("every:3"));
  ASSERT_EQ(ev.size(), 3u);
  EXPECT_EQ(ev[2].t, 6);
  const auto one = fixtures::random_sequence(h, "one", 1, 2, data::Label::Stable);
  EXPECT_EQ(select_samples(one, SampleSelection::parse("first_last")).size(), 1u);
  EXPECT_THROW(SampleSelection::parse("sometimes"), UsageError);
}

TEST(Extract, ValuesOfEachRepresentationForOneSample) {
  const auto h = fixtures::small_hand();
  const auto q = fixtures::random_sequence(h, "q", 3, 5, data::Label::Unstable);
  const auto t = extract_features(h, {q}, spec_of({"raw", "moments", "histogram", "partition", "rowcol", "lbp"}), 1);
  ASSERT_EQ(t.rows(), 1u);
  ASSERT_EQ(t.cols(), t.feature_names.size());
  EXPECT_EQ(t.time_index[0], 2);
  EXPECT_EQ(t.label[0], 0);
  EXPECT_EQ(t.sequence_id[0], "q");
  EXPECT_EQ(t.groups.at("strategy")[0], "top");
  auto col = [&](const std::string& n) {
    for (std::size_t c = 0; c < t.cols(); ++c)
      if (t.feature_names[c] == n) return t.X(0, static_cast<Eigen::Index>(c));
    ADD_FAILURE() << "no column " << n;
    return 0.0f;
  };
  const Frame fa = q.frame(h, 0, 2), fb = q.frame(h, 1, 2);
  EXPECT_EQ(col("raw/a/r2c3"), fa(2, 3));
  EXPECT_EQ(col("raw/b/r4c0"), fb(4, 0));
  double m00 = 0, m10 = 0;
  float hist_b = 0;
  for (int r = 0; r < 5; ++r)
    for (int c = 0; c < 3; ++c) {
      m00 += fb(r, c);
      m10 += c * fb(r, c);
      hist_b += (fb(r, c) >= 50 && fb(r, c) < 60);  // bin 5 of 10 over [0, 100]
    }
  EXPECT_FLOAT_EQ(col("moments/b/m00"), static_cast<float>(m00));
  EXPECT_FLOAT_EQ(col("moments/b/m10"), static_cast<float>(m10));
  EXPECT_EQ(col("histogram/b/b5"), hist_b);
  EXPECT_FLOAT_EQ(col("partition/b/p11"), fb(2, 1) + fb(2, 2) + fb(3, 1) + fb(3, 2) + fb(4, 1) + fb(4, 2));
  EXPECT_FLOAT_EQ(col("rowcol/a/r1"), fa(1, 0) + fa(1, 1) + fa(1, 2) + fa(1, 3));
  EXPECT_FLOAT_EQ(col("joints/j1"), q.joints[2 * 2 + 1]);
  float lbp_total = 0;
  for (int b = 0; b < 59; ++b) lbp_total += t.X(0, static_cast<Eigen::Index>(t.cols() - 2 - 59 + b));
  EXPECT_EQ(lbp_total, 12 + 15);
}

TEST(Extract, SameResultForAnyThreadCountAndViaJson) {
  const auto h = fixtures::small_hand();
  std::vector<data::GraspSequence> seqs;
  for (int i = 0; i < 40; ++i)
    seqs.push_back(fixtures::random_sequence(h, "s" + std::to_string(i), 2 + i % 5, 100 + i,
                                             i % 3 ? data::Label::Stable : data::Label::Unstable));
  ExtractSpec s = spec_of({"moments", "histogram", "lbp"});
  s.samples = SampleSelection::parse("all");
  const auto one = extract_features(h, seqs, s, 1);
  const auto two = extract_features(h, seqs, s, 2);
  EXPECT_EQ(one.X, two.X);
  EXPECT_EQ(one.time_index, two.time_index);
  const auto viajson = extract_features(h, seqs, s.to_json());
  EXPECT_EQ(viajson.X, one.X);
  EXPECT_EQ(viajson.spec, one.spec);
  std::size_t expect_rows = 0;
  for (const auto& q : seqs) expect_rows += q.length();
  EXPECT_EQ(one.rows(), expect_rows);
  EXPECT_EQ(one.sequence.back(), 39);
}

TEST(Extract, NanInRawDataIsAnErrorNamingTheSequence) {
  const auto h = fixtures::small_hand();
  auto q = fixtures::random_sequence(h, "broken", 2, 1, data::Label::Stable);
  q.tactile[1][15 + 4] = std::numeric_limits<float>::quiet_NaN();  // sample 1
  const std::string msg = error_of([&] { extract_features(h, {q}, spec_of({"moments"}), 1); });
  EXPECT_NE(msg.find("sequence 'broken' sample 1"), std::string::npos) << msg;
  EXPECT_NE(msg.find("sensor 'b' taxel 4"), std::string::npos) << msg;
  // Counting representations would hide a NaN (it falls in no bin / sets no bit): still refused.
  for (const char* rep : {"histogram", "lbp", "partition"})
    EXPECT_THROW(extract_features(h, {q}, spec_of({rep}), 1), DataError) << rep;
  auto qj = fixtures::random_sequence(h, "joint", 1, 1, data::Label::Stable);
  qj.joints[1] = std::numeric_limits<float>::infinity();
  EXPECT_THROW(extract_features(h, {qj}, spec_of({}, true), 1), DataError);
  EXPECT_NO_THROW(extract_features(h, {qj}, spec_of({"moments"}, false), 1));
  // The first sample alone is clean.
  ExtractSpec first = spec_of({"moments"});
  first.samples = SampleSelection::parse("every:5");
  EXPECT_NO_THROW(extract_features(h, {q}, first, 1));
}
