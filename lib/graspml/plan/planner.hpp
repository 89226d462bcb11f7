#pragma once
/// Algorithm 5.1 find_stable_grasp: sample the initial pose particles, then
/// repeat { plan the grasp that maximises the objective under the current
/// particles (Algorithm 5.3 or PSO), execute it in the world, update the
/// particles with all grasps so far (Algorithm 5.4 or 5.5), approximate
/// P(S|G) = (1/n) Σ_i P(S|G, O_i) } until P(S|G) > p or max_grasps grasps.
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>

#include "graspml/plan/inference.hpp"
#include "graspml/plan/object_model.hpp"
#include "graspml/plan/objective.hpp"
#include "graspml/plan/optimize.hpp"
#include "graspml/plan/world.hpp"

namespace graspml::plan {

enum class InferenceMethod { particle_filter, metropolis };
enum class OptimizerMethod { pso, particles };
InferenceMethod parse_inference(const std::string& name);  ///< "particle_filter" | "metropolis"
OptimizerMethod parse_optimizer(const std::string& name);  ///< "pso" | "particles"
std::string to_string(InferenceMethod m);
std::string to_string(OptimizerMethod m);

/// Every parameter of the planner; defaults and documentation in
/// configs/plan.json ("planner" section).
struct PlannerConfig {
  std::size_t particles = 1000;  ///< n, pose particles (5.3.2: 1000)
  int max_grasps = 4;            ///< 5.3.2: four grasps
  double threshold = 0.5;        ///< p of Algorithm 5.1 (5.3.1: 0.5)
  Prior prior;                   ///< μ_init, σ_init
  InferenceMethod inference = InferenceMethod::metropolis;
  MetropolisOptions metropolis;
  ParticleFilterOptions particle_filter;
  OptimizerMethod optimizer = OptimizerMethod::pso;
  PsoOptions pso;
  ParticleSearchOptions particle_search;
  /// PSO box: posterior mean ± (search_sigmas · posterior std + search_margin).
  double search_sigmas = 3.0;
  Pose search_margin{0.1, 0.1, 2.0};
  Objective objective = Objective::stability;
  InformationOptions information;
  /// Also plan the stability-optimal grasp in information mode and ask the
  /// world whether it would hold (plan bench's comparison of objectives).
  bool probe_stability_choice = false;

  /// From the "planner" object of configs/plan.json; UsageError naming `where`
  /// and the key for a wrong type or an out-of-range value.
  static PlannerConfig from_json(const nlohmann::json& j, const std::string& where);
};

/// What happened at one grasp of Algorithm 5.1.
struct GraspRecord {
  int index = 0;                   ///< 1-based grasp number q
  Pose grasp = Pose::Zero();       ///< chosen G
  double objective_value = 0.0;    ///< the optimiser's value at G
  double planned_stability = 0.0;  ///< P(S|G) under the particles before the grasp
  GraspOutcome outcome;            ///< measurement T*, stable, quality
  double posterior_stability = 0.0;  ///< P(S|G) under the updated particles (line 10)
  Pose mean = Pose::Zero(), std = Pose::Zero();  ///< of the updated particles
  InferenceStats inference;
  double plan_seconds = 0.0, update_seconds = 0.0;
  std::optional<bool> stability_choice_stable;  ///< see probe_stability_choice
  PoseMatrix particles;            ///< the updated particle set
};

struct EpisodeResult {
  PoseMatrix initial;              ///< particles of line 1
  std::vector<GraspRecord> grasps;
  bool reached_threshold = false;  ///< stopped because P(S|G) > p
};

using GraspCallback = std::function<void(const GraspRecord&)>;

class Planner {
 public:
  /// `threads` 0 = all cores; results do not depend on it.
  Planner(const ObjectModel& model, PlannerConfig config, int threads = 0);

  const PlannerConfig& config() const { return cfg_; }
  /// Line 1: n particles from N(μ_init, diag σ_init²).
  PoseMatrix initial_particles(util::Rng& rng) const;
  /// Line 4: the grasp maximising `objective` under `particles`.
  OptimResult plan(const PoseMatrix& particles, Objective objective, util::Rng& rng) const;
  /// Line 8: refine `particles` with `history` (the newest observation last).
  InferenceStats update(const std::vector<Observation>& history, PoseMatrix& particles, util::Rng& rng) const;
  /// The whole loop against `world`; `on_grasp` is called after every grasp.
  /// Every random choice derives from `seed`.
  EpisodeResult run(World& world, std::uint64_t seed, const GraspCallback& on_grasp = {}) const;

 private:
  const ObjectModel& model_;
  PlannerConfig cfg_;
  int threads_;
};

}  // namespace graspml::plan
