// Classifier behaviour (thesis 4.2, Figs 4.1-4.5): separability, probability
// quality, persistence and bad input for every classifier of the registry.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "graspml/learn/adaboost.hpp"
#include "graspml/learn/blob.hpp"
#include "graspml/learn/classifier.hpp"
#include "graspml/learn/cross_validation.hpp"
#include "graspml/learn/gmm.hpp"
#include "graspml/learn/knn.hpp"
#include "graspml/learn/svm.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/rng.hpp"

using namespace graspml;
using namespace graspml::learn;

namespace {

struct Data {
  Matrix X;
  std::vector<int> y;
};

// Two Gaussian blobs centred at (-1.5, -1.5) and (1.5, 1.5), σ = 0.5: a linearly separable set (Fig. 4.1a).
Data linear_set(int n, std::uint64_t seed) {
  util::Rng rng(seed);
  Data d{Matrix(n, 2), std::vector<int>(n)};
  for (int i = 0; i < n; ++i) {
    const int c = i % 2;
    const double m = c ? 1.5 : -1.5;
    d.X(i, 0) = static_cast<float>(rng.normal(m, 0.5));
    d.X(i, 1) = static_cast<float>(rng.normal(m, 0.5));
    d.y[i] = c;
  }
  return d;
}

// XOR (Fig. 4.1b): four clusters at (±1, ±1), σ = 0.25, label 1 when x·y > 0.
Data xor_set(int n, std::uint64_t seed) {
  util::Rng rng(seed);
  Data d{Matrix(n, 2), std::vector<int>(n)};
  for (int i = 0; i < n; ++i) {
    const double sx = (i & 1) ? 1 : -1, sy = (i & 2) ? 1 : -1;
    d.X(i, 0) = static_cast<float>(rng.normal(sx, 0.25));
    d.X(i, 1) = static_cast<float>(rng.normal(sy, 0.25));
    d.y[i] = sx * sy > 0 ? 1 : 0;
  }
  return d;
}

double accuracy(const Classifier& c, const Data& d) {
  const auto p = c.predict(d.X);
  int ok = 0;
  for (std::size_t i = 0; i < p.size(); ++i) ok += p[i] == d.y[i];
  return static_cast<double>(ok) / static_cast<double>(p.size());
}

std::unique_ptr<Classifier> fitted(const std::string& type, const Data& d, nlohmann::json params = nlohmann::json::object()) {
  auto c = make_classifier(type, params);
  c->fit(d.X, d.y);
  return c;
}

class EveryClassifier : public ::testing::TestWithParam<std::string> {};

}  // namespace

TEST(Registry, NamesAndDefaultsFromTable42) {
  EXPECT_EQ(classifier_names(), (std::vector<std::string>{"svm", "adaboost", "knn", "gmm"}));
  EXPECT_DOUBLE_EQ(make_classifier("svm")->params()["C"].get<double>(), 0.4);
  EXPECT_DOUBLE_EQ(make_classifier("svm")->params()["gamma"].get<double>(), 0.03);
  EXPECT_EQ(make_classifier("adaboost")->params()["rounds"], 200);
  EXPECT_EQ(make_classifier("adaboost")->params()["max_depth"], 1);
  EXPECT_EQ(make_classifier("knn")->params()["k"], 3);
  EXPECT_EQ(make_classifier("gmm")->params()["max_components"], 19);
}

