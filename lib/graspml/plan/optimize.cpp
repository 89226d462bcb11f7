#include "graspml/plan/optimize.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "graspml/plan/particles.hpp"

namespace graspml::plan {
namespace {

Eigen::MatrixXd cholesky_factor(const Eigen::MatrixXd& cov) {
  const double scale = std::max(cov.diagonal().maxCoeff(), 1e-300);
  const auto d = cov.rows();
  for (double jitter = 0.0;; jitter = jitter == 0.0 ? 1e-12 * scale : jitter * 100.0) {
    Eigen::LLT<Eigen::MatrixXd> llt(cov + jitter * Eigen::MatrixXd::Identity(d, d));
    if (llt.info() == Eigen::Success) return llt.matrixL();
    if (jitter > scale) throw std::invalid_argument("covariance is not positive semidefinite");
  }
}

void check_values(const Eigen::VectorXd& v, Eigen::Index k) {
  if (v.size() != k) throw std::logic_error("objective returned a wrong number of values");
}

}  // namespace

OptimResult pso_maximize(const BatchObjective& f, const Eigen::VectorXd& lower, const Eigen::VectorXd& upper,
                         const PsoOptions& opt, util::Rng& rng, const Eigen::VectorXd& start) {
  const Eigen::Index d = lower.size();
  const Eigen::Index k = std::max(1, opt.particles);
  if (upper.size() != d || d == 0) throw std::invalid_argument("pso_maximize: bounds of different sizes");
  const Eigen::VectorXd width = upper - lower;
  const Eigen::VectorXd vmax = opt.max_velocity_fraction * width;
  Eigen::MatrixXd x(k, d), v(k, d);
  for (Eigen::Index i = 0; i < k; ++i)
    for (Eigen::Index j = 0; j < d; ++j) {
      x(i, j) = rng.uniform(lower[j], upper[j]);
      v(i, j) = rng.uniform(-vmax[j], vmax[j]);
    }
  if (start.size() == d) x.row(0) = start.cwiseMax(lower).cwiseMin(upper).transpose();
  Eigen::VectorXd fx = f(x);
  check_values(fx, k);
  Eigen::MatrixXd pbest = x;
  Eigen::VectorXd pval = fx;
  Eigen::Index g;
  pval.maxCoeff(&g);
  OptimResult res;
  res.best = pbest.row(g).transpose();
  res.value = pval[g];
  res.evaluations = static_cast<std::size_t>(k);
  for (int it = 1; it < opt.iterations; ++it) {
    for (Eigen::Index i = 0; i < k; ++i)
      for (Eigen::Index j = 0; j < d; ++j) {
        const double r1 = rng.uniform(), r2 = rng.uniform();
        double vel = opt.inertia * v(i, j) + opt.cognitive * r1 * (pbest(i, j) - x(i, j)) +
                     opt.social * r2 * (res.best[j] - x(i, j));
        vel = std::clamp(vel, -vmax[j], vmax[j]);
        double pos = x(i, j) + vel;
        // Clamp to the box and stop the velocity component that hit the wall.
        if (pos < lower[j]) pos = lower[j], vel = 0.0;
        if (pos > upper[j]) pos = upper[j], vel = 0.0;
        v(i, j) = vel;
        x(i, j) = pos;
      }
    fx = f(x);
    check_values(fx, k);
    res.evaluations += static_cast<std::size_t>(k);
    for (Eigen::Index i = 0; i < k; ++i) {
      if (fx[i] > pval[i]) {
        pval[i] = fx[i];
        pbest.row(i) = x.row(i);
      }
      if (fx[i] > res.value) {
        res.value = fx[i];
        res.best = x.row(i).transpose();
      }
    }
  }
  return res;
}

OptimResult particle_search_maximize(const BatchObjective& f, const Eigen::VectorXd& mean, const Eigen::MatrixXd& cov,
                                     const Eigen::MatrixXd& proposal_cov, const ParticleSearchOptions& opt,
                                     util::Rng& rng) {
  const Eigen::Index d = mean.size();
  const Eigen::Index m = std::max(1, opt.particles);
  const Eigen::MatrixXd L0 = cholesky_factor(opt.init_cov_scale * cov);
  const Eigen::MatrixXd Lp = cholesky_factor(opt.proposal_cov_fraction * proposal_cov);
  Eigen::MatrixXd M(m, d);
  Eigen::VectorXd z(d);
  for (Eigen::Index i = 0; i < m; ++i) {
    for (Eigen::Index j = 0; j < d; ++j) z[j] = rng.normal();
    M.row(i) = (mean + L0 * z).transpose();
  }
  OptimResult res;
  res.value = -std::numeric_limits<double>::infinity();
  for (int it = 0; it < std::max(1, opt.iterations); ++it) {
    // Line 5: w ∝ P(S|G, O) for every particle of M.
    Eigen::VectorXd w = f(M);
    check_values(w, m);
    res.evaluations += static_cast<std::size_t>(m);
    Eigen::Index b;
    // Line 6: keep the best grasp seen so far.
    if (w.maxCoeff(&b) > res.value) {
      res.value = w[b];
      res.best = M.row(b).transpose();
    }
    w = w.cwiseMax(0.0);
    if (!(w.sum() > 0.0)) w.setOnes();  // nothing stable yet: resample uniformly
    // Line 7: importance filtering; line 8: proposal noise N(0, 0.2 Σ_init).
    const auto idx = systematic_resample(w, static_cast<std::size_t>(m), rng);
    Eigen::MatrixXd next(m, d);
    for (Eigen::Index i = 0; i < m; ++i) {
      for (Eigen::Index j = 0; j < d; ++j) z[j] = rng.normal();
      next.row(i) = M.row(static_cast<Eigen::Index>(idx[static_cast<std::size_t>(i)])) + (Lp * z).transpose();
    }
    M = std::move(next);
  }
  return res;
}

}  // namespace graspml::plan
