// Core GP tests: closed-form cases, FITC = exact when U = X, analytic
// gradients against finite differences, NN covariance PSD, variance growth.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <numbers>

#include "graspml/gp/covariance.hpp"
#include "graspml/gp/gp.hpp"
#include "graspml/gp/optimize.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/rng.hpp"

using namespace graspml;
using namespace graspml::gp;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

MatrixXd random_inputs(int n, int d, std::uint64_t seed, double lo = -1, double hi = 1) {
  util::Rng rng(seed);
  MatrixXd X(n, d);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < d; ++j) X(i, j) = rng.uniform(lo, hi);
  return X;
}

VectorXd smooth_targets(const MatrixXd& X, std::uint64_t seed) {
  util::Rng rng(seed);
  VectorXd y(X.rows());
  for (int i = 0; i < X.rows(); ++i)
    y(i) = std::sin(3 * X(i, 0)) + (X.cols() > 1 ? 0.5 * X(i, 1) * X(i, 1) : 0.0) + 0.3 + 0.05 * rng.normal() +
           (X(i, 0) > 0.2 ? 0.7 : 0.0);
  return y;
}

VectorXd theta_for(const GaussianProcess& gp, std::uint64_t seed) {
  util::Rng rng(seed);
  VectorXd t(gp.hyperparameter_count());
  for (int i = 0; i < t.size(); ++i) t(i) = rng.uniform(-0.7, 0.7);
  t(t.size() - 2) = std::log(0.2);
  t(t.size() - 1) = 0.1;
  return t;
}

}  // namespace

TEST(GpAsin, MatchesStdAsin) {
  std::vector<double> u;
  for (int i = -10000; i <= 10000; ++i) u.push_back(i / 10000.0 * 0.999999);
  for (double v : {0.625, -0.625, 0.6250001, 1e-12, -1e-300, 0.0, 0.9999999999}) u.push_back(v);
  std::vector<double> r = u;
  asin_inplace(r.data(), r.size());
  for (std::size_t i = 0; i < u.size(); ++i) EXPECT_NEAR(r[i], std::asin(u[i]), 4e-16 * (1 + std::abs(std::asin(u[i])))) << u[i];
}

TEST(GpCovariance, NeuralNetworkMatchesEq57ByHand) {
  // eq. 5.7 with Σ = diag(σ²): k = (2/π) asin(2x̃ᵀΣx̃' / sqrt((1+2x̃ᵀΣx̃)(1+2x̃'ᵀΣx̃'))).
  // GPML parameterisation: P = 2Σ = diag(ℓ⁻²), sf² = 2/π reproduces it.
  NeuralNetworkCovariance k(2, true);
  const double s0 = 0.7, s1 = 1.3, s2 = 0.4;  // Σ diagonal (bias, x1, x2)
  VectorXd p(4);
  p << std::log(1 / std::sqrt(2 * s0 * s0)), std::log(1 / std::sqrt(2 * s1 * s1)), std::log(1 / std::sqrt(2 * s2 * s2)),
      0.5 * std::log(2 / std::numbers::pi);
  k.set_params(p);
  MatrixXd A(1, 2), B(1, 2);
  A << 0.3, -0.8;
  B << -1.1, 0.25;
  auto q = [&](const MatrixXd& a, const MatrixXd& b) {
    return 2 * (s0 * s0 + s1 * s1 * a(0, 0) * b(0, 0) + s2 * s2 * a(0, 1) * b(0, 1));
  };
  const double expect = 2 / std::numbers::pi * std::asin(q(A, B) / std::sqrt((1 + q(A, A)) * (1 + q(B, B))));
  MatrixXd K;
  k.cross(A, B, K);
  EXPECT_NEAR(K(0, 0), expect, 1e-14);
  VectorXd d;
  k.diag(A, d);
  EXPECT_NEAR(d(0), 2 / std::numbers::pi * std::asin(q(A, A) / (1 + q(A, A))), 1e-14);
}