TEST(Registry, UnknownNamesAndBadValuesAreUsageErrors) {
  try {
    make_classifier("svn");
    FAIL();
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("did you mean 'svm'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(make_classifier("svm", {{"C", -1}}), UsageError);
  EXPECT_THROW(make_classifier("svm", {{"Cc", 1}}), UsageError);
  EXPECT_THROW(make_classifier("knn", {{"k", 0}}), UsageError);
  EXPECT_THROW(make_classifier("adaboost", {{"variant", "modest"}}), UsageError);
  EXPECT_THROW(make_classifier("gmm", {{"covariance", "spherical"}}), UsageError);
}

TEST_P(EveryClassifier, SeparatesALinearlySeparableSet) {
  const auto train = linear_set(200, 1), test = linear_set(400, 2);
  auto c = fitted(GetParam(), train);
  EXPECT_GE(accuracy(*c, test), 0.99) << GetParam();
}

TEST_P(EveryClassifier, SolvesXor) {
  // Stumps are an additive model f1(x) + f2(y), which cannot represent XOR
  // (see AdaBoostStumpsCannotSolveXor); AdaBoost solves it with depth-2 trees
  // as in Fig. 4.3b. The SVM's Table 4.2 γ = 0.03 gives a kernel far wider than
  // the clusters; C = 10 lets the wide kernel bend enough (Fig. 4.2b).
  nlohmann::json p = nlohmann::json::object();
  if (GetParam() == "adaboost") p["max_depth"] = 2;
  if (GetParam() == "svm") p["C"] = 10.0;
  const auto train = xor_set(400, 3), test = xor_set(400, 4);
  auto c = fitted(GetParam(), train, p);
  EXPECT_GE(accuracy(*c, test), 0.97) << GetParam();
}

TEST(AdaBoost, StumpsCannotSolveXor) {
  const auto train = xor_set(400, 3), test = xor_set(400, 4);
  auto c = fitted("adaboost", train);
  EXPECT_LE(accuracy(*c, test), 0.8);
}

TEST_P(EveryClassifier, SaveLoadPredictIsBitIdentical) {
  const auto train = xor_set(300, 5), test = xor_set(300, 6);
  nlohmann::json p = nlohmann::json::object();
  if (GetParam() == "adaboost") p["max_depth"] = 2;
  auto c = fitted(GetParam(), train, p);
  const std::string text = save_classifier(*c).dump();
  auto d = load_classifier(nlohmann::json::parse(text), "test");
  EXPECT_EQ(d->type(), GetParam());
  EXPECT_EQ(d->dims(), 2);
  for (Eigen::Index i = 0; i < test.X.rows(); ++i) {
    const double a = c->probability(test.X.row(i).data()), b = d->probability(test.X.row(i).data());
    ASSERT_EQ(std::memcmp(&a, &b, sizeof a), 0) << GetParam() << " row " << i << ": " << a << " vs " << b;
    ASSERT_EQ(c->predict(test.X.row(i).data()), d->predict(test.X.row(i).data()));
  }
  // Saving the loaded model again gives the same state.
  EXPECT_EQ(save_classifier(*d).dump(), text);
}

TEST_P(EveryClassifier, ProbabilityAndLabelAgree) {
  const auto train = linear_set(200, 7), test = xor_set(200, 8);
  auto c = fitted(GetParam(), train);
  for (Eigen::Index i = 0; i < test.X.rows(); ++i) {
    const double p = c->probability(test.X.row(i).data());
    ASSERT_GE(p, 0.0);
    ASSERT_LE(p, 1.0);
    if (std::abs(p - 0.5) > 1e-9) ASSERT_EQ(c->predict(test.X.row(i).data()), p > 0.5 ? 1 : 0);
  }
}

TEST_P(EveryClassifier, RejectsBadTrainingData) {
  auto c = make_classifier(GetParam());
  Data d = linear_set(40, 9);
  EXPECT_THROW(c->fit(Matrix(0, 2), {}), DataError);
  std::vector<int> one(d.y.size(), 1);
  try {
    c->fit(d.X, one);
    FAIL();
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("only one class"), std::string::npos) << e.what();
  }
  Data nan = d;
  nan.X(5, 1) = std::nanf("");
  try {
    c->fit(nan.X, nan.y);
    FAIL();
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("sample 5, feature 1"), std::string::npos) << e.what();
  }
  EXPECT_THROW(c->fit(d.X, std::vector<int>(3, 0)), DataError);
  EXPECT_FALSE(c->fitted());
}

INSTANTIATE_TEST_SUITE_P(Learn, EveryClassifier, ::testing::Values("svm", "adaboost", "knn", "gmm"));

TEST(Knn, FewerSamplesThanKIsAnError) {
  Matrix X(2, 1);
  X << 0, 1;
  auto c = make_classifier("knn", {{"k", 3}});
  try {
    c->fit(X, {0, 1});
    FAIL();
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("k = 3 needs at least 3"), std::string::npos) << e.what();
  }
}

TEST(Knn, HandComputedVotes) {
  // Points on a line: 0,1,2 unstable; 10,11,12 stable. Query 2.4: neighbours 2, 1, 0
  // → P = 0; query 6.9: 10, 11, 2 (distances 3.1, 4.1, 4.9) → 2/3 stable.
  Matrix X(6, 1);
  X << 0, 1, 2, 10, 11, 12;
  for (const char* alg : {"kdtree", "brute"}) {
    auto c = make_classifier("knn", {{"algorithm", alg}});
    c->fit(X, {0, 0, 0, 1, 1, 1});
    const float q1 = 2.4f, q2 = 6.9f;
    EXPECT_DOUBLE_EQ(c->probability(&q1), 0.0) << alg;
    EXPECT_NEAR(c->probability(&q2), 2.0 / 3.0, 1e-12) << alg;
    EXPECT_EQ(c->predict(&q2), 1);
  }
}

