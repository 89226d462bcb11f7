// Drift measurement and the compensations on synthetic sessions with a known
// sensor model x -> g x + o (tests/unit/drift/drift_fixtures.hpp).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "drift_fixtures.hpp"
#include "graspml/drift/drift.hpp"
#include "graspml/features/compensation.hpp"
#include "graspml/features/spec.hpp"
#include "graspml/util/error.hpp"

using namespace graspml;
using drift::fixtures::hand;
using drift::fixtures::session;

namespace {
drift::DriftConfig config() {
  drift::DriftConfig c;
  c.contact.threshold = 0.02;  // 20 counts on a 1000 full scale
  c.contact.max_samples = 10;
  return c;
}

features::FeatureTable extract(const data::HandSpec& h, const std::vector<data::GraspSequence>& s,
                               const std::string& reps, const nlohmann::json& comp, const std::string& mode = "all") {
  nlohmann::json j = {{"representations", nlohmann::json::array()}, {"joints", true}, {"samples", mode}};
  for (const auto& r : {reps}) j["representations"].push_back(r);
  if (!comp.is_null()) j["compensation"] = comp;
  return features::extract_features(h, s, features::ExtractSpec::from_json(j), 1);
}
}  // namespace

TEST(DriftMeasure, IdenticalSessionsGiveZero) {
  const auto h = hand();
  const auto a = session(h, 30, 7, 1.0, 20, "s1", true);
  const auto r = drift::measure_drift(h, a, a, config(), "s1", "s1");
  EXPECT_EQ(r.score, 0.0);
  for (const auto& s : r.sensors) {
    EXPECT_EQ(s.score, 0.0);
    EXPECT_EQ(s.significant_baseline, 0u);
    EXPECT_EQ(s.significant_contact, 0u);
    ASSERT_TRUE(s.gain.has_value());
    EXPECT_NEAR(*s.gain, 1.0, 1e-12);
    EXPECT_NEAR(s.offset, 0.0, 1e-9);
    for (const auto& t : s.contact) {
      EXPECT_EQ(t.ks_d, 0.0);
      EXPECT_EQ(t.smd, 0.0);
    }
  }
}

TEST(DriftMeasure, DetectsAndEstimatesInjectedGainAndOffset) {
  const auto h = hand();
  // Same underlying loads (same seed), sensor B half as sensitive and +40 counts.
  const auto a = session(h, 40, 11, 1.0, 10, "s1");
  const auto b = session(h, 40, 11, 0.5, 40, "s2");
  const auto r = drift::measure_drift(h, a, b, config(), "s1", "s2");
  EXPECT_GT(r.score, 0.5);
  for (const auto& s : r.sensors) {
    ASSERT_TRUE(s.gain.has_value());
    // x_B = 0.5 x_A + (40 - 0.5 * 10) exactly: the estimate recovers it (float rounding only).
    EXPECT_NEAR(*s.gain, 0.5, 1e-5) << s.name;
    EXPECT_NEAR(s.offset, 40 - 0.5 * 10, 1e-3) << s.name;
    EXPECT_EQ(s.significant_baseline, static_cast<std::size_t>(s.rows * s.cols)) << s.name;
    EXPECT_GT(s.significant_contact, 0u) << s.name;
  }
  // Only an offset: baseline shifts everywhere, gain stays 1.
  const auto c = session(h, 40, 11, 1.0, 25, "s3");
  const auto r2 = drift::measure_drift(h, a, c, config());
  for (const auto& s : r2.sensors) {
    EXPECT_NEAR(*s.gain, 1.0, 1e-6);
    EXPECT_NEAR(s.offset, 15, 1e-3);
  }
  EXPECT_THROW(drift::measure_drift(h, {}, a, config()), DataError);
}

