#include "graspml/learn/knn.hpp"

#include <algorithm>
#include <Eigen/Eigenvalues>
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

// One squared distance, Σ_j (q_j - x_j)² with j in order: the same float
// operations in the same order as one lane of squared_distances, so a sample
// checked alone gets the bit-identical distance the full scan would give it.
float squared_distance(const float* x, const float* q, int d) {
  float s = 0.0f;
  for (int j = 0; j < d; ++j) {
    const float t = q[j] - x[j];
    s += t * t;
  }
  return s;
}

// Squared distances in the projected space, lb[i] = Σ_r (p_r - z_ir)², zt
// dimension-major (zt[r * n + i]); double, so the bound carries no float
// rounding of its own worth mentioning (see bounded_neighbours).
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
__attribute__((target_clones("avx512f", "avx2", "default")))
#endif
void projected_distances(const double* zt, std::size_t n, int r, const double* p, double* lb) {
  for (std::size_t i = 0; i < n; ++i) lb[i] = 0.0;
  for (int j = 0; j < r; ++j) {
    const double* c = zt + static_cast<std::size_t>(j) * n;
    const double pj = p[j];
    for (std::size_t i = 0; i < n; ++i) {
      const double t = pj - c[i];
      lb[i] += t * t;
    }
  }
}

// Keeps the k smallest (distance, index) pairs seen, sorted; a tie in distance
// goes to the smaller index, whatever order the pairs arrive in.
template <class Distance>
struct KSmallest {
  std::size_t k, found = 0;
  Distance* dist;
  std::uint32_t* idx;
  bool full() const { return found == k; }
  void offer(Distance di, std::uint32_t i) {
    if (full()) {
      if (!(di <= dist[k - 1])) return;  // the common case first (and NaN)
      if (di == dist[k - 1] && i >= idx[k - 1]) return;
    }
    std::size_t pos = full() ? k - 1 : found++;
    while (pos > 0 && (dist[pos - 1] > di || (dist[pos - 1] == di && idx[pos - 1] > i))) {
      dist[pos] = dist[pos - 1];
      idx[pos] = idx[pos - 1];
      --pos;
    }
    dist[pos] = di;
    idx[pos] = i;
  }
};
}  // namespace

struct KnnClassifier::Index {
  RowsAdaptor adaptor;
  std::unique_ptr<Tree> tree;
};

KnnClassifier::KnnClassifier(const nlohmann::json& p) : params_(p) {
  using namespace detail;
  k_ = param_int(p, "knn", "k", 1, 1000000);
  param_choice(p, "knn", "metric", {"euclidean"});
  algorithm_ = param_choice(p, "knn", "algorithm", {"auto", "kdtree", "brute", "bounded"});
  kdtree_max_dims_ = param_int(p, "knn", "kdtree_max_dims", 1, 1000000);
  leaf_size_ = param_int(p, "knn", "leaf_size", 1, 100000);
  // Optional (bundles written before the bounded scan lack them).
  if (p.contains("bound_dims")) bound_dims_ = param_int(p, "knn", "bound_dims", 1, 1000);
  if (p.contains("bound_min_dims")) bound_min_dims_ = param_int(p, "knn", "bound_min_dims", 1, 1000000);
}

KnnClassifier::~KnnClassifier() = default;

bool KnnClassifier::uses_kdtree() const {
  return algorithm_ == "kdtree" || (algorithm_ == "auto" && X_.cols() <= kdtree_max_dims_);
}

bool KnnClassifier::uses_bound() const {
  if (uses_kdtree()) return false;
  return algorithm_ == "bounded" || (algorithm_ == "auto" && X_.cols() >= bound_min_dims_);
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
  basis_.resize(0, 0);
  zt_.clear();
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
  if (uses_bound()) build_bound();
}

void KnnClassifier::build_bound() {
  // An orthonormal basis of the directions in which the training samples vary
  // most: the leading eigenvectors of the covariance of an evenly spaced
  // subsample (any orthonormal basis keeps the bound valid, a good one only
  // makes it tight; tactile images and joints are strongly correlated, which
  // is why the thesis reduces raw taxels by PCA, 4.3).
  const Eigen::Index n = X_.rows(), d = X_.cols();
  const int r = static_cast<int>(std::min<Eigen::Index>(bound_dims_, d));
  const Eigen::Index step = std::max<Eigen::Index>(1, n / 1024);
  const Eigen::Index m = (n + step - 1) / step;
  Eigen::MatrixXd S(m, d);
  for (Eigen::Index i = 0; i < m; ++i) S.row(i) = X_.row(i * step).cast<double>();
  S.rowwise() -= S.colwise().mean();
  const Eigen::MatrixXd C = (S.transpose() * S) / static_cast<double>(std::max<Eigen::Index>(1, m - 1));
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(C);
  // Eigenvalues ascending: the last r columns, largest first.
  basis_ = eig.eigenvectors().rightCols(r).rowwise().reverse().transpose();
  // Re-orthonormalise (Householder QR of the transpose): the bound needs
  // |B u| <= |u|, i.e. rows orthonormal to rounding.
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(basis_.transpose());
  basis_ = (qr.householderQ() * Eigen::MatrixXd::Identity(d, r)).transpose();
  const Eigen::MatrixXd Z = X_.cast<double>() * basis_.transpose();  // n x r
  zt_.resize(static_cast<std::size_t>(n) * r);
  for (Eigen::Index i = 0; i < n; ++i)
    for (int j = 0; j < r; ++j) zt_[static_cast<std::size_t>(j) * n + i] = Z(i, j);
}

