// Unit tests of the planner (thesis chapter 5). Reference values are worked
// out by hand in the comments, or come from invariants the algorithms must keep.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <Eigen/LU>

#include "graspml/plan/analytic2d.hpp"
#include "graspml/plan/bench.hpp"
#include "graspml/plan/catalog.hpp"
#include "graspml/plan/inference.hpp"
#include "graspml/plan/objective.hpp"
#include "graspml/plan/optimize.hpp"
#include "graspml/plan/particles.hpp"
#include "graspml/plan/planner.hpp"
#include "graspml/plan/world.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"

using namespace graspml;
using namespace graspml::plan;

namespace {
const double kPi = 3.14159265358979323846;

PlannerConfig fast_config() {
  PlannerConfig c;
  c.particles = 500;
  c.pso.particles = 20;
  c.pso.iterations = 10;
  c.metropolis.iterations = 20;
  c.metropolis.resample = true;
  return c;
}

PoseMatrix one_pose(const Pose& p) {
  PoseMatrix m(1, 3);
  m.row(0) = p.transpose();
  return m;
}
}  // namespace

// --- the analytic 2-D model (5.3.1) -----------------------------------------

TEST(Analytic2d, CentredAlignedGraspMeasuresHalfWidth) {
  Analytic2dModel m({});
  // G = O, φ = 0: both fingers stop on the long sides at W/2 = 1.
  const Eigen::Vector2d d = m.measure(Pose(0.3, -0.2, 10), Pose(0.3, -0.2, 10));
  EXPECT_NEAR(d[0], 1.0, 1e-12);
  EXPECT_NEAR(d[1], 1.0, 1e-12);
  EXPECT_NEAR(m.stability(Pose(0.3, -0.2, 10), Pose(0.3, -0.2, 10)), 1.0, 1e-12);
}

TEST(Analytic2d, OffsetAndTiltByHand) {
  Analytic2dModel m({});
  // Gripper 0.25 above the object's axis, aligned: d1 = 1 - 0.25, d2 = 1 + 0.25.
  Eigen::Vector2d d = m.measure(Pose(0, 0.25, 0), Pose(0, 0, 0));
  EXPECT_NEAR(d[0], 0.75, 1e-12);
  EXPECT_NEAR(d[1], 1.25, 1e-12);
  // Tilted by 30°: d = (1 + 0.5 · 1 · sin 30°) / cos 30° = 1.25 / 0.8660254 = 1.4433757.
  d = m.measure(Pose(0, 0, 30), Pose(0, 0, 0));
  EXPECT_NEAR(d[0], 1.25 / std::cos(kPi / 6), 1e-12);
  EXPECT_NEAR(d[1], d[0], 1e-12);
  // The object rotated by 90° and the gripper too: the object frame is what counts.
  d = m.measure(Pose(-0.25, 0, 90), Pose(0, 0, 90));
  EXPECT_NEAR(d[0], 0.75, 1e-12);
  EXPECT_NEAR(d[1], 1.25, 1e-12);
}

TEST(Analytic2d, OrientationAmbiguityOfFig55) {
  Analytic2dModel m({});
  // With the gripper at θ = 0 and centred on the object, θ0 = −15 and +15
  // give the same measurements: the two modes of Fig. 5.5(b).
  const Eigen::Vector2d a = m.measure(Pose(0, 0, 0), Pose(0, 0, -15));
  const Eigen::Vector2d b = m.measure(Pose(0, 0, 0), Pose(0, 0, 15));
  EXPECT_NEAR(a[0], b[0], 1e-12);
  EXPECT_NEAR(a[1], b[1], 1e-12);
  // A half turn of the gripper swaps the fingers.
  const Eigen::Vector2d c = m.measure(Pose(0, 0.2, 0), Pose(0, 0, 0));
  const Eigen::Vector2d e = m.measure(Pose(0, 0.2, 180), Pose(0, 0, 0));
  EXPECT_NEAR(c[0], e[1], 1e-12);
  EXPECT_NEAR(c[1], e[0], 1e-12);
  // x along the long axis does not change the measurements (x stays uncertain).
  const Eigen::Vector2d f = m.measure(Pose(0.7, 0.2, 0), Pose(0, 0, 0));
  EXPECT_NEAR(c[0], f[0], 1e-12);
}