TEST(DriftMeasure, HeatmapIsAPng) {
  const auto h = hand();
  const auto r = drift::measure_drift(h, session(h, 10, 1, 1, 0, "a"), session(h, 10, 1, 0.5, 5, "b"), config());
  const std::string png = drift::render_heatmap_png(r, 0);
  ASSERT_GT(png.size(), 8u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  const auto j = r.to_json();
  EXPECT_EQ(j["format"], "grasp-ml/drift");
  EXPECT_EQ(j["sensors"][0]["baseline"].size(), 12u);
  EXPECT_NE(r.markdown().find("Drift score"), std::string::npos);
}

TEST(Compensation, ContactIndexAndBaseline) {
  const auto h = hand();
  const auto a = session(h, 1, 3, 1.0, 17, "s1", false, 20, 6);
  EXPECT_EQ(features::contact_index(h, a[0], config().contact), 6u);
  const auto b = features::baseline_at(h, a[0], 19, config().contact);
  EXPECT_EQ(b.count(), 6u);
  EXPECT_TRUE(b.contact());
  for (const auto& s : b.baseline())
    for (double v : s) EXPECT_EQ(v, 17.0);
  // Causal: at t = 2 only samples 0..2 are used.
  EXPECT_EQ(features::baseline_at(h, a[0], 2, config().contact).count(), 3u);
  // max_samples caps the baseline.
  features::ContactParams p = config().contact;
  p.max_samples = 4;
  EXPECT_EQ(features::baseline_at(h, a[0], 19, p).count(), 4u);
}

// Each compensation removes exactly the drift it is designed for.
TEST(Compensation, BaselineRemovesAnOffsetExactly) {
  const auto h = hand();
  const auto a = session(h, 12, 5, 1.0, 0, "s1");
  const auto b = session(h, 12, 5, 1.0, 75, "s2");
  const nlohmann::json comp = {{"baseline", true}};
  for (const char* rep : {"raw", "moments", "rowcol", "partition"}) {
    const auto ta = extract(h, a, rep, comp), tb = extract(h, b, rep, comp);
    ASSERT_EQ(ta.X.rows(), tb.X.rows());
    EXPECT_LE((ta.X - tb.X).cwiseAbs().maxCoeff(), 1e-3f * std::max(1.0f, ta.X.cwiseAbs().maxCoeff()) * 1e-3f)
        << rep;
    // Without the compensation the offset shows.
    EXPECT_GT((extract(h, a, rep, nullptr).X - extract(h, b, rep, nullptr).X).cwiseAbs().maxCoeff(), 1.0f) << rep;
  }
}

TEST(Compensation, GainNormalisationRemovesACommonGainExactly) {
  const auto h = hand();
  const auto a = session(h, 12, 5, 1.0, 0, "s1");
  const auto b = session(h, 12, 5, 0.55, 0, "s2");
  for (const char* norm : {"hand", "sensor"}) {
    const nlohmann::json comp = {{"normalise", norm}};
    const auto ta = extract(h, a, "raw", comp), tb = extract(h, b, "raw", comp);
    EXPECT_LE((ta.X - tb.X).cwiseAbs().maxCoeff(), 1e-6f) << norm;
  }
  // Gain and offset together: tare + normalise.
  const auto c = session(h, 12, 5, 0.55, 33, "s3");
  const nlohmann::json both = {{"baseline", true}, {"normalise", "hand"}};
  const auto ta = extract(h, a, "raw", both), tc = extract(h, c, "raw", both);
  EXPECT_LE((ta.X - tc.X).cwiseAbs().maxCoeff(), 1e-5f);
  // Pre-contact frames (total 0 after tare) give all-zero normalised frames.
  for (Eigen::Index r = 0; r < ta.X.rows(); ++r)
    if (ta.time_index[r] < 5)
      for (Eigen::Index k = 0; k < 21; ++k) EXPECT_EQ(ta.X(r, k), 0.0f);
}

TEST(Compensation, SessionStandardizerRemovesAffineColumnDriftExactly) {
  const auto h = hand();
  const auto a = session(h, 20, 9, 1.0, 0, "s1", true);
  auto t = extract(h, a, "moments", nullptr, "last");
  // Session 2: every tactile column x -> g_j x + o_j.
  features::FeatureMatrix X(2 * t.X.rows(), t.X.cols());
  X.topRows(t.X.rows()) = t.X;
  std::vector<std::string> ses(static_cast<std::size_t>(X.rows()), "s1");
  for (Eigen::Index r = 0; r < t.X.rows(); ++r) {
    ses[static_cast<std::size_t>(t.X.rows() + r)] = "s2";
    for (Eigen::Index c = 0; c < t.X.cols(); ++c) {
      const bool joint = t.feature_names[c].rfind("joints/", 0) == 0;
      X(t.X.rows() + r, c) = joint ? t.X(r, c) : static_cast<float>(t.X(r, c) * (0.5 + 0.1 * c) + 3.0 * c);
    }
  }
  features::SessionStandardizer st;
  const auto Z = st.fit_transform(X, t.feature_names, ses);
  const auto top = Z.topRows(t.X.rows()), bottom = Z.bottomRows(t.X.rows());
  const float tol = 1e-4f;
  EXPECT_LE((top - bottom).cwiseAbs().maxCoeff(), tol);
  // Joint columns are left as they are.
  for (Eigen::Index c = 0; c < t.X.cols(); ++c)
    if (t.feature_names[c].rfind("joints/", 0) == 0) EXPECT_EQ(Z(0, c), X(0, c));
  // Serialised and reloaded: same transform; an unknown session is refused.
  const auto st2 = features::SessionStandardizer::from_json(st.to_json());
  EXPECT_EQ(st2.transform(X, ses), Z);
  EXPECT_TRUE(st.to_json()["transductive"].get<bool>());
  std::vector<std::string> other(ses.size(), "s9");
  EXPECT_THROW(st.transform(X, other), DataError);
}

// No compensation looks at labels: permuting the labels leaves every feature unchanged.
TEST(Compensation, IgnoresLabels) {
  const auto h = hand();
  auto a = session(h, 16, 21, 0.8, 12, "s1", true);
  const nlohmann::json comp = {{"baseline", true}, {"normalise", "hand"}};
  const auto t0 = extract(h, a, "raw", comp);
  for (std::size_t i = 0; i < a.size(); ++i)
    a[i].label = a[(i + 5) % a.size()].label == data::Label::Stable ? data::Label::Unstable : data::Label::Stable;
  const auto t1 = extract(h, a, "raw", comp);
  EXPECT_EQ(t0.X, t1.X);
  std::vector<std::string> ses(t0.rows(), "s1");
  features::SessionStandardizer s0, s1;
  EXPECT_EQ(s0.fit_transform(t0.X, t0.feature_names, ses), s1.fit_transform(t1.X, t1.feature_names, ses));
}

// The online tracker (stream) gives the same features as offline extraction.
TEST(Compensation, OnlineBaselineEqualsOffline) {
  const auto h = hand();
  const auto a = session(h, 3, 4, 0.9, 30, "s1", true);
  nlohmann::json j = {{"representations", {"moments", "raw"}}, {"samples", "all"},
                      {"compensation", {{"baseline", true}, {"normalise", "hand"}}}};
  const auto spec = features::ExtractSpec::from_json(j);
  const features::Extractor ex(h, spec);
  const auto table = features::extract_features(h, a, spec, 1);
  std::size_t row = 0;
  for (const auto& q : a) {
    features::BaselineTracker tr(h, spec.compensation.contact);
    for (std::size_t t = 0; t < q.length(); ++t, ++row) {
      // One-sample sequence as the stream holds it.
      auto one = data::GraspSequence::for_hand(h);
      std::vector<std::span<const float>> fr;
      std::vector<const float*> ptr;
      for (std::size_t s = 0; s < h.sensors.size(); ++s) {
        const auto n = static_cast<std::size_t>(h.sensors[s].taxel_count());
        fr.emplace_back(q.tactile[s].data() + t * n, n);
        ptr.push_back(q.tactile[s].data() + t * n);
      }
      one.push_sample(q.time[t], fr, q.joint_vector(1, t));
      tr.push(ptr);
      std::vector<float> out(ex.size());
      ex.extract(one, 0, out.data(), &tr);
      for (std::size_t k = 0; k < out.size(); ++k) ASSERT_EQ(out[k], table.X(row, k)) << "t " << t << " col " << k;
    }
  }
}

TEST(Compensation, SpecRoundTripAndNames) {
  nlohmann::json j = {{"representations", {"moments"}},
                      {"compensation", {{"baseline", true}, {"contact", {{"threshold", 0.05}, {"max_samples", 4}}}}}};
  const auto s = features::ExtractSpec::from_json(j);
  EXPECT_TRUE(s.compensation.baseline);
  EXPECT_EQ(s.compensation.contact.max_samples, 4);
  const auto back = features::ExtractSpec::from_json(s.to_json());
  EXPECT_EQ(back.compensation.to_json(), s.compensation.to_json());
  // No compensation: the spec JSON is as before (no key).
  EXPECT_FALSE(features::ExtractSpec::from_json({{"representations", {"moments"}}}).to_json().contains("compensation"));
  EXPECT_EQ(features::Compensation::parse_list("baseline+robust", {}).name(), "baseline+robust");
  EXPECT_EQ(features::Compensation::parse_list("session", {}).name(), "session");
  EXPECT_EQ(features::Compensation::parse_list("none", {}).name(), "none");
  EXPECT_THROW(features::Compensation::parse_list("baselin", {}), UsageError);
  EXPECT_THROW(features::ExtractSpec::from_json({{"compensation", {{"normalise", "all"}}}}), UsageError);
  EXPECT_THROW(features::ExtractSpec::from_json({{"compensation", {{"contact", {{"threshold", -1}}}}}}), UsageError);
}
