#include "graspml/plan/inference.hpp"

#include <algorithm>
#include <cmath>

#include "graspml/plan/particles.hpp"
#include "graspml/util/parallel.hpp"

namespace graspml::plan {

Eigen::VectorXd evaluate_rows(const LogDensity& f, const PoseMatrix& poses, int threads) {
  const Eigen::Index n = poses.rows();
  const unsigned t = util::thread_count(threads);
  if (t <= 1 || n < 64) return f(poses);
  // A few blocks per thread balance the load; block boundaries depend only on
  // n and t, and each row's value only on the row, so the result is exact.
  const Eigen::Index blocks = std::min<Eigen::Index>(n, static_cast<Eigen::Index>(4 * t));
  const Eigen::Index size = (n + blocks - 1) / blocks;
  Eigen::VectorXd out(n);
  util::parallel_for(
      static_cast<std::size_t>(blocks),
      [&](std::size_t b) {
        const Eigen::Index lo = static_cast<Eigen::Index>(b) * size;
        const Eigen::Index len = std::min(size, n - lo);
        if (len <= 0) return;
        PoseMatrix block = poses.middleRows(lo, len);
        out.segment(lo, len) = f(block);
      },
      static_cast<int>(t));
  return out;
}

Eigen::VectorXd history_log_likelihood(const ObjectModel& model, const std::vector<Observation>& history,
                                       const PoseMatrix& poses, int threads) {
  const Eigen::VectorXd sigma = model.measurement_sigma();
  LogDensity f = [&](const PoseMatrix& p) {
    Eigen::VectorXd ll = Eigen::VectorXd::Zero(p.rows());
    Eigen::MatrixXd mean, var;
    for (const auto& obs : history) {
      model.predict_measurements(obs.grasp, p, mean, var);
      ll += measurement_log_likelihood(obs.measurement, mean, var, sigma);
    }
    return ll;
  };
  return evaluate_rows(f, poses, threads);
}

InferenceStats particle_filter(const LogDensity& loglik, PoseMatrix& particles, const ParticleFilterOptions& opt,
                               util::Rng& rng, int threads) {
  InferenceStats st;
  st.min_ess = static_cast<double>(particles.rows());
  const int passes = std::max(1, opt.iterations);
  const auto n = static_cast<std::size_t>(particles.rows());
  for (int it = 0; it < passes; ++it) {
    // Weigh: w ∝ P(T_i|T*)^(1/passes) (Algorithm 5.4, line 7).
    const Eigen::VectorXd ll = evaluate_rows(loglik, particles, threads);
    const Eigen::VectorXd w = normalise_log_weights(ll / static_cast<double>(passes));
    st.min_ess = std::min(st.min_ess, effective_sample_size(w));
    // Importance filtering (line 8): systematic resampling.
    const auto idx = systematic_resample(w, n, rng);
    PoseMatrix next(particles.rows(), 3);
    for (std::size_t k = 0; k < n; ++k) next.row(static_cast<Eigen::Index>(k)) = particles.row(static_cast<Eigen::Index>(idx[k]));
    // Proposal distribution (line 9): Gaussian roughening noise, which keeps
    // duplicated particles from staying identical.
    for (Eigen::Index i = 0; i < next.rows(); ++i)
      for (int k = 0; k < 3; ++k) next(i, k) += rng.normal(0.0, opt.proposal_sigma[k]);
    particles = std::move(next);
  }
  return st;
}

InferenceStats particle_filter_update(const ObjectModel& model, const Observation& newest, PoseMatrix& particles,
                                      const ParticleFilterOptions& opt, util::Rng& rng, int threads) {
  const std::vector<Observation> one{newest};
  // history_log_likelihood already splits the work over threads; the filter
  // calls it on whole sets, so evaluate_rows below runs it on one thread.
  LogDensity f = [&](const PoseMatrix& p) { return history_log_likelihood(model, one, p, 1); };
  return particle_filter(f, particles, opt, rng, threads);
}

InferenceStats metropolis(const LogDensity& log_target, PoseMatrix& particles, const Pose& proposal_sigma,
                          int iterations, util::Rng& rng, int threads) {
  InferenceStats st;
  const Eigen::Index n = particles.rows();
  if (n == 0 || iterations <= 0) return st;
  Eigen::VectorXd cur = evaluate_rows(log_target, particles, threads);
  PoseMatrix prop(n, 3);
  Eigen::VectorXd u(n);
  std::size_t accepted = 0;
  for (int it = 0; it < iterations; ++it) {
    // Line 2: a proposal O_i^new = O_i + N(0, Σ) for every chain.
    for (Eigen::Index i = 0; i < n; ++i) {
      for (int k = 0; k < 3; ++k) prop(i, k) = particles(i, k) + rng.normal(0.0, proposal_sigma[k]);
      u[i] = rng.uniform();
    }
    const Eigen::VectorXd lp = evaluate_rows(log_target, prop, threads);
    for (Eigen::Index i = 0; i < n; ++i) {
      // Line 8. The printed Algorithm 5.5 has α = min[1, P(T_i|T*) / P(T_i^new|T*)],
      // i.e. old over new, which would favour moves to LESS likely poses and
      // drive the chains away from the posterior. The Metropolis rule is
      // α = min[1, P(T_i^new|T*) / P(T_i|T*)] (new over old), used here, in logs.
      const double log_alpha = lp[i] - cur[i];
      if (std::isfinite(lp[i]) && (log_alpha >= 0.0 || std::log(u[i]) < log_alpha)) {
        particles.row(i) = prop.row(i);
        cur[i] = lp[i];
        ++accepted;
      }
    }
  }
  st.acceptance = static_cast<double>(accepted) / static_cast<double>(n * iterations);
  return st;
}

InferenceStats metropolis_update(const ObjectModel& model, const std::vector<Observation>& history, const Prior& prior,
                                 PoseMatrix& particles, const MetropolisOptions& opt, util::Rng& rng, int threads) {
  auto proposal_sigma = [&]() {
    const Pose spread = particle_std(particles);
    Pose sigma;
    for (int k = 0; k < 3; ++k)
      sigma[k] = std::max(opt.proposal_scale * spread[k], opt.min_sigma_fraction * prior.sigma[k]);
    return sigma;
  };
  const bool with_prior = opt.include_prior;
  if (!opt.resample || history.empty()) {
    LogDensity target = [&](const PoseMatrix& p) {
      Eigen::VectorXd lt = history_log_likelihood(model, history, p, 1);
      if (with_prior) lt += gaussian_log_density(p, prior.mean, prior.sigma);
      return lt;
    };
    return metropolis(target, particles, proposal_sigma(), opt.iterations, rng, threads);
  }
  // Tempered resample-move: see MetropolisOptions::resample.
  const std::vector<Observation> earlier(history.begin(), history.end() - 1);
  const std::vector<Observation> newest{history.back()};
  const int stages = std::max(1, opt.stages);
  InferenceStats total;
  double accepted = 0.0;
  int done = 0;
  for (int k = 1; k <= stages; ++k) {
    const Eigen::VectorXd ll_new = history_log_likelihood(model, newest, particles, threads);
    const Eigen::VectorXd w = normalise_log_weights(ll_new / static_cast<double>(stages));
    const auto idx = systematic_resample(w, static_cast<std::size_t>(particles.rows()), rng);
    PoseMatrix next(particles.rows(), 3);
    for (std::size_t r = 0; r < idx.size(); ++r)
      next.row(static_cast<Eigen::Index>(r)) = particles.row(static_cast<Eigen::Index>(idx[r]));
    particles = std::move(next);
    const double beta = static_cast<double>(k) / stages;
    LogDensity target = [&](const PoseMatrix& p) {
      Eigen::VectorXd lt = beta * history_log_likelihood(model, newest, p, 1);
      if (!earlier.empty()) lt += history_log_likelihood(model, earlier, p, 1);
      if (with_prior) lt += gaussian_log_density(p, prior.mean, prior.sigma);
      return lt;
    };
    // Spread the iterations over the stages (the remainder goes to the last).
    const int iters = k < stages ? opt.iterations / stages : opt.iterations - done;
    const InferenceStats st = metropolis(target, particles, proposal_sigma(), iters, rng, threads);
    accepted += st.acceptance * iters;
    done += iters;
  }
  total.acceptance = done ? accepted / done : 0.0;
  return total;
}

}  // namespace graspml::plan
