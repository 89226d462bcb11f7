#include "graspml/plan/bench.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <cstdio>
#include <mutex>
#include <sstream>

#include "graspml/plan/particles.hpp"
#include "graspml/util/parallel.hpp"

namespace graspml::plan {

Interval agresti_coull_interval(std::size_t successes, std::size_t n, double z) {
  if (n == 0) return {0.0, 1.0};
  const double z2 = z * z;
  const double nt = static_cast<double>(n) + z2;
  const double pt = (static_cast<double>(successes) + 0.5 * z2) / nt;
  const double h = z * std::sqrt(pt * (1.0 - pt) / nt);
  return {std::max(0.0, pt - h), std::min(1.0, pt + h)};
}

BenchResult run_bench(const ModelLookup& models, const PlannerConfig& base, const BenchOptions& opt,
                      const std::function<void()>& progress) {
  BenchResult res;
  res.runs = opt.runs;
  res.grasps = opt.grasps;
  res.seed = opt.seed;
  PlannerConfig cfg = base;
  cfg.max_grasps = opt.grasps;
  cfg.threshold = std::numeric_limits<double>::infinity();  // never stop early
  cfg.probe_stability_choice = true;
  // True poses, one per run, shared by all objects and objectives.
  std::vector<Pose> truth(static_cast<std::size_t>(opt.runs));
  for (int r = 0; r < opt.runs; ++r) {
    util::Rng rng = util::Rng::stream(opt.seed, static_cast<std::uint64_t>(r));
    for (int k = 0; k < 3; ++k) truth[static_cast<std::size_t>(r)][k] = rng.uniform(opt.true_low[k], opt.true_high[k]);
  }
  std::mutex mu;
  for (const auto& name : opt.objects) {
    const auto model = models(name);
    for (Objective objective : opt.objectives) {
      BenchSeries s;
      s.object = model->name();  // a .gpm path shows as its stem
      s.objective = objective;
      const auto K = static_cast<std::size_t>(opt.grasps);
      s.executed.resize(K);
      s.stability_choice.resize(K);
      s.mean_entropy.assign(K, 0.0);
      s.mean_abs_theta_error.assign(K, 0.0);
      double seconds = 0.0;
      std::size_t steps = 0;
      PlannerConfig c = cfg;
      c.objective = objective;
      const Planner planner(*model, c, 1);
      util::parallel_for(
          static_cast<std::size_t>(opt.runs),
          [&](std::size_t r) {
            std::uint64_t x = opt.seed * 0x9E3779B97F4A7C15ull + r;
            const std::uint64_t run_seed = util::splitmix64(x);
            std::unique_ptr<World> world =
                opt.world ? opt.world(name, truth[r], run_seed ^ 0xA5A5A5A5ull)
                          : std::make_unique<ModelWorld>(model, truth[r], opt.outcome_threshold, run_seed ^ 0xA5A5A5A5ull);
            const EpisodeResult e = planner.run(*world, run_seed);
            std::lock_guard<std::mutex> lock(mu);
            for (std::size_t k = 0; k < e.grasps.size() && k < K; ++k) {
              const auto& g = e.grasps[k];
              s.executed[k].trials++;
              s.executed[k].successes += g.outcome.stable ? 1 : 0;
              s.stability_choice[k].trials++;
              s.stability_choice[k].successes += g.stability_choice_stable.value_or(false) ? 1 : 0;
              s.mean_entropy[k] += gaussian_entropy(g.particles);
              s.mean_abs_theta_error[k] += std::abs(g.mean[2] - truth[r][2]);
              seconds += g.plan_seconds + g.update_seconds;
              ++steps;
            }
            if (progress) progress();
          },
          opt.threads);
      for (std::size_t k = 0; k < K; ++k) {
        const double t = static_cast<double>(std::max<std::size_t>(1, s.executed[k].trials));
        s.mean_entropy[k] /= t;
        s.mean_abs_theta_error[k] /= t;
      }
      s.seconds_per_step = steps ? seconds / static_cast<double>(steps) : 0.0;
      res.series.push_back(std::move(s));
    }
  }
  return res;
}

namespace {
std::string cell_text(const BenchCell& c) {
  const Interval i = c.interval();
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.2f [%.2f, %.2f]", c.fraction(), i.lo, i.hi);
  return buf;
}
}  // namespace

std::string bench_markdown(const BenchResult& r) {
  std::ostringstream o;
  std::vector<Objective> objectives;
  std::vector<std::string> objects;
  for (const auto& s : r.series) {
    if (std::find(objectives.begin(), objectives.end(), s.objective) == objectives.end()) objectives.push_back(s.objective);
    if (std::find(objects.begin(), objects.end(), s.object) == objects.end()) objects.push_back(s.object);
  }
  auto find = [&](const std::string& obj, Objective ob) -> const BenchSeries* {
    for (const auto& s : r.series)
      if (s.object == obj && s.objective == ob) return &s;
    return nullptr;
  };
  for (Objective ob : objectives) {
    o << "Fraction of stable grasps across " << r.runs << " runs, objective " << to_string(ob)
      << " (95% Agresti-Coull intervals; cf. Table 5.1)\n\n| Grasp |";
    for (const auto& obj : objects) o << " " << obj << " |";
    o << "\n|---|";
    for (std::size_t i = 0; i < objects.size(); ++i) o << "---|";
    o << "\n";
    for (int k = 0; k < r.grasps; ++k) {
      o << "| " << (k + 1) << " |";
      for (const auto& obj : objects) o << " " << cell_text(find(obj, ob)->executed[static_cast<std::size_t>(k)]) << " |";
      o << "\n";
    }
    o << "\n";
  }
  if (objectives.size() > 1) {
    o << "Comparison of objectives: would the stability-optimal grasp planned after k-1 grasps hold? "
         "(posterior entropy in nats, |theta error| in degrees)\n\n| Object | Objective |";
    for (int k = 0; k < r.grasps; ++k) o << " grasp " << (k + 1) << " |";
    o << " entropy after " << r.grasps << " | abs theta err after " << r.grasps << " | s/step |\n|---|---|";
    for (int k = 0; k < r.grasps + 3; ++k) o << "---|";
    o << "\n";
    for (const auto& obj : objects)
      for (Objective ob : objectives) {
        const BenchSeries* s = find(obj, ob);
        o << "| " << obj << " | " << to_string(ob) << " |";
        for (int k = 0; k < r.grasps; ++k) o << " " << cell_text(s->stability_choice[static_cast<std::size_t>(k)]) << " |";
        char buf[128];
        std::snprintf(buf, sizeof buf, " %.2f | %.2f | %.3f |", s->mean_entropy.back(), s->mean_abs_theta_error.back(),
                      s->seconds_per_step);
        o << buf << "\n";
      }
    o << "\n";
  }
  return o.str();
}

std::string bench_csv(const BenchResult& r) {
  std::ostringstream o;
  o << "object,objective,grasp,trials,stable,fraction,ci_low,ci_high,choice_stable,choice_fraction,choice_ci_low,"
       "choice_ci_high,mean_entropy,mean_abs_theta_error\n";
  for (const auto& s : r.series)
    for (std::size_t k = 0; k < s.executed.size(); ++k) {
      const auto& e = s.executed[k];
      const auto& c = s.stability_choice[k];
      const Interval ei = e.interval(), ci = c.interval();
      char buf[512];
      std::snprintf(buf, sizeof buf, "%s,%s,%zu,%zu,%zu,%.6g,%.6g,%.6g,%zu,%.6g,%.6g,%.6g,%.6g,%.6g\n", s.object.c_str(),
                    to_string(s.objective).c_str(), k + 1, e.trials, e.successes, e.fraction(), ei.lo, ei.hi,
                    c.successes, c.fraction(), ci.lo, ci.hi, s.mean_entropy[k], s.mean_abs_theta_error[k]);
      o << buf;
    }
  return o.str();
}

nlohmann::json bench_json(const BenchResult& r) {
  nlohmann::json j;
  j["runs"] = r.runs;
  j["grasps"] = r.grasps;
  j["seed"] = r.seed;
  j["series"] = nlohmann::json::array();
  for (const auto& s : r.series) {
    nlohmann::json js;
    js["object"] = s.object;
    js["objective"] = to_string(s.objective);
    js["seconds_per_step"] = s.seconds_per_step;
    for (std::size_t k = 0; k < s.executed.size(); ++k) {
      const Interval ei = s.executed[k].interval(), ci = s.stability_choice[k].interval();
      js["grasps"].push_back({{"grasp", k + 1},
                              {"trials", s.executed[k].trials},
                              {"stable", s.executed[k].successes},
                              {"fraction", s.executed[k].fraction()},
                              {"ci", {ei.lo, ei.hi}},
                              {"stability_choice_stable", s.stability_choice[k].successes},
                              {"stability_choice_fraction", s.stability_choice[k].fraction()},
                              {"stability_choice_ci", {ci.lo, ci.hi}},
                              {"mean_entropy", s.mean_entropy[k]},
                              {"mean_abs_theta_error", s.mean_abs_theta_error[k]}});
    }
    j["series"].push_back(js);
  }
  return j;
}

}  // namespace graspml::plan
