// Filters and early decisions of thesis 4.3 against hand-computed sequences.
#include <gtest/gtest.h>

#include <cmath>

#include "graspml/temporal/filters.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/rng.hpp"

using namespace graspml;
using namespace graspml::temporal;

namespace {
FilterParams exp_params(double alpha, double thr) {
  FilterParams p;
  p.kind = FilterKind::Exponential;
  p.alpha = alpha;
  p.threshold = thr;
  return p;
}
FilterParams mean_params(int w, double thr) {
  FilterParams p;
  p.kind = FilterKind::Mean;
  p.window = w;
  p.threshold = thr;
  return p;
}
}  // namespace

TEST(Filters, ExponentialHandComputed) {
  // y(t) = (1 - a) y(t-1) + a x(t), y(0) = 0 (eq. 4.3), a = 0.5:
  // 0.5, 0.75, 0.375, 0.6875, 0.84375
  const auto y = filter_sequence({1, 1, 0, 1, 1}, exp_params(0.5, 0.61));
  const std::vector<double> want = {0.5, 0.75, 0.375, 0.6875, 0.84375};
  ASSERT_EQ(y.size(), want.size());
  for (std::size_t t = 0; t < y.size(); ++t) EXPECT_DOUBLE_EQ(y[t], want[t]) << t;
  const Decision d = decide({1, 1, 0, 1, 1}, exp_params(0.5, 0.61));
  EXPECT_EQ(d.label, 1);
  EXPECT_EQ(d.time, 1);  // 0.75 is the first value >= 0.61
  EXPECT_DOUBLE_EQ(d.fraction(), 2.0 / 5.0);
}

TEST(Filters, ExponentialInitialValue) {
  FilterParams p = exp_params(0.25, 0.5);
  p.initial = 1.0;
  const auto y = filter_sequence({0, 0}, p);
  EXPECT_DOUBLE_EQ(y[0], 0.75);
  EXPECT_DOUBLE_EQ(y[1], 0.5625);
}

TEST(Filters, ThesisDefaultsDecisionTimes) {
  // All ones: exponential y(t) = 1 - 0.944^t; 0.944^16 = 0.3977 (y 0.602 < 0.61),
  // 0.944^17 = 0.3754 (y 0.625): stable at the 17th sample, index 16.
  std::vector<double> ones(100, 1.0);
  Decision de = decide(ones, exp_params(0.056, 0.61));
  EXPECT_EQ(de.label, 1);
  EXPECT_EQ(de.time, 16);
  // Mean w = 25 with the window padded by zeros: y(t) = t / 25, >= 0.61 from t = 16 (index 15).
  Decision dm = decide(ones, mean_params(25, 0.61));
  EXPECT_EQ(dm.label, 1);
  EXPECT_EQ(dm.time, 15);
  EXPECT_DOUBLE_EQ(dm.fraction(), 16.0 / 100.0);
  // No filter: the first stable output decides.
  FilterParams none;
  none.kind = FilterKind::None;
  none.threshold = 0.5;
  std::vector<double> x(50, 0.0);
  x[37] = 1;
  Decision dn = decide(x, none);
  EXPECT_EQ(dn.label, 1);
  EXPECT_EQ(dn.time, 37);
}

TEST(Filters, MeanHandComputed) {
  // w = 3, zeros before the grasp: (1)/3, (1+0)/3, (1+0+1)/3, (0+1+1)/3, (1+1+0)/3, (1+0+0)/3
  const std::vector<double> x = {1, 0, 1, 1, 0, 0};
  const auto y = filter_sequence(x, mean_params(3, 0.61));
  const std::vector<double> want = {1. / 3, 1. / 3, 2. / 3, 2. / 3, 2. / 3, 1. / 3};
  for (std::size_t t = 0; t < y.size(); ++t) EXPECT_NEAR(y[t], want[t], 1e-15) << t;
  const Decision d = decide(x, mean_params(3, 0.61));
  EXPECT_EQ(d.time, 2);
  // Window 1 is the unfiltered output.
  EXPECT_EQ(filter_sequence(x, mean_params(1, 0.5)), x);
}

