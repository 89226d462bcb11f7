#pragma once
/// plan bench: the experiment of Table 5.1 — for each object, many runs of
/// Algorithm 5.1 from random true poses with a fixed number of grasps, and the
/// fraction of runs whose k-th grasp was stable, with Agresti–Coull intervals;
/// optionally the same runs with the information objective for comparison.
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "graspml/plan/planner.hpp"

namespace graspml::plan {

struct Interval {
  double lo = 0.0, hi = 1.0;
};

/// The Agresti–Coull interval for a binomial proportion (A. Agresti and
/// B. A. Coull, "Approximate is better than 'exact' for interval estimation of
/// binomial proportions", The American Statistician 52(2):119-126, 1998):
/// ñ = n + z², p̃ = (x + z²/2) / ñ, p̃ ± z √(p̃(1 − p̃)/ñ), clipped to [0, 1].
/// z = 1.96 gives 95 %. n = 0 gives [0, 1].
Interval agresti_coull_interval(std::size_t successes, std::size_t n, double z = 1.959963984540054);

struct BenchCell {
  std::size_t successes = 0, trials = 0;
  double fraction() const { return trials ? static_cast<double>(successes) / static_cast<double>(trials) : 0.0; }
  Interval interval() const { return agresti_coull_interval(successes, trials); }
};

struct BenchOptions {
  std::vector<std::string> objects;
  std::vector<Objective> objectives{Objective::stability};
  int runs = 100;
  int grasps = 4;
  std::uint64_t seed = 1;
  int threads = 0;  ///< runs are spread over threads; each run is single-threaded
  Pose true_low{-0.6, -0.6, -12.0}, true_high{0.6, 0.6, 12.0};  ///< uniform true poses
  double outcome_threshold = 0.5;
  /// Where run r's grasps are executed: (object, true pose, seed) → world.
  /// Empty: the object model itself (ModelWorld). A simulated hand makes the
  /// bench the Table 5.1 experiment with the grasps executed in MuJoCo.
  std::function<std::unique_ptr<World>(const std::string&, const Pose&, std::uint64_t)> world;
};

struct BenchSeries {
  std::string object;
  Objective objective = Objective::stability;
  std::vector<BenchCell> executed;          ///< grasp k held (Table 5.1)
  std::vector<BenchCell> stability_choice;  ///< the stability-optimal grasp after k−1 grasps would hold
  std::vector<double> mean_entropy;         ///< mean Gaussian entropy of the posterior after grasp k (nats)
  std::vector<double> mean_abs_theta_error; ///< mean |posterior mean θ − true θ| after grasp k (degrees)
  double seconds_per_step = 0.0;            ///< mean planning + update time per grasp
};

struct BenchResult {
  int runs = 0, grasps = 0;
  std::uint64_t seed = 0;
  std::vector<BenchSeries> series;  ///< objects × objectives
};

using ModelLookup = std::function<std::shared_ptr<const ObjectModel>(const std::string&)>;

/// Run the experiment. The threshold of `base` is ignored (every run makes
/// opt.grasps grasps, as in 5.3.2); the true pose of run r is the same for
/// every object and objective (paired comparison). `progress` is called once
/// per finished run (thread-safe callers only).
BenchResult run_bench(const ModelLookup& models, const PlannerConfig& base, const BenchOptions& opt,
                      const std::function<void()>& progress = {});

/// Table 5.1 layout: rows = grasp 1..k, columns = objects, cells
/// "0.43 [0.34, 0.53]"; one table per objective, then the comparison.
std::string bench_markdown(const BenchResult& r);
std::string bench_csv(const BenchResult& r);
nlohmann::json bench_json(const BenchResult& r);

}  // namespace graspml::plan
