#include "graspml/learn/knn.hpp"

#include <algorithm>
#include <nanoflann.hpp>

#include "graspml/learn/blob.hpp"
#include "graspml/learn/params.hpp"
#include "graspml/util/error.hpp"

namespace graspml::learn {

namespace {
struct RowsAdaptor {
  const Matrix* X;
  std::size_t kdtree_get_point_count() const { return static_cast<std::size_t>(X->rows()); }
  float kdtree_get_pt(std::size_t i, std::size_t d) const { return (*X)(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(d)); }
  template <class Box>
  bool kdtree_get_bbox(Box&) const { return false; }
};
using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, RowsAdaptor>, RowsAdaptor, -1, std::uint32_t>;

// Squared distances from q to every training sample, d2[i] = Σ_j (q_j - x_ij)²
// with j in order. xt is dimension-major (xt[j * n + i]), so the inner loop
// runs over samples in contiguous memory and vectorises without reordering any
// sum: every build computes the same d2 (the file is compiled with
// -ffp-contract=off, so no clone uses FMA). GCC picks an AVX-512 / AVX2 clone at
// load time.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
__attribute__((target_clones("avx512f", "avx2", "default")))
#endif
void squared_distances(const float* xt, std::size_t n, int d, const float* q, float* d2) {
  for (std::size_t i = 0; i < n; ++i) d2[i] = 0.0f;
  for (int j = 0; j < d; ++j) {
    const float* c = xt + static_cast<std::size_t>(j) * n;
    const float qj = q[j];
    for (std::size_t i = 0; i < n; ++i) {
      const float t = qj - c[i];
      d2[i] += t * t;
    }
  }
}
}  // namespace

struct KnnClassifier::Index {
  RowsAdaptor adaptor;
  std::unique_ptr<Tree> tree;
};

KnnClassifier::KnnClassifier(const nlohmann::json& p) : params_(p) {
  using namespace detail;
  k_ = param_int(p, "knn", "k", 1, 1000000);
  param_choice(p, "knn", "metric", {"euclidean"});
  algorithm_ = param_choice(p, "knn", "algorithm", {"auto", "kdtree", "brute"});
  kdtree_max_dims_ = param_int(p, "knn", "kdtree_max_dims", 1, 1000000);
  leaf_size_ = param_int(p, "knn", "leaf_size", 1, 100000);
}

KnnClassifier::~KnnClassifier() = default;

bool KnnClassifier::uses_kdtree() const {
  return algorithm_ == "kdtree" || (algorithm_ == "auto" && X_.cols() <= kdtree_max_dims_);
}

void KnnClassifier::fit_impl(const Matrix& X, const std::vector<int>& y, const FitOptions& opt) {
  if (X.rows() < k_)
    throw DataError("training data", "k-NN with k = " + std::to_string(k_) + " needs at least " + std::to_string(k_) +
                                         " training samples, found " + std::to_string(X.rows()));
  X_ = X;
  y_.assign(y.begin(), y.end());
  weight_ = opt.class_weight;
  build();
}

void KnnClassifier::build() {
  index_.reset();
  xt_.clear();
  if (uses_kdtree()) {
    index_ = std::make_unique<Index>();
    index_->adaptor.X = &X_;
    index_->tree = std::make_unique<Tree>(static_cast<int>(X_.cols()), index_->adaptor,
                                          nanoflann::KDTreeSingleIndexAdaptorParams(leaf_size_));
    return;
  }
  const std::size_t n = static_cast<std::size_t>(X_.rows());
  const Eigen::Index d = X_.cols();
  xt_.resize(n * static_cast<std::size_t>(d));
  for (std::size_t i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < d; ++j) xt_[static_cast<std::size_t>(j) * n + i] = X_(static_cast<Eigen::Index>(i), j);
}

double KnnClassifier::probability(const float* x) const {
  const int k = k_;
  std::uint32_t idx_buf[64];
  float dist_buf[64];
  std::vector<std::uint32_t> idx_v;
  std::vector<float> dist_v;
  std::uint32_t* idx = idx_buf;
  float* dist = dist_buf;
  if (k > 64) {
    idx_v.resize(k);
    dist_v.resize(k);
    idx = idx_v.data();
    dist = dist_v.data();
  }
  std::size_t found = 0;
  if (index_) {
    nanoflann::KNNResultSet<float, std::uint32_t> rs(static_cast<std::size_t>(k));
    rs.init(idx, dist);
    index_->tree->findNeighbors(rs, x, nanoflann::SearchParams());
    found = rs.size();
  } else {
    // Exact linear scan (brute force beats the KD-tree above ~16 dimensions:
    // docs/classifiers.md); keeps the k smallest (distance, index) pairs, so
    // ties go to the earlier training sample.
    const std::size_t n = static_cast<std::size_t>(X_.rows());
    thread_local std::vector<float> d2;
    d2.resize(n);
    squared_distances(xt_.data(), n, static_cast<int>(X_.cols()), x, d2.data());
    found = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const float di = d2[i];
      if (found == static_cast<std::size_t>(k) && !(di < dist[found - 1])) continue;
      std::size_t pos = found < static_cast<std::size_t>(k) ? found++ : found - 1;
      while (pos > 0 && dist[pos - 1] > di) {
        dist[pos] = dist[pos - 1];
        idx[pos] = idx[pos - 1];
        --pos;
      }
      dist[pos] = di;
      idx[pos] = static_cast<std::uint32_t>(i);
    }
  }
  double w1 = 0, w = 0;
  for (std::size_t i = 0; i < found; ++i) {
    const int c = y_[idx[i]];
    w += weight_[c];
    if (c == 1) w1 += weight_[c];
  }
  return w > 0 ? w1 / w : 0.0;
}

nlohmann::json KnnClassifier::save_state() const {
  std::vector<float> xs(X_.data(), X_.data() + X_.size());
  return {{"dims", X_.cols()},
          {"X", blob_f32(xs, {static_cast<std::int64_t>(X_.rows()), static_cast<std::int64_t>(X_.cols())})},
          {"y", blob_i32(y_)},
          {"class_weight", {weight_[0], weight_[1]}}};
}

void KnnClassifier::load_state(const nlohmann::json& st) {
  const std::string where = "knn state";
  const int d = require(st, "dims", where).get<int>();
  y_ = unblob_i32(require(st, "y", where), where + " y");
  const auto xs = unblob_f32(require(st, "X", where), where + " X", static_cast<long long>(y_.size()) * d);
  if (d <= 0 || y_.size() < static_cast<std::size_t>(k_)) throw FormatError(where, "fewer samples than k");
  for (auto c : y_)
    if (c != 0 && c != 1) throw FormatError(where, "label outside {0, 1}");
  const auto& cw = require(st, "class_weight", where);
  weight_ = {cw.at(0).get<double>(), cw.at(1).get<double>()};
  X_ = Eigen::Map<const Matrix>(xs.data(), static_cast<Eigen::Index>(y_.size()), d);
  dims_ = d;
  build();
}

}  // namespace graspml::learn
