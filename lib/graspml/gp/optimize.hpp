#pragma once
/// Hyperparameter learning: maximise the log marginal likelihood (exact or
/// FITC) with NLopt's L-BFGS under box bounds, from the given start and from
/// `restarts` further starts drawn uniformly (seeded) inside the start box;
/// the best converged run wins. Inducing-input selection for FITC.
#include <Eigen/Core>
#include <cstdint>
#include <string>

#include "graspml/gp/gp.hpp"

namespace graspml::gp {

struct OptimizeOptions {
  int restarts = 3;             ///< random restarts after the first run
  int max_evaluations = 200;    ///< per run
  double ftol_rel = 1e-9;       ///< NLopt stopping tolerances
  double xtol_rel = 1e-7;
  std::uint64_t seed = 1;
  Eigen::VectorXd lower, upper;           ///< bounds on θ (empty: default_bounds)
  Eigen::VectorXd start_lower, start_upper;  ///< box for the random starts (empty: derived)
};

struct OptimizeReport {
  double lml = 0;               ///< best log marginal likelihood
  int evaluations = 0;          ///< over all runs
  int runs_converged = 0;       ///< runs that stopped on a tolerance
  int runs_failed = 0;          ///< runs stopped by a numerical failure
  int best_run = -1;
  bool converged = false;       ///< the best run stopped on a tolerance, not the evaluation limit
  std::string stop_reason;      ///< NLopt's result of the best run
};

/// Default bounds for inputs scaled to about [-1, 1] and targets of unit
/// scale: log length-scales and log sf in [-5, 5], log σ_n in [ln 1e-4, ln 2],
/// mean in [min y - 2·range, max y + 2·range].
void default_bounds(const GaussianProcess& gp, const Eigen::VectorXd& y, Eigen::VectorXd& lower,
                    Eigen::VectorXd& upper);

/// Optimise gp's hyperparameters in place (its current θ is the first start).
/// DataError naming `what` if every run fails or gives a non-finite result.
OptimizeReport optimize_hyperparameters(GaussianProcess& gp, const Eigen::MatrixXd& X, const Eigen::VectorXd& y,
                                        const Eigen::MatrixXd& U, const OptimizeOptions& opt,
                                        const std::string& what);

/// m inducing inputs chosen among the distinct rows of X: "random" (a seeded
/// subset) or "kmeans" (Lloyd's algorithm from a seeded k-means++ start, 30
/// iterations, centres snapped to no data). DataError naming `what` if X has
/// fewer than m distinct rows.
Eigen::MatrixXd select_inducing(const Eigen::MatrixXd& X, int m, const std::string& method, std::uint64_t seed,
                                const std::string& what);

}  // namespace graspml::gp
