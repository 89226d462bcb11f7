#pragma once
/// AdaBoost (Freund & Schapire; thesis 4.2) with decision-tree weak learners of
/// branch factor 1 (stumps) and 200 rounds (Table 4.2). Trained by OpenCV's
/// cv::ml::Boost; the variant is selectable: "real" (default: Real AdaBoost,
/// Schapire & Singer 1999, OpenCV's default and one of the variants of the GML
/// toolbox the thesis used), "discrete", "gentle" or "logit". After training
/// the trees are copied into plain arrays, so prediction and the saved state
/// do not depend on OpenCV (and one sample takes well under a microsecond).
#include "graspml/learn/classifier.hpp"

namespace graspml::learn {

class AdaBoostClassifier : public Classifier {
 public:
  /// params: variant, rounds >= 1, max_depth >= 1 (1 = stumps),
  /// weight_trim_rate in [0, 1) (0 = off; OpenCV's trimming speeds training),
  /// implementation auto|opencv (optional; auto = own stumps where they apply).
  explicit AdaBoostClassifier(const nlohmann::json& params);

  std::string type() const override { return "adaboost"; }
  nlohmann::json params() const override { return params_; }
  /// 1 / (1 + exp(-2 F(x))), F = Σ_t h_t(x) the boosted margin (positive = stable).
  double probability(const float* x) const override;
  /// 1 exactly when F(x) > 0 (as cv::ml::Boost::predict).
  int predict(const float* x) const override { return margin(x) > 0 ? 1 : 0; }
  /// F(x) = Σ over trees of the leaf value reached by x.
  double margin(const float* x) const;
  int tree_count() const { return static_cast<int>(roots_.size()); }
  /// Whether fit trains the stumps itself (Real AdaBoost, depth 1, no weight
  /// trimming or class weights, implementation "auto") instead of through
  /// cv::ml::Boost; both give the same trees (adaboost.cpp).
  bool uses_own_stumps(const FitOptions& opt) const;
  /// Flattened trees (for tests comparing implementations).
  const std::vector<std::int32_t>& tree_vars() const { return var_; }
  const std::vector<float>& tree_thresholds() const { return thr_; }
  const std::vector<double>& tree_values() const { return value_; }

  nlohmann::json save_state() const override;
  void load_state(const nlohmann::json& state) override;

 protected:
  void fit_impl(const Matrix& X, const std::vector<int>& y, const FitOptions& opt) override;

 private:
  void fit_stumps(const Matrix& X, const std::vector<int>& y);
  nlohmann::json params_;
  std::string variant_, implementation_;
  int rounds_ = 200, max_depth_ = 1;
  double trim_ = 0;
  // Flattened trees: node i splits on var_[i] at thr_[i] (x <= thr goes left
  // unless inv_[i]); var_[i] < 0 marks a leaf with value_[i].
  std::vector<std::int32_t> roots_, var_, left_, right_, inv_;
  std::vector<float> thr_;
  std::vector<double> value_;
};

}  // namespace graspml::learn
