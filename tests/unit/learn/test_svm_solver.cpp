// The own SMO solver (svm_solver.cpp, libsvm 3.24's Solver on a dense Gram
// matrix) against libsvm's svm_train on the same precomputed kernel: support
// vectors, coefficients, rho and Platt's A, B must be bit-identical. Compared
// through save_state(), whose blobs hold the doubles' exact bits.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "graspml/learn/blob.hpp"
#include "graspml/learn/classifier.hpp"
#include "graspml/learn/svm.hpp"
#include "graspml/learn/svm_solver.hpp"
#include "graspml/util/rng.hpp"

using namespace graspml;
using namespace graspml::learn;

namespace {

struct Data {
  Matrix X;
  std::vector<int> y;
};

// Two blobs at ±(sep, sep, 0, ...), σ = 1: separable for large sep, overlapping for small.
Data blobs(int n, int d, double sep, std::uint64_t seed) {
  util::Rng rng(seed);
  Data s{Matrix(n, d), std::vector<int>(n)};
  for (int i = 0; i < n; ++i) {
    const int c = rng.uniform(0, 1) < 0.5 ? 1 : 0;
    for (int j = 0; j < d; ++j) s.X(i, j) = static_cast<float>(rng.normal(j < 2 ? (c ? sep : -sep) : 0.0, 1.0));
    s.y[i] = c;
  }
  return s;
}

// XOR of the signs of two coordinates, σ = 0.4 around (±1, ±1).
Data xor_data(int n, std::uint64_t seed) {
  util::Rng rng(seed);
  Data s{Matrix(n, 2), std::vector<int>(n)};
  for (int i = 0; i < n; ++i) {
    const double sx = rng.uniform(0, 1) < 0.5 ? 1 : -1, sy = rng.uniform(0, 1) < 0.5 ? 1 : -1;
    s.X(i, 0) = static_cast<float>(rng.normal(sx, 0.4));
    s.X(i, 1) = static_cast<float>(rng.normal(sy, 0.4));
    s.y[i] = sx * sy > 0 ? 1 : 0;
  }
  return s;
}

// Noisy non-linear labels (as the benchmark's): x0 x1 + 0.5 x2 + noise > 0, 10 % flipped.
Data noisy(int n, int d, std::uint64_t seed) {
  util::Rng rng(seed);
  Data s{Matrix(n, d), std::vector<int>(n)};
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < d; ++j) s.X(i, j) = static_cast<float>(rng.normal(0, 1));
    const double score = s.X(i, 0) * s.X(i, 1) + 0.5 * s.X(i, 2) + rng.normal(0, 0.3);
    s.y[i] = score > 0 ? 1 : 0;
    if (rng.uniform(0, 1) < 0.1) s.y[i] = 1 - s.y[i];
  }
  return s;
}

nlohmann::json train_state(const Data& d, nlohmann::json params, const FitOptions& fo = {}) {
  auto c = make_classifier("svm", params);
  c->fit(d.X, d.y, fo);
  return c->save_state();
}

