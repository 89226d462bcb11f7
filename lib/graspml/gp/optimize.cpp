#include "graspml/gp/optimize.hpp"

#include <nlopt.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <vector>

#include "graspml/util/error.hpp"
#include "graspml/util/rng.hpp"

namespace graspml::gp {

using Eigen::MatrixXd;
using Eigen::VectorXd;

void default_bounds(const GaussianProcess& gp, const VectorXd& y, VectorXd& lower, VectorXd& upper) {
  const int k = gp.hyperparameter_count();
  lower = VectorXd::Constant(k, -5.0);
  upper = VectorXd::Constant(k, 5.0);
  lower(k - 2) = std::log(1e-4);
  upper(k - 2) = std::log(2.0);
  const double lo = y.minCoeff(), hi = y.maxCoeff(), range = std::max(hi - lo, 1e-12);
  lower(k - 1) = lo - 2.0 * range;
  upper(k - 1) = hi + 2.0 * range;
}

namespace {

struct Objective {
  const GaussianProcess* proto;
  const MatrixXd* X;
  const VectorXd* y;
  const MatrixXd* U;
  std::string what;
  int evaluations = 0;
  bool failed = false;
  std::string failure;
};

double nlopt_objective(unsigned n, const double* x, double* grad, void* data) {
  auto* o = static_cast<Objective*>(data);
  ++o->evaluations;
  GaussianProcess gp(*o->proto);
  gp.set_hyperparameters(Eigen::Map<const VectorXd>(x, n));
  VectorXd g;
  double lml;
  try {
    lml = gp.log_marginal_likelihood(*o->X, *o->y, *o->U, grad ? &g : nullptr,
                                     o->what + ", optimiser evaluation " + std::to_string(o->evaluations));
  } catch (const DataError& e) {
    o->failed = true;
    o->failure = e.what();
    lml = -std::numeric_limits<double>::infinity();
  }
  if (!std::isfinite(lml) || (grad && !g.allFinite())) {
    if (!o->failed) o->failure = o->what + ": non-finite log marginal likelihood or gradient";
    o->failed = true;
    return HUGE_VAL;  // with forced stop below; NLopt minimises -lml
  }
  if (grad)
    for (unsigned i = 0; i < n; ++i) grad[i] = -g(i);
  return -lml;
}

std::string result_name(nlopt_result r) {
  switch (r) {
    case NLOPT_SUCCESS: return "success";
    case NLOPT_STOPVAL_REACHED: return "stopval reached";
    case NLOPT_FTOL_REACHED: return "ftol reached";
    case NLOPT_XTOL_REACHED: return "xtol reached";
    case NLOPT_MAXEVAL_REACHED: return "evaluation limit reached";
    case NLOPT_MAXTIME_REACHED: return "time limit reached";
    case NLOPT_FAILURE: return "failure";
    case NLOPT_INVALID_ARGS: return "invalid arguments";
    case NLOPT_OUT_OF_MEMORY: return "out of memory";
    case NLOPT_ROUNDOFF_LIMITED: return "roundoff limited";
    case NLOPT_FORCED_STOP: return "forced stop (numerical failure)";
    default: break;
  }
  return "unknown";
}

}  // namespace

OptimizeReport optimize_hyperparameters(GaussianProcess& gp, const MatrixXd& X, const VectorXd& y, const MatrixXd& U,
                                        const OptimizeOptions& opt, const std::string& what) {
  const int k = gp.hyperparameter_count();
  VectorXd lo = opt.lower, hi = opt.upper;
  if (lo.size() == 0 || hi.size() == 0) default_bounds(gp, y, lo, hi);
  if (lo.size() != k || hi.size() != k) throw UsageError(what + ": hyperparameter bounds have the wrong length");
  VectorXd slo = opt.start_lower, shi = opt.start_upper;
  if (slo.size() != k || shi.size() != k) {
    // random starts in the middle of the box: extreme length-scales are rarely a good start
    slo = 0.6 * lo + 0.4 * hi;
    shi = 0.4 * lo + 0.6 * hi;
  }
  util::Rng rng(opt.seed);
  OptimizeReport rep;
  double best = -std::numeric_limits<double>::infinity();
  VectorXd best_theta = gp.hyperparameters();
  std::string first_failure;
  for (int run = 0; run <= opt.restarts; ++run) {
    VectorXd x0 = run == 0 ? gp.hyperparameters() : VectorXd(k);
    if (run > 0)
      for (int i = 0; i < k; ++i) x0(i) = rng.uniform(slo(i), shi(i));
    x0 = x0.cwiseMax(lo).cwiseMin(hi);
    Objective obj{&gp, &X, &y, &U, what + " (run " + std::to_string(run) + ")"};
    nlopt_opt o = nlopt_create(NLOPT_LD_LBFGS, static_cast<unsigned>(k));
    nlopt_set_lower_bounds(o, lo.data());
    nlopt_set_upper_bounds(o, hi.data());
    nlopt_set_min_objective(o, nlopt_objective, &obj);
    nlopt_set_maxeval(o, opt.max_evaluations);
    nlopt_set_ftol_rel(o, opt.ftol_rel);
    nlopt_set_xtol_rel(o, opt.xtol_rel);
    nlopt_set_stopval(o, -HUGE_VAL);
    double fmin = HUGE_VAL;
    std::vector<double> x(x0.data(), x0.data() + k);
    nlopt_result r = nlopt_optimize(o, x.data(), &fmin);
    nlopt_destroy(o);
    rep.evaluations += obj.evaluations;
    const bool stopped_on_tol = r == NLOPT_SUCCESS || r == NLOPT_FTOL_REACHED || r == NLOPT_XTOL_REACHED ||
                                r == NLOPT_ROUNDOFF_LIMITED;
    // A run is usable if it ended at a finite value; a numerical failure at
    // some trial point (NLopt then returns its best point so far) still is.
    const bool usable = std::isfinite(fmin) && r != NLOPT_INVALID_ARGS && r != NLOPT_OUT_OF_MEMORY;
    if (obj.failed && first_failure.empty()) first_failure = obj.failure;
    if (!usable) {
      ++rep.runs_failed;
      continue;
    }
    if (stopped_on_tol) ++rep.runs_converged;
    if (-fmin > best) {
      best = -fmin;
      best_theta = Eigen::Map<VectorXd>(x.data(), k);
      rep.best_run = run;
      rep.converged = stopped_on_tol || r == NLOPT_MAXEVAL_REACHED ? stopped_on_tol : false;
      rep.stop_reason = result_name(r);
    }
  }
  if (rep.best_run < 0)
    throw DataError("", what + ": hyperparameter optimisation failed in every run (" +
                            std::to_string(opt.restarts + 1) + " runs)" +
                            (first_failure.empty() ? "" : "; first failure: " + first_failure));
  gp.set_hyperparameters(best_theta);
  rep.lml = best;
  return rep;
}

MatrixXd select_inducing(const MatrixXd& X, int m, const std::string& method, std::uint64_t seed,
                         const std::string& what) {
  if (m <= 0) throw UsageError(what + ": the number of inducing inputs must be positive");
  // distinct rows (exact comparison: the periodic θ mapping makes θ = ±π equal)
  std::map<std::vector<double>, Eigen::Index> seen;
  std::vector<Eigen::Index> distinct;
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    std::vector<double> key(X.row(i).data(), X.row(i).data() + 0);
    key.resize(static_cast<std::size_t>(X.cols()));
    for (Eigen::Index c = 0; c < X.cols(); ++c) key[static_cast<std::size_t>(c)] = X(i, c);
    if (seen.emplace(key, i).second) distinct.push_back(i);
  }
  if (static_cast<Eigen::Index>(distinct.size()) < m)
    throw DataError("", what + ", inducing-input selection: " + std::to_string(m) + " inducing inputs requested but the data have only " +
                            std::to_string(distinct.size()) + " distinct inputs");
  util::Rng rng(seed);
  if (method == "random") {
    rng.shuffle(distinct);
    std::vector<Eigen::Index> pick(distinct.begin(), distinct.begin() + m);
    std::sort(pick.begin(), pick.end());
    MatrixXd U(m, X.cols());
    for (int i = 0; i < m; ++i) U.row(i) = X.row(pick[static_cast<std::size_t>(i)]);
    return U;
  }
  if (method != "kmeans") throw UsageError("unknown inducing-input method '" + method + "' (expected random or kmeans)");
  // k-means++ seeding over the distinct rows, then Lloyd iterations.
  const Eigen::Index nd = static_cast<Eigen::Index>(distinct.size());
  MatrixXd D(nd, X.cols());
  for (Eigen::Index i = 0; i < nd; ++i) D.row(i) = X.row(distinct[static_cast<std::size_t>(i)]);
  MatrixXd C(m, X.cols());
  C.row(0) = D.row(static_cast<Eigen::Index>(rng.below(static_cast<std::uint64_t>(nd))));
  VectorXd d2 = (D.rowwise() - C.row(0)).rowwise().squaredNorm();
  for (int c = 1; c < m; ++c) {
    const double total = d2.sum();
    Eigen::Index pick = 0;
    if (total > 0) {
      double u = rng.uniform() * total;
      for (pick = 0; pick < nd - 1; ++pick) {
        u -= d2(pick);
        if (u < 0) break;
      }
    }
    C.row(c) = D.row(pick);
    d2 = d2.cwiseMin((D.rowwise() - C.row(c)).rowwise().squaredNorm());
  }
  std::vector<int> assign(static_cast<std::size_t>(nd), -1);
  for (int it = 0; it < 30; ++it) {
    bool changed = false;
    for (Eigen::Index i = 0; i < nd; ++i) {
      Eigen::Index best;
      (C.rowwise() - D.row(i)).rowwise().squaredNorm().minCoeff(&best);
      if (assign[static_cast<std::size_t>(i)] != best) changed = true, assign[static_cast<std::size_t>(i)] = static_cast<int>(best);
    }
    MatrixXd S = MatrixXd::Zero(m, X.cols());
    VectorXd cnt = VectorXd::Zero(m);
    for (Eigen::Index i = 0; i < nd; ++i) S.row(assign[static_cast<std::size_t>(i)]) += D.row(i), cnt(assign[static_cast<std::size_t>(i)]) += 1;
    for (int c = 0; c < m; ++c)
      if (cnt(c) > 0) C.row(c) = S.row(c) / cnt(c);  // an empty cluster keeps its centre
    if (!changed) break;
  }
  return C;
}

}  // namespace graspml::gp
