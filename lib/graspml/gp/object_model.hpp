#pragma once
/// Object models of thesis 5.3.2: Gaussian-process regressions from the
/// relative hand–object pose (x, z, θ) to each finger measurement (the model
/// T|G,O, one GP per channel) and to grasp stability (S|G,O), learned from
/// grasps sampled on a pose grid. The planner (lib/graspml/plan) evaluates them
/// millions of times per experiment, so predictions are batched.
///
/// Inputs. A pose row is (x, z, θ): x and z in the units of the training data
/// (metres for grasps.h5, whatever the CSV used otherwise; `input_units()`), θ
/// in radians unless the model was fitted with degrees (`theta_in_degrees()`).
/// Internally x and z are mapped linearly to [-1, 1] over the training range
/// and θ is replaced by (sin θ, cos θ), so θ and θ + 2π give the same
/// prediction and there is no seam at ±180°. Poses outside the training range
/// are allowed; the predictive variance grows there.
///
/// File (.gpm): JSON text, root keys "format" = kObjectModelFormatName and
/// "version" = kObjectModelVersion (integer, independent of tool releases;
/// loaders refuse other formats and newer versions by name). It holds, per GP,
/// the covariance function and its hyperparameters, mean, noise, the inducing
/// inputs (FITC) or training inputs (exact), the precomputed prediction
/// vectors, output name, scale and range; plus input names and ranges and
/// provenance. docs/gp.md documents every key.
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace graspml::gp {

inline constexpr const char* kObjectModelFormatName = "grasp-ml/object-model";
inline constexpr int kObjectModelVersion = 1;

class GaussianProcess;  // gp.hpp

/// Grid data to learn an object model from: n grasps.
struct GridData {
  Eigen::MatrixXd poses;          ///< n × 3: x, z, θ (θ in radians unless theta_in_degrees)
  Eigen::MatrixXd measurements;   ///< n × c: finger joints / actuator positions after closing
  std::vector<std::string> measurement_names;  ///< c names, e.g. "joint0"
  Eigen::VectorXd stability;      ///< n grasp-quality values (empty: no stability GP)
  std::string stability_name = "stability";
  bool theta_in_degrees = false;
  std::string input_units = "m";  ///< units of x and z, recorded in the model
  std::string source;             ///< provenance: where the grid came from
};

/// How to fit an object model; defaults follow thesis 5.3.2 (configs/gp.json
/// holds the same defaults for the CLI).
struct ObjectModelOptions {
  std::string covariance = "nn_ard";   ///< "nn_iso", "nn_ard", "se_ard", or a sum "nn_ard+se_ard"
  std::string inference = "fitc";      ///< "fitc" or "exact"
  double inducing_fraction = 0.05;     ///< m = round(fraction · n) inducing inputs (FITC)
  int inducing_count = 0;              ///< > 0 overrides inducing_fraction
  std::string inducing_method = "random";  ///< "random" subset or "kmeans"
  int restarts = 3;                    ///< optimiser restarts from random hyperparameters
  int max_evaluations = 200;           ///< per restart
  double stability_threshold = 0.1;    ///< quality above this is stable (thesis 5.3.2)
  bool allow_duplicates = false;       ///< identical pose rows are an error unless set
  /// Exact inference costs O(n³) per optimiser step; with n above this, its
  /// hyperparameters are learned on a seeded random subset of this size and
  /// the GP is then conditioned on all n points (0 = always all).
  int exact_hyper_subset = 1000;
  /// An optimiser that stops at max_evaluations is an error if set, else a
  /// warning in fit_report() (the CLI prints it).
  bool require_convergence = false;
  std::uint64_t seed = 1;
  int threads = 0;                     ///< 0 = all cores
};

/// A fitted object model: immutable, cheap to copy (shared state), safe to use
/// from several threads at once.
class ObjectModel {
 public:
  ObjectModel();

  /// Learn one GP per measurement channel and, if data.stability is non-empty,
  /// a stability GP. Throws DataError naming the output and the step (input
  /// check, inducing selection, Cholesky, optimiser) on bad data.
  static ObjectModel fit(const GridData& data, const ObjectModelOptions& opt);

  /// Read a .gpm file. FormatError for another format or a newer version,
  /// DataError naming the JSON key for inconsistent contents.
  static ObjectModel load(const std::string& path);
  /// Write atomically (no partial file on failure); "-" writes to stdout.
  void save(const std::string& path) const;
  nlohmann::json to_json() const;
  static ObjectModel from_json(const nlohmann::json& j, const std::string& where);

  /// Predict every measurement channel at n poses (n × 3: x, z, θ).
  /// mean and var become n × measurement_count(); var is the predictive
  /// variance of a new measurement (latent variance + noise variance), in
  /// squared measurement units. Either pointer may be null (skipping the
  /// variance saves most of the work). threads: 0 = all cores.
  void predict(const Eigen::MatrixXd& poses, Eigen::MatrixXd* mean, Eigen::MatrixXd* var,
               int threads = 0) const;

  /// Predicted stability (grasp-quality) mean at n poses; compare with
  /// stability_threshold(). UsageError if the model has no stability GP.
  Eigen::VectorXd predict_stability(const Eigen::MatrixXd& poses, int threads = 0) const;
  /// Mean and variance of the stability GP (var may be null).
  void predict_stability(const Eigen::MatrixXd& poses, Eigen::VectorXd* mean, Eigen::VectorXd* var,
                         int threads = 0) const;

  std::size_t measurement_count() const;
  const std::vector<std::string>& measurement_names() const;
  bool has_stability() const;
  double stability_threshold() const;
  /// Training range of x, z, θ: row i = (min, max) of input i.
  Eigen::Matrix<double, 3, 2> input_ranges() const;
  const std::vector<std::string>& input_names() const;  ///< {"x", "z", "theta"}
  const std::string& input_units() const;
  bool theta_in_degrees() const;
  /// Noise variance of measurement channel c (original units squared).
  double noise_variance(std::size_t c) const;

  /// Per output: log marginal likelihood, evaluations, converged, stop reason,
  /// seconds; plus "warnings" (array of strings). Empty for loaded old files.
  const nlohmann::json& fit_report() const;

  /// The underlying GPs (measurement channels, then stability), for tests/benchmarks.
  const GaussianProcess& measurement_gp(std::size_t c) const;
  const GaussianProcess& stability_gp() const;

  struct Impl;

 private:
  std::shared_ptr<const Impl> impl_;
};

/// A summary of a .gpm file for `grasp-ml info`: format, version, inputs,
/// outputs with covariance, inference, inducing count, hyperparameters,
/// training size and fit statistics, provenance.
nlohmann::json describe_object_model(const std::string& path);

/// The synthetic grid of the tests and of `grasp-ml gp eval`: 11 × 11 × 25
/// poses like the thesis's cube/cylinder grid (x, z in [-0.05, 0.05] m, θ from
/// -180° to 180° step 15°, in radians), three finger-joint channels that jump
/// where a finger misses a box-shaped object (discontinuous in x, z, θ) plus
/// a force-closure-like quality, with Gaussian noise of sd `noise`.
GridData make_synthetic_grid(std::uint64_t seed = 1, double noise = 0.01, int nx = 11, int nz = 11,
                             int ntheta = 25);

}  // namespace graspml::gp
