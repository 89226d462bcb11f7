#pragma once
/// Object-attribute inference, Algorithm 5.2 find_object_attributes: refine the
/// particle set O with the grasps executed so far and their measurements T*.
/// Two implementations, as in the thesis: a particle filter (Algorithm 5.4,
/// used with the simulation model of 5.3.1) and many parallel Metropolis
/// chains (Algorithm 5.5, used with the GP models of 5.3.2).
#include <functional>
#include <vector>

#include "graspml/plan/object_model.hpp"
#include "graspml/util/rng.hpp"

namespace graspml::plan {

/// One executed grasp and what the fingers measured (Algorithm 5.1, lines 5, 7).
struct Observation {
  Pose grasp;
  Eigen::VectorXd measurement;  ///< T*, measurement_dim() values
};

/// The Gaussian initial estimate N(μ_init, diag σ_init²) of Algorithm 5.1.
struct Prior {
  Pose mean = Pose::Zero();
  Pose sigma{0.3, 0.3, 6.0};
};

/// A batched log-density: one value per row of the pose matrix.
using LogDensity = std::function<Eigen::VectorXd(const PoseMatrix&)>;

/// Evaluate `f` on row blocks of `poses` on `threads` threads (0 = all cores);
/// the result does not depend on the thread count.
Eigen::VectorXd evaluate_rows(const LogDensity& f, const PoseMatrix& poses, int threads);

/// Σ_j log P(T*_j | T(G_j, O_i)) for every particle O_i: the likelihood of all
/// observations `history` (Algorithm 5.2 lines 2-7) with the Gaussian
/// measurement model (Fig. 5.4(a)) and the model's predictive variance.
Eigen::VectorXd history_log_likelihood(const ObjectModel& model, const std::vector<Observation>& history,
                                       const PoseMatrix& poses, int threads);

struct ParticleFilterOptions {
  /// Passes of the "while O is not converged" loop of Algorithm 5.4.
  int iterations = 10;
  /// σ of the Gaussian proposal ("roughening") noise added after resampling.
  Pose proposal_sigma{0.015, 0.015, 0.3};
};

struct InferenceStats {
  double acceptance = 0.0;  ///< Metropolis: accepted / proposed
  double min_ess = 0.0;     ///< particle filter: smallest effective sample size of a pass
};

/// Algorithm 5.4 for a generic log-likelihood: `iterations` passes of
/// weigh (w ∝ exp(loglik/iterations)) → systematic resampling → proposal noise.
/// The likelihood is split into equal tempered factors so that the passes
/// together apply it exactly once (annealed importance sampling, Neal 2001):
/// repeating the full weight in every pass, as a literal reading of the
/// printed loop suggests, would sharpen the posterior to L^iterations. The
/// tempering also keeps a sharp likelihood from collapsing the set onto a few
/// prior particles.
InferenceStats particle_filter(const LogDensity& loglik, PoseMatrix& particles, const ParticleFilterOptions& opt,
                               util::Rng& rng, int threads);

/// Algorithm 5.4 after grasp q. The set already represents the posterior of
/// grasps 1..q-1 (it was resampled by the earlier updates), so only the newest
/// observation's likelihood is applied; the printed algorithm loops over all
/// grasps j = 1..q, which is the same thing for a set freshly drawn from the
/// prior but would count the earlier grasps twice on an updated set.
InferenceStats particle_filter_update(const ObjectModel& model, const Observation& newest, PoseMatrix& particles,
                                      const ParticleFilterOptions& opt, util::Rng& rng, int threads);

/// Algorithm 5.5 for a generic target: one Metropolis chain per particle, each
/// iterated `iterations` times with the symmetric proposal N(0, diag σ²) and
/// accepted with probability min(1, π(O_new) / π(O_old)). The target values of
/// the current states are cached (the model is deterministic, so re-querying
/// them as the printed algorithm does changes nothing). Random numbers are
/// drawn in one sequence, so results do not depend on `threads`.
InferenceStats metropolis(const LogDensity& log_target, PoseMatrix& particles, const Pose& proposal_sigma,
                          int iterations, util::Rng& rng, int threads);

struct MetropolisOptions {
  int iterations = 50;
  /// Proposal σ per axis = max(proposal_scale · std(O), min_sigma_fraction · σ_init),
  /// computed once per update from the current set and then held fixed.
  double proposal_scale = 0.5;
  double min_sigma_fraction = 0.01;
  /// Target prior(O) · likelihood; false targets the likelihood alone (the
  /// printed algorithm's flat prior).
  bool include_prior = true;
  /// Beyond the printed algorithm: tempered resample-move (Del Moral, Doucet &
  /// Jasra 2006; Gilks & Berzuini 2001). The newest grasp's likelihood L is
  /// brought in over `stages` steps: weigh by L^(1/stages), resample
  /// systematically, then iterations/stages Metropolis iterations targeting
  /// prior · (earlier grasps) · L^(k/stages). Chains in a mode the new grasp
  /// rules out are dropped at once instead of having to walk out in 50 local
  /// steps, and the tempering keeps a sharp likelihood from collapsing the set
  /// onto a few particles. The final target is the same posterior; the total
  /// number of Metropolis iterations stays `iterations`.
  bool resample = false;
  int stages = 5;
};

/// Algorithm 5.5 with the target P(O) Π_j P(T*_j | T(G_j, O)) over all grasps.
InferenceStats metropolis_update(const ObjectModel& model, const std::vector<Observation>& history, const Prior& prior,
                                 PoseMatrix& particles, const MetropolisOptions& opt, util::Rng& rng, int threads);

}  // namespace graspml::plan