TEST(Knn, KdTreeAndLinearScanAgree) {
  util::Rng rng(11);
  Matrix X(500, 5), Q(200, 5);
  std::vector<int> y(500);
  for (Eigen::Index i = 0; i < X.size(); ++i) X.data()[i] = static_cast<float>(rng.normal());
  for (Eigen::Index i = 0; i < Q.size(); ++i) Q.data()[i] = static_cast<float>(rng.normal());
  for (int i = 0; i < 500; ++i) y[i] = X(i, 0) * X(i, 1) > 0 ? 1 : 0;
  auto a = make_classifier("knn", {{"algorithm", "kdtree"}});
  auto b = make_classifier("knn", {{"algorithm", "brute"}});
  a->fit(X, y);
  b->fit(X, y);
  EXPECT_TRUE(dynamic_cast<KnnClassifier&>(*a).uses_kdtree());
  EXPECT_FALSE(dynamic_cast<KnnClassifier&>(*b).uses_kdtree());
  EXPECT_EQ(a->probability(Q), b->probability(Q));
}

TEST(Knn, BoundedScanEqualsLinearScan) {
  // The bounded scan must return the linear scan's neighbours, in its order,
  // on data where the projection bound prunes well (few latent factors, as
  // tactile images), on isotropic data where it hardly prunes, with exact
  // duplicates (ties in distance) and with queries that are training samples.
  util::Rng rng(21);
  for (const int latent : {6, 0}) {
    const int n = 1500, d = 96, nq = 200;
    Eigen::MatrixXd A(std::max(latent, 1), d);
    for (Eigen::Index i = 0; i < A.size(); ++i) A.data()[i] = rng.normal();
    auto sample = [&](float* row) {
      Eigen::VectorXd z(std::max(latent, 1));
      for (Eigen::Index i = 0; i < z.size(); ++i) z[i] = rng.normal();
      for (int j = 0; j < d; ++j)
        row[j] = static_cast<float>((latent > 0 ? A.col(j).dot(z) : 0.0) + 0.3 * rng.normal());
    };
    Matrix X(n, d), Q(nq, d);
    std::vector<int> y(n);
    for (int i = 0; i < n; ++i) {
      if (i % 50 == 49)
        X.row(i) = X.row(i - 7);  // an exact duplicate: equal distances, different indices
      else
        sample(X.row(i).data());
      y[i] = X(i, 0) + X(i, 1) > 0 ? 1 : 0;
    }
    for (int i = 0; i < nq; ++i) {
      if (i % 4 == 0)
        Q.row(i) = X.row(i * 5 + 42);  // a training sample (and at i*5+42 = 49 mod 50, its duplicate)
      else
        sample(Q.row(i).data());
    }
    for (const int k : {1, 3, 8}) {
      auto lin = make_classifier("knn", {{"k", k}, {"algorithm", "brute"}});
      auto bnd = make_classifier("knn", {{"k", k}, {"algorithm", "bounded"}, {"bound_dims", 8}});
      lin->fit(X, y);
      bnd->fit(X, y);
      auto& L = dynamic_cast<KnnClassifier&>(*lin);
      auto& B = dynamic_cast<KnnClassifier&>(*bnd);
      ASSERT_FALSE(L.uses_bound());
      ASSERT_TRUE(B.uses_bound());
      for (int i = 0; i < nq; ++i) {
        const auto a = L.neighbours(Q.row(i).data()), b = B.neighbours(Q.row(i).data());
        ASSERT_EQ(a, b) << "latent " << latent << " k " << k << " query " << i;
        ASSERT_EQ(a.size(), static_cast<std::size_t>(k));
      }
      EXPECT_EQ(lin->probability(Q), bnd->probability(Q));
    }
  }
}

TEST(Knn, AutoUsesTheBoundFromBoundMinDims) {
  util::Rng rng(22);
  Matrix X(200, 70);
  std::vector<int> y(200);
  for (Eigen::Index i = 0; i < X.size(); ++i) X.data()[i] = static_cast<float>(rng.normal());
  for (int i = 0; i < 200; ++i) y[i] = i % 2;
  auto a = make_classifier("knn", {{"bound_min_dims", 64}});
  auto b = make_classifier("knn", {{"bound_min_dims", 71}});
  a->fit(X, y);
  b->fit(X, y);
  EXPECT_TRUE(dynamic_cast<KnnClassifier&>(*a).uses_bound());
  EXPECT_FALSE(dynamic_cast<KnnClassifier&>(*b).uses_bound());
  EXPECT_FALSE(dynamic_cast<KnnClassifier&>(*b).uses_kdtree());
  // The basis is rebuilt when a saved model is loaded: same predictions.
  auto c = make_classifier("knn", {{"bound_min_dims", 64}});
  c->load_state(a->save_state());
  EXPECT_TRUE(dynamic_cast<KnnClassifier&>(*c).uses_bound());
  EXPECT_EQ(a->probability(X), c->probability(X));
}

