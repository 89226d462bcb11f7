// The continuous protocol of thesis 4.3 / 4.5.4: training-sample selection,
// per-sample application, confusion matrices, decision fractions, search.
#include <gtest/gtest.h>

#include "graspml/features/spec.hpp"
#include "graspml/temporal/continuous.hpp"
#include "graspml/util/error.hpp"
#include "synthetic.hpp"

using namespace graspml;
using namespace graspml::temporal;

TEST(Continuous, TrainingRowsAreFirstUnstableAndLastByOutcome) {
  const auto hand = test::tiny_hand();
  util::Rng rng(1);
  std::vector<data::GraspSequence> s;
  s.push_back(test::synthetic_grasp(hand, 0, true, 8, rng));   // stable, T = 8
  s.push_back(test::synthetic_grasp(hand, 1, false, 6, rng));  // unstable, T = 6
  s.push_back(test::synthetic_grasp(hand, 2, true, 8, rng));
  s.back().label = data::Label::Unlabelled;                    // skipped
  s.push_back(test::synthetic_grasp(hand, 3, true, 8, rng));
  s.back().time.resize(1);                                     // one sample: only its last (= first) sample
  s.back().tactile[0].resize(4);
  s.back().joints.resize(1);
  const auto rows = continuous_training_rows(s, {0, 1, 2, 3});
  ASSERT_EQ(rows.size(), 5u);
  EXPECT_EQ(rows[0].seq, 0u); EXPECT_EQ(rows[0].t, 0); EXPECT_EQ(rows[0].label, 0);  // first sample: unstable
  EXPECT_EQ(rows[1].seq, 0u); EXPECT_EQ(rows[1].t, 7); EXPECT_EQ(rows[1].label, 1);  // last: the outcome
  EXPECT_EQ(rows[2].seq, 1u); EXPECT_EQ(rows[2].t, 0); EXPECT_EQ(rows[2].label, 0);
  EXPECT_EQ(rows[3].seq, 1u); EXPECT_EQ(rows[3].t, 5); EXPECT_EQ(rows[3].label, 0);
  EXPECT_EQ(rows[4].seq, 3u); EXPECT_EQ(rows[4].t, 0); EXPECT_EQ(rows[4].label, 1);
  // Only the chosen sequences.
  EXPECT_EQ(continuous_training_rows(s, {1}).size(), 2u);
}

TEST(Continuous, ConfusionRatesAreRowNormalised) {
  Confusion c;
  for (int i = 0; i < 3; ++i) c.add(1, 1);
  c.add(1, 0);
  c.add(0, 1);
  c.add(0, 0);
  EXPECT_DOUBLE_EQ(c.rate(1, 1), 0.75);
  EXPECT_DOUBLE_EQ(c.rate(1, 0), 0.25);
  EXPECT_DOUBLE_EQ(c.rate(0, 1), 0.5);
  EXPECT_DOUBLE_EQ(c.accuracy(), 4.0 / 6.0);
  EXPECT_DOUBLE_EQ(c.balanced_accuracy(), 0.625);
  Confusion empty;
  EXPECT_DOUBLE_EQ(empty.rate(1, 1), 0.0);
}

TEST(Continuous, MethodResultFractions) {
  MethodResult m;
  m.method = "mean";
  Decision d1{1, 49, 100};   // stable after half the grasp
  Decision d2{1, 24, 100};   // a false positive after a quarter
  Decision d3{0, -1, 100};
  m.add(1, d1);
  m.add(0, d2);
  m.add(0, d3);
  EXPECT_EQ(m.stable_decisions, 2u);
  EXPECT_DOUBLE_EQ(m.mean_fraction(), 0.375);
  EXPECT_DOUBLE_EQ(m.mean_fraction_tp(), 0.5);
}

TEST(Continuous, LastSampleDecision) {
  SequenceOutputs o;
  o.label = {0, 1, 1, 0};
  EXPECT_EQ(decide_last(o).label, 0);
  o.label.back() = 1;
  const Decision d = decide_last(o);
  EXPECT_EQ(d.label, 1);
  EXPECT_DOUBLE_EQ(d.fraction(), 1.0);
}

