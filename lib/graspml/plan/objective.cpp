#include "graspml/plan/objective.hpp"

#include <cmath>
#include <memory>

#include "graspml/plan/particles.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/parallel.hpp"

namespace graspml::plan {

Objective parse_objective(const std::string& name) {
  if (name == "stability") return Objective::stability;
  if (name == "information") return Objective::information;
  throw UsageError("unknown objective '" + name + "' (expected stability or information)");
}

std::string to_string(Objective o) { return o == Objective::stability ? "stability" : "information"; }

double marginal_stability(const ObjectModel& model, const Pose& g, const PoseMatrix& particles) {
  Eigen::VectorXd s;
  model.predict_stability(g, particles, s);
  return s.mean();
}

BatchObjective stability_objective(const ObjectModel& model, const PoseMatrix& particles, int threads) {
  return [&model, &particles, threads](const Eigen::MatrixXd& G) {
    Eigen::VectorXd out(G.rows());
    util::parallel_for(
        static_cast<std::size_t>(G.rows()),
        [&](std::size_t r) {
          const Pose g = G.row(static_cast<Eigen::Index>(r)).transpose();
          out[static_cast<Eigen::Index>(r)] = marginal_stability(model, g, particles);
        },
        threads);
    return out;
  };
}

BatchObjective information_objective(const ObjectModel& model, const PoseMatrix& particles,
                                     const InformationOptions& opt, util::Rng& rng, int threads) {
  const Eigen::Index n = particles.rows();
  const Eigen::Index ns = std::min<Eigen::Index>(n, std::max(1, opt.particles));
  const int K = std::max(1, opt.samples);
  const int m = model.measurement_dim();
  // The subset: ns particles chosen without replacement (a shuffled prefix).
  std::vector<Eigen::Index> order(static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) order[static_cast<std::size_t>(i)] = i;
  rng.shuffle(order);
  auto subset = std::make_shared<PoseMatrix>(ns, 3);
  for (Eigen::Index i = 0; i < ns; ++i) subset->row(i) = particles.row(order[static_cast<std::size_t>(i)]);
  auto source = std::make_shared<std::vector<Eigen::Index>>(K);
  auto noise = std::make_shared<Eigen::MatrixXd>(K, m);
  for (int k = 0; k < K; ++k) {
    (*source)[static_cast<std::size_t>(k)] = static_cast<Eigen::Index>(rng.below(static_cast<std::uint64_t>(ns)));
    for (int c = 0; c < m; ++c) (*noise)(k, c) = rng.normal();
  }
  const Eigen::VectorXd sigma = model.measurement_sigma();
  return [&model, subset, source, noise, sigma, K, m, threads](const Eigen::MatrixXd& G) {
    Eigen::VectorXd out(G.rows());
    util::parallel_for(
        static_cast<std::size_t>(G.rows()),
        [&](std::size_t r) {
          const Pose g = G.row(static_cast<Eigen::Index>(r)).transpose();
          Eigen::MatrixXd mean, var;
          model.predict_measurements(g, *subset, mean, var);
          double h_sum = 0.0;
          Eigen::VectorXd t(m);
          for (int k = 0; k < K; ++k) {
            const Eigen::Index src = (*source)[static_cast<std::size_t>(k)];
            for (int c = 0; c < m; ++c)
              t[c] = mean(src, c) + std::sqrt(sigma[c] * sigma[c] + var(src, c)) * (*noise)(k, c);
            const Eigen::VectorXd w = normalise_log_weights(measurement_log_likelihood(t, mean, var, sigma));
            double h = 0.0;
            for (Eigen::Index i = 0; i < w.size(); ++i)
              if (w[i] > 0.0) h -= w[i] * std::log(w[i]);
            h_sum += h;
          }
          out[static_cast<Eigen::Index>(r)] = -h_sum / K;
        },
        threads);
    return out;
  };
}

}  // namespace graspml::plan