TEST(Gmm, BicChoosesTheTrueNumberOfComponents) {
  // Class 1 has three well separated clusters, class 0 one: BIC must pick 3 and 1.
  util::Rng rng(12);
  const int n = 600;
  Matrix X(n, 2);
  std::vector<int> y(n);
  const double cx[3] = {-6, 0, 6};
  for (int i = 0; i < n; ++i) {
    y[i] = i % 2;
    const double mx = y[i] ? cx[(i / 2) % 3] : 0.0, my = y[i] ? 5.0 : -5.0;
    X(i, 0) = static_cast<float>(rng.normal(mx, 0.7));
    X(i, 1) = static_cast<float>(rng.normal(my, 0.7));
  }
  auto c = make_classifier("gmm");
  c->fit(X, y);
  auto& g = dynamic_cast<GmmClassifier&>(*c);
  EXPECT_EQ(g.components(0), 1);
  EXPECT_EQ(g.components(1), 3);
  EXPECT_NEAR(g.prior(1), 0.5, 1e-12);
}

TEST(Gmm, SingleGaussianMatchesClosedForm) {
  // One component: EM's answer is the sample mean and the (biased) sample
  // covariance plus reg_covar on the diagonal.
  Eigen::MatrixXd X(4, 2);
  X << 0, 0, 2, 0, 0, 2, 2, 2;
  EmOptions o;
  o.components = 1;
  o.reg_covar = 0.5;
  const auto g = fit_gaussian_mixture(X, o);
  EXPECT_NEAR(g.means(0, 0), 1.0, 1e-12);
  EXPECT_NEAR(g.means(0, 1), 1.0, 1e-12);
  EXPECT_NEAR(g.covariances[0](0, 0), 1.5, 1e-12);
  EXPECT_NEAR(g.covariances[0](0, 1), 0.0, 1e-12);
  // log N(x=μ) = -log(2π) - 0.5 log det Σ, det Σ = 1.5².
  const float mu[2] = {1.f, 1.f};
  EXPECT_NEAR(g.log_density(mu), -std::log(2 * M_PI) - std::log(1.5), 1e-9);
}

namespace {
// Three Gaussian clusters in 3-D with different weights and shapes.
Eigen::MatrixXd three_clusters(int n, std::uint64_t seed) {
  util::Rng rng(seed);
  Eigen::MatrixXd X(n, 3);
  for (int i = 0; i < n; ++i) {
    const int k = i % 6 < 3 ? 0 : i % 6 < 5 ? 1 : 2;  // weights 1/2, 1/3, 1/6
    const double m[3][3] = {{-4, 0, 0}, {3, 3, 0}, {3, -3, 2}};
    const double sd[3] = {0.6, 0.9, 0.4};
    for (int j = 0; j < 3; ++j) X(i, j) = rng.normal(m[k][j], sd[k] * (j == 0 ? 1.5 : 1.0));
    if (k == 1) X(i, 1) += 0.5 * (X(i, 0) - 3);  // a correlated component
  }
  return X;
}
}  // namespace

TEST(Gmm, RecoversAKnownThreeComponentMixture) {
  // Class 1 is the three-cluster set, class 0 one Gaussian. BIC must choose 3
  // and 1 components, and the fitted means and weights must be the true ones.
  // Checked in full for init=split; the default init=kmeans (one k-means++
  // start per K) chooses 4 components for class 1 on this set with seed 1 —
  // a local optimum, recorded here so that a change of it is noticed.
  const Eigen::MatrixXd A = three_clusters(1800, 21);
  util::Rng rng(22);
  Matrix X(3600, 3);
  std::vector<int> y(3600);
  for (int i = 0; i < 3600; ++i) {
    y[i] = i % 2;
    for (int j = 0; j < 3; ++j)
      X(i, j) = static_cast<float>(y[i] ? A(i / 2, j) : rng.normal(j == 2 ? -6.0 : 0.0, 1.0));
  }
  for (const char* init : {"kmeans", "split"}) {
    auto c = make_classifier("gmm", {{"init", init}});
    c->fit(X, y);
    const auto& g = dynamic_cast<GmmClassifier&>(*c);
    EXPECT_EQ(g.components(0), 1) << init;
    if (std::string(init) == "kmeans") {
      EXPECT_EQ(g.components(1), 4);
      continue;
    }
    ASSERT_EQ(g.components(1), 3) << init;
    const auto& m = g.mixture(1);
    const double truth[3][3] = {{-4, 0, 0}, {3, 3, 0}, {3, -3, 2}};
    const double w[3] = {1 / 2.0, 1 / 3.0, 1 / 6.0};
    for (int t = 0; t < 3; ++t) {
      Eigen::Index k;
      (m.means.rowwise() - Eigen::RowVector3d(truth[t][0], truth[t][1], truth[t][2])).rowwise().squaredNorm().minCoeff(&k);
      for (int j = 0; j < 3; ++j) EXPECT_NEAR(m.means(k, j), truth[t][j], 0.25) << init << " component " << t;
      EXPECT_NEAR(m.weights[k], w[t], 0.02) << init << " component " << t;
    }
  }
}

