#include "graspml/learn/svm.hpp"

#include <libsvm/svm.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstdint>
#include <mutex>
#if defined(__linux__)
#include <sys/mman.h>
#endif

#include "graspml/learn/blob.hpp"
#include "graspml/learn/cross_validation.hpp"
#include "graspml/learn/params.hpp"
#include "graspml/learn/svm_solver.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/parallel.hpp"

namespace graspml::learn {

namespace {
// libsvm prints progress to stdout by default; stdout carries results only.
void silent_print(const char*) {}

// libsvm's Platt estimate shuffles with rand(); srand + svm_train must not
// interleave between threads (grid search trains in parallel).
std::mutex& libsvm_mutex() {
  static std::mutex m;
  return m;
}
}  // namespace

struct SvmClassifier::Impl {
  int d = 0;
  // Model storage owned here (not by libsvm): dense SVs with index -1 ends.
  std::vector<svm_node> nodes;
  std::vector<svm_node*> sv;
  std::vector<double> coef, rho, probA, probB;
  std::vector<int> label, nSV;
  svm_parameter param{};
  svm_model model{};
  double* coef_ptr = nullptr;
  // Dense copy for prediction: support vectors dimension-major (svt[j * l + i]
  // is coordinate j of SV i), so the squared distances to all SVs accumulate
  // one dimension at a time over contiguous memory (vectorised), in libsvm's
  // own summation order.
  // Trained on float features, every SV coordinate is a float: stored as
  // float (half the memory traffic per prediction) and widened exactly. A
  // loaded state whose values are not all floats keeps them as double.
  std::vector<double> svt;
  std::vector<float> svt_f;

  void link() {
    sv.resize(nSV[0] + nSV[1]);
    for (std::size_t i = 0; i < sv.size(); ++i) sv[i] = nodes.data() + i * (d + 1);
    coef_ptr = coef.data();
    model = svm_model{};
    model.param = param;
    model.nr_class = 2;
    model.l = static_cast<int>(sv.size());
    model.SV = sv.data();
    model.sv_coef = &coef_ptr;
    model.rho = rho.data();
    model.probA = probA.empty() ? nullptr : probA.data();
    model.probB = probB.empty() ? nullptr : probB.data();
    model.sv_indices = nullptr;
    model.label = label.data();
    model.nSV = nSV.data();
    model.free_sv = 0;
    const std::size_t l = sv.size();
    svt.assign(l * static_cast<std::size_t>(d), 0.0);
    bool all_float = true;
    for (std::size_t i = 0; i < l; ++i)
      for (int j = 0; j < d; ++j) {
        const double v = nodes[i * (d + 1) + j].value;
        svt[static_cast<std::size_t>(j) * l + i] = v;
        all_float = all_float && static_cast<double>(static_cast<float>(v)) == v;
      }
    svt_f.clear();
    if (all_float) {
      svt_f.assign(svt.begin(), svt.end());
      svt.clear();
      svt.shrink_to_fit();
    }
  }
};

SvmClassifier::SvmClassifier(const nlohmann::json& p) : params_(p), impl_(std::make_unique<Impl>()) {
  using namespace detail;
  auto& prm = impl_->param;
  prm.svm_type = C_SVC;
  prm.kernel_type = RBF;
  prm.degree = 3;
  prm.coef0 = 0;
  prm.C = param_number(p, "svm", "C", 0, 1e12, true);
  prm.gamma = param_number(p, "svm", "gamma", 0, 1e12, true);
  prm.eps = param_number(p, "svm", "eps", 0, 1, true);
  prm.cache_size = param_number(p, "svm", "cache_mb", 0, 1e6, true);
  prm.shrinking = param_bool(p, "svm", "shrinking") ? 1 : 0;
  prm.probability = param_bool(p, "svm", "probability") ? 1 : 0;
  // Optional (bundles written before it existed lack it): memory budget of the
  // precomputed kernel matrix handed to libsvm; 0 = always libsvm's own kernel.
  kernel_matrix_mb_ = p.contains("kernel_matrix_mb") ? param_number(p, "svm", "kernel_matrix_mb", 0, 1e7) : 1536.0;
  // Optional: "own" runs libsvm's Platt cross-validation step by step here
  // with a private rand() (thread-safe, same result); "libsvm" leaves it to
  // svm_train under a process-wide lock (the reference in the unit tests).
  platt_cv_ = p.contains("platt_cv") ? param_choice(p, "svm", "platt_cv", {"own", "libsvm"}) : std::string("own");
  // Optional: "own" trains with the SMO solver of svm_solver.cpp on the dense
  // Gram matrix (libsvm 3.24's algorithm, bit-identical results), "libsvm"
  // with libsvm's svm_train (the reference in the unit tests).
  solver_ = p.contains("solver") ? param_choice(p, "svm", "solver", {"own", "libsvm"}) : std::string("own");
  prm.nr_weight = 0;
  prm.weight_label = nullptr;
  prm.weight = nullptr;
  prm.nu = 0.5;
  prm.p = 0.1;
  svm_problem dummy{};
  if (const char* err = svm_check_parameter(&dummy, &prm)) throw UsageError(std::string("svm: ") + err);
}

SvmClassifier::~SvmClassifier() = default;

namespace {
// Squared distances from q to every support vector, d2[i] = Σ_j (q_j - sv_ij)²
// summed over j in order — the same operations and order as libsvm's
// Kernel::k_function for RBF, so d2 is bit-identical to libsvm's. The loop runs
// over SVs (contiguous in svt), so it vectorises without reassociation; the
// translation unit is compiled with -ffp-contract=off so no FMA changes the
// rounding. GCC builds clones for AVX-512 / AVX2 chosen at load time.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
__attribute__((target_clones("avx512f", "avx2", "default")))
#endif
void squared_distances(const double* svt, std::size_t l, int d, const double* q, double* d2) {
  for (std::size_t i = 0; i < l; ++i) d2[i] = 0.0;
  for (int j = 0; j < d; ++j) {
    const double* s = svt + static_cast<std::size_t>(j) * l;
    const double qj = q[j];
    for (std::size_t i = 0; i < l; ++i) {
      const double t = qj - s[i];
      d2[i] += t * t;
    }
  }
}
// The same with float-stored SVs, widened to double before any arithmetic.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
__attribute__((target_clones("avx512f", "avx2", "default")))
#endif
void squared_distances_f(const float* svt, std::size_t l, int d, const double* q, double* d2) {
  for (std::size_t i = 0; i < l; ++i) d2[i] = 0.0;
  for (int j = 0; j < d; ++j) {
    const float* s = svt + static_cast<std::size_t>(j) * l;
    const double qj = q[j];
    for (std::size_t i = 0; i < l; ++i) {
      const double t = qj - static_cast<double>(s[i]);
      d2[i] += t * t;
    }
  }
}

// libsvm 3.24's sigmoid_predict (Platt's sigmoid, written to avoid
// cancellation in 1 - p).
double sigmoid_predict(double dec, double A, double B) {
  const double fApB = dec * A + B;
  if (fApB >= 0) return std::exp(-fApB) / (1.0 + std::exp(-fApB));
  return 1.0 / (1 + std::exp(fApB));
}

#if defined(__GLIBC__)
// glibc's rand() after srand(seed) with private state: rand() is random_r on a
// TYPE_3 state of 128 bytes, which initstate_r with a 128-byte buffer also
// selects, so the sequence is the same (unit test Svm.OwnPlattEqualsLibsvmPlatt).
class GlibcRand {
 public:
  explicit GlibcRand(unsigned seed) { initstate_r(seed, state_, sizeof state_, &buf_); }
  int operator()() {
    std::int32_t r = 0;
    random_r(&buf_, &r);
    return r;
  }