TEST(Analytic2d, FactorisedStabilityByHand) {
  Analytic2dParams p;
  p.stability_sigma = {0.3, 0.1, 2.0};
  Analytic2dModel m(p);
  // u = 0.3, v = 0.1, φ = 2: exp(−(1 + 1 + 1)/2).
  EXPECT_NEAR(m.stability(Pose(0.3, 0.1, 2), Pose(0, 0, 0)), std::exp(-1.5), 1e-12);
  // Marginal over two particles = mean of the two values (Algorithm 5.1 line 10).
  PoseMatrix two(2, 3);
  two << 0, 0, 0, 0.3, 0, 0;
  EXPECT_NEAR(marginal_stability(m, Pose(0, 0, 0), two), 0.5 * (1 + std::exp(-0.5)), 1e-12);
}

TEST(Analytic2d, BatchEqualsSingle) {
  Analytic2dModel m({});
  util::Rng rng(3);
  const PoseMatrix p = sample_gaussian(50, Pose(0, 0, 0), Pose(0.5, 0.5, 20), rng);
  Eigen::MatrixXd mean, var;
  Eigen::VectorXd s;
  const Pose g(0.1, -0.2, 5);
  m.predict_measurements(g, p, mean, var);
  m.predict_stability(g, p, s);
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    EXPECT_DOUBLE_EQ(mean(i, 0), m.measure(g, p.row(i).transpose())[0]);
    EXPECT_DOUBLE_EQ(s[i], m.stability(g, p.row(i).transpose()));
  }
  EXPECT_EQ(var.maxCoeff(), 0.0);
}

TEST(Likelihood, GaussianByHand) {
  Eigen::VectorXd obs(2), sigma(2);
  obs << 1.0, 2.0;
  sigma << 0.5, 1.0;
  Eigen::MatrixXd mean(1, 2), var(1, 2);
  mean << 1.5, 2.0;
  var << 0.0, 3.0;
  // Channel 1: e = 0.5, v = 0.25; channel 2: e = 0, v = 4.
  const double expect = -0.5 * (1.0 + std::log(0.25) + std::log(2 * kPi)) - 0.5 * (std::log(4.0) + std::log(2 * kPi));
  EXPECT_NEAR(measurement_log_likelihood(obs, mean, var, sigma)[0], expect, 1e-12);
}

// --- particles ---------------------------------------------------------------

TEST(Particles, SystematicResamplingCounts) {
  util::Rng rng(5);
  Eigen::VectorXd w(4);
  w << 0.1, 0.4, 0.0, 0.5;
  for (int rep = 0; rep < 20; ++rep) {
    const auto idx = systematic_resample(w, 10, rng);
    std::vector<int> count(4, 0);
    for (auto i : idx) count[i]++;
    // Systematic resampling gives each particle floor(n w) or ceil(n w) copies.
    EXPECT_TRUE(count[0] == 1 || count[0] == 0 || count[0] == 2);
    EXPECT_EQ(count[1], 4);
    EXPECT_EQ(count[2], 0);
    EXPECT_EQ(count[3], 5);
    EXPECT_TRUE(std::is_sorted(idx.begin(), idx.end()));
  }
  Eigen::VectorXd zero = Eigen::VectorXd::Zero(3);
  EXPECT_THROW(systematic_resample(zero, 3, rng), std::invalid_argument);
}

TEST(Particles, MomentsOfGaussianSample) {
  util::Rng rng(11);
  const PoseMatrix p = sample_gaussian(20000, Pose(1, -2, 30), Pose(0.3, 0.5, 6), rng);
  const Pose m = particle_mean(p), s = particle_std(p);
  EXPECT_NEAR(m[0], 1, 0.01);
  EXPECT_NEAR(m[2], 30, 0.15);
  EXPECT_NEAR(s[1], 0.5, 0.01);
  EXPECT_NEAR(s[2], 6, 0.1);
}

// --- Metropolis (Algorithm 5.5) ------------------------------------------------

