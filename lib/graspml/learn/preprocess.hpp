#pragma once
/// The fitted stages between a feature table and a classifier (thesis 4.5.2:
/// "all of the features were normalized to zero mean and unit standard
/// deviation"; raw taxels to [0, 1]; PCA fitted on training data only).
/// Which normaliser a column gets follows the extraction spec's "normalise"
/// map by representation (the part of the column name before the first '/'),
/// e.g. {"raw": "minmax", "default": "standardize"}; the "pca/..." columns are
/// replaced by the spec's PCA components, which are then normalised as "pca".
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "graspml/features/stages.hpp"
#include "graspml/learn/classifier.hpp"

namespace graspml::learn {

class Preprocessor {
 public:
  /// Fit on training rows X whose columns are `names`, following `spec`
  /// (an extraction spec JSON). UsageError for an unknown normaliser name.
  void fit(const Matrix& X, const std::vector<std::string>& names, const nlohmann::json& spec);
  /// Input columns -> classifier columns. DataError if X has another width.
  Matrix transform(const Matrix& X) const;
  /// One row: in has input_dim() values, out gets output_dim() values.
  void transform_row(const float* in, float* out) const;

  bool fitted() const { return input_dim_ > 0; }
  int input_dim() const { return input_dim_; }
  int output_dim() const { return static_cast<int>(pass_.size() + (pca_ ? pca_->output_dim() : 0)); }
  /// Names of the output columns (classifier inputs).
  std::vector<std::string> output_names() const;
  const std::optional<features::Pca>& pca() const { return pca_; }

  /// {"version": 1, "columns": [...], "standardizer": {...}|null, "minmax": {...}|null, "pca": {...}|null, ...}
  nlohmann::json to_json() const;
  static Preprocessor from_json(const nlohmann::json& j, const std::string& where);

 private:
  void derive();
  int input_dim_ = 0;
  std::vector<std::string> in_names_;
  // Output column i (< pass_.size()) is input column pass_[i] mapped by
  // float((double(x) - offset_[i]) / divisor_[i]) — the stages' own formula.
  std::vector<int> pass_;
  std::vector<std::string> method_;  // per pass_ column: standardize | minmax | none
  std::vector<double> offset_, divisor_;
  std::vector<int> pca_cols_;
  std::string pca_method_ = "standardize";
  std::optional<features::Standardizer> std_, pca_std_;
  std::optional<features::MinMaxScaler> minmax_, pca_minmax_;
  std::optional<features::Pca> pca_;
  std::vector<double> pca_offset_, pca_divisor_;
};

}  // namespace graspml::learn