// Own solver vs libsvm (svm_train on the same PRECOMPUTED Gram matrix, same
// private Platt shuffle): the whole stored model must be equal bit for bit.
void expect_identical(const Data& d, nlohmann::json params, const FitOptions& fo, const std::string& what) {
  params["solver"] = "own";
  const auto own = train_state(d, params, fo);
  params["solver"] = "libsvm";
  const auto ref = train_state(d, params, fo);
  ASSERT_EQ(own["nSV"], ref["nSV"]) << what;
  ASSERT_EQ(own["label"], ref["label"]) << what;
  const auto rho_a = unblob_f64(own["rho"], "rho"), rho_b = unblob_f64(ref["rho"], "rho");
  EXPECT_EQ(std::memcmp(rho_a.data(), rho_b.data(), sizeof(double)), 0) << what << ": rho " << rho_a[0] << " vs " << rho_b[0];
  const auto ca = unblob_f64(own["sv_coef"], "c"), cb = unblob_f64(ref["sv_coef"], "c");
  ASSERT_EQ(ca.size(), cb.size()) << what;
  std::size_t coef_diff = 0;
  for (std::size_t i = 0; i < ca.size(); ++i) coef_diff += std::memcmp(&ca[i], &cb[i], sizeof(double)) != 0;
  EXPECT_EQ(coef_diff, 0u) << what << ": coefficients differ";
  EXPECT_EQ(own["SV"], ref["SV"]) << what << ": support vectors differ";
  ASSERT_EQ(own.contains("probA"), ref.contains("probA")) << what;
  if (own.contains("probA")) {
    const auto a1 = unblob_f64(own["probA"], "A"), a2 = unblob_f64(ref["probA"], "A");
    const auto b1 = unblob_f64(own["probB"], "B"), b2 = unblob_f64(ref["probB"], "B");
    EXPECT_EQ(std::memcmp(a1.data(), a2.data(), sizeof(double)), 0) << what << ": A " << a1[0] << " vs " << a2[0];
    EXPECT_EQ(std::memcmp(b1.data(), b2.data(), sizeof(double)), 0) << what << ": B " << b1[0] << " vs " << b2[0];
  }
  EXPECT_EQ(own.dump(), ref.dump()) << what;
}

}  // namespace

TEST(SvmSolver, SeparableBlobsEqualLibsvm) {
  expect_identical(blobs(300, 2, 2.5, 1), {{"C", 10.0}, {"gamma", 0.5}}, {}, "separable");
}

TEST(SvmSolver, XorEqualsLibsvm) {
  expect_identical(xor_data(400, 2), {{"C", 4.0}, {"gamma", 1.0}}, {}, "xor");
  expect_identical(xor_data(400, 3), {{"C", 4.0}, {"gamma", 1.0}, {"probability", false}}, {}, "xor, no Platt");
}

TEST(SvmSolver, NoisyOverlappingEqualsLibsvm) {
  // The thesis parameters (C = 0.4, γ = 0.03) at 25 dimensions: many bounded
  // SVs, thousands of iterations.
  expect_identical(noisy(800, 25, 3), nlohmann::json::object(), {}, "noisy 25-d");
  expect_identical(blobs(500, 5, 0.4, 4), {{"C", 2.0}, {"gamma", 0.2}}, {}, "overlapping blobs");
}

TEST(SvmSolver, ClassWeightsEqualLibsvm) {
  FitOptions fo;
  fo.class_weight = {0.6, 1.7};
  fo.seed = 11;
  expect_identical(noisy(500, 8, 5), {{"C", 1.0}, {"gamma", 0.1}}, fo, "weighted");
  // First sample of class 1 (label order 1, 0) with weights the other way.
  auto d = noisy(501, 8, 6);
  if (d.y[0] == 0)
    for (std::size_t i = 1; i < d.y.size(); ++i)
      if (d.y[i] == 1) {
        std::swap(d.y[0], d.y[i]);
        break;
      }
  fo.class_weight = {1.9, 0.5};
  expect_identical(d, {{"C", 1.0}, {"gamma", 0.1}}, fo, "weighted, label order 1 0");
}

TEST(SvmSolver, UnequalPlattFoldsEqualLibsvm) {
  // n = 403: Platt's folds have 80 or 81 samples (f * l / 5 boundaries).
  FitOptions fo;
  fo.seed = 1234567;
  expect_identical(noisy(403, 6, 7), {{"C", 0.8}, {"gamma", 0.15}}, fo, "n = 403");
  expect_identical(noisy(17, 3, 8), {{"C", 1.0}, {"gamma", 0.5}}, fo, "n = 17");
}