namespace {
// A correlated 3-D Gaussian target.
struct GaussTarget {
  Eigen::Vector3d mu{1.0, -2.0, 5.0};
  Eigen::Matrix3d cov;
  GaussTarget() { cov << 1.0, 0.6, 0.0, 0.6, 2.0, -0.5, 0.0, -0.5, 0.5; }
  LogDensity log_density() const {
    const Eigen::Matrix3d P = cov.inverse();
    const Eigen::Vector3d m = mu;
    return [P, m](const PoseMatrix& x) {
      Eigen::VectorXd out(x.rows());
      for (Eigen::Index i = 0; i < x.rows(); ++i) {
        const Eigen::Vector3d d = x.row(i).transpose() - m;
        out[i] = -0.5 * d.dot(P * d);
      }
      return out;
    };
  }
};
}  // namespace

TEST(Metropolis, LeavesGaussianTargetInvariant) {
  GaussTarget t;
  util::Rng rng(17);
  const std::size_t n = 4000;
  PoseMatrix chains = sample_gaussian_cov(n, t.mu, t.cov, rng);
  const auto st = metropolis(t.log_density(), chains, Pose(0.8, 0.8, 0.5), 50, rng, 2);
  EXPECT_GT(st.acceptance, 0.1);
  EXPECT_LT(st.acceptance, 0.9);
  const Pose m = particle_mean(chains);
  const Eigen::Matrix3d c = particle_cov(chains);
  for (int k = 0; k < 3; ++k) {
    const double se = std::sqrt(t.cov(k, k) / n);
    EXPECT_NEAR(m[k], t.mu[k], 5 * se) << "axis " << k;
    EXPECT_NEAR(c(k, k), t.cov(k, k), 0.1 * t.cov(k, k)) << "axis " << k;
  }
  EXPECT_NEAR(c(0, 1), t.cov(0, 1), 0.1);
  EXPECT_NEAR(c(1, 2), t.cov(1, 2), 0.1);
}

TEST(Metropolis, ConvergesFromDisplacedStart) {
  // Chains started 6 σ away reach the target: with the printed (inverted)
  // ratio they would walk away from it instead.
  GaussTarget t;
  util::Rng rng(19);
  PoseMatrix chains = sample_gaussian(2000, Pose(7, 4, 9), Pose(0.2, 0.2, 0.2), rng);
  metropolis(t.log_density(), chains, Pose(0.8, 0.8, 0.5), 400, rng, 1);
  const Pose m = particle_mean(chains);
  const Pose s = particle_std(chains);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(m[k], t.mu[k], 0.1 * std::sqrt(t.cov(k, k)) + 0.05) << "axis " << k;
    EXPECT_NEAR(s[k], std::sqrt(t.cov(k, k)), 0.15 * std::sqrt(t.cov(k, k))) << "axis " << k;
  }
}

TEST(Metropolis, ResultDoesNotDependOnThreads) {
  GaussTarget t;
  util::Rng a(23), b(23);
  PoseMatrix p1 = sample_gaussian(300, Pose(0, 0, 0), Pose(1, 1, 1), a);
  PoseMatrix p2 = sample_gaussian(300, Pose(0, 0, 0), Pose(1, 1, 1), b);
  metropolis(t.log_density(), p1, Pose(0.5, 0.5, 0.5), 10, a, 1);
  metropolis(t.log_density(), p2, Pose(0.5, 0.5, 0.5), 10, b, 2);
  EXPECT_EQ((p1 - p2).cwiseAbs().maxCoeff(), 0.0);
}

// --- particle filter (Algorithm 5.4) on the 2-D model ------------------------