TEST(Continuous, SearchFindsTheSeparatingCell) {
  // Stable grasps: outputs 1 from t = 10 on. Unstable: a blip of three 1s.
  std::vector<SequenceOutputs> outs;
  for (int i = 0; i < 6; ++i) {
    SequenceOutputs o;
    o.truth = i % 2;
    o.label.assign(30, 0.0);
    if (o.truth)
      for (int t = 10; t < 30; ++t) o.label[t] = 1;
    else
      for (int t = 12; t < 15; ++t) o.label[t] = 1;
    o.probability = o.label;
    outs.push_back(o);
  }
  SearchGrid g;
  g.windows = {2, 5};
  g.alphas = {0.1, 0.9};
  g.thresholds = {0.5, 0.9};
  FilterParams base;
  base.kind = FilterKind::Mean;
  const auto r = search_filter(outs, base, g, FilterInput::Label);
  ASSERT_EQ(r.cells.size(), 4u);
  EXPECT_EQ(r.best.window, 5);  // blip max 3/5 = 0.6 < 0.9 <= the stable plateau
  EXPECT_DOUBLE_EQ(r.best.threshold, 0.9);
  EXPECT_DOUBLE_EQ(r.score, 1.0);
  EXPECT_DOUBLE_EQ(r.cells[0][2], 0.5);  // (2, 0.5): every blip reaches 1
  // Exponential: alpha 0.1 after three 1s: 1 - 0.9^3 = 0.271 < 0.5; the stable plateau reaches 0.88 >= 0.5.
  base.kind = FilterKind::Exponential;
  const auto e = search_filter(outs, base, g, FilterInput::Label);
  EXPECT_DOUBLE_EQ(e.best.alpha, 0.1);
  EXPECT_DOUBLE_EQ(e.best.threshold, 0.5);
  EXPECT_DOUBLE_EQ(e.score, 1.0);
}

TEST(Continuous, TrainAndApplyOnEverySample) {
  const auto hand = test::tiny_hand();
  const auto seqs = test::synthetic_grasps(hand, 24, 3);
  nlohmann::json spec = features::ExtractSpec::default_json();
  spec["representations"] = {"moments"};
  const SampleFeatures F = all_sample_features(hand, seqs, spec, 1);
  ASSERT_EQ(F.offset.size(), seqs.size());
  EXPECT_EQ(F.spec["samples"]["mode"], "first_last");
  std::vector<std::size_t> train, test;
  for (std::size_t i = 0; i < seqs.size(); ++i) (i < 16 ? train : test).push_back(i);
  ModelChoice m;
  m.type = "svm";
  m.params = learn::load_classifier_config()["svm"];
  auto model = fit_continuous(F, seqs, train, m);
  const auto outs = apply_continuous(*model, F, seqs, test, 2);
  ASSERT_EQ(outs.size(), test.size());
  FilterParams mean;
  mean.kind = FilterKind::Mean;
  mean.window = 5;
  mean.threshold = 0.61;
  for (const auto& o : outs) {
    ASSERT_EQ(o.label.size(), seqs[o.seq].length());
    EXPECT_EQ(o.label.front(), 0) << o.id << ": no contact yet must be unstable (thesis 4.3)";
    EXPECT_EQ(o.label.back(), o.truth) << o.id;
    const Decision d = decide(o.label, mean);
    EXPECT_EQ(d.label, o.truth) << o.id;
    if (d.label == 1) {
      EXPECT_LT(d.fraction(), 1.0);  // stable grasps are decided before T
    }
  }
}

TEST(Continuous, OneClassTrainingIsADataError) {
  const auto hand = test::tiny_hand();
  auto seqs = test::synthetic_grasps(hand, 6, 3);
  for (auto& s : seqs) s.label = data::Label::Unstable;
  nlohmann::json spec = features::ExtractSpec::default_json();
  spec["representations"] = {"moments"};
  const SampleFeatures F = all_sample_features(hand, seqs, spec, 1);
  ModelChoice m;
  m.params = learn::load_classifier_config()["svm"];
  EXPECT_THROW(fit_continuous(F, seqs, {0, 1, 2, 3}, m), DataError);
}
