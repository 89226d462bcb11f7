#pragma once
/// k-nearest-neighbour classifier (thesis 4.2; Table 4.2: k = 3, Euclidean).
/// Neighbours come from a nanoflann KD-tree for low dimensions; above
/// `kdtree_max_dims` a KD-tree visits nearly every leaf anyway, so an exact
/// vectorised linear scan is used instead, and from `bound_min_dims` on a scan
/// that skips every sample a lower bound from a `bound_dims`-dimensional
/// projection excludes ("algorithm": "auto"; "kdtree", "brute" or "bounded"
/// force one). All are exact: the scan and the bounded scan give the same
/// neighbours in the same order, the KD-tree the same up to ties in distance.
#include <memory>

#include "graspml/learn/classifier.hpp"

namespace graspml::learn {

class KnnClassifier : public Classifier {
 public:
  /// params: k >= 1, metric "euclidean", algorithm auto|kdtree|brute|bounded,
  /// kdtree_max_dims >= 1, leaf_size >= 1, optional bound_dims >= 1 and
  /// bound_min_dims >= 1.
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
  /// True when neighbours come from the projection-bounded scan (exact: the
  /// same neighbours as the linear scan, fewer distances computed).
  bool uses_bound() const;
  /// Indices of the k nearest training samples, nearest first (ties in
  /// distance: the earlier sample first).
  std::vector<std::uint32_t> neighbours(const float* x) const;

 protected:
  void fit_impl(const Matrix& X, const std::vector<int>& y, const FitOptions& opt) override;

 private:
  void build();
  void build_bound();
  std::size_t find_neighbours(const float* x, float* dist, std::uint32_t* idx) const;
  std::size_t bounded_neighbours(const float* x, float* dist, std::uint32_t* idx) const;
  struct Index;
  nlohmann::json params_;
  int k_ = 3, kdtree_max_dims_ = 16, leaf_size_ = 10;
  int bound_dims_ = 16, bound_min_dims_ = 64;
  std::string algorithm_;
  Matrix X_;
  std::vector<float> xt_;  ///< X_ dimension-major, for the linear scan
  Eigen::MatrixXd basis_;   ///< bound_dims x d, orthonormal rows (bounded scan)
  std::vector<double> zt_;  ///< X_ projected on basis_, dimension-major
  std::vector<std::int32_t> y_;
  std::array<double, 2> weight_{1.0, 1.0};
  std::unique_ptr<Index> index_;
};

}  // namespace graspml::learn
