// One planning step of Algorithm 5.1 as in thesis 5.3.2: the Metropolis update
// (Algorithm 5.5) of 1000 pose particles, 50 iterations, over the previous
// grasps (4: the last step of a four-grasp experiment), then PSO 40 × 20
// maximising P(S|G) marginalised over the 1000 particles.
//   bench_plan --benchmark_filter=Analytic     (the 2-D model of 5.3.1)
//   bench_plan --benchmark_filter=Gp           (a FITC GP object model, 5.3.2)
// Args: {previous grasps, threads}. Goal: < 1 s per step on 2 cores.
#include <benchmark/benchmark.h>

#include <memory>

#include "graspml/plan/analytic2d.hpp"
#include "graspml/plan/particles.hpp"
#include "graspml/plan/planner.hpp"
#if GRASPML_PLAN_HAS_GP
#include "graspml/gp/object_model.hpp"
#include "graspml/plan/gp_adapter.hpp"
#endif

using namespace graspml;
using namespace graspml::plan;

namespace {

void planning_step(benchmark::State& state, const ObjectModel& model, const Prior& prior, const Pose& truth) {
  const int q = static_cast<int>(state.range(0));
  const int threads = static_cast<int>(state.range(1));
  PlannerConfig cfg;  // 1000 particles, Metropolis 50, PSO 40 × 20 (configs/plan.json defaults)
  cfg.prior = prior;
  cfg.metropolis.resample = true;
  const Planner planner(model, cfg, threads);
  util::Rng rng(1);
  // q previous grasps around the truth with their noise-free measurements.
  std::vector<Observation> history;
  for (int j = 0; j < q; ++j) {
    const Pose g = truth + Pose(0.1 * prior.sigma[0] * j, -0.1 * prior.sigma[1] * j, 0.5 * prior.sigma[2] * (j - 1));
    PoseMatrix o(1, 3);
    o.row(0) = truth.transpose();
    Eigen::MatrixXd mean, var;
    model.predict_measurements(g, o, mean, var);
    history.push_back({g, mean.row(0).transpose()});
  }
  const PoseMatrix start = planner.initial_particles(rng);
  std::size_t evaluations = 0;
  for (auto _ : state) {
    PoseMatrix O = start;
    planner.update(history, O, rng);
    const auto best = planner.plan(O, Objective::stability, rng);
    benchmark::DoNotOptimize(best.value);
    evaluations += best.evaluations;
  }
  // Per step: (1 + 50) × q × 1000 measurement-model and 800 × 1000 stability-model evaluations.
  state.counters["T_evals"] = benchmark::Counter(double(51 * q * 1000 + 1000), benchmark::Counter::kDefaults);
  state.counters["S_evals"] = benchmark::Counter(double(800 * 1000), benchmark::Counter::kDefaults);
}

void BM_PlanningStep_Analytic(benchmark::State& state) {
  static const Analytic2dModel model(Analytic2dParams{});
  planning_step(state, model, Prior{}, Pose(0, -0.3, -15));
}
BENCHMARK(BM_PlanningStep_Analytic)->Args({4, 1})->Args({4, 2})->Unit(benchmark::kMillisecond);

#if GRASPML_PLAN_HAS_GP
// The synthetic 11 × 11 × 25 grid of lib/graspml/gp (x, z in metres, θ in
// radians), FITC with 5 % inducing inputs (151), as in thesis 5.3.2.
const GpObjectModel& gp_model() {
  static const GpObjectModel m = [] {
    gp::ObjectModelOptions opt;
    opt.inference = "fitc";
    opt.inducing_fraction = 0.05;
    opt.restarts = 1;
    opt.max_evaluations = 60;
    return GpObjectModel(gp::ObjectModel::fit(gp::make_synthetic_grid(1), opt), "synthetic");
  }();
  return m;
}

void BM_PlanningStep_Gp(benchmark::State& state) {
  Prior prior;
  prior.mean = Pose(0, 0, 0);
  prior.sigma = Pose(0.03, 0.03, 30);  // thesis 5.3.2: σ_o = (30 mm, 30 mm, 30°)
  planning_step(state, gp_model(), prior, Pose(0.01, -0.02, 20));
}
BENCHMARK(BM_PlanningStep_Gp)->Args({4, 1})->Args({4, 2})->Unit(benchmark::kMillisecond)->Iterations(3);
#endif

}  // namespace

BENCHMARK_MAIN();
