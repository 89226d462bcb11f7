#pragma once
/// Grasp optimisers for arg max_G P(S|G) (eq. 5.3): particle swarm optimisation
/// (Kennedy & Eberhart 1995 [139], used in 5.3.2) and the particle-based
/// search of Algorithm 5.3 find_best_grasp (used in 5.3.1). Both maximise a
/// batched objective over a d-dimensional box and are generic in d, so they
/// are tested on known functions (sphere, Rosenbrock).
#include <Eigen/Core>
#include <functional>

#include "graspml/util/rng.hpp"

namespace graspml::plan {

/// Values f(x_r) for each row x_r of a k × d matrix; larger is better.
using BatchObjective = std::function<Eigen::VectorXd(const Eigen::MatrixXd&)>;

struct OptimResult {
  Eigen::VectorXd best;          ///< arg max found
  double value = 0.0;            ///< f(best)
  std::size_t evaluations = 0;   ///< number of points evaluated
};

struct PsoOptions {
  int particles = 40;
  int iterations = 20;
  /// Constriction coefficients of Clerc & Kennedy (2002): the standard
  /// inertia-weight form w = 0.7298, c1 = c2 = 1.49618.
  double inertia = 0.7298;
  double cognitive = 1.49618;
  double social = 1.49618;
  /// Velocities are clamped to this fraction of the box width per axis.
  double max_velocity_fraction = 0.5;
};

/// Global-best PSO inside [lower, upper] (positions are clamped to the box).
/// If `start` is non-empty, it becomes the first swarm member's initial
/// position (e.g. the posterior mean), so the result is never worse than it.
/// The swarm is evaluated one iteration at a time as a batch.
OptimResult pso_maximize(const BatchObjective& f, const Eigen::VectorXd& lower, const Eigen::VectorXd& upper,
                         const PsoOptions& opt, util::Rng& rng, const Eigen::VectorXd& start = {});

struct ParticleSearchOptions {
  int particles = 100;     ///< size of the set M (the thesis's WRT-102 runs used 100)
  int iterations = 20;     ///< passes of "while M is not converged"
  double init_cov_scale = 5.0;        ///< M ~ N(μ_O, 5 Σ_O) (line 3)
  double proposal_cov_fraction = 0.2; ///< proposal N(0, 0.2 Σ_init) (line 8)
};

/// Algorithm 5.3: draw M ~ N(mean, init_cov_scale · cov); repeat: weigh
/// w ∝ f (f ≥ 0, e.g. P(S|G)), remember the best point, resample
/// systematically by w, add N(0, proposal_cov_fraction · proposal_cov) noise.
/// `cov` is the particle covariance Σ_O, `proposal_cov` is Σ_init.
OptimResult particle_search_maximize(const BatchObjective& f, const Eigen::VectorXd& mean, const Eigen::MatrixXd& cov,
                                     const Eigen::MatrixXd& proposal_cov, const ParticleSearchOptions& opt,
                                     util::Rng& rng);

}  // namespace graspml::plan
