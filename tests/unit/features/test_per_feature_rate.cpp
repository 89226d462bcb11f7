#include <gtest/gtest.h>

#include <algorithm>
#include <map>

#include "graspml/features/per_feature_rate.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/rng.hpp"

using namespace graspml;
using namespace graspml::features;

namespace {
/// n sequences x rows_per rows; column 0 = label, column 1 = constant,
/// column 2 = small integers (many ties), column 3 = noise.
FeatureTable table(int n, int rows_per, std::uint64_t seed) {
  util::Rng rng(seed);
  FeatureTable t;
  t.feature_names = {"a/label", "a/const", "b/ties", "b/noise"};
  t.X.resize(n * rows_per, 4);
  for (int s = 0; s < n; ++s)
    for (int k = 0; k < rows_per; ++k) {
      const int r = s * rows_per + k;
      const int lab = static_cast<int>(rng.below(2));
      t.label.push_back(static_cast<std::int8_t>(lab));
      t.sequence.push_back(s);
      t.X(r, 0) = static_cast<float>(lab);
      t.X(r, 1) = 3.0f;
      t.X(r, 2) = static_cast<float>(rng.below(3) + (lab && rng.uniform() < 0.5 ? 1 : 0));
      t.X(r, 3) = static_cast<float>(rng.normal());
    }
  t.label.push_back(-1);  // an unlabelled row is skipped
  t.sequence.push_back(n);
  t.X.conservativeResize(t.X.rows() + 1, 4);
  t.X.row(t.X.rows() - 1).setZero();
  return t;
}

/// Brute-force reference with the documented rules: folds over shuffled
/// sequence indices, every training value within the k-th distance votes,
/// tied votes go to the training majority (stable if equal).
std::vector<double> brute_force(const FeatureTable& t, int k, int folds, std::uint64_t seed) {
  std::vector<std::int64_t> seqs;
  for (std::size_t r = 0; r < t.rows(); ++r)
    if (t.label[r] >= 0) seqs.push_back(t.sequence[r]);
  std::sort(seqs.begin(), seqs.end());
  seqs.erase(std::unique(seqs.begin(), seqs.end()), seqs.end());
  util::Rng rng(seed);
  rng.shuffle(seqs);
  std::map<std::int64_t, int> fold;
  for (std::size_t i = 0; i < seqs.size(); ++i) fold[seqs[i]] = static_cast<int>(i % folds);
  std::vector<double> rates;
  for (std::size_t c = 0; c < t.cols(); ++c) {
    int correct = 0, total = 0;
    for (std::size_t i = 0; i < t.rows(); ++i) {
      if (t.label[i] < 0) continue;
      std::vector<std::pair<double, int>> d;
      int stable_train = 0;
      for (std::size_t j = 0; j < t.rows(); ++j)
        if (t.label[j] >= 0 && fold[t.sequence[j]] != fold[t.sequence[i]]) {
          d.emplace_back(std::abs(static_cast<double>(t.X(i, c)) - t.X(j, c)), t.label[j]);
          stable_train += t.label[j];
        }
      std::sort(d.begin(), d.end());
      const double dk = d[static_cast<std::size_t>(k - 1)].first;
      int votes = 0, stable = 0;
      for (auto& [dist, lab] : d)
        if (dist <= dk) ++votes, stable += lab;
      const int majority = 2 * stable_train >= static_cast<int>(d.size()) ? 1 : 0;
      const int pred = 2 * stable > votes ? 1 : (2 * stable < votes ? 0 : majority);
      correct += pred == t.label[i];
      ++total;
    }
    rates.push_back(static_cast<double>(correct) / total);
  }
  return rates;
}
}  // namespace

TEST(PerFeatureRate, MatchesBruteForceReference) {
  const FeatureTable t = table(40, 2, 5);
  PerFeatureRateOptions opt;
  opt.seed = 9;
  const auto rates = per_feature_rate(t, opt);
  const auto ref = brute_force(t, 3, 10, 9);
  ASSERT_EQ(rates.size(), 4u);
  for (std::size_t c = 0; c < 4; ++c) {
    EXPECT_EQ(rates[c].total, 80u);
    EXPECT_DOUBLE_EQ(rates[c].rate(), ref[c]) << t.feature_names[c];
  }
  EXPECT_EQ(rates[0].rate(), 1.0);  // the label itself
  EXPECT_EQ(rates[0].name, "a/label");
}

TEST(PerFeatureRate, SeedChangesFoldsNotValidity) {
  const FeatureTable t = table(30, 1, 2);
  PerFeatureRateOptions a, b;
  a.seed = 1;
  b.seed = 1;
  EXPECT_EQ(per_feature_rate(t, a)[3].correct, per_feature_rate(t, b)[3].correct);
  b.seed = 2;
  const auto r = per_feature_rate(t, b);
  EXPECT_DOUBLE_EQ(r[3].rate(), brute_force(t, 3, 10, 2)[3]);
}

TEST(PerFeatureRate, RefusesTooFewSequences) {
  const FeatureTable t = table(5, 3, 1);
  EXPECT_THROW(per_feature_rate(t, {}), DataError);
  PerFeatureRateOptions o;
  o.k = 0;
  EXPECT_THROW(per_feature_rate(t, o), UsageError);
}