TEST(SvmSolver, TiesBreakLikeLibsvm) {
  // Duplicated samples on a coarse grid: equal kernel rows give exactly equal
  // gradients and second-order gains, so the working-set selection meets
  // ties, which libsvm breaks towards the last index (>= and <=).
  util::Rng rng(12);
  Data d{Matrix(600, 3), std::vector<int>(600)};
  for (int i = 0; i < 300; ++i) {
    for (int j = 0; j < 3; ++j) d.X(i, j) = static_cast<float>(std::round(rng.normal(0, 1) * 2) / 2);
    d.y[i] = d.X(i, 0) + d.X(i, 1) * d.X(i, 2) + rng.normal(0, 0.5) > 0 ? 1 : 0;
  }
  for (int i = 300; i < 600; ++i) {
    d.X.row(i) = d.X.row(i - 300);
    d.y[i] = d.y[i - 300];
  }
  expect_identical(d, {{"C", 3.0}, {"gamma", 0.5}}, {}, "ties");
  expect_identical(d, {{"C", 3.0}, {"gamma", 0.5}, {"shrinking", false}, {"probability", false}}, {}, "ties, no shrinking");
}

TEST(SvmSolver, ShrinkingIsExercisedAndEqualsLibsvm) {
  // With more iterations than min(l, 1000) shrinking runs, removes bounded
  // variables, and later unshrinks (reconstruct_gradient). Overlapping blobs
  // with a large C: many variables at both bounds, thousands of iterations.
  // Shrinking must change the rounding of the result (else it did not run),
  // and both settings must match libsvm's.
  const auto d = blobs(1000, 2, 0.5, 9);
  const double C = 100.0, gamma = 2.0;
  const nlohmann::json p = {{"C", C}, {"gamma", gamma}, {"probability", false}};
  auto q = p;
  q["shrinking"] = false;
  expect_identical(d, p, {}, "shrinking");
  expect_identical(d, q, {}, "no shrinking");
  const auto with = train_state(d, p), without = train_state(d, q);
  EXPECT_FALSE(with["sv_coef"] == without["sv_coef"] && with["rho"] == without["rho"])
      << "shrinking had no effect: not exercised";

  // The solver itself: iterations beyond min(l, 1000), and the same problem
  // solved with and without shrinking up to the stopping tolerance.
  const int n = static_cast<int>(d.X.rows());
  std::vector<double> K(static_cast<std::size_t>(n) * n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      K[static_cast<std::size_t>(i) * n + j] = std::exp(-gamma * (d.X.row(i) - d.X.row(j)).cast<double>().squaredNorm());
  std::vector<int> rows(n);
  std::vector<double> labels(n);
  for (int i = 0; i < n; ++i) {
    rows[i] = i;
    labels[i] = d.y[i];
  }
  const smo::Gram g{K.data(), static_cast<std::size_t>(n)};
  const auto a = smo::train_binary(g, rows.data(), labels.data(), n, C, 0, nullptr, nullptr, 1e-3, true);
  const auto b = smo::train_binary(g, rows.data(), labels.data(), n, C, 0, nullptr, nullptr, 1e-3, false);
  EXPECT_GT(a.iterations, 3000);
  EXPECT_NE(a.iterations, b.iterations);
  EXPECT_NEAR(a.rho, b.rho, 0.05 * (1 + std::abs(b.rho)));
}

TEST(SvmSolver, RejectsOneClass) {
  std::vector<double> K = {1.0, 0.5, 0.5, 1.0};
  const int rows[2] = {0, 1};
  const double labels[2] = {1, 1};
  EXPECT_THROW(smo::train_binary({K.data(), 2}, rows, labels, 2, 1.0, 0, nullptr, nullptr, 1e-3, true),
               std::invalid_argument);
}

TEST(SvmSolver, FallsBackToLibsvmOverTheMemoryBudget) {
  // kernel_matrix_mb = 0: libsvm with its own RBF kernel whatever svm.solver says.
  const auto d = noisy(200, 4, 10);
  const auto a = train_state(d, {{"solver", "own"}, {"kernel_matrix_mb", 0}});
  const auto b = train_state(d, {{"solver", "libsvm"}, {"kernel_matrix_mb", 0}});
  EXPECT_EQ(a.dump(), b.dump());
  EXPECT_THROW(make_classifier("svm", {{"solver", "fast"}}), std::exception);
}
