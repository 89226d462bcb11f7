#pragma once
/// What the planner maximises over grasps G.
///  - stability: P(S|G) ≈ (1/n) Σ_i P(S|G, O_i), the marginal of eq. 5.2 over
///    the particle set (Algorithm 5.1, line 10);
///  - information (beyond the thesis, its chapter 6): minus the expected
///    entropy of the pose posterior after executing G,
///    −E_{T ~ P(T|G)} [ H(P(O | T, G)) ], estimated on the particle set.
#include "graspml/plan/object_model.hpp"
#include "graspml/plan/optimize.hpp"
#include "graspml/util/rng.hpp"

namespace graspml::plan {

enum class Objective { stability, information };
/// "stability" | "information"; UsageError otherwise.
Objective parse_objective(const std::string& name);
std::string to_string(Objective o);

/// P(S|G) ≈ (1/n) Σ_i P(S|G, O_i) for one grasp.
double marginal_stability(const ObjectModel& model, const Pose& g, const PoseMatrix& particles);

/// Batched marginal stability over the rows (grasps) of a k × 3 matrix,
/// evaluated on `threads` threads (one grasp per task).
BatchObjective stability_objective(const ObjectModel& model, const PoseMatrix& particles, int threads);

struct InformationOptions {
  int particles = 200;  ///< subset of the pose particles used for the estimate
  int samples = 16;     ///< hypothetical measurements T per grasp
};

/// Batched −E[H(posterior)] over grasps. For each grasp, `samples`
/// hypothetical measurements are drawn from the predictive P(T|G) (a particle
/// O_k of the subset, then T = mean(G, O_k) + noise), each turns the subset's
/// uniform weights into posterior weights w_i ∝ P(T|G, O_i), and the entropy
/// H = −Σ w_i log w_i of those weights (the particle approximation of the
/// posterior entropy, up to a constant) is averaged. The subset, the chosen
/// O_k and the noise draws are fixed when the objective is made (common random
/// numbers), so the objective is a deterministic, smooth-enough function of G
/// for the optimiser.
BatchObjective information_objective(const ObjectModel& model, const PoseMatrix& particles,
                                     const InformationOptions& opt, util::Rng& rng, int threads);

}  // namespace graspml::plan