TEST(GpCovariance, NeuralNetworkIsPositiveSemidefinite) {
  for (bool ard : {false, true}) {
    for (std::uint64_t seed : {1u, 2u, 3u}) {
      NeuralNetworkCovariance k(3, ard);
      util::Rng rng(seed + 100);
      VectorXd p(k.param_count());
      for (int i = 0; i < p.size(); ++i) p(i) = rng.uniform(-2, 2);
      k.set_params(p);
      const MatrixXd X = random_inputs(200, 3, seed, -5, 5);
      MatrixXd K;
      k.cross(X, X, K);
      EXPECT_LT((K - K.transpose()).cwiseAbs().maxCoeff(), 1e-12 * K.cwiseAbs().maxCoeff());
      Eigen::SelfAdjointEigenSolver<MatrixXd> es(K);
      EXPECT_GT(es.eigenvalues().minCoeff(), -1e-10 * es.eigenvalues().maxCoeff()) << "ard " << ard << " seed " << seed;
      VectorXd dg;
      k.diag(X, dg);
      EXPECT_LT((dg - K.diagonal()).cwiseAbs().maxCoeff(), 1e-12 * dg.maxCoeff());
    }
  }
}

TEST(GpExact, MatchesClosedFormTwoPoints) {
  // SE kernel in 1-D, two training points: invert the 2×2 matrix by hand.
  const double ell = 0.8, sf = 1.5, sn = 0.3, m = 0.25;
  GaussianProcess gp(make_covariance("se_ard", 1), Inference::Exact);
  VectorXd t(4);
  t << std::log(ell), std::log(sf), std::log(sn), m;
  gp.set_hyperparameters(t);
  MatrixXd X(2, 1);
  X << 0.0, 1.0;
  VectorXd y(2);
  y << 1.0, -0.5;
  const double e = sf * sf * std::exp(-0.5 / (ell * ell));
  const double a = sf * sf + sn * sn;  // K = [[a, e], [e, a]]
  const double det = a * a - e * e;
  const double r0 = y(0) - m, r1 = y(1) - m;
  const double al0 = (a * r0 - e * r1) / det, al1 = (-e * r0 + a * r1) / det;
  const double lml = -0.5 * (r0 * al0 + r1 * al1) - 0.5 * std::log(det) - std::log(2 * std::numbers::pi);
  EXPECT_NEAR(gp.log_marginal_likelihood(X, y, MatrixXd(), nullptr), lml, 1e-12);
  gp.condition(X, y, MatrixXd());
  MatrixXd Xs(1, 1);
  Xs << 0.4;
  const double k0 = sf * sf * std::exp(-0.5 * 0.16 / (ell * ell)), k1 = sf * sf * std::exp(-0.5 * 0.36 / (ell * ell));
  const double mean = m + k0 * al0 + k1 * al1;
  const double var = sf * sf - (k0 * (a * k0 - e * k1) + k1 * (-e * k0 + a * k1)) / det;
  VectorXd mu, v, vn;
  gp.predict(Xs, &mu, &v, false, 1);
  EXPECT_NEAR(mu(0), mean, 1e-12);
  EXPECT_NEAR(v(0), var, 1e-12);
  gp.predict(Xs, nullptr, &vn, true, 1);
  EXPECT_NEAR(vn(0), var + sn * sn, 1e-12);
}

TEST(GpFitc, EqualsExactWhenInducingInputsAreTheTrainingInputs) {
  for (const char* spec : {"nn_iso", "nn_ard", "se_ard"}) {
    const MatrixXd X = random_inputs(40, 2, 7);
    const VectorXd y = smooth_targets(X, 8);
    GaussianProcess ex(make_covariance(spec, 2), Inference::Exact);
    ex.set_hyperparameters(theta_for(ex, 9));
    GaussianProcess fi(make_covariance(spec, 2), Inference::Fitc);
    fi.set_hyperparameters(ex.hyperparameters());
    VectorXd ge, gf;
    const double le = ex.log_marginal_likelihood(X, y, X, &ge);
    const double lf = fi.log_marginal_likelihood(X, y, X, &gf);
    // only the 1e-8 K_uu jitter separates them
    EXPECT_NEAR(le, lf, 1e-4 * std::abs(le)) << spec;
    EXPECT_LT((ge - gf).cwiseAbs().maxCoeff(), 1e-3 * (1 + ge.cwiseAbs().maxCoeff())) << spec;
    ex.condition(X, y, X);
    fi.condition(X, y, X);
    const MatrixXd Xs = random_inputs(30, 2, 10, -1.5, 1.5);
    VectorXd me, ve, mf, vf;
    ex.predict(Xs, &me, &ve, false, 2);
    fi.predict(Xs, &mf, &vf, false, 2);
    EXPECT_LT((me - mf).cwiseAbs().maxCoeff(), 1e-4) << spec;
    EXPECT_LT((ve - vf).cwiseAbs().maxCoeff(), 1e-4) << spec;
  }
}

