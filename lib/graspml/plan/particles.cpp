#include "graspml/plan/particles.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace graspml::plan {

PoseMatrix sample_gaussian(std::size_t n, const Pose& mean, const Pose& sigma, util::Rng& rng) {
  PoseMatrix p(static_cast<Eigen::Index>(n), 3);
  for (Eigen::Index i = 0; i < p.rows(); ++i)
    for (int k = 0; k < 3; ++k) p(i, k) = rng.normal(mean[k], sigma[k]);
  return p;
}

PoseMatrix sample_gaussian_cov(std::size_t n, const Pose& mean, const Eigen::Matrix3d& cov, util::Rng& rng) {
  Eigen::Matrix3d c = cov;
  // A particle set collapsed onto a line (e.g. x unobservable but y, θ exact)
  // has a singular covariance; a jitter relative to its scale keeps LLT valid.
  const double scale = std::max(c.diagonal().maxCoeff(), 1e-300);
  Eigen::LLT<Eigen::Matrix3d> llt;
  for (double jitter = 0.0;; jitter = jitter == 0.0 ? 1e-12 * scale : jitter * 100.0) {
    llt.compute(c + jitter * Eigen::Matrix3d::Identity());
    if (llt.info() == Eigen::Success) break;
    if (jitter > scale) throw std::invalid_argument("sample_gaussian_cov: covariance is not positive semidefinite");
  }
  const Eigen::Matrix3d L = llt.matrixL();
  PoseMatrix p(static_cast<Eigen::Index>(n), 3);
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    Eigen::Vector3d z(rng.normal(), rng.normal(), rng.normal());
    p.row(i) = (mean + L * z).transpose();
  }
  return p;
}

std::vector<std::size_t> systematic_resample(const Eigen::VectorXd& weights, std::size_t n, util::Rng& rng) {
  double total = 0.0;
  for (Eigen::Index i = 0; i < weights.size(); ++i) {
    if (!std::isfinite(weights[i]) || weights[i] < 0.0)
      throw std::invalid_argument("systematic_resample: weights must be finite and non-negative");
    total += weights[i];
  }
  if (!(total > 0.0)) throw std::invalid_argument("systematic_resample: all weights are zero");
  std::vector<std::size_t> idx(n);
  const double step = total / static_cast<double>(n);
  double u = rng.uniform() * step;
  double cum = weights[0];
  std::size_t j = 0;
  const std::size_t last = static_cast<std::size_t>(weights.size()) - 1;
  for (std::size_t k = 0; k < n; ++k) {
    while (u >= cum && j < last) cum += weights[static_cast<Eigen::Index>(++j)];
    idx[k] = j;
    u += step;
  }
  return idx;
}

Eigen::VectorXd normalise_log_weights(const Eigen::VectorXd& logw) {
  const double mx = logw.maxCoeff();
  if (!std::isfinite(mx)) throw std::invalid_argument("normalise_log_weights: no particle has a finite weight");
  Eigen::VectorXd w = (logw.array() - mx).exp().matrix();
  return w / w.sum();
}

double effective_sample_size(const Eigen::VectorXd& w) { return 1.0 / w.squaredNorm(); }

Pose particle_mean(const PoseMatrix& p) { return p.colwise().mean().transpose(); }

Eigen::Matrix3d particle_cov(const PoseMatrix& p) {
  const Eigen::Index n = p.rows();
  if (n < 2) return Eigen::Matrix3d::Zero();
  const Eigen::RowVector3d m = p.colwise().mean();
  const Eigen::Matrix<double, Eigen::Dynamic, 3> c = p.rowwise() - m;
  return (c.transpose() * c) / static_cast<double>(n - 1);
}

Pose particle_std(const PoseMatrix& p) { return particle_cov(p).diagonal().cwiseSqrt(); }

double gaussian_entropy(const PoseMatrix& p) {
  constexpr double kTwoPiE = 17.079468445347132;
  const double det = particle_cov(p).determinant();
  if (!(det > 0.0)) return -std::numeric_limits<double>::infinity();
  return 0.5 * (3.0 * std::log(kTwoPiE) + std::log(det));
}

Eigen::VectorXd gaussian_log_density(const PoseMatrix& p, const Pose& mean, const Pose& sigma) {
  constexpr double kLog2Pi = 1.8378770664093454836;
  Eigen::VectorXd out(p.rows());
  const double norm = -std::log(sigma[0] * sigma[1] * sigma[2]) - 1.5 * kLog2Pi;
  for (Eigen::Index i = 0; i < p.rows(); ++i) {
    double q = 0;
    for (int k = 0; k < 3; ++k) {
      const double z = (p(i, k) - mean[k]) / sigma[k];
      q += z * z;
    }
    out[i] = norm - 0.5 * q;
  }
  return out;
}

}  // namespace graspml::plan
