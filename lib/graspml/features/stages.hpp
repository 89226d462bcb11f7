#pragma once
/// Fitted (stateful) feature stages. Unlike the extractors these learn from
/// data, so they are fitted on training rows only (inside each cross-validation
/// fold) and saved in the model bundle with their parameters; `extract` never
/// fits them on a whole file (no leakage between folds).
///
/// All stages take and return row-major float matrices (samples x features);
/// arithmetic is done in double. Inputs must be finite (DataError otherwise).
#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <vector>

#include "graspml/features/feature_table.hpp"

namespace graspml::features {

/// How many principal components to keep: a fixed number (thesis: 60) or the
/// fewest components whose cumulative explained variance reaches a fraction
/// (thesis: 60 components explained ~90 %).
struct PcaSize {
  int components = 0;            ///< > 0: keep this many
  double variance_fraction = 0;  ///< in (0, 1]: keep the fewest reaching this fraction
  static PcaSize count(int n) { return {n, 0.0}; }
  static PcaSize fraction(double f) { return {0, f}; }
  /// {"components": 60} or {"variance": 0.9}; UsageError otherwise.
  static PcaSize from_json(const nlohmann::json& j);
  nlohmann::json to_json() const;
};

/// Principal component analysis (thesis eqs. 4.4-4.5): C = cov(X) with the
/// sample covariance (denominator N-1), V^-1 C V = D; keep the eigenvectors of
/// the largest eigenvalues. Each component's sign is fixed so that its largest
/// absolute loading is positive (deterministic output).
class Pca {
 public:
  /// Fit on the rows of X (N x d, N >= 2). UsageError if components > d or the
  /// fraction is outside (0, 1]; DataError if X has < 2 rows or a non-finite value.
  void fit(const FeatureMatrix& X, PcaSize size);
  /// (X - mean) V_k: N x k. DataError if X has another column count.
  FeatureMatrix transform(const FeatureMatrix& X) const;
  /// Z V_k^T + mean: N x d (reconstruction from the kept components).
  FeatureMatrix inverse_transform(const FeatureMatrix& Z) const;

  bool fitted() const { return components_.rows() > 0; }
  int input_dim() const { return static_cast<int>(mean_.size()); }
  int output_dim() const { return static_cast<int>(components_.rows()); }
  /// Eigenvalue of each kept component / sum of all eigenvalues (as scikit-learn).
  std::vector<double> explained_variance_ratio() const;
  /// Eigenvalues (variances along the kept components), largest first.
  const Eigen::VectorXd& explained_variance() const { return variance_; }
  const Eigen::MatrixXd& components() const { return components_; }  ///< k x d, rows are eigenvectors
  const Eigen::VectorXd& mean() const { return mean_; }

  /// {"type": "pca", "version": 1, "mean": [...], "components": [[...]...], "variance": [...], "total_variance": v}
  nlohmann::json to_json() const;
  /// FormatError if the JSON is not a PCA of version <= 1 or shapes disagree.
  static Pca from_json(const nlohmann::json& j);

 private:
  Eigen::VectorXd mean_;
  Eigen::MatrixXd components_;
  Eigen::VectorXd variance_;
  double total_variance_ = 0;
};

/// Zero mean, unit variance per column (thesis 4.5.2: "normalized to zero mean
/// and unit standard deviation", parameters from the training set). Uses the
/// population standard deviation (as scikit-learn's StandardScaler); a constant
/// column gets scale 1, so it maps to 0 instead of dividing by zero.
class Standardizer {
 public:
  /// DataError if X has no rows or a non-finite value.
  void fit(const FeatureMatrix& X);
  FeatureMatrix transform(const FeatureMatrix& X) const;
  bool fitted() const { return mean_.size() > 0; }
  int dim() const { return static_cast<int>(mean_.size()); }
  const Eigen::VectorXd& mean() const { return mean_; }
  const Eigen::VectorXd& scale() const { return scale_; }
  /// {"type": "standardizer", "version": 1, "mean": [...], "scale": [...]}
  nlohmann::json to_json() const;
  static Standardizer from_json(const nlohmann::json& j);

 private:
  Eigen::VectorXd mean_, scale_;
};

/// Maps each column to [0, 1] with the training minimum and maximum (thesis
/// 4.5.2: raw features normalised to [0, 1]). Constant columns map to 0. Test
/// values outside the training range fall outside [0, 1] (not clipped).
class MinMaxScaler {
 public:
  void fit(const FeatureMatrix& X);
  FeatureMatrix transform(const FeatureMatrix& X) const;
  bool fitted() const { return min_.size() > 0; }
  int dim() const { return static_cast<int>(min_.size()); }
  /// {"type": "minmax", "version": 1, "min": [...], "range": [...]}
  nlohmann::json to_json() const;
  static MinMaxScaler from_json(const nlohmann::json& j);

 private:
  Eigen::VectorXd min_, range_;
};

}  // namespace graspml::features
