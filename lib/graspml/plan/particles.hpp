#pragma once
/// Particle sets for the object attributes O (thesis Algorithm 5.1, line 1):
/// n equally weighted poses representing P(O | G_{t0:t-1}, T_{t0:t-1}), and the
/// sampling, resampling and moment helpers the planner's algorithms share.
#include <Eigen/Core>
#include <cstdint>

#include "graspml/plan/object_model.hpp"
#include "graspml/util/rng.hpp"

namespace graspml::plan {

/// n rows of N(mean, diag(sigma²)) (Algorithm 5.1, line 1).
PoseMatrix sample_gaussian(std::size_t n, const Pose& mean, const Pose& sigma, util::Rng& rng);
/// n rows of N(mean, cov) through the Cholesky factor of cov (Algorithm 5.3,
/// line 3); a semidefinite cov is handled by a tiny diagonal jitter.
PoseMatrix sample_gaussian_cov(std::size_t n, const Pose& mean, const Eigen::Matrix3d& cov, util::Rng& rng);

/// Systematic resampling (Kitagawa 1996): one uniform u ~ U[0, 1/n) and the
/// n points u + k/n through the cumulative weights. Lower variance than
/// multinomial resampling, O(n). `weights` need not be normalised but must be
/// finite, non-negative and not all zero (else std::invalid_argument).
/// Returns the n chosen indices in ascending order.
std::vector<std::size_t> systematic_resample(const Eigen::VectorXd& weights, std::size_t n, util::Rng& rng);

/// Normalised weights exp(logw − max) / Σ; all −inf gives std::invalid_argument.
Eigen::VectorXd normalise_log_weights(const Eigen::VectorXd& logw);
/// Effective sample size 1 / Σ w² of normalised weights.
double effective_sample_size(const Eigen::VectorXd& w);

/// Column means and covariance (divisor n − 1) of a particle set.
Pose particle_mean(const PoseMatrix& p);
Eigen::Matrix3d particle_cov(const PoseMatrix& p);
Pose particle_std(const PoseMatrix& p);

/// Differential entropy of the Gaussian with the particles' covariance,
/// 0.5 log det(2πe Σ) (nats): a spread summary for reports.
double gaussian_entropy(const PoseMatrix& p);

/// log N(o; mean, diag(sigma²)) for each row (the prior of Algorithm 5.1).
Eigen::VectorXd gaussian_log_density(const PoseMatrix& p, const Pose& mean, const Pose& sigma);

}  // namespace graspml::plan