TEST(ParticleFilter, ConcentratesAtTruePoseAndKeepsSymmetricMode) {
  // Reference: the exact posterior on a grid (tests/fixtures/plan/grid_posterior.py,
  // second part). After grasp 1 the modes sit at ±12.3 (not ±15: the prior
  // N(0, 6²) pulls them in), with equal mass; after grasp 2 the mirror mode is
  // gone and θ0 = −13.23 ± 2.04, y0 = −0.282 ± 0.074, x0 = −0.07 ± 0.29.
  Analytic2dModel m({});
  const Pose truth(0, -0.3, -15);
  ParticleFilterOptions opt;
  opt.iterations = 10;
  opt.proposal_sigma = 0.05 * Pose(0.3, 0.3, 6);
  util::Rng rng(29);
  PoseMatrix O = sample_gaussian(2000, Pose::Zero(), Pose(0.3, 0.3, 6), rng);
  // Grasp 1 at (0, 0, 0) with noise-free measurements of the true pose.
  const Pose g1(0, 0, 0);
  Observation o1{g1, m.measure(g1, truth)};
  particle_filter_update(m, o1, O, opt, rng, 2);
  std::vector<double> neg, pos;
  for (Eigen::Index i = 0; i < O.rows(); ++i) (O(i, 2) < 0 ? neg : pos).push_back(O(i, 2));
  // Both modes survive (Fig. 5.5(b)).
  EXPECT_GT(neg.size(), 0.3 * O.rows());
  EXPECT_GT(pos.size(), 0.3 * O.rows());
  auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return s / v.size();
  };
  EXPECT_NEAR(mean(neg), -12.30, 0.7);
  EXPECT_NEAR(mean(pos), 12.30, 0.7);
  EXPECT_NEAR(particle_mean(O)[1], -0.282, 0.02);
  // Grasp 2 aligned with the true mode removes the mirror mode.
  const Pose g2(0, -0.3, -15);
  Observation o2{g2, m.measure(g2, truth)};
  particle_filter_update(m, o2, O, opt, rng, 2);
  const Pose mu = particle_mean(O), sd = particle_std(O);
  int mirror = 0;
  for (Eigen::Index i = 0; i < O.rows(); ++i) mirror += O(i, 2) > 0;
  EXPECT_LT(mirror, 0.01 * O.rows());
  EXPECT_NEAR(mu[2], -13.23, 0.6);
  EXPECT_NEAR(sd[2], 2.04, 0.3);
  // Half a posterior σ: a particle filter after two sharp updates carries
  // Monte Carlo error of that order (the Metropolis test below is tighter).
  EXPECT_NEAR(mu[1], -0.282, 0.04);
  // x along the long axis stays as uncertain as the prior (5.3.1).
  EXPECT_NEAR(sd[0], 0.29, 0.04);
}

TEST(MetropolisUpdate, MatchesGridPosteriorOnTwoGrasps) {
  // The posterior mean after two grasps, computed on a dense grid by
  // tests/fixtures/plan/grid_posterior.py: θ0 = −13.214 ± 1.432,
  // y0 = −0.282 ± 0.073, x0 = −0.066 ± 0.292.
  Analytic2dModel m({});
  std::vector<Observation> h;
  Eigen::VectorXd t1(2), t2(2);
  t1 << 0.926, 1.405;
  t2 << 1.303, 1.434;
  h.push_back({Pose(0.04, -0.05, 0.3), t1});
  h.push_back({Pose(0.06, -0.27, 12.7), t2});
  Prior prior;
  MetropolisOptions opt;
  opt.iterations = 200;
  util::Rng rng(31);
  // Start from samples near the right mode so the test checks the target, not mixing.
  PoseMatrix O = sample_gaussian(3000, Pose(0, -0.3, -13), Pose(0.3, 0.1, 2), rng);
  metropolis_update(m, h, prior, O, opt, rng, 2);
  const Pose mu = particle_mean(O), sd = particle_std(O);
  EXPECT_NEAR(mu[2], -13.214, 0.15);
  EXPECT_NEAR(sd[2], 1.432, 0.15);
  EXPECT_NEAR(mu[1], -0.282, 0.01);
  EXPECT_NEAR(sd[1], 0.073, 0.01);
  EXPECT_NEAR(mu[0], -0.066, 0.03);
  EXPECT_NEAR(sd[0], 0.292, 0.03);
}