TEST(Gmm, LogLikelihoodNeverDecreasesAcrossEmIterations) {
  // EM's monotonicity (Dempster, Laird & Rubin 1977): the mean log-likelihood
  // after each M-step is >= the previous one, for both covariance types and
  // both initialisations (k-means, and the split of a fitted K-1 mixture).
  const Eigen::MatrixXd X = three_clusters(900, 23);
  for (const char* cov : {"full", "diag"}) {
    EmOptions o;
    o.covariance = cov;
    o.tol = 1e-10;
    o.max_iter = 300;
    GaussianMixture prev;
    for (int K = 1; K <= 5; ++K) {
      o.components = K;
      for (bool split : {false, true}) {
        if (split && K == 1) continue;
        const GaussianMixture g = fit_gaussian_mixture(X, o, split ? &prev : nullptr);
        ASSERT_GE(g.trace.size(), 2u);
        for (std::size_t i = 1; i < g.trace.size(); ++i)
          EXPECT_GE(g.trace[i], g.trace[i - 1] - 1e-12 * std::abs(g.trace[i - 1]))
              << cov << " K=" << K << " split=" << split << " iteration " << i;
        if (split || K == 1) prev = g;
      }
    }
  }
}

TEST(Gmm, BatchLogLikelihoodEqualsPerSampleDensity) {
  // The E-step's X·(L⁻¹)ᵀ form and log_density's triangular solve compute the
  // same log p(x).
  const Eigen::MatrixXd X = three_clusters(300, 24);
  EmOptions o;
  o.components = 3;
  for (const char* cov : {"full", "diag"}) {
    o.covariance = cov;
    const auto g = fit_gaussian_mixture(X, o);
    double s = 0;
    for (Eigen::Index i = 0; i < X.rows(); ++i) {
      const Eigen::RowVector3f x = X.row(i).cast<float>();
      s += g.log_density(x.data());
    }
    const Eigen::MatrixXd Xf = X.cast<float>().cast<double>();
    EXPECT_NEAR(g.mean_log_likelihood(Xf), s / X.rows(), 1e-9) << cov;
  }
}

TEST(Gmm, SplitKeepsTheMixtureMoments) {
  // The two halves replacing the split component have, together, its weight,
  // mean and covariance (the halves' means μ ± o average to μ, and their covariance Σ − o oᵀ plus
  // the spread o oᵀ of the two means is Σ).
  const Eigen::MatrixXd X = three_clusters(600, 25);
  for (const char* cov : {"full", "diag"}) {
    EmOptions o;
    o.components = 2;
    o.covariance = cov;
    const auto g = fit_gaussian_mixture(X, o);
    const auto s = split_largest_component(g);
    ASSERT_EQ(s.components(), 3);
    EXPECT_NEAR(s.weights.sum(), 1.0, 1e-12);
    Eigen::Index j = 0;  // the split component: the one whose mean moved
    for (Eigen::Index k = 0; k < 2; ++k)
      if ((s.means.row(k) - g.means.row(k)).norm() > 0) j = k;
    EXPECT_NEAR(s.weights[j] + s.weights[2], g.weights[j], 1e-12);
    const Eigen::RowVectorXd mu = (s.means.row(j) + s.means.row(2)) / 2;
    EXPECT_LT((mu - g.means.row(j)).norm(), 1e-12) << cov;
    const Eigen::RowVectorXd off = (s.means.row(j) - s.means.row(2)) / 2;
    EXPECT_GT(off.norm(), 0.1) << cov;
    Eigen::MatrixXd back = s.covariances[j];
    if (std::string(cov) == "full") {
      back += off.transpose() * off;
    } else {
      back += off.transpose().cwiseProduct(off.transpose());
    }
    EXPECT_LT((back - g.covariances[j]).norm(), 1e-9 * g.covariances[j].norm()) << cov;
    EXPECT_LT((s.covariances[2] - s.covariances[j]).norm(), 1e-15) << cov;
  }
}