TEST(GpGradient, MatchesFiniteDifferencesForEveryCovarianceAndInference) {
  for (const char* spec : {"nn_iso", "nn_ard", "se_ard", "nn_ard+se_ard", "nn_iso+nn_ard"}) {
    for (Inference inf : {Inference::Exact, Inference::Fitc}) {
      const MatrixXd X = random_inputs(35, 3, 11);
      const VectorXd y = smooth_targets(X, 12);
      const MatrixXd U = random_inputs(8, 3, 13);
      GaussianProcess gp(make_covariance(spec, 3), inf);
      const VectorXd t = theta_for(gp, 14);
      gp.set_hyperparameters(t);
      VectorXd g;
      gp.log_marginal_likelihood(X, y, U, &g);
      for (int i = 0; i < t.size(); ++i) {
        const double h = 1e-5;
        VectorXd tp = t, tm = t;
        tp(i) += h;
        tm(i) -= h;
        GaussianProcess a(gp), b(gp);
        a.set_hyperparameters(tp);
        b.set_hyperparameters(tm);
        const double fd = (a.log_marginal_likelihood(X, y, U, nullptr) - b.log_marginal_likelihood(X, y, U, nullptr)) / (2 * h);
        EXPECT_NEAR(g(i), fd, 1e-5 * (1 + std::abs(fd)))
            << spec << " " << inference_name(inf) << " " << gp.hyperparameter_names()[static_cast<std::size_t>(i)];
      }
    }
  }
}

TEST(GpPredict, VarianceGrowsAwayFromTheData) {
  for (const char* spec : {"nn_ard", "se_ard"}) {
    for (Inference inf : {Inference::Exact, Inference::Fitc}) {
      const MatrixXd X = random_inputs(60, 1, 15, -1, 1);
      const VectorXd y = smooth_targets(X, 16);
      GaussianProcess gp(make_covariance(spec, 1), inf);
      gp.set_hyperparameters(theta_for(gp, 17));
      const MatrixXd U = random_inputs(10, 1, 18, -1, 1);
      gp.condition(X, y, U);
      MatrixXd Xs(5, 1);
      Xs << 0.0, 1.5, 3.0, 6.0, 12.0;
      VectorXd v;
      gp.predict(Xs, nullptr, &v, false, 1);
      for (int i = 1; i < 5; ++i) EXPECT_GT(v(i), v(i - 1)) << spec << " " << inference_name(inf) << " at " << Xs(i, 0);
      EXPECT_LT(v(0), 0.1 * v(4));
    }
  }
}