TEST(MetropolisUpdate, TemperedResampleMoveMatchesGridPosteriorFromThePrior) {
  // The default update (resample-move over 5 tempered stages) started from the
  // prior, grasp by grasp, against the same grid reference: after grasp 1 the
  // mirror mode θ0 > 0 holds 0.437 of the mass, after grasp 2 θ0 = −13.214 ± 1.432.
  Analytic2dModel m({});
  Eigen::VectorXd t1(2), t2(2);
  t1 << 0.926, 1.405;
  t2 << 1.303, 1.434;
  std::vector<Observation> h{{Pose(0.04, -0.05, 0.3), t1}};
  Prior prior;
  MetropolisOptions opt;
  opt.resample = true;
  opt.stages = 5;
  opt.iterations = 50;
  util::Rng rng(59);
  PoseMatrix O = sample_gaussian(4000, prior.mean, prior.sigma, rng);
  metropolis_update(m, h, prior, O, opt, rng, 2);
  double positive = 0;
  for (Eigen::Index i = 0; i < O.rows(); ++i) positive += O(i, 2) > 0;
  EXPECT_NEAR(positive / O.rows(), 0.437, 0.08);
  h.push_back({Pose(0.06, -0.27, 12.7), t2});
  metropolis_update(m, h, prior, O, opt, rng, 2);
  const Pose mu = particle_mean(O), sd = particle_std(O);
  EXPECT_NEAR(mu[2], -13.214, 0.4);
  EXPECT_NEAR(sd[2], 1.432, 0.3);
  EXPECT_NEAR(mu[1], -0.282, 0.02);
  EXPECT_NEAR(sd[0], 0.292, 0.05);
}

// --- optimisers ----------------------------------------------------------------

namespace {
BatchObjective neg_sphere(const Eigen::Vector2d& c) {
  return [c](const Eigen::MatrixXd& X) {
    Eigen::VectorXd v(X.rows());
    for (Eigen::Index i = 0; i < X.rows(); ++i) v[i] = -(X.row(i).transpose() - c).squaredNorm();
    return v;
  };
}
BatchObjective neg_rosenbrock() {
  return [](const Eigen::MatrixXd& X) {
    Eigen::VectorXd v(X.rows());
    for (Eigen::Index i = 0; i < X.rows(); ++i) {
      const double x = X(i, 0), y = X(i, 1);
      v[i] = -((1 - x) * (1 - x) + 100 * (y - x * x) * (y - x * x));
    }
    return v;
  };
}
}  // namespace

TEST(Pso, FindsSphereOptimumWithDefaultBudget) {
  util::Rng rng(37);
  PsoOptions opt;  // 40 particles × 20 iterations
  const auto r = pso_maximize(neg_sphere({1.5, -0.7}), Eigen::Vector2d(-5, -5), Eigen::Vector2d(5, 5), opt, rng);
  EXPECT_NEAR(r.best[0], 1.5, 0.05);
  EXPECT_NEAR(r.best[1], -0.7, 0.05);
  EXPECT_EQ(r.evaluations, 800u);
}

TEST(Pso, FindsRosenbrockOptimum) {
  util::Rng rng(41);
  PsoOptions opt;
  opt.iterations = 300;
  const auto r = pso_maximize(neg_rosenbrock(), Eigen::Vector2d(-2, -1), Eigen::Vector2d(2, 3), opt, rng);
  EXPECT_NEAR(r.best[0], 1.0, 0.02);
  EXPECT_NEAR(r.best[1], 1.0, 0.04);
  EXPECT_GT(r.value, -1e-3);
}

TEST(Pso, StartPointIsNeverBeaten) {
  util::Rng rng(43);
  PsoOptions opt;
  opt.particles = 3;
  opt.iterations = 1;
  const auto r = pso_maximize(neg_sphere({0.2, 0.3}), Eigen::Vector2d(-5, -5), Eigen::Vector2d(5, 5), opt, rng,
                              Eigen::Vector2d(0.2, 0.3));
  EXPECT_EQ(r.value, 0.0);
}

TEST(ParticleSearch, Algorithm53FindsBumpMaximum) {
  // A positive objective (like P(S|G)): a Gaussian bump at (0.4, -0.2).
  const BatchObjective f = [](const Eigen::MatrixXd& X) {
    Eigen::VectorXd v(X.rows());
    for (Eigen::Index i = 0; i < X.rows(); ++i)
      v[i] = std::exp(-0.5 * (std::pow((X(i, 0) - 0.4) / 0.1, 2) + std::pow((X(i, 1) + 0.2) / 0.1, 2)));
    return v;
  };
  util::Rng rng(47);
  ParticleSearchOptions opt;
  const auto r = particle_search_maximize(f, Eigen::Vector2d(0, 0), Eigen::Matrix2d::Identity() * 0.04,
                                          Eigen::Matrix2d::Identity() * 0.01, opt, rng);
  EXPECT_NEAR(r.best[0], 0.4, 0.03);
  EXPECT_NEAR(r.best[1], -0.2, 0.03);
  EXPECT_GT(r.value, 0.95);
}