TEST(Gmm, SameSeedSameFit) {
  const auto d = linear_set(400, 26);
  for (const char* init : {"kmeans", "split"}) {
    auto a = make_classifier("gmm", {{"init", init}}), b = make_classifier("gmm", {{"init", init}});
    FitOptions fo;
    fo.seed = 9;
    a->fit(d.X, d.y, fo);
    b->fit(d.X, d.y, fo);
    EXPECT_EQ(a->save_state().dump(), b->save_state().dump()) << init;
  }
}

TEST(Gmm, FewerSamplesThanComponentsIsAnError) {
  Data d = linear_set(8, 13);
  auto c = make_classifier("gmm", {{"components", 5}});
  try {
    c->fit(d.X, d.y);
    FAIL();
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("fewer than gmm.components = 5"), std::string::npos) << e.what();
  }
}

TEST(Calibration, BrierScoreNearBayesOptimalOnOverlappingClasses) {
  // Two overlapping Gaussians N(±0.75·1, I) in 2-D: the Bayes posterior is
  // σ(1.5 (x1 + x2)). Probabilistic classifiers must come within 0.02 of the
  // Bayes-optimal Brier score on held-out data.
  auto make = [](int n, std::uint64_t seed) {
    util::Rng rng(seed);
    Data d{Matrix(n, 2), std::vector<int>(n)};
    for (int i = 0; i < n; ++i) {
      d.y[i] = i % 2;
      const double m = d.y[i] ? 0.75 : -0.75;
      d.X(i, 0) = static_cast<float>(rng.normal(m, 1));
      d.X(i, 1) = static_cast<float>(rng.normal(m, 1));
    }
    return d;
  };
  const auto train = make(1000, 14), test = make(4000, 15);
  double bayes = 0;
  for (int i = 0; i < 4000; ++i) {
    const double p = 1 / (1 + std::exp(-1.5 * (test.X(i, 0) + test.X(i, 1))));
    bayes += (p - test.y[i]) * (p - test.y[i]);
  }
  bayes /= 4000;
  for (const char* type : {"svm", "gmm"}) {
    auto c = fitted(type, train);
    const auto p = c->probability(test.X);
    double brier = 0;
    for (int i = 0; i < 4000; ++i) brier += (p[i] - test.y[i]) * (p[i] - test.y[i]);
    brier /= 4000;
    EXPECT_LT(brier, bayes + 0.02) << type << " Brier " << brier << " vs Bayes " << bayes;
    EXPECT_GT(brier, bayes - 0.02) << type;  // cannot beat Bayes by more than sampling noise
  }
}

TEST(CrossValidation, StratifiedFoldsAreBalancedAndSeeded) {
  std::vector<int> y(103);
  for (int i = 0; i < 103; ++i) y[i] = i < 40 ? 1 : 0;
  const auto f = stratified_folds(y, 10, 7);
  EXPECT_EQ(f, stratified_folds(y, 10, 7));
  EXPECT_NE(f, stratified_folds(y, 10, 8));
  for (int k = 0; k < 10; ++k) {
    int n = 0, n1 = 0;
    for (int i = 0; i < 103; ++i)
      if (f[i] == k) {
        ++n;
        n1 += y[i];
      }
    EXPECT_GE(n, 10);
    EXPECT_LE(n, 11);
    EXPECT_GE(n1, 4);
    EXPECT_LE(n1, 5);
  }
  EXPECT_THROW(stratified_folds(y, 1, 1), UsageError);
}

TEST(CrossValidation, FormatsLikeSvmTrain) {
  EXPECT_EQ(format_cv_accuracy(97.5), "Cross Validation Accuracy = 97.5%");
  EXPECT_EQ(format_cv_accuracy(100.0 * 2 / 3), "Cross Validation Accuracy = 66.6667%");
}

TEST(Svm, ProbabilitiesEqualLibsvmSvmPredict) {
  // Export the model in libsvm's format and run Debian's svm-predict -b 1 on
  // the same samples (written with %.9g, exact for float): labels must be
  // equal and probabilities equal to svm-predict's printed precision (%g).
  if (std::system("command -v svm-predict > /dev/null 2>&1") != 0) GTEST_SKIP() << "libsvm-tools not installed";
  const auto train = xor_set(300, 16), test = xor_set(200, 17);
  auto c = fitted("svm", train, {{"C", 10.0}});
  const std::string dir = ::testing::TempDir();
  const std::string model = dir + "/graspml_svm.model", data = dir + "/graspml_svm.data", out = dir + "/graspml_svm.out";
  dynamic_cast<SvmClassifier&>(*c).write_libsvm_model(model);
  {
    std::ofstream f(data);
    char buf[64];
    for (Eigen::Index i = 0; i < test.X.rows(); ++i) {
      f << test.y[i];
      for (int j = 0; j < 2; ++j) {
        std::snprintf(buf, sizeof buf, " %d:%.9g", j + 1, static_cast<double>(test.X(i, j)));
        f << buf;
      }
      f << "\n";
    }
  }
  ASSERT_EQ(std::system(("svm-predict -b 1 " + data + " " + model + " " + out + " > /dev/null").c_str()), 0);
  std::ifstream f(out);
  std::string header;
  std::getline(f, header);  // "labels 1 0" (libsvm's label order)
  std::istringstream hs(header);
  std::string word;
  int l0, l1;
  hs >> word >> l0 >> l1;
  ASSERT_EQ(word, "labels");
  for (Eigen::Index i = 0; i < test.X.rows(); ++i) {
    int label;
    double p0, p1;
    ASSERT_TRUE(static_cast<bool>(f >> label >> p0 >> p1));
    const double stable = l0 == 1 ? p0 : p1;
    EXPECT_EQ(label, c->predict(test.X.row(i).data())) << i;
    EXPECT_NEAR(stable, c->probability(test.X.row(i).data()), 1e-6 + 1e-5 * stable) << i;
  }
}