std::vector<std::uint32_t> KnnClassifier::neighbours(const float* x) const {
  std::vector<std::uint32_t> idx(static_cast<std::size_t>(k_));
  std::vector<float> dist(static_cast<std::size_t>(k_));
  idx.resize(find_neighbours(x, dist.data(), idx.data()));
  return idx;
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
  const std::size_t found = find_neighbours(x, dist, idx);
  double w1 = 0, w = 0;
  for (std::size_t i = 0; i < found; ++i) {
    const int c = y_[idx[i]];
    w += weight_[c];
    if (c == 1) w1 += weight_[c];
  }
  return w > 0 ? w1 / w : 0.0;
}

std::size_t KnnClassifier::find_neighbours(const float* x, float* dist, std::uint32_t* idx) const {
  const int k = k_;
  std::size_t found = 0;
  if (index_) {
    nanoflann::KNNResultSet<float, std::uint32_t> rs(static_cast<std::size_t>(k));
    rs.init(idx, dist);
    index_->tree->findNeighbors(rs, x, nanoflann::SearchParams());
    found = rs.size();
  } else if (!zt_.empty()) {
    found = bounded_neighbours(x, dist, idx);
  } else {
    // Exact linear scan (brute force beats the KD-tree above ~16 dimensions:
    // docs/classifiers.md); keeps the k smallest (distance, index) pairs, so
    // ties go to the earlier training sample.
    const std::size_t n = static_cast<std::size_t>(X_.rows());
    thread_local std::vector<float> d2;
    d2.resize(n);
    squared_distances(xt_.data(), n, static_cast<int>(X_.cols()), x, d2.data());
    KSmallest<float> best{static_cast<std::size_t>(k), 0, dist, idx};
    for (std::size_t i = 0; i < n; ++i) best.offer(d2[i], static_cast<std::uint32_t>(i));
    found = best.found;
  }
  return found;
}

std::size_t KnnClassifier::bounded_neighbours(const float* x, float* dist, std::uint32_t* idx) const {
  // Exact k nearest neighbours without computing every distance. For the
  // orthonormal rows B, |B(q - x)| <= |q - x|, so the distance in the
  // r-dimensional projection is a lower bound on the true one: a sample whose
  // bound exceeds the k-th smallest distance found so far cannot be among the
  // k nearest and its full distance is never computed (the lower-bound
  // filtering of Seidl & Kriegel, SIGMOD 1998; the lower-bounding lemma of
  // Faloutsos, Ranganathan & Manolopoulos, SIGMOD 1994). Pass 1 takes the k samples with the smallest bounds and computes
  // their distances; pass 2 visits the rest and computes a distance only where
  // the bound does not exclude the sample. The distances computed are the
  // scan's own (squared_distance), so the neighbours and their order are the
  // linear scan's exactly (unit test Knn.BoundedScanEqualsLinearScan).
  // Margin: the float distance is within d·2⁻²⁴ (relative) of the real one and
  // the double bound within ~1e-12, so a bound is used only scaled by
  // 1 - 1e-4; a sample is skipped only if it is certainly farther.
  const std::size_t n = static_cast<std::size_t>(X_.rows());
  const int d = static_cast<int>(X_.cols());
  const int r = static_cast<int>(basis_.rows());
  const std::size_t k = static_cast<std::size_t>(k_);
  double pbuf[256];
  std::vector<double> pv;
  double* p = pbuf;
  if (r > 256) {
    pv.resize(r);
    p = pv.data();
  }
  for (int j = 0; j < r; ++j) {
    double s = 0;
    for (int c = 0; c < d; ++c) s += basis_(j, c) * static_cast<double>(x[c]);
    p[j] = s;
  }
  thread_local std::vector<double> lb;
  thread_local std::vector<std::uint32_t> first;
  thread_local std::vector<double> firstlb;
  lb.resize(n);
  projected_distances(zt_.data(), n, r, p, lb.data());
  constexpr double kMargin = 1.0 - 1e-4;
  // Pass 1: the k smallest bounds (ties to the smaller index).
  first.resize(k);
  firstlb.resize(k);
  KSmallest<double> smallest_bounds{k, 0, firstlb.data(), first.data()};
  for (std::size_t i = 0; i < n; ++i) smallest_bounds.offer(lb[i], static_cast<std::uint32_t>(i));
  const std::size_t nf = smallest_bounds.found;
  KSmallest<float> best{k, 0, dist, idx};
  for (std::size_t a = 0; a < nf; ++a)
    best.offer(squared_distance(X_.data() + static_cast<std::size_t>(first[a]) * d, x, d), first[a]);
  // Pass 2: every other sample the bound cannot exclude.
  for (std::size_t i = 0; i < n; ++i) {
    if (lb[i] * kMargin > static_cast<double>(best.dist[k - 1])) continue;
    if (std::find(first.begin(), first.begin() + static_cast<std::ptrdiff_t>(nf), static_cast<std::uint32_t>(i)) !=
        first.begin() + static_cast<std::ptrdiff_t>(nf))
      continue;
    best.offer(squared_distance(X_.data() + i * static_cast<std::size_t>(d), x, d), static_cast<std::uint32_t>(i));
  }
  return best.found;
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
