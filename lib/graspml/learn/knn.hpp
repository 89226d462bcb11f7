#pragma once
/// k-nearest-neighbour classifier (thesis 4.2; Table 4.2: k = 3, Euclidean).
/// Neighbours come from a nanoflann KD-tree for low dimensions; above
/// `kdtree_max_dims` a KD-tree visits nearly every leaf anyway, so an exact
/// vectorised (Eigen) linear scan is used instead ("algorithm": "auto";
/// "kdtree" or "brute" force one). Both are exact and give the same neighbours
/// up to ties in distance.
#include <memory>

#include "graspml/learn/classifier.hpp"

namespace graspml::learn {

class KnnClassifier : public Classifier {
 public:
  /// params: k >= 1, metric "euclidean", algorithm auto|kdtree|brute,
  /// kdtree_max_dims >= 1, leaf_size >= 1.
  explicit KnnClassifier(const nlohmann::json& params);
  ~KnnClassifier() override;

  std::string type() const override { return "knn"; }
  nlohmann::json params() const override { return params_; }
  /// Weighted fraction of stable samples among the k nearest training samples
  /// (weights = class weights, 1 unless --balance weight). Label 1 when > 0.5:
  /// an even split goes to unstable, the cautious answer for a grasp.
  double probability(const float* x) const override;

  nlohmann::json save_state() const override;
  void load_state(const nlohmann::json& state) override;
  bool uses_kdtree() const;

 protected:
  void fit_impl(const Matrix& X, const std::vector<int>& y, const FitOptions& opt) override;

 private:
  void build();
  struct Index;
  nlohmann::json params_;
  int k_ = 3, kdtree_max_dims_ = 16, leaf_size_ = 10;
  std::string algorithm_;
  Matrix X_;
  std::vector<float> xt_;  ///< X_ dimension-major, for the linear scan
  std::vector<std::int32_t> y_;
  std::array<double, 2> weight_{1.0, 1.0};
  std::unique_ptr<Index> index_;
};

}  // namespace graspml::learn