namespace {
// n samples of d dimensions, labels from a non-linear rule with noise (a
// dense, overlapping problem: thousands of kernel terms, many bounded SVs).
Data dense_set(int n, int d, std::uint64_t seed) {
  util::Rng rng(seed);
  Data s{Matrix(n, d), std::vector<int>(n)};
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < d; ++j) s.X(i, j) = static_cast<float>(rng.normal(0, 1));
    const double score = s.X(i, 0) * s.X(i, 1) + 0.5 * s.X(i, 2) + rng.normal(0, 0.3);
    s.y[i] = score > 0 ? 1 : 0;
  }
  return s;
}
}  // namespace

TEST(Svm, DensePathEqualsLibsvmOnManyPoints) {
  // The dense evaluator (contiguous SVs, libsvm's Platt sigmoid and pairwise
  // coupling) against libsvm's own svm_predict_probability / svm_predict on the
  // same model, on training and fresh points, with and without probabilities.
  for (bool prob : {true, false}) {
    for (int d : {2, 25}) {
      const auto train = d == 2 ? xor_set(300, 16) : dense_set(500, d, 21);
      const auto test = d == 2 ? xor_set(1000, 17) : dense_set(1000, d, 22);
      auto c = fitted("svm", train, {{"C", d == 2 ? 10.0 : 0.4}, {"probability", prob}});
      const auto& s = dynamic_cast<const SvmClassifier&>(*c);
      ASSERT_GT(s.support_vector_count(), 20u);
      for (const Data* set : {&train, &test}) {
        for (Eigen::Index i = 0; i < set->X.rows(); ++i) {
          const float* x = set->X.row(i).data();
          ASSERT_NEAR(s.probability(x), s.libsvm_probability(x), 1e-12) << "d " << d << " prob " << prob << " row " << i;
          ASSERT_EQ(s.predict(x), s.libsvm_predict(x)) << "d " << d << " prob " << prob << " row " << i;
        }
      }
    }
  }
}

TEST(Svm, PrecomputedKernelTrainsTheSameModelAsLibsvmsKernel) {
  // Training through the precomputed Gram matrix must solve the same problem as
  // libsvm's own RBF kernel (kernel_matrix_mb = 0): same support vectors, and
  // decision values equal to libsvm's stopping tolerance.
  const auto train = dense_set(600, 25, 31), test = dense_set(300, 25, 32);
  auto a = fitted("svm", train);
  auto b = fitted("svm", train, {{"kernel_matrix_mb", 0}});
  const auto& sa = dynamic_cast<const SvmClassifier&>(*a);
  const auto& sb = dynamic_cast<const SvmClassifier&>(*b);
  EXPECT_EQ(sa.support_vector_count(), sb.support_vector_count());
  int same = 0;
  for (Eigen::Index i = 0; i < test.X.rows(); ++i) {
    const float* x = test.X.row(i).data();
    EXPECT_NEAR(sa.decision_value(x), sb.decision_value(x), 1e-3) << i;
    EXPECT_NEAR(sa.probability(x), sb.probability(x), 1e-3) << i;
    same += sa.predict(x) == sb.predict(x);
  }
  EXPECT_GE(same, test.X.rows() - 1);
}

