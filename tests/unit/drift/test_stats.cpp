// KS / BH / SMD against SciPy references (tests/fixtures/drift/make_reference.py)
// and hand-computed cases.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "graspml/drift/stats.hpp"

using namespace graspml::drift;

namespace {
std::map<std::string, std::string> reference() {
  std::ifstream in(std::string(GRASPML_FIXTURES) + "/drift/reference.txt");
  std::map<std::string, std::string> m;
  std::string line;
  std::vector<std::string> order;
  while (std::getline(in, line)) {
    // "key value" with key possibly containing spaces: the value is the last token
    // for scalar lines; "c ..." and "d ..." are arrays.
    if (line.rfind("c ", 0) == 0 || line.rfind("d ", 0) == 0) {
      m[line.substr(0, 1)] = line.substr(2);
      continue;
    }
    const auto sp = line.rfind(' ');
    m[line.substr(0, sp)] = line.substr(sp + 1);
  }
  return m;
}
std::vector<double> parse_list(const std::string& s) {
  std::vector<double> v;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) v.push_back(std::stod(item));
  return v;
}
}  // namespace

TEST(DriftStats, KolmogorovSurvivalMatchesScipy) {
  const auto ref = reference();
  ASSERT_FALSE(ref.empty()) << "tests/fixtures/drift/reference.txt missing";
  for (double x : {0.3, 0.8, 1.0, 1.18, 1.5, 2.5}) {
    std::ostringstream k;
    k << "kolmogorov_sf(" << x << ")";
    ASSERT_TRUE(ref.count(k.str())) << k.str();
    const double want = std::stod(ref.at(k.str()));
    EXPECT_NEAR(kolmogorov_sf(x), want, 1e-12 + 1e-10 * want) << x;
  }
  EXPECT_EQ(kolmogorov_sf(0), 1.0);
}

TEST(DriftStats, KsTwoSampleWithTiesMatchesScipy) {
  const auto ref = reference();
  const std::vector<double> a = {0.1, 0.5, 0.5, 1.2, 2.0, 2.0, 3.5, 4.0};
  const std::vector<double> b = {0.4, 0.5, 1.9, 2.0, 2.5, 3.0, 5.0, 6.5, 7.0};
  const KsResult r = ks_two_sample(a, b);
  EXPECT_NEAR(r.d, std::stod(ref.at("ks d")), 1e-15);
  EXPECT_NEAR(r.p, std::stod(ref.at("ks p_asymp")), 1e-12);
  // Hand check: after 0.5, F_a = 3/8, F_b = 2/9; after 4.0, F_a = 1, F_b = 6/9 -> D = 1/3.
  EXPECT_NEAR(r.d, 1.0 / 3.0, 1e-15);
}

TEST(DriftStats, KsNormalSamplesMatchScipy) {
  const auto ref = reference();
  const auto c = parse_list(ref.at("c")), d = parse_list(ref.at("d"));
  ASSERT_EQ(c.size(), 40u);
  ASSERT_EQ(d.size(), 55u);
  const KsResult r = ks_two_sample(c, d);
  EXPECT_NEAR(r.d, std::stod(ref.at("ks2 d")), 1e-15);
  EXPECT_NEAR(r.p, std::stod(ref.at("ks2 p_asymp")), 1e-12);
}

TEST(DriftStats, IdenticalSamplesGiveZero) {
  const std::vector<double> a = {1, 2, 2, 3, 7};
  const KsResult r = ks_two_sample(a, a);
  EXPECT_EQ(r.d, 0.0);
  EXPECT_EQ(r.p, 1.0);
  EXPECT_EQ(standardized_mean_difference(a, a), 0.0);
  EXPECT_EQ(ks_two_sample({}, a).d, 0.0);
}

TEST(DriftStats, StandardisedMeanDifferenceByHand) {
  // a: mean 2, ss 2; b: mean 5, ss 8 -> s_p = sqrt(10 / 4) -> d = 3 / 1.5811...
  const std::vector<double> a = {1, 2, 3}, b = {3, 5, 7};
  EXPECT_NEAR(standardized_mean_difference(a, b), 3.0 / std::sqrt(10.0 / 4.0), 1e-14);
  EXPECT_NEAR(standardized_mean_difference(b, a), -3.0 / std::sqrt(10.0 / 4.0), 1e-14);
  // Constant but different: capped, sign kept.
  EXPECT_EQ(standardized_mean_difference({1, 1}, {2, 2}, 50), 50);
  EXPECT_EQ(standardized_mean_difference({2, 2}, {1, 1}, 50), -50);
}

TEST(DriftStats, BenjaminiHochbergByHand) {
  // m = 5, sorted p: .01 .02 .03 .04 .2 -> m p / rank: .05 .05 .05 .05 .2
  const std::vector<double> p = {0.04, 0.01, 0.2, 0.03, 0.02};
  const auto q = benjamini_hochberg(p);
  ASSERT_EQ(q.size(), 5u);
  EXPECT_NEAR(q[0], 0.05, 1e-15);
  EXPECT_NEAR(q[1], 0.05, 1e-15);
  EXPECT_NEAR(q[2], 0.2, 1e-15);
  EXPECT_NEAR(q[3], 0.05, 1e-15);
  EXPECT_NEAR(q[4], 0.05, 1e-15);
  // Monotone step-up: p = .01 .04 -> q = .02 .04; capped at 1.
  const auto q2 = benjamini_hochberg({0.04, 0.01});
  EXPECT_NEAR(q2[0], 0.04, 1e-15);
  EXPECT_NEAR(q2[1], 0.02, 1e-15);
  EXPECT_EQ(benjamini_hochberg({0.9, 0.8, 0.7})[0], 0.9);
}