 private:
  random_data buf_{};
  char state_[128]{};
};
constexpr bool kPrivateRand = true;
#else
class GlibcRand {
 public:
  explicit GlibcRand(unsigned) {}
  int operator()() { return 0; }
};
constexpr bool kPrivateRand = false;
#endif

// libsvm 3.24's sigmoid_train: Platt's sigmoid fitted by Newton's method with
// backtracking (Lin, Lin & Weng 2007), targets smoothed by the class priors.
void sigmoid_train(int l, const double* dec, const double* labels, double& A, double& B) {
  double prior1 = 0, prior0 = 0;
  for (int i = 0; i < l; ++i) (labels[i] > 0 ? prior1 : prior0) += 1;
  const int max_iter = 100;
  const double min_step = 1e-10, sigma = 1e-12, eps = 1e-5;
  const double hiTarget = (prior1 + 1.0) / (prior1 + 2.0), loTarget = 1 / (prior0 + 2.0);
  std::vector<double> t(l);
  A = 0.0;
  B = std::log((prior0 + 1.0) / (prior1 + 1.0));
  double fval = 0.0;
  for (int i = 0; i < l; ++i) {
    t[i] = labels[i] > 0 ? hiTarget : loTarget;
    const double fApB = dec[i] * A + B;
    if (fApB >= 0)
      fval += t[i] * fApB + std::log(1 + std::exp(-fApB));
    else
      fval += (t[i] - 1) * fApB + std::log(1 + std::exp(fApB));
  }
  for (int iter = 0; iter < max_iter; ++iter) {
    double h11 = sigma, h22 = sigma, h21 = 0.0, g1 = 0.0, g2 = 0.0;
    for (int i = 0; i < l; ++i) {
      const double fApB = dec[i] * A + B;
      double p, q;
      if (fApB >= 0) {
        p = std::exp(-fApB) / (1.0 + std::exp(-fApB));
        q = 1.0 / (1.0 + std::exp(-fApB));
      } else {
        p = 1.0 / (1.0 + std::exp(fApB));
        q = std::exp(fApB) / (1.0 + std::exp(fApB));
      }
      const double d2 = p * q;
      h11 += dec[i] * dec[i] * d2;
      h22 += d2;
      h21 += dec[i] * d2;
      const double d1 = t[i] - p;
      g1 += dec[i] * d1;
      g2 += d1;
    }
    if (std::fabs(g1) < eps && std::fabs(g2) < eps) break;
    const double det = h11 * h22 - h21 * h21;
    const double dA = -(h22 * g1 - h21 * g2) / det;
    const double dB = -(-h21 * g1 + h11 * g2) / det;
    const double gd = g1 * dA + g2 * dB;
    double stepsize = 1;
    while (stepsize >= min_step) {
      const double newA = A + stepsize * dA, newB = B + stepsize * dB;
      double newf = 0.0;
      for (int i = 0; i < l; ++i) {
        const double fApB = dec[i] * newA + newB;
        if (fApB >= 0)
          newf += t[i] * fApB + std::log(1 + std::exp(-fApB));
        else
          newf += (t[i] - 1) * fApB + std::log(1 + std::exp(fApB));
      }
      if (newf < fval + 0.0001 * stepsize * gd) {
        A = newA;
        B = newB;
        fval = newf;
        break;
      }
      stepsize = stepsize / 2.0;
    }
    if (stepsize < min_step) break;  // line search fails: keep the last A, B (as libsvm)
  }
}

// libsvm 3.24's svm_binary_svc_probability for a two-class problem of l
// samples with labels y (+1 for label[0], -1 for label[1], rows grouped by
// class as svm_train builds it): shuffle with rand(), five folds, each trained
// with C = 1 and class weights Cp, Cn (train_fold), decision values of the
// held-out fold, then sigmoid_train. Done here only so that the shuffle uses a
// private generator: libsvm's rand() is process-global, so it had to be
// trained under one lock and folds could not train in parallel. Same
// operations in the same order, so A and B equal libsvm's (unit test
// Svm.OwnPlattEqualsLibsvmPlatt). train_fold(train, heldout, dec) trains on the
// problem positions `train` and writes the decision value of each position in
// `heldout` (already multiplied by the fold model's label[0], as libsvm) to
// dec[position].
template <class TrainFold>
void platt_probability(int l, const double* y, unsigned seed, TrainFold&& train_fold, double& probA, double& probB) {
  const int nr_fold = 5;
  std::vector<int> perm(l);
  std::vector<double> dec(l);
  GlibcRand rnd(seed);
  for (int i = 0; i < l; ++i) perm[i] = i;
  for (int i = 0; i < l; ++i) std::swap(perm[i], perm[i + rnd() % (l - i)]);
  std::vector<int> train, heldout;
  for (int f = 0; f < nr_fold; ++f) {
    const int begin = f * l / nr_fold, end = (f + 1) * l / nr_fold;
    train.clear();
    heldout.assign(perm.begin() + begin, perm.begin() + end);
    for (int j = 0; j < l; ++j)
      if (j < begin || j >= end) train.push_back(perm[j]);
    int p_count = 0, n_count = 0;
    for (int t : train) (y[t] > 0 ? p_count : n_count)++;
    if (p_count == 0 && n_count == 0) {
      for (int t : heldout) dec[t] = 0;
    } else if (p_count > 0 && n_count == 0) {
      for (int t : heldout) dec[t] = 1;
    } else if (p_count == 0 && n_count > 0) {
      for (int t : heldout) dec[t] = -1;
    } else {
      train_fold(train, heldout, dec);
    }
  }
  sigmoid_train(l, dec.data(), y, probA, probB);
}

// The fold trainings through libsvm (svm_train on the sub-problem).
void binary_svc_probability(const svm_problem& prob, const svm_parameter& param, double Cp, double Cn, unsigned seed,
                            double& probA, double& probB) {
  auto fold = [&](const std::vector<int>& train, const std::vector<int>& heldout, std::vector<double>& dec) {
    std::vector<svm_node*> sx;
    std::vector<double> sy;
    for (int t : train) {
      sx.push_back(prob.x[t]);
      sy.push_back(prob.y[t]);
    }
    svm_problem sub{static_cast<int>(sx.size()), sy.data(), sx.data()};
    svm_parameter sp = param;
    sp.probability = 0;
    sp.C = 1.0;
    int wl[2] = {+1, -1};
    double w[2] = {Cp, Cn};
    sp.nr_weight = 2;
    sp.weight_label = wl;
    sp.weight = w;
    svm_model* sm = svm_train(&sub, &sp);
    for (int t : heldout) {
      svm_predict_values(sm, prob.x[t], &dec[t]);
      dec[t] *= sm->label[0];  // +1/-1 order, as libsvm
    }
    svm_free_and_destroy_model(&sm);
  };
  platt_probability(prob.l, prob.y, seed, fold, probA, probB);
}

// The same fold trainings through the own solver (svm_solver.cpp) on the
// dense Gram matrix g; rows[t] is the Gram row of problem position t.
void binary_svc_probability(const smo::Gram& g, const int* rows, const double* y, int l, const svm_parameter& param,
                            double Cp, double Cn, unsigned seed, double& probA, double& probB) {
  auto fold = [&](const std::vector<int>& train, const std::vector<int>& heldout, std::vector<double>& dec) {
    std::vector<int> sr;
    std::vector<double> sy;
    for (int t : train) {
      sr.push_back(rows[t]);
      sy.push_back(y[t]);
    }
    const int wl[2] = {+1, -1};
    const double w[2] = {Cp, Cn};
    const smo::BinaryModel sm = smo::train_binary(g, sr.data(), sy.data(), static_cast<int>(sr.size()), 1.0, 2, wl, w,
                                                  param.eps, param.shrinking != 0);
    for (int t : heldout) dec[t] = sm.decision(g, rows[t]) * sm.label[0];
  };
  platt_probability(l, y, seed, fold, probA, probB);
}

// Storage of the precomputed problem. libsvm reads K(i, j) as
// x[i][x[j][0].value].value, so every kernel value it fetches also touches the
// first node of another row, rows n * 16 bytes apart: with 4 KB pages nearly
// every fetch is a TLB miss. Transparent huge pages (2 MB) where the kernel
// allows them on request (madvise) remove most of them.
// The buffer is kept per thread and reused by the next training that fits in
// it: a fresh one costs the kernel's zeroing of every page (≈ 15 % of a fit).
template <class T>
struct HugeBuffer {
  T* data = nullptr;
  std::size_t capacity = 0;  // elements
  HugeBuffer() = default;
  HugeBuffer(const HugeBuffer&) = delete;
  HugeBuffer& operator=(const HugeBuffer&) = delete;
  ~HugeBuffer() { std::free(data); }
  void allocate(std::size_t count) {
    if (count <= capacity) return;
    std::free(data);
    data = nullptr;
    capacity = 0;
    constexpr std::size_t huge = std::size_t{2} << 20;
    const std::size_t bytes = (count * sizeof(T) + huge - 1) / huge * huge;
    data = static_cast<T*>(std::aligned_alloc(huge, bytes));
    if (!data) throw std::bad_alloc();
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    madvise(data, bytes, MADV_HUGEPAGE);  // advice only: without THP it is ignored
#endif
    capacity = bytes / sizeof(T);
  }
};
using NodeBuffer = HugeBuffer<svm_node>;

// The RBF Gram matrix of X (n x d): at(i, j) = K(x_i, x_j) for all i, j. The
// kernel is exp(-γ (|x_i|² + |x_j|² - 2 x_i·x_j)), the formula libsvm's own
// training kernel (Kernel::kernel_rbf) uses, with the dot products from one
// Eigen matrix product per block of rows instead of libsvm's sparse merge
// loop. K is symmetric: each block of rows is computed from its diagonal on
// (columns j >= the block's first row), the rest copied from the transposed
// entries, in tiles (a column-wise copy would miss the cache on every value).
// Both solvers' matrices come from this one function, so they hold the same
// values; where the product's rounding is not symmetric inside a diagonal
// block, both read row i as libsvm's kernel_precomputed does.
template <class At>
void gram_fill(const Matrix& X, double gamma, At&& at) {
  const Eigen::Index n = X.rows();
  using MatD = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const MatD Xd = X.cast<double>();
  const Eigen::VectorXd sq = Xd.rowwise().squaredNorm();
  const Eigen::Index block = 256;
  MatD G;
  Eigen::ArrayXd k;
  for (Eigen::Index b = 0; b < n; b += block) {
    const Eigen::Index m = std::min(block, n - b), w = n - b;
    G.noalias() = Xd.middleRows(b, m) * Xd.middleRows(b, w).transpose();
    for (Eigen::Index r = 0; r < m; ++r) {
      const Eigen::Index i = b + r;
      k = (-gamma * ((sq[i] + sq.segment(b, w).array()).transpose() - 2 * G.row(r).array())).exp();
      for (Eigen::Index j = 0; j < w; ++j) at(i, b + j) = k[j];
    }
  }
  const Eigen::Index tile = 64;
  for (Eigen::Index b = block; b < n; b += block) {
    const Eigen::Index end = std::min(b + block, n);
    for (Eigen::Index i0 = b; i0 < end; i0 += tile)
      for (Eigen::Index j0 = 0; j0 < b; j0 += tile)
        for (Eigen::Index i = i0; i < std::min(i0 + tile, end); ++i)
          for (Eigen::Index j = j0; j < std::min(j0 + tile, b); ++j) at(i, j) = at(j, i);
  }
}

// ... as libsvm's PRECOMPUTED problem: row i is {0: i + 1 (the sample's serial
// number), 1..n: K(x_i, x_j), -1}.
void gram_nodes(const Matrix& X, double gamma, NodeBuffer& nodes) {
  const Eigen::Index n = X.rows();
  const std::size_t stride = static_cast<std::size_t>(n) + 2;
  nodes.allocate(stride * static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) {
    svm_node* row = nodes.data + static_cast<std::size_t>(i) * stride;
    row[0] = {0, static_cast<double>(i + 1)};
    for (Eigen::Index j = 0; j < n; ++j) row[j + 1].index = static_cast<int>(j + 1);
    row[n + 1] = {-1, 0.0};
  }
  gram_fill(X, gamma, [&](Eigen::Index i, Eigen::Index j) -> double& {
    return nodes.data[static_cast<std::size_t>(i) * stride + static_cast<std::size_t>(j) + 1].value;
  });
}

// ... as a dense row-major n x n matrix for the own solver (8 bytes a value,
// half of the node form's 16).
void gram_dense(const Matrix& X, double gamma, HugeBuffer<double>& K) {
  const Eigen::Index n = X.rows();
  K.allocate(static_cast<std::size_t>(n) * static_cast<std::size_t>(n));
  gram_fill(X, gamma, [&](Eigen::Index i, Eigen::Index j) -> double& {
    return K.data[static_cast<std::size_t>(i) * static_cast<std::size_t>(n) + static_cast<std::size_t>(j)];
  });
}
}  // namespace

void SvmClassifier::fit_impl(const Matrix& X, const std::vector<int>& y, const FitOptions& opt) {
  const int n = static_cast<int>(X.rows());
  const int d = static_cast<int>(X.cols());
  svm_parameter prm = impl_->param;
  // libsvm evaluates the RBF kernel through its sparse node lists (a merge
  // loop per pair), and with probability outputs it trains six times (five for
  // Platt's internal CV, then the final model) recomputing the kernel each time.
  // Handing it the Gram matrix once (PRECOMPUTED) leaves the SMO solver and
  // Platt's fit untouched and costs one Eigen product; within the memory budget
  // only (n² nodes of 16 bytes). Benchmark in docs/classifiers.md.
  int wl[2] = {0, 1};
  double w[2] = {opt.class_weight[0], opt.class_weight[1]};
  if (w[0] != 1.0 || w[1] != 1.0) {
    prm.nr_weight = 2;
    prm.weight_label = wl;
    prm.weight = w;
  }
  const auto seed = static_cast<unsigned>(opt.seed ^ (opt.seed >> 32));
  // The own solver (svm_solver.cpp): libsvm's SMO on the dense Gram matrix
  // (n² doubles) instead of libsvm's row cache, which reads every kernel value
  // through x[i][x[j][0].value] (a cache miss per value) and page-faults its
  // rows in. Same alphas, rho, Platt A and B (unit tests SvmSolver.*).
  const double dense_mb = 8.0 * n * static_cast<double>(n) / (1024.0 * 1024.0);
  // Within the kernel_matrix_mb budget only; platt_cv "libsvm" (svm_train's
  // own Platt estimate with the global rand()) needs libsvm's svm_train.
  const bool own_platt_possible = !prm.probability || (kPrivateRand && platt_cv_ == "own");
  if (solver_ == "own" && kernel_matrix_mb_ > 0 && dense_mb <= kernel_matrix_mb_ && own_platt_possible) {
    thread_local HugeBuffer<double> K;
    gram_dense(X, prm.gamma, K);
    const smo::Gram g{K.data, static_cast<std::size_t>(n)};
    std::vector<double> ys(n);
    std::vector<int> rows(n);
    for (int i = 0; i < n; ++i) {
      ys[i] = y[i];
      rows[i] = i;
    }
    double probA = 0, probB = 0;
    if (prm.probability) {
      // svm_train's order: Platt's estimate on the class-grouped problem
      // (label[0] = the class of the first sample), then the final model.
      const double first = ys[0];
      std::vector<int> gr;
      std::vector<double> gy;
      for (int pass = 0; pass < 2; ++pass)
        for (int i = 0; i < n; ++i)
          if ((ys[i] == first) == (pass == 0)) {
            gr.push_back(i);
            gy.push_back(pass == 0 ? +1.0 : -1.0);
          }
      auto weighted_c = [&](double label) {
        for (int k = 0; k < prm.nr_weight; ++k)
          if (prm.weight_label[k] == static_cast<int>(label)) return prm.C * prm.weight[k];
        return prm.C;
      };
      binary_svc_probability(g, gr.data(), gy.data(), n, prm, weighted_c(first), weighted_c(1 - first), seed, probA,
                             probB);
    }
    const smo::BinaryModel m = smo::train_binary(g, rows.data(), ys.data(), n, prm.C, prm.nr_weight, prm.weight_label,
                                                 prm.weight, prm.eps, prm.shrinking != 0);
    Impl& s = *impl_;
    s.d = d;
    s.label = {m.label[0], m.label[1]};
    s.nSV = {m.nSV[0], m.nSV[1]};
    s.rho = {m.rho};
    s.coef = m.coef;
    s.probA.clear();
    s.probB.clear();
    if (prm.probability) {
      s.probA = {probA};
      s.probB = {probB};
    }
    s.nodes.resize(m.sv.size() * static_cast<std::size_t>(d + 1));
    for (std::size_t i = 0; i < m.sv.size(); ++i) {
      svm_node* r = s.nodes.data() + i * static_cast<std::size_t>(d + 1);
      for (int j = 0; j < d; ++j) r[j] = {j + 1, static_cast<double>(X(m.sv[i], j))};
      r[d] = {-1, 0.0};
    }
    s.link();
    return;
  }
  const double gram_mb = 16.0 * (static_cast<double>(n) + 2) * n / (1024.0 * 1024.0);
  const bool precomputed = kernel_matrix_mb_ > 0 && gram_mb <= kernel_matrix_mb_;
  std::vector<svm_node> xs;
  thread_local NodeBuffer gram;
  std::vector<svm_node*> rows(n);
  std::vector<double> ys(n);
  if (precomputed) {
    gram_nodes(X, prm.gamma, gram);
    prm.kernel_type = PRECOMPUTED;
    for (int i = 0; i < n; ++i) rows[i] = gram.data + static_cast<std::size_t>(i) * (n + 2);
  } else {
    xs.resize(static_cast<std::size_t>(n) * (d + 1));
    for (int i = 0; i < n; ++i) {
      svm_node* r = xs.data() + static_cast<std::size_t>(i) * (d + 1);
      for (int j = 0; j < d; ++j) r[j] = {j + 1, static_cast<double>(X(i, j))};
      r[d] = {-1, 0.0};
      rows[i] = r;
    }
  }
  for (int i = 0; i < n; ++i) ys[i] = y[i];
  svm_problem prob{n, ys.data(), rows.data()};
  if (const char* err = svm_check_parameter(&prob, &prm)) throw UsageError(std::string("svm: ") + err);
  static std::once_flag quiet;
  std::call_once(quiet, [] { svm_set_print_string_function(&silent_print); });
  svm_model* m = nullptr;
  double probA = 0, probB = 0;
  const bool own_platt = prm.probability && kPrivateRand && platt_cv_ == "own";
  if (own_platt) {
    // svm_train's own order: Platt's estimate on the class-grouped problem
    // (label[0] = the class of the first sample), then the final model.
    const double first = ys[0];
    std::vector<svm_node*> gx;
    std::vector<double> gy;
    for (int pass = 0; pass < 2; ++pass)
      for (int i = 0; i < n; ++i)
        if ((ys[i] == first) == (pass == 0)) {
          gx.push_back(rows[i]);
          gy.push_back(pass == 0 ? +1.0 : -1.0);
        }
    auto weighted_c = [&](double label) {
      for (int k = 0; k < prm.nr_weight; ++k)
        if (prm.weight_label[k] == static_cast<int>(label)) return prm.C * prm.weight[k];
      return prm.C;
    };
    svm_problem grouped{n, gy.data(), gx.data()};
    binary_svc_probability(grouped, prm, weighted_c(first), weighted_c(1 - first), seed, probA, probB);
    prm.probability = 0;
    m = svm_train(&prob, &prm);
  } else if (prm.probability) {
    std::lock_guard<std::mutex> lock(libsvm_mutex());
    std::srand(seed);
    m = svm_train(&prob, &prm);
  } else {
    m = svm_train(&prob, &prm);  // no rand() without probabilities: no lock
  }
  if (!m) throw Error("svm: libsvm failed to train");
  // Copy the model out of libsvm (its SVs point into `xs`, freed on return).
  // A precomputed model's SV holds the sample's serial number; the stored
  // model is the equivalent RBF model over the original feature vectors.
  Impl& s = *impl_;
  s.d = d;
  s.label.assign(m->label, m->label + 2);
  s.nSV.assign(m->nSV, m->nSV + 2);
  s.rho.assign(m->rho, m->rho + 1);
  s.coef.assign(m->sv_coef[0], m->sv_coef[0] + m->l);
  s.probA.clear();
  s.probB.clear();
  if (m->probA) s.probA.assign(m->probA, m->probA + 1);
  if (m->probB) s.probB.assign(m->probB, m->probB + 1);
  if (own_platt) {
    s.probA = {probA};
    s.probB = {probB};
  }
  s.nodes.resize(static_cast<std::size_t>(m->l) * (d + 1));
  for (int i = 0; i < m->l; ++i) {
    svm_node* r = s.nodes.data() + static_cast<std::size_t>(i) * (d + 1);
    if (precomputed) {
      const int row = static_cast<int>(m->SV[i][0].value) - 1;
      for (int j = 0; j < d; ++j) r[j] = {j + 1, static_cast<double>(X(row, j))};
      r[d] = {-1, 0.0};
    } else {
      std::copy(m->SV[i], m->SV[i] + d + 1, r);
    }
  }
  svm_free_and_destroy_model(&m);
  s.link();
}

double SvmClassifier::decision_value(const float* x) const {
  const Impl& s = *impl_;
  const std::size_t l = s.sv.size();
  double qbuf[512];
  std::vector<double> qv;
  double* q = qbuf;
  if (s.d > 512) {
    qv.resize(s.d);
    q = qv.data();
  }
  for (int j = 0; j < s.d; ++j) q[j] = x[j];
  thread_local std::vector<double> d2;
  d2.resize(l);
  if (!s.svt_f.empty())
    squared_distances_f(s.svt_f.data(), l, s.d, q, d2.data());
  else
    squared_distances(s.svt.data(), l, s.d, q, d2.data());
  // Σ α_i y_i exp(-γ d²_i) - ρ as svm_predict_values; Eigen's vectorised exp
  // and dot order differ from libsvm's scalar loop by a few ulps only.
  const Eigen::Map<const Eigen::ArrayXd> dist(d2.data(), static_cast<Eigen::Index>(l));
  const Eigen::Map<const Eigen::ArrayXd> coef(s.coef.data(), static_cast<Eigen::Index>(l));
  const double dec = (coef * (-s.param.gamma * dist).exp()).sum() - s.rho[0];
  // libsvm's decision value is positive towards label[0].
  return s.label[0] == 1 ? dec : -dec;
}

double SvmClassifier::probability(const float* x) const {
  const Impl& s = *impl_;
  const double dec = decision_value(x);
  if (s.probA.empty()) return 1.0 / (1.0 + std::exp(-dec));
  // svm_predict_probability (libsvm >= 3.22) for two classes: the pairwise
  // Platt probability of label[0], clamped to [1e-7, 1 - 1e-7], is the result
  // (pairwise coupling is only run for more than two classes).
  const double dec0 = s.label[0] == 1 ? dec : -dec;
  const double p0 = std::min(std::max(sigmoid_predict(dec0, s.probA[0], s.probB[0]), 1e-7), 1 - 1e-7);
  return s.label[0] == 1 ? p0 : 1 - p0;
}

int SvmClassifier::predict(const float* x) const {
  const Impl& s = *impl_;
  const double dec = decision_value(x);
  const double dec0 = s.label[0] == 1 ? dec : -dec;  // libsvm's sign: towards label[0]
  if (!s.probA.empty()) {
    // svm_predict_probability's label: label[1] only if its probability
    // 1 - p0 is strictly larger.
    const double p0 = std::min(std::max(sigmoid_predict(dec0, s.probA[0], s.probB[0]), 1e-7), 1 - 1e-7);
    return 1 - p0 > p0 ? s.label[1] : s.label[0];
  }
  // svm_predict for two classes: label[0] when the decision value is > 0.
  return dec0 > 0 ? s.label[0] : s.label[1];
}

double SvmClassifier::libsvm_probability(const float* x) const {
  const Impl& s = *impl_;
  std::vector<svm_node> q(s.d + 1);
  for (int j = 0; j < s.d; ++j) q[j] = {j + 1, static_cast<double>(x[j])};
  q[s.d] = {-1, 0.0};
  if (!s.model.probA) {
    double dec = 0;
    svm_predict_values(&s.model, q.data(), &dec);
    return 1.0 / (1.0 + std::exp(-(s.label[0] == 1 ? dec : -dec)));
  }
  double pr[2];
  svm_predict_probability(&s.model, q.data(), pr);
  return s.label[0] == 1 ? pr[0] : pr[1];
}

int SvmClassifier::libsvm_predict(const float* x) const {
  const Impl& s = *impl_;
  std::vector<svm_node> q(s.d + 1);
  for (int j = 0; j < s.d; ++j) q[j] = {j + 1, static_cast<double>(x[j])};
  q[s.d] = {-1, 0.0};
  if (s.model.probA) {
    double pr[2];
    return static_cast<int>(svm_predict_probability(&s.model, q.data(), pr));
  }
  return static_cast<int>(svm_predict(&s.model, q.data()));
}

std::size_t SvmClassifier::support_vector_count() const { return impl_->sv.size(); }

std::vector<double> SvmClassifier::platt_parameters() const {
  if (impl_->probA.empty()) return {};
  return {impl_->probA[0], impl_->probB[0]};
}

nlohmann::json SvmClassifier::save_state() const {
  const Impl& s = *impl_;
  std::vector<double> svs;
  svs.reserve(s.sv.size() * s.d);
  for (auto* r : s.sv)
    for (int j = 0; j < s.d; ++j) svs.push_back(r[j].value);
  nlohmann::json j = {{"dims", s.d},
                      {"label", s.label},
                      {"nSV", s.nSV},
                      {"rho", blob_f64(s.rho)},
                      {"sv_coef", blob_f64(s.coef)},
                      {"SV", blob_f64(svs, {static_cast<std::int64_t>(s.sv.size()), s.d})}};
  if (!s.probA.empty()) {
    j["probA"] = blob_f64(s.probA);
    j["probB"] = blob_f64(s.probB);
  }
  return j;
}

void SvmClassifier::load_state(const nlohmann::json& st) {
  const std::string where = "svm state";
  Impl& s = *impl_;
  s.d = require(st, "dims", where).get<int>();
  s.label = require(st, "label", where).get<std::vector<int>>();
  s.nSV = require(st, "nSV", where).get<std::vector<int>>();
  if (s.d <= 0 || s.label.size() != 2 || s.nSV.size() != 2 || s.nSV[0] < 0 || s.nSV[1] < 0)
    throw FormatError(where, "bad dims/label/nSV");
  const long long l = s.nSV[0] + s.nSV[1];
  s.rho = unblob_f64(require(st, "rho", where), where + " rho", 1);
  s.coef = unblob_f64(require(st, "sv_coef", where), where + " sv_coef", l);
  const auto svs = unblob_f64(require(st, "SV", where), where + " SV", l * s.d);
  s.probA.clear();
  s.probB.clear();
  if (st.contains("probA")) {
    s.probA = unblob_f64(st["probA"], where + " probA", 1);
    s.probB = unblob_f64(require(st, "probB", where), where + " probB", 1);
  }
  s.nodes.resize(static_cast<std::size_t>(l) * (s.d + 1));
  for (long long i = 0; i < l; ++i) {
    svm_node* r = s.nodes.data() + i * (s.d + 1);
    for (int j = 0; j < s.d; ++j) r[j] = {j + 1, svs[i * s.d + j]};
    r[s.d] = {-1, 0.0};
  }
  s.link();
  dims_ = s.d;
}

void SvmClassifier::write_libsvm_model(const std::string& path) const {
  if (!fitted()) throw Error("svm: model is not fitted");
  if (svm_save_model(path.c_str(), &impl_->model) != 0) throw IoError("cannot write libsvm model " + path);
}

std::vector<GridCell> svm_grid_search(const nlohmann::json& svm_params, const Matrix& X, const std::vector<int>& y,
                                      const FitOptions& opt, GridCell* best, int threads,
                                      const ClassifierFactory& make_model) {
  using namespace detail;
  const auto& g = param(svm_params, "svm", "grid");
  auto range = [&](const char* key) {
    const auto& r = param(g, "svm.grid", key);
    if (!r.is_array() || r.size() != 3 || !r[0].is_number() || !r[1].is_number() || !r[2].is_number() ||
        r[2].get<double>() == 0)
      throw UsageError(std::string("svm.grid.") + key + " must be [begin, end, step] with step != 0");
    std::vector<double> v;
    const double b = r[0], e = r[1], s = r[2];
    for (double x = b; s > 0 ? x <= e + 1e-9 : x >= e - 1e-9; x += s) v.push_back(x);
    return v;
  };
  const auto cs = range("log2c");
  const auto gs = range("log2g");
  const int folds = param_int(g, "svm.grid", "folds", 2, 100);
  const auto fold_of = stratified_folds(y, folds, opt.seed);
  std::vector<GridCell> cells;
  for (double c : cs)
    for (double gm : gs) cells.push_back({c, gm, 0.0});
  util::parallel_for(
      cells.size(),
      [&](std::size_t i) {
        nlohmann::json p = svm_params;
        p["C"] = std::exp2(cells[i].log2c);
        p["gamma"] = std::exp2(cells[i].log2g);
        p["probability"] = false;  // as grid.py: svm-train -v without -b
        auto make = [&] {
          return make_model ? make_model(p) : std::unique_ptr<Classifier>(new SvmClassifier(p));
        };
        cells[i].accuracy = cross_validation_accuracy(make, X, y, fold_of, opt, 1);
      },
      threads);
  if (best) {
    *best = cells.front();
    for (const auto& c : cells)
      if (c.accuracy > best->accuracy) *best = c;
  }
  return cells;
}

}  // namespace graspml::learn
