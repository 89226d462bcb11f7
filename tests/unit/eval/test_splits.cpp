// Splits: stratified, disjoint, covering; exact balancing; clear errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <set>

#include "graspml/eval/splits.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/rng.hpp"

using namespace graspml;
using namespace graspml::eval;

namespace {
std::vector<int> labels(std::size_t n, double frac, std::uint64_t seed) {
  util::Rng r(seed);
  std::vector<int> y(n);
  for (auto& v : y) v = r.uniform() < frac ? 1 : 0;
  return y;
}
std::vector<std::size_t> iota_rows(std::size_t n) {
  std::vector<std::size_t> r(n);
  std::iota(r.begin(), r.end(), 0);
  return r;
}
}  // namespace

TEST(Balance, ExactlyEqualClassesOfTheSmallerSize) {
  const auto y = labels(503, 0.7, 3);
  const auto rows = iota_rows(y.size());
  const std::size_t n1 = std::count(y.begin(), y.end(), 1), n0 = y.size() - n1;
  const auto b = balance_subsample(y, rows, 42);
  std::size_t c[2] = {0, 0};
  for (auto r : b) ++c[y[r]];
  EXPECT_EQ(c[0], std::min(n0, n1));
  EXPECT_EQ(c[1], std::min(n0, n1));
  EXPECT_TRUE(std::is_sorted(b.begin(), b.end()));
  EXPECT_EQ(std::set<std::size_t>(b.begin(), b.end()).size(), b.size());
  // Every row of the smaller class is kept; the subsample depends on the seed only.
  for (std::size_t r = 0; r < y.size(); ++r)
    if (y[r] == (n0 < n1 ? 0 : 1)) EXPECT_TRUE(std::binary_search(b.begin(), b.end(), r));
  EXPECT_EQ(b, balance_subsample(y, rows, 42));
  EXPECT_NE(b, balance_subsample(y, rows, 43));
}

TEST(Balance, BalancedSampleOfAGivenSize) {
  const auto y = labels(300, 0.5, 5);
  const auto s = balanced_sample(y, iota_rows(300), 100, 9, "d.h5");
  ASSERT_EQ(s.size(), 100u);
  EXPECT_EQ(std::count_if(s.begin(), s.end(), [&](std::size_t r) { return y[r] == 1; }), 50);
  EXPECT_THROW(balanced_sample(y, iota_rows(300), 101, 9, "d.h5"), UsageError);
  try {
    balanced_sample(y, iota_rows(300), 400, 9, "d.h5");
    FAIL();
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("d.h5"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("200"), std::string::npos);
  }
}

TEST(KFold, StratifiedDisjointAndCovering) {
  const auto y = labels(257, 0.4, 11);
  auto rows = iota_rows(y.size());
  rows.erase(rows.begin() + 7);  // a subset of the table, as after balancing
  for (int k : {2, 5, 10}) {
    const auto fold = stratified_kfold(y, rows, k, 1, "x");
    const auto splits = folds_to_splits(rows, fold, k);
    ASSERT_EQ(splits.size(), static_cast<std::size_t>(k));
    std::size_t cls[2] = {0, 0};
    for (auto r : rows) ++cls[y[r]];
    std::multiset<std::size_t> all_tests;
    for (const auto& s : splits) {
      // disjoint train / test, together exactly the rows
      std::vector<std::size_t> both;
      std::set_intersection(s.train.begin(), s.train.end(), s.test.begin(), s.test.end(), std::back_inserter(both));
      EXPECT_TRUE(both.empty());
      EXPECT_EQ(s.train.size() + s.test.size(), rows.size());
      all_tests.insert(s.test.begin(), s.test.end());
      // stratified: each class has floor or ceil of its count / k in every fold
      for (int c : {0, 1}) {
        const auto m = static_cast<std::size_t>(std::count_if(s.test.begin(), s.test.end(), [&](auto r) { return y[r] == c; }));
        EXPECT_GE(m, cls[c] / k);
        EXPECT_LE(m, cls[c] / k + 1);
      }
    }
    // covering: every row is tested exactly once
    EXPECT_EQ(all_tests.size(), rows.size());
    EXPECT_EQ(std::set<std::size_t>(all_tests.begin(), all_tests.end()), std::set<std::size_t>(rows.begin(), rows.end()));
    EXPECT_EQ(fold, stratified_kfold(y, rows, k, 1, "x"));
  }
}

TEST(KFold, FewerSamplesOfAClassThanFoldsIsAClearError) {
  std::vector<int> y = {1, 1, 1, 1, 1, 1, 0, 0, 0};
  try {
    stratified_kfold(y, iota_rows(9), 4, 1, "small.h5");
    FAIL();
  } catch (const DataError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("small.h5"), std::string::npos) << m;
    EXPECT_NE(m.find("4-fold"), std::string::npos) << m;
    EXPECT_NE(m.find("at least 4 unstable samples, found 3"), std::string::npos) << m;
  }
  EXPECT_THROW(stratified_kfold(y, iota_rows(9), 1, 1, "x"), UsageError);
  EXPECT_NO_THROW(stratified_kfold(y, iota_rows(9), 3, 1, "x"));
}

// Whichever class is short is the one named, with a fold count it allows.
TEST(KFold, TheScarcerClassIsNamed) {
  auto message = [](const std::vector<int>& y, int k) {
    try {
      stratified_kfold(y, iota_rows(y.size()), k, 1, "s.h5");
    } catch (const DataError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  // 2 stable, 6 unstable: stable is short although unstable is checked first.
  std::string m = message({0, 0, 0, 1, 0, 0, 1, 0}, 4);
  EXPECT_NE(m.find("at least 4 stable samples, found 2 (after balancing; 6 unstable); use --folds 2 or fewer"),
            std::string::npos) << m;
  // Both short: the fewer one decides the fold count suggested.
  m = message({0, 0, 0, 1, 1}, 5);
  EXPECT_NE(m.find("at least 5 stable samples, found 2 (after balancing; 3 unstable); use --folds 2"),
            std::string::npos) << m;
}

TEST(Groups, ValuesAndRows) {
  const std::vector<std::string> g = {"b", "a", "b", "c", "a"};
  EXPECT_EQ(group_values(g, iota_rows(5)), (std::vector<std::string>{"a", "b", "c"}));
  EXPECT_EQ(rows_where(g, iota_rows(5), "b"), (std::vector<std::size_t>{0, 2}));
  EXPECT_EQ(rows_where(g, iota_rows(5), "b", false), (std::vector<std::size_t>{1, 3, 4}));
}