// --- objectives ---------------------------------------------------------------

TEST(Information, PrefersGraspThatSeparatesTheModes) {
  Analytic2dModel m({});
  util::Rng rng(53);
  // A bimodal posterior like Fig. 5.5(b): θ0 = ±15, y0 = −0.3.
  PoseMatrix O = sample_gaussian(400, Pose(0, -0.3, -15), Pose(0.05, 0.02, 1), rng);
  O.bottomRows(200) = sample_gaussian(200, Pose(0, -0.3, 15), Pose(0.05, 0.02, 1), rng);
  InformationOptions opt;
  const auto f = information_objective(m, O, opt, rng, 1);
  Eigen::MatrixXd G(2, 3);
  G << 0, -0.3, 0,   // symmetric: both modes predict the same d1, d2
      0, -0.3, 15;   // aligned with one mode: the modes predict different sums
  const Eigen::VectorXd v = f(G);
  EXPECT_GT(v[1], v[0] + 0.3);
}

// --- the loop (Algorithm 5.1) ------------------------------------------------------

TEST(Loop, StopsWhenStabilityExceedsThreshold) {
  auto model = std::make_shared<Analytic2dModel>(Analytic2dParams{});
  for (double p : {0.0, 0.3, 2.0}) {
    PlannerConfig c = fast_config();
    c.threshold = p;
    c.max_grasps = 4;
    ModelWorld world(model, Pose(0, -0.3, -15), 0.5, 7);
    const auto e = Planner(*model, c, 1).run(world, 5);
    ASSERT_FALSE(e.grasps.empty());
    for (std::size_t k = 0; k + 1 < e.grasps.size(); ++k) EXPECT_LE(e.grasps[k].posterior_stability, p);
    if (e.reached_threshold) {
      EXPECT_GT(e.grasps.back().posterior_stability, p);
    } else {
      EXPECT_EQ(e.grasps.size(), 4u);
    }
    if (p == 0.0) EXPECT_EQ(e.grasps.size(), 1u);
    if (p == 2.0) EXPECT_EQ(e.grasps.size(), 4u);
  }
}

TEST(Loop, SeededRunsAreIdenticalAndThreadIndependent) {
  auto model = std::make_shared<Analytic2dModel>(Analytic2dParams{});
  for (auto inf : {InferenceMethod::metropolis, InferenceMethod::particle_filter}) {
    PlannerConfig c = fast_config();
    c.inference = inf;
    c.threshold = 2.0;
    c.max_grasps = 3;
    ModelWorld w1(model, Pose(0.1, -0.3, -15), 0.5, 9), w2(model, Pose(0.1, -0.3, -15), 0.5, 9);
    const auto a = Planner(*model, c, 1).run(w1, 77);
    const auto b = Planner(*model, c, 2).run(w2, 77);
    ASSERT_EQ(a.grasps.size(), b.grasps.size());
    for (std::size_t k = 0; k < a.grasps.size(); ++k) {
      EXPECT_EQ(a.grasps[k].grasp, b.grasps[k].grasp);
      EXPECT_EQ(a.grasps[k].outcome.measurement, b.grasps[k].outcome.measurement);
      EXPECT_EQ((a.grasps[k].particles - b.grasps[k].particles).cwiseAbs().maxCoeff(), 0.0);
    }
    ModelWorld w3(model, Pose(0.1, -0.3, -15), 0.5, 9);
    const auto d = Planner(*model, c, 1).run(w3, 78);
    EXPECT_NE(a.grasps[0].grasp, d.grasps[0].grasp);
  }
}

TEST(Loop, LaterGraspsAreMoreStableOnAverage) {
  // Table 5.1's claim in miniature: over 30 random true poses, the third grasp
  // holds more often than the first.
  auto model = std::make_shared<Analytic2dModel>(Analytic2dParams{});
  PlannerConfig c = fast_config();
  BenchOptions opt;
  opt.objects = {"rect6x2"};
  opt.runs = 30;
  opt.grasps = 3;
  opt.threads = 2;
  const auto r = run_bench([&](const std::string&) { return model; }, c, opt);
  ASSERT_EQ(r.series.size(), 1u);
  const auto& s = r.series[0];
  EXPECT_GT(s.executed[2].fraction(), s.executed[0].fraction() + 0.2);
}