TEST(Filters, NeverCrossingIsUnstableAtT) {
  std::vector<double> x = {0, 1, 0, 1, 0, 0, 1, 0};
  const Decision d = decide(x, mean_params(4, 0.61));  // max 2/4
  EXPECT_EQ(d.label, 0);
  EXPECT_EQ(d.time, -1);
  EXPECT_EQ(d.length, x.size());
  EXPECT_DOUBLE_EQ(d.fraction(), 1.0);
  EXPECT_EQ(decide({}, mean_params(4, 0.61)).label, 0);
}

TEST(Filters, ThresholdReachedExactlyCounts) {
  // "crosses" is y >= thr: w = 2, thr = 0.5 decides at the first 1.
  const Decision d = decide({0, 1, 0}, mean_params(2, 0.5));
  EXPECT_EQ(d.label, 1);
  EXPECT_EQ(d.time, 1);
}

TEST(Filters, DecisionIsLatchedAndFilteredValuesComplete) {
  std::vector<double> y;
  const Decision d = decide({1, 1, 1, 0, 0, 0, 0, 0}, mean_params(2, 0.9), &y);
  EXPECT_EQ(d.time, 1);
  ASSERT_EQ(y.size(), 8u);  // filtered values go on after the decision (for plots)
  EXPECT_DOUBLE_EQ(y[7], 0.0);
  EXPECT_EQ(d.label, 1);  // later drops do not undo a stable decision
}

TEST(Filters, OnlineMeanMatchesBruteForceOnLongSequences) {
  util::Rng rng(7);
  std::vector<double> x(200000);
  for (auto& v : x) v = rng.uniform() < 0.3 ? 1.0 : rng.uniform();  // mixed values (probability input)
  for (int w : {1, 7, 25, 100}) {
    const auto y = filter_sequence(x, mean_params(w, 0.5));
    for (std::size_t t = 0; t < x.size(); t += 997) {
      double s = 0;
      for (std::size_t k = (t + 1 >= std::size_t(w) ? t + 1 - w : 0); k <= t; ++k) s += x[k];
      EXPECT_NEAR(y[t], s / w, 1e-12) << "w " << w << " t " << t;
    }
  }
}

TEST(Filters, ResetRestartsTheGrasp) {
  OnlineFilter f(mean_params(3, 0.5));
  for (double v : {1.0, 1.0, 1.0}) f.push(v);
  f.reset();
  EXPECT_DOUBLE_EQ(f.push(1.0), 1.0 / 3.0);
  OnlineFilter e(exp_params(0.5, 0.5));
  e.push(1);
  e.reset();
  EXPECT_DOUBLE_EQ(e.push(1), 0.5);
}

TEST(Filters, BadParametersAreUsageErrors) {
  EXPECT_THROW(OnlineFilter(mean_params(0, 0.5)), UsageError);
  EXPECT_THROW(OnlineFilter(exp_params(0.0, 0.5)), UsageError);
  EXPECT_THROW(OnlineFilter(exp_params(1.5, 0.5)), UsageError);
  EXPECT_THROW(OnlineFilter(exp_params(0.5, NAN)), UsageError);
  EXPECT_NO_THROW(OnlineFilter(exp_params(1.0, 0.5)));
  EXPECT_THROW(parse_filter_kind("gaussian"), UsageError);
  EXPECT_EQ(parse_filter_kind("exp"), FilterKind::Exponential);
  EXPECT_EQ(parse_filter_kind("Mean"), FilterKind::Mean);
  EXPECT_EQ(parse_filter_kind("none"), FilterKind::None);
  EXPECT_THROW(parse_filter_input("votes"), UsageError);
}

TEST(Filters, ConfigHoldsTheThesisDefaults) {
  const auto cfg = load_temporal_config();
  const auto m = FilterParams::from_config(cfg["filters"], FilterKind::Mean);
  const auto e = FilterParams::from_config(cfg["filters"], FilterKind::Exponential);
  EXPECT_EQ(m.window, 25);       // Table 4.12
  EXPECT_DOUBLE_EQ(m.threshold, 0.61);
  EXPECT_DOUBLE_EQ(e.alpha, 0.056);  // Table 4.13
  EXPECT_DOUBLE_EQ(e.threshold, 0.61);
  const auto o = load_temporal_config({"filters.mean.window=5"});
  EXPECT_EQ(FilterParams::from_config(o["filters"], FilterKind::Mean).window, 5);
  EXPECT_THROW(load_temporal_config({"filters.median.window=5"}), UsageError);
}