TEST(GpPredict, ThreadsAndBlocksGiveTheSameResult) {
  const MatrixXd X = random_inputs(100, 3, 19);
  const VectorXd y = smooth_targets(X, 20);
  GaussianProcess gp(make_covariance("nn_ard", 3), Inference::Fitc);
  gp.set_hyperparameters(theta_for(gp, 21));
  gp.condition(X, y, select_inducing(X, 20, "random", 3, "test"));
  const MatrixXd Xs = random_inputs(20000, 3, 22);
  VectorXd m1, v1, m2, v2;
  gp.predict(Xs, &m1, &v1, false, 1);
  gp.predict(Xs, &m2, &v2, false, 2);
  EXPECT_EQ((m1 - m2).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((v1 - v2).cwiseAbs().maxCoeff(), 0.0);
  // the vectorised NN kernels equal the plain formula
  MatrixXd Ks;
  gp.covariance().cross(Xs, gp.support(), Ks);
  VectorXd kss;
  gp.covariance().diag(Xs, kss);
  const VectorXd mref = (Ks * gp.alpha()).array() + gp.mean_value();
  const VectorXd vref = kss - (Ks * gp.variance_matrix()).cwiseProduct(Ks).rowwise().sum();
  EXPECT_LT((m1 - mref).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_LT((v1 - vref.cwiseMax(0.0)).cwiseAbs().maxCoeff(), 1e-8);
  // one row at a time equals the batch
  for (int i : {0, 777, 19999}) {
    VectorXd m, v;
    gp.predict(Xs.row(i), &m, &v, false, 1);
    EXPECT_NEAR(m(0), m1(i), 1e-12);
    EXPECT_NEAR(v(0), v1(i), 1e-12);
  }
}

TEST(GpErrors, NonFiniteInputsAreReportedWithTheStep) {
  MatrixXd X = random_inputs(10, 2, 23);
  X(3, 1) = std::nan("");
  const VectorXd y = smooth_targets(random_inputs(10, 2, 23), 24);
  GaussianProcess gp(make_covariance("nn_ard", 2), Inference::Exact);
  try {
    gp.log_marginal_likelihood(X, y, MatrixXd(), nullptr, "output joint1, step test");
    FAIL() << "no error";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("output joint1, step test"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("non-finite"), std::string::npos) << e.what();
  }
}

TEST(GpInducing, RandomAndKmeansPickDistinctRows) {
  MatrixXd X = random_inputs(50, 2, 25);
  X.row(10) = X.row(3);  // a duplicate must not be picked twice
  const MatrixXd U = select_inducing(X, 49, "random", 1, "t");
  EXPECT_EQ(U.rows(), 49);
  for (int i = 0; i < U.rows(); ++i)
    for (int j = i + 1; j < U.rows(); ++j) EXPECT_GT((U.row(i) - U.row(j)).norm(), 0.0);
  EXPECT_THROW(select_inducing(X, 50, "random", 1, "t"), DataError);
  const MatrixXd K = select_inducing(X, 5, "kmeans", 1, "t");
  EXPECT_EQ(K.rows(), 5);
  EXPECT_TRUE(K.allFinite());
  // same seed, same choice
  EXPECT_EQ((select_inducing(X, 7, "random", 9, "t") - select_inducing(X, 7, "random", 9, "t")).norm(), 0.0);
  EXPECT_THROW(select_inducing(X, 5, "nope", 1, "t"), UsageError);
}

TEST(GpLearn, RecoversAGeneratingKernel) {
  // Sample y ~ GP(0.5, SE-ARD(ℓ = 0.3, 1.2; sf = 1) + σ_n = 0.1) at 300
  // points, learn θ from a wrong start. Stated tolerance: length-scales and
  // sf within a factor 1.5, σ_n within 25%. The constant mean is not checked:
  // one draw's level deviates from it by about sf, so it is weakly identified.
  const int n = 300;
  const MatrixXd X = random_inputs(n, 2, 31);
  SquaredExponentialArd k(2);
  VectorXd p(3);
  p << std::log(0.3), std::log(1.2), 0.0;
  k.set_params(p);
  MatrixXd K;
  k.cross(X, X, K);
  K.diagonal().array() += 0.01 + 1e-10;
  Eigen::LLT<MatrixXd> llt(K);
  util::Rng rng(32);
  VectorXd z(n);
  for (int i = 0; i < n; ++i) z(i) = rng.normal();
  const VectorXd y = (llt.matrixL() * z).array() + 0.5;
  GaussianProcess gp(make_covariance("se_ard", 2), Inference::Exact);
  VectorXd t0(5);
  t0 << 0.0, 0.0, 0.0, std::log(0.5), 0.0;
  gp.set_hyperparameters(t0);
  OptimizeOptions opt;
  opt.restarts = 2;
  const OptimizeReport rep = optimize_hyperparameters(gp, X, y, MatrixXd(), opt, "test");
  const VectorXd t = gp.hyperparameters();
  EXPECT_NEAR(t(0), std::log(0.3), std::log(1.5));
  EXPECT_NEAR(t(1), std::log(1.2), std::log(1.5));
  EXPECT_NEAR(t(2), 0.0, std::log(1.5));
  EXPECT_NEAR(std::exp(t(3)), 0.1, 0.025);
  EXPECT_GE(rep.lml, gp.log_marginal_likelihood(X, y, MatrixXd(), nullptr) - 1e-9);
  GaussianProcess start(make_covariance("se_ard", 2), Inference::Exact);
  start.set_hyperparameters(t0);
  EXPECT_GT(rep.lml, start.log_marginal_likelihood(X, y, MatrixXd(), nullptr));
}

TEST(GpLearn, FitcLearnsNeuralNetworkHyperparameters) {
  const MatrixXd X = random_inputs(400, 2, 41);
  const VectorXd y = smooth_targets(X, 42);
  GaussianProcess gp(make_covariance("nn_ard", 2), Inference::Fitc);
  const MatrixXd U = select_inducing(X, 20, "kmeans", 1, "t");
  const double before = gp.log_marginal_likelihood(X, y, U, nullptr);
  OptimizeOptions opt;
  opt.restarts = 1;
  const OptimizeReport rep = optimize_hyperparameters(gp, X, y, U, opt, "t");
  EXPECT_GT(rep.lml, before + 10);
  EXPECT_LT(std::exp(gp.hyperparameters()(4)), 0.2);  // noise sd 0.05 plus FITC misfit
}