// --- worlds, config, intervals --------------------------------------------------------

TEST(World, UnwiredKindsAreClearUsageErrors) {
  auto model = std::make_shared<Analytic2dModel>(Analytic2dParams{});
  WorldRequest req;
  req.model = model;
  EXPECT_THROW(make_world("model", req), UsageError);  // no true pose
  req.true_pose = Pose(0, 0, 0);
  EXPECT_NO_THROW(make_world("model", req));
  try {
    make_world("sim:3f", req);
    FAIL();
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("lib/graspml/sim"), std::string::npos);
  }
  EXPECT_THROW(make_world("jsonl:-", req), UsageError);
  EXPECT_THROW(make_world("mujoco", req), UsageError);
  register_world("test", [&](const WorldRequest& r) {
    return std::make_unique<ModelWorld>(r.model, Pose(1, 2, 3), 0.5, 1);
  });
  EXPECT_EQ(*make_world("test:x", req)->true_pose(), Pose(1, 2, 3));
}

TEST(World, ModelWorldNoiseAndOutcome) {
  auto model = std::make_shared<Analytic2dModel>(Analytic2dParams{});
  ModelWorld w(model, Pose(0, 0, 0), 0.5, 3, false);
  const auto r = w.execute(Pose(0, 0, 0));
  EXPECT_DOUBLE_EQ(r.measurement[0], 1.0);
  EXPECT_TRUE(r.stable);
  EXPECT_FALSE(w.execute(Pose(0, 0.5, 0)).stable);
  EXPECT_EQ(w.probe_stable(Pose(0, 0, 0)), std::optional<bool>(true));
}

TEST(Config, ShippedPlanJsonLoadsAndBadKeysAreRejected) {
  const auto j = util::load_json_file(std::string(GRASPML_SOURCE_DIR) + "/configs/plan.json");
  const PlannerConfig c = PlannerConfig::from_json(j.at("planner"), "plan.json");
  EXPECT_EQ(c.particles, 1000u);
  EXPECT_EQ(c.metropolis.iterations, 50);
  EXPECT_EQ(c.max_grasps, 4);
  EXPECT_EQ(c.pso.particles, 40);
  EXPECT_EQ(c.pso.iterations, 20);
  EXPECT_EQ(c.prior.sigma, Pose(0.3, 0.3, 6));
  for (const auto& name : {"rect6x2", "rect4x2", "bar8x1"}) EXPECT_NO_THROW(make_object_model(name, j, "plan.json"));
  EXPECT_THROW(make_object_model("rect6x3", j, "plan.json"), UsageError);
  EXPECT_THROW(make_object_model("missing-cube.gpm", j, "plan.json"), graspml::Error);
  nlohmann::json bad = j.at("planner");
  bad["particels"] = 10;
  EXPECT_THROW(PlannerConfig::from_json(bad, "x.json"), UsageError);
  bad = j.at("planner");
  bad["pso"]["particles"] = 0;
  EXPECT_THROW(PlannerConfig::from_json(bad, "x.json"), UsageError);
  bad = j.at("planner");
  bad["init_sigma"] = {0.3, 0, 6};
  EXPECT_THROW(PlannerConfig::from_json(bad, "x.json"), UsageError);
}

TEST(AgrestiCoull, HandComputedIntervals) {
  // ñ = 100 + 1.96², p̃ = (43 + 1.96²/2)/ñ, p̃ ± 1.96 √(p̃(1−p̃)/ñ).
  Interval i = agresti_coull_interval(43, 100);
  EXPECT_NEAR(i.lo, 0.3372990950541255, 1e-12);
  EXPECT_NEAR(i.hi, 0.5278799946948525, 1e-12);
  i = agresti_coull_interval(0, 10);
  EXPECT_EQ(i.lo, 0.0);
  EXPECT_NEAR(i.hi, 0.3208873057505457, 1e-12);
  i = agresti_coull_interval(10, 10);
  EXPECT_NEAR(i.lo, 0.6791126942494543, 1e-12);
  EXPECT_EQ(i.hi, 1.0);
}