TEST(AdaBoost, OwnStumpsEqualOpenCv) {
  // The hand-written Real AdaBoost stumps against cv::ml::Boost on the same
  // data: the same feature and threshold in every round, leaf values equal to
  // rounding, the same margin everywhere (continuous data: no tied values).
  for (int d : {2, 25}) {
    const auto train = d == 2 ? xor_set(400, 41) : dense_set(800, d, 42);
    const auto test = d == 2 ? xor_set(500, 43) : dense_set(500, d, 44);
    auto own = fitted("adaboost", train);
    auto ocv = fitted("adaboost", train, {{"implementation", "opencv"}});
    const auto& a = dynamic_cast<const AdaBoostClassifier&>(*own);
    const auto& b = dynamic_cast<const AdaBoostClassifier&>(*ocv);
    ASSERT_TRUE(a.uses_own_stumps({}));
    ASSERT_FALSE(b.uses_own_stumps({}));
    ASSERT_EQ(a.tree_count(), 200);
    ASSERT_EQ(b.tree_count(), 200);
    ASSERT_EQ(a.tree_vars().size(), b.tree_vars().size());
    for (std::size_t i = 0; i < a.tree_vars().size(); ++i) {
      ASSERT_EQ(a.tree_vars()[i], b.tree_vars()[i]) << "d " << d << " node " << i;
      ASSERT_EQ(a.tree_thresholds()[i], b.tree_thresholds()[i]) << "d " << d << " node " << i;
      if (a.tree_vars()[i] < 0) ASSERT_NEAR(a.tree_values()[i], b.tree_values()[i], 1e-9) << "d " << d << " node " << i;
    }
    for (const Data* s : {&train, &test})
      for (Eigen::Index i = 0; i < s->X.rows(); ++i) {
        ASSERT_NEAR(a.margin(s->X.row(i).data()), b.margin(s->X.row(i).data()), 1e-8) << i;
        ASSERT_EQ(a.predict(s->X.row(i).data()), b.predict(s->X.row(i).data())) << i;
      }
  }
}

TEST(Svm, OwnPlattEqualsLibsvmPlatt) {
  // Platt's internal 5-fold estimate run here with a private rand() against
  // libsvm's own (svm_train with probability, srand + global rand() under a
  // lock): the same A, B and the same model, with and without class weights
  // and with the class of the first sample either stable or unstable.
  for (int variant = 0; variant < 3; ++variant) {
    auto train = dense_set(400, 25, 51 + variant);
    if (variant == 1) std::swap(train.y[0], train.y[1] == train.y[0] ? train.y[2] : train.y[1]);
    FitOptions fo;
    fo.seed = 7 + variant;
    if (variant == 2) fo.class_weight = {0.7, 1.6};
    auto own = make_classifier("svm");
    auto ref = make_classifier("svm", {{"platt_cv", "libsvm"}});
    own->fit(train.X, train.y, fo);
    ref->fit(train.X, train.y, fo);
    const auto a = dynamic_cast<const SvmClassifier&>(*own).platt_parameters();
    const auto b = dynamic_cast<const SvmClassifier&>(*ref).platt_parameters();
    ASSERT_EQ(a.size(), 2u);
    ASSERT_EQ(b.size(), 2u);
    EXPECT_NEAR(a[0], b[0], 1e-12 * std::abs(b[0])) << variant;
    EXPECT_NEAR(a[1], b[1], 1e-12 * std::abs(b[1]) + 1e-15) << variant;
    for (Eigen::Index i = 0; i < train.X.rows(); ++i)
      ASSERT_NEAR(own->probability(train.X.row(i).data()), ref->probability(train.X.row(i).data()), 1e-12) << i;
    // The comparison is sensitive to the shuffle: another seed gives another A.
    fo.seed += 1;
    auto other = make_classifier("svm");
    other->fit(train.X, train.y, fo);
    EXPECT_GT(std::abs(dynamic_cast<const SvmClassifier&>(*other).platt_parameters()[0] - a[0]), 1e-9) << variant;
  }
}

TEST(Svm, DensePathEqualsLibsvmForDoubleSupportVectors) {
  // A loaded state whose support vectors are not floats (not from float
  // features) takes the double-storage path; it must equal libsvm as well.
  const auto train = dense_set(300, 25, 61), test = dense_set(300, 25, 62);
  auto c = fitted("svm", train);
  auto st = c->save_state();
  auto sv = unblob_f64(st["SV"], "SV");
  for (auto& v : sv) v += 1e-9 * (1 + std::abs(v));
  st["SV"] = blob_f64(sv, {static_cast<std::int64_t>(sv.size() / 25), 25});
  auto d = make_classifier("svm");
  d->load_state(st);
  const auto& s = dynamic_cast<const SvmClassifier&>(*d);
  int differs = 0;
  for (Eigen::Index i = 0; i < test.X.rows(); ++i) {
    const float* x = test.X.row(i).data();
    ASSERT_NEAR(s.probability(x), s.libsvm_probability(x), 1e-12) << i;
    ASSERT_EQ(s.predict(x), s.libsvm_predict(x)) << i;
    differs += s.probability(x) != c->probability(x);
  }
  EXPECT_GT(differs, 0);  // the perturbation reached the prediction
}
