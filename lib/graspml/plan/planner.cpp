#include "graspml/plan/planner.hpp"

#include <chrono>
#include <cmath>
#include <set>
#include <sstream>

#include "graspml/plan/particles.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"

namespace graspml::plan {
namespace {
using nlohmann::json;

// Strict reading of one config object: every key must be known, every value of
// the right type and range, and the message names the key path.
class Reader {
 public:
  Reader(const json& j, std::string where, std::string path, std::set<std::string> keys)
      : j_(j), where_(std::move(where)), path_(std::move(path)) {
    if (!j_.is_object()) fail(path_.empty() ? "planner" : path_, "must be a JSON object");
    std::vector<std::string> known(keys.begin(), keys.end());
    for (auto it = j_.begin(); it != j_.end(); ++it)
      if (!keys.count(it.key())) {
        const std::string hint = util::did_you_mean(it.key(), known);
        fail(name(it.key()), "unknown key" + (hint.empty() ? std::string() : " (did you mean '" + hint + "'?)"));
      }
  }
  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw UsageError(where_ + ": '" + key + "' " + what);
  }
  std::string name(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  bool has(const char* key) const { return j_.contains(key); }
  const json& at(const char* key) const { return j_.at(key); }

  double number(const char* key, double v, double lo, double hi, bool open_lo = false) const {
    if (!has(key)) return v;
    const auto& x = j_[key];
    if (!x.is_number()) fail(name(key), "must be a number");
    const double d = x.get<double>();
    if (!std::isfinite(d) || d < lo || d > hi || (open_lo && d == lo))
      fail(name(key), "must be in " + std::string(open_lo ? "(" : "[") + fmt(lo) + ", " + fmt(hi) + "], got " + fmt(d));
    return d;
  }
  long integer(const char* key, long v, long lo, long hi) const {
    if (!has(key)) return v;
    const auto& x = j_[key];
    if (!x.is_number_integer()) fail(name(key), "must be an integer");
    const long d = x.get<long>();
    if (d < lo || d > hi) fail(name(key), "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    return d;
  }
  bool boolean(const char* key, bool v) const {
    if (!has(key)) return v;
    if (!j_[key].is_boolean()) fail(name(key), "must be true or false");
    return j_[key].get<bool>();
  }
  std::string text(const char* key, const std::string& v) const {
    if (!has(key)) return v;
    if (!j_[key].is_string()) fail(name(key), "must be a string");
    return j_[key].get<std::string>();
  }
  enum Sign { any, non_negative, positive };
  Pose pose(const char* key, const Pose& v, Sign sign) const {
    if (!has(key)) return v;
    const auto& x = j_[key];
    if (!x.is_array() || x.size() != 3) fail(name(key), "must be an array of 3 numbers (x, y, theta)");
    Pose p;
    for (int k = 0; k < 3; ++k) {
      if (!x[k].is_number()) fail(name(key), "must be an array of 3 numbers (x, y, theta)");
      p[k] = x[k].get<double>();
      if (!std::isfinite(p[k]) || (sign == positive && !(p[k] > 0)) || (sign == non_negative && p[k] < 0))
        fail(name(key), sign == positive ? "must hold 3 positive numbers"
                                         : sign == non_negative ? "must hold 3 non-negative numbers"
                                                                : "must hold 3 finite numbers");
    }
    return p;
  }
  static std::string fmt(double d) {
    std::ostringstream s;
    s << d;
    return s.str();
  }

 private:
  const json& j_;
  std::string where_, path_;
};

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

InferenceMethod parse_inference(const std::string& name) {
  if (name == "particle_filter" || name == "pf") return InferenceMethod::particle_filter;
  if (name == "metropolis") return InferenceMethod::metropolis;
  throw UsageError("unknown inference method '" + name + "' (expected particle_filter or metropolis)");
}
OptimizerMethod parse_optimizer(const std::string& name) {
  if (name == "pso") return OptimizerMethod::pso;
  if (name == "particles") return OptimizerMethod::particles;
  throw UsageError("unknown optimizer '" + name + "' (expected pso or particles)");
}
std::string to_string(InferenceMethod m) { return m == InferenceMethod::metropolis ? "metropolis" : "particle_filter"; }
std::string to_string(OptimizerMethod m) { return m == OptimizerMethod::pso ? "pso" : "particles"; }

PlannerConfig PlannerConfig::from_json(const json& j, const std::string& where) {
  PlannerConfig c;
  Reader r(j, where, "planner",
           {"particles", "max_grasps", "threshold", "init_mean", "init_sigma", "inference", "metropolis",
            "particle_filter", "optimizer", "pso", "particle_search", "search_sigmas", "search_margin", "objective",
            "information", "probe_stability_choice"});
  c.particles = static_cast<std::size_t>(r.integer("particles", 1000, 2, 10'000'000));
  c.max_grasps = static_cast<int>(r.integer("max_grasps", 4, 1, 1000));
  c.threshold = r.number("threshold", 0.5, 0.0, 1e300);
  c.prior.mean = r.pose("init_mean", Pose::Zero(), Reader::any);
  c.prior.sigma = r.pose("init_sigma", c.prior.sigma, Reader::positive);
  c.inference = parse_inference(r.text("inference", "metropolis"));
  c.optimizer = parse_optimizer(r.text("optimizer", "pso"));
  c.objective = parse_objective(r.text("objective", "stability"));
  c.search_sigmas = r.number("search_sigmas", 3.0, 0.0, 1e6, true);
  c.search_margin = r.pose("search_margin", c.search_margin, Reader::non_negative);
  c.probe_stability_choice = r.boolean("probe_stability_choice", false);
  if (r.has("metropolis")) {
    Reader m(r.at("metropolis"), where, "planner.metropolis",
             {"iterations", "proposal_scale", "min_sigma_fraction", "include_prior", "resample", "stages"});
    c.metropolis.iterations = static_cast<int>(m.integer("iterations", 50, 0, 1'000'000));
    c.metropolis.proposal_scale = m.number("proposal_scale", 0.5, 0.0, 1e6);
    c.metropolis.min_sigma_fraction = m.number("min_sigma_fraction", 0.01, 0.0, 1e6);
    c.metropolis.include_prior = m.boolean("include_prior", true);
    c.metropolis.resample = m.boolean("resample", false);
    c.metropolis.stages = static_cast<int>(m.integer("stages", 5, 1, 1000));
    if (!(c.metropolis.proposal_scale > 0 || c.metropolis.min_sigma_fraction > 0))
      m.fail("planner.metropolis", "needs proposal_scale > 0 or min_sigma_fraction > 0");
  }
  double pf_fraction = 0.05;
  if (r.has("particle_filter")) {
    Reader p(r.at("particle_filter"), where, "planner.particle_filter", {"iterations", "proposal_sigma_fraction"});
    c.particle_filter.iterations = static_cast<int>(p.integer("iterations", 10, 1, 100000));
    pf_fraction = p.number("proposal_sigma_fraction", pf_fraction, 0.0, 1e6);
  }
  c.particle_filter.proposal_sigma = pf_fraction * c.prior.sigma;
  if (r.has("pso")) {
    Reader p(r.at("pso"), where, "planner.pso",
             {"particles", "iterations", "inertia", "cognitive", "social", "max_velocity_fraction"});
    c.pso.particles = static_cast<int>(p.integer("particles", 40, 1, 1'000'000));
    c.pso.iterations = static_cast<int>(p.integer("iterations", 20, 1, 1'000'000));
    c.pso.inertia = p.number("inertia", c.pso.inertia, 0.0, 2.0);
    c.pso.cognitive = p.number("cognitive", c.pso.cognitive, 0.0, 10.0);
    c.pso.social = p.number("social", c.pso.social, 0.0, 10.0);
    c.pso.max_velocity_fraction = p.number("max_velocity_fraction", c.pso.max_velocity_fraction, 0.0, 10.0, true);
  }
  if (r.has("particle_search")) {
    Reader p(r.at("particle_search"), where, "planner.particle_search",
             {"particles", "iterations", "init_cov_scale", "proposal_cov_fraction"});
    c.particle_search.particles = static_cast<int>(p.integer("particles", 100, 1, 1'000'000));
    c.particle_search.iterations = static_cast<int>(p.integer("iterations", 20, 1, 1'000'000));
    c.particle_search.init_cov_scale = p.number("init_cov_scale", 5.0, 0.0, 1e6, true);
    c.particle_search.proposal_cov_fraction = p.number("proposal_cov_fraction", 0.2, 0.0, 1e6, true);
  }
  if (r.has("information")) {
    Reader p(r.at("information"), where, "planner.information", {"particles", "samples"});
    c.information.particles = static_cast<int>(p.integer("particles", 200, 2, 10'000'000));
    c.information.samples = static_cast<int>(p.integer("samples", 16, 1, 1'000'000));
  }
  return c;
}

Planner::Planner(const ObjectModel& model, PlannerConfig config, int threads)
    : model_(model), cfg_(std::move(config)), threads_(threads) {}

PoseMatrix Planner::initial_particles(util::Rng& rng) const {
  return sample_gaussian(cfg_.particles, cfg_.prior.mean, cfg_.prior.sigma, rng);
}

OptimResult Planner::plan(const PoseMatrix& particles, Objective objective, util::Rng& rng) const {
  BatchObjective f = objective == Objective::stability
                         ? stability_objective(model_, particles, threads_)
                         : information_objective(model_, particles, cfg_.information, rng, threads_);
  const Pose mean = particle_mean(particles);
  if (cfg_.optimizer == OptimizerMethod::pso) {
    const Pose half = cfg_.search_sigmas * particle_std(particles) + cfg_.search_margin;
    return pso_maximize(f, mean - half, mean + half, cfg_.pso, rng, mean);
  }
  const Eigen::Matrix3d init_cov = cfg_.prior.sigma.array().square().matrix().asDiagonal();
  return particle_search_maximize(f, mean, particle_cov(particles), init_cov, cfg_.particle_search, rng);
}

InferenceStats Planner::update(const std::vector<Observation>& history, PoseMatrix& particles,
                               util::Rng& rng) const {
  if (history.empty()) return {};
  if (cfg_.inference == InferenceMethod::particle_filter)
    return particle_filter_update(model_, history.back(), particles, cfg_.particle_filter, rng, threads_);
  return metropolis_update(model_, history, cfg_.prior, particles, cfg_.metropolis, rng, threads_);
}

EpisodeResult Planner::run(World& world, std::uint64_t seed, const GraspCallback& on_grasp) const {
  EpisodeResult res;
  util::Rng init_rng = util::Rng::stream(seed, 0);
  PoseMatrix O = initial_particles(init_rng);
  res.initial = O;
  std::vector<Observation> history;
  for (int q = 1; q <= cfg_.max_grasps; ++q) {
    GraspRecord rec;
    rec.index = q;
    // Independent streams per grasp and per stage keep a run reproducible
    // whatever each stage consumes.
    util::Rng plan_rng = util::Rng::stream(seed, 3 * static_cast<std::uint64_t>(q) + 1);
    util::Rng update_rng = util::Rng::stream(seed, 3 * static_cast<std::uint64_t>(q) + 2);
    util::Rng probe_rng = util::Rng::stream(seed, 3 * static_cast<std::uint64_t>(q) + 3);
    auto t0 = std::chrono::steady_clock::now();
    const OptimResult best = plan(O, cfg_.objective, plan_rng);  // line 4
    rec.grasp = best.best;                                        // line 5
    rec.objective_value = best.value;
    rec.planned_stability = cfg_.objective == Objective::stability ? best.value : marginal_stability(model_, rec.grasp, O);
    if (cfg_.probe_stability_choice) {
      if (cfg_.objective == Objective::stability) {
        rec.stability_choice_stable = world.probe_stable(rec.grasp);
      } else {
        const OptimResult s = plan(O, Objective::stability, probe_rng);
        rec.stability_choice_stable = world.probe_stable(s.best);
      }
    }
    rec.plan_seconds = seconds_since(t0);
    rec.outcome = world.execute(rec.grasp);  // lines 6-7
    if (rec.outcome.measurement.size() != model_.measurement_dim())
      throw DataError(world.describe(), "the world returned " + std::to_string(rec.outcome.measurement.size()) +
                                            " measurements, the object model expects " +
                                            std::to_string(model_.measurement_dim()));
    history.push_back({rec.grasp, rec.outcome.measurement});
    t0 = std::chrono::steady_clock::now();
    rec.inference = update(history, O, update_rng);  // line 8
    rec.update_seconds = seconds_since(t0);
    rec.posterior_stability = marginal_stability(model_, rec.grasp, O);  // lines 9-10
    rec.mean = particle_mean(O);
    rec.std = particle_std(O);
    rec.particles = O;
    res.grasps.push_back(rec);
    if (on_grasp) on_grasp(res.grasps.back());
    if (rec.posterior_stability > cfg_.threshold) {  // lines 11-13
      res.reached_threshold = true;
      break;
    }
  }
  return res;
}

}  // namespace graspml::plan
