#include "graspml/learn/gmm.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>

#include "graspml/learn/blob.hpp"
#include "graspml/learn/params.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/rng.hpp"

namespace graspml::learn {

namespace {
constexpr double kLog2Pi = 1.8378770664093454836;

// Seeded k-means++ seeding followed by Lloyd iterations: hard assignments
// used as the initial responsibilities of EM (as scikit-learn's default).
std::vector<int> kmeans_labels(const Eigen::MatrixXd& X, int K, std::uint64_t seed) {
  const Eigen::Index n = X.rows();
  util::Rng rng(seed);
  Eigen::MatrixXd C(K, X.cols());
  C.row(0) = X.row(static_cast<Eigen::Index>(rng.below(n)));
  Eigen::VectorXd best = (X.rowwise() - C.row(0)).rowwise().squaredNorm();
  for (int k = 1; k < K; ++k) {
    const double total = best.sum();
    Eigen::Index pick = 0;
    if (total > 0) {
      double u = rng.uniform() * total;
      for (pick = 0; pick < n - 1; ++pick) {
        u -= best[pick];
        if (u < 0) break;
      }
    } else {
      pick = static_cast<Eigen::Index>(rng.below(n));
    }
    C.row(k) = X.row(pick);
    best = best.cwiseMin((X.rowwise() - C.row(k)).rowwise().squaredNorm());
  }
  std::vector<int> label(n, 0);
  for (int it = 0; it < 100; ++it) {
    // Squared distances via ||x||² - 2 x·c + ||c||² (one GEMM).
    const Eigen::MatrixXd D = (-2.0 * X * C.transpose()).rowwise() + C.rowwise().squaredNorm().transpose();
    bool changed = false;
    for (Eigen::Index i = 0; i < n; ++i) {
      Eigen::Index k;
      D.row(i).minCoeff(&k);
      if (label[i] != static_cast<int>(k) || it == 0) changed |= label[i] != static_cast<int>(k);
      label[i] = static_cast<int>(k);
    }
    if (!changed && it > 0) break;
    Eigen::MatrixXd S = Eigen::MatrixXd::Zero(K, X.cols());
    Eigen::VectorXd cnt = Eigen::VectorXd::Zero(K);
    for (Eigen::Index i = 0; i < n; ++i) {
      S.row(label[i]) += X.row(i);
      cnt[label[i]] += 1;
    }
    for (int k = 0; k < K; ++k) {
      if (cnt[k] > 0) {
        C.row(k) = S.row(k) / cnt[k];
      } else {  // empty cluster: move it to the point farthest from its centre
        Eigen::Index far = 0;
        double fd = -1;
        for (Eigen::Index i = 0; i < n; ++i) {
          const double dd = (X.row(i) - C.row(label[i])).squaredNorm();
          if (dd > fd) { fd = dd; far = i; }
        }
        C.row(k) = X.row(far);
        label[far] = k;
      }
    }
  }
  return label;
}

// M-step: weights, means and regularised covariances from responsibilities R (n x K).
// The full covariance Σ_k = Σ_i r_ik (x_i − μ_k)(x_i − μ_k)ᵀ / N_k is one
// symmetric rank-n update of the rows (x_i − μ_k)·√r_ik (SYRK: half the flops
// of the general product, and this product is most of EM's time).
void m_step(const Eigen::MatrixXd& X, const Eigen::MatrixXd& R, const EmOptions& opt, GaussianMixture& g) {
  const int K = static_cast<int>(R.cols());
  const Eigen::Index d = X.cols();
  const Eigen::VectorXd Nk = R.colwise().sum().transpose().array() + 10 * std::numeric_limits<double>::epsilon();
  g.weights = Nk / Nk.sum();
  g.means = (R.transpose() * X).array().colwise() / Nk.array();
  g.covariances.assign(K, {});
  Eigen::MatrixXd D(X.rows(), d);
  for (int k = 0; k < K; ++k) {
    if (opt.covariance == "full") {
      D = (X.rowwise() - g.means.row(k)).array().colwise() * R.col(k).array().sqrt();
      Eigen::MatrixXd S = Eigen::MatrixXd::Zero(d, d);
      S.selfadjointView<Eigen::Lower>().rankUpdate(D.transpose(), 1.0 / Nk[k]);
      S.triangularView<Eigen::StrictlyUpper>() = S.transpose();
      S.diagonal().array() += opt.reg_covar;
      g.covariances[k] = std::move(S);
    } else {
      D = X.rowwise() - g.means.row(k);
      Eigen::VectorXd v = (D.array().square().colwise() * R.col(k).array()).colwise().sum().transpose() / Nk[k];
      v.array() += opt.reg_covar;
      g.covariances[k] = v;
    }
  }
}

// log(w_k N(x_i | μ_k, Σ_k)) for all i, k. Full covariances: with the inverse
// Cholesky factor P_k = L_k⁻¹ (computed once per component by prepare()), the
// Mahalanobis distance is ‖P_k x_i − P_k μ_k‖², i.e. one triangular matrix
// product X P_kᵀ for all samples instead of a triangular solve of X − μ_k.
Eigen::MatrixXd weighted_log_prob(const Eigen::MatrixXd& X, const GaussianMixture& g) {
  const int K = g.components();
  Eigen::MatrixXd L(X.rows(), K);
  Eigen::MatrixXd Z(X.rows(), X.cols());
  for (int k = 0; k < K; ++k) {
    Eigen::VectorXd m;
    if (g.covariance == "full") {
      const Eigen::MatrixXd& P = g.prec_chol_[k];
      Z.noalias() = X * P.transpose().triangularView<Eigen::Upper>();
      const Eigen::RowVectorXd c = (P.triangularView<Eigen::Lower>() * g.means.row(k).transpose()).transpose();
      m = (Z.rowwise() - c).rowwise().squaredNorm();
    } else {
      const Eigen::MatrixXd D = X.rowwise() - g.means.row(k);
      m = (D.array().rowwise() * g.chol_[k].col(0).transpose().array()).square().rowwise().sum();
    }
    L.col(k) = (-0.5 * m.array() + g.log_norm_[k] + std::log(g.weights[k])).matrix();
  }
  return L;
}

Eigen::VectorXd logsumexp_rows(const Eigen::MatrixXd& L) {
  const Eigen::VectorXd mx = L.rowwise().maxCoeff();
  return mx.array() + (L.colwise() - mx).array().exp().rowwise().sum().log();
}
}  // namespace

void GaussianMixture::prepare() {
  const int K = components();
  const Eigen::Index d = means.cols();
  chol_.assign(K, {});
  prec_chol_.assign(covariance == "full" ? K : 0, {});
  log_norm_.resize(K);
  for (int k = 0; k < K; ++k) {
    if (covariance == "full") {
      Eigen::LLT<Eigen::MatrixXd> llt(covariances[k]);
      if (llt.info() != Eigen::Success)
        throw DataError("training data", "covariance of mixture component " + std::to_string(k) +
                                             " is not positive definite (increase gmm.reg_covar)");
      chol_[k] = llt.matrixL();
      prec_chol_[k] = chol_[k].triangularView<Eigen::Lower>().solve(Eigen::MatrixXd::Identity(d, d));
      log_norm_[k] = -0.5 * d * kLog2Pi - chol_[k].diagonal().array().log().sum();
    } else {
      if ((covariances[k].array() <= 0).any())
        throw DataError("training data", "variance of mixture component " + std::to_string(k) + " is not positive");
      chol_[k] = covariances[k].array().rsqrt().matrix();  // 1 / σ per dimension
      log_norm_[k] = -0.5 * d * kLog2Pi - 0.5 * covariances[k].array().log().sum();
    }
  }
}

double GaussianMixture::log_density(const float* x) const {
  const Eigen::Index d = means.cols();
  const Eigen::VectorXd v = Eigen::Map<const Eigen::VectorXf>(x, d).cast<double>();
  double mx = -std::numeric_limits<double>::infinity();
  double lp[128];
  std::vector<double> big;
  double* l = lp;
  if (components() > 128) {
    big.resize(components());
    l = big.data();
  }
  for (int k = 0; k < components(); ++k) {
    const Eigen::VectorXd diff = v - means.row(k).transpose();
    double m;
    if (covariance == "full") {
      m = chol_[k].triangularView<Eigen::Lower>().solve(diff).squaredNorm();
    } else {
      m = diff.cwiseProduct(chol_[k].col(0)).squaredNorm();
    }
    l[k] = -0.5 * m + log_norm_[k] + std::log(weights[k]);
    mx = std::max(mx, l[k]);
  }
  double s = 0;
  for (int k = 0; k < components(); ++k) s += std::exp(l[k] - mx);
  return mx + std::log(s);
}

double GaussianMixture::mean_log_likelihood(const Eigen::MatrixXd& X) const {
  return logsumexp_rows(weighted_log_prob(X, *this)).mean();
}

GaussianMixture split_largest_component(const GaussianMixture& from) {
  const int K = from.components();
  const Eigen::Index d = from.means.cols();
  // Cut a component through its mean, perpendicular to its principal axis v
  // (variance λ): each half of a Gaussian has its mean at ±√(2λ/π) v and the
  // covariance Σ − (2/π) λ v vᵀ. Those moments, with half the weight each,
  // start the component and the new component K. The component cut is the
  // one whose cut removes the most scatter, w·(2/π)·λ (as bisecting k-means
  // bisects the cluster of largest scatter): the heaviest component is often
  // a compact one, and cutting it leaves two real clusters merged.
  int j = 0;
  double best = -1, lambda = 0;
  Eigen::VectorXd v = Eigen::VectorXd::Zero(d);
  for (int k = 0; k < K; ++k) {
    double l;
    Eigen::VectorXd u = Eigen::VectorXd::Zero(d);
    if (from.covariance == "full") {
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(from.covariances[k]);
      l = es.eigenvalues()[d - 1];
      u = es.eigenvectors().col(d - 1);
    } else {
      Eigen::Index a;
      l = from.covariances[k].col(0).maxCoeff(&a);
      u[a] = 1;
    }
    if (from.weights[k] * l > best) {
      best = from.weights[k] * l;
      j = k;
      lambda = l;
      v = u;
    }
  }
  const double c = 2.0 / M_PI;
  GaussianMixture g;
  g.covariance = from.covariance;
  g.weights.resize(K + 1);
  g.weights.head(K) = from.weights;
  g.weights[j] = g.weights[K] = from.weights[j] / 2;
  g.means.resize(K + 1, d);
  g.means.topRows(K) = from.means;
  const Eigen::RowVectorXd off = std::sqrt(c * lambda) * v.transpose();
  g.means.row(j) = from.means.row(j) + off;
  g.means.row(K) = from.means.row(j) - off;
  g.covariances = from.covariances;
  if (g.covariance == "full")
    g.covariances[j] -= c * lambda * v * v.transpose();
  else
    g.covariances[j] -= c * lambda * v.cwiseProduct(v);
  g.covariances.push_back(g.covariances[j]);
  return g;
}

GaussianMixture fit_gaussian_mixture(const Eigen::MatrixXd& X, const EmOptions& opt, const GaussianMixture* from) {
  const Eigen::Index n = X.rows(), d = X.cols();
  const int K = opt.components;
  if (n < K)
    throw DataError("training data", "a mixture of " + std::to_string(K) + " components needs at least " +
                                         std::to_string(K) + " samples, found " + std::to_string(n));
  GaussianMixture g;
  g.covariance = opt.covariance;
  if (from && from->components() == K - 1 && from->covariance == opt.covariance) {
    g = split_largest_component(*from);
  } else {
    const auto lab = kmeans_labels(X, K, opt.seed);
    Eigen::MatrixXd R = Eigen::MatrixXd::Zero(n, K);
    for (Eigen::Index i = 0; i < n; ++i) R(i, lab[i]) = 1.0;
    m_step(X, R, opt, g);
  }
  g.prepare();
  Eigen::MatrixXd R;
  double prev = -std::numeric_limits<double>::infinity(), ll = prev;
  for (int it = 1; it <= opt.max_iter; ++it) {
    const Eigen::MatrixXd L = weighted_log_prob(X, g);
    const Eigen::VectorXd lse = logsumexp_rows(L);
    ll = lse.mean();
    g.trace.push_back(ll);
    g.iterations = it;
    if (std::abs(ll - prev) < opt.tol) {
      g.converged = true;
      break;
    }
    prev = ll;
    R = (L.colwise() - lse).array().exp();
    m_step(X, R, opt, g);
    g.prepare();
  }
  if (!g.converged) ll = g.mean_log_likelihood(X);
  const double p = (K - 1) + K * d + (opt.covariance == "full" ? K * d * (d + 1) / 2.0 : static_cast<double>(K * d));
  g.bic = -2.0 * ll * n + p * std::log(static_cast<double>(n));
  return g;
}

GmmClassifier::GmmClassifier(const nlohmann::json& p) : params_(p) {
  using namespace detail;
  components_ = param_int(p, "gmm", "components", 0, 1000);
  max_components_ = param_int(p, "gmm", "max_components", 1, 1000);
  covariance_ = param_choice(p, "gmm", "covariance", {"full", "diag"});
  reg_ = param_number(p, "gmm", "reg_covar", 0, 1e6);
  max_iter_ = param_int(p, "gmm", "max_iter", 1, 100000);
  tol_ = param_number(p, "gmm", "tol", 0, 1e6, true);
  patience_ = param_int(p, "gmm", "patience", 1, 1000);
  init_ = p.contains("init") ? param_choice(p, "gmm", "init", {"kmeans", "split"}) : std::string("kmeans");
  priors_ = param_choice(p, "gmm", "priors", {"empirical", "equal"});
}

void GmmClassifier::fit_impl(const Matrix& X, const std::vector<int>& y, const FitOptions& opt) {
  double count[2] = {0, 0};
  for (int c : y) count[c] += 1;
  for (int c : {0, 1}) {
    std::vector<Eigen::Index> rows;
    for (std::size_t i = 0; i < y.size(); ++i)
      if (y[i] == c) rows.push_back(static_cast<Eigen::Index>(i));
    Eigen::MatrixXd Xc(rows.size(), X.cols());
    for (std::size_t i = 0; i < rows.size(); ++i) Xc.row(i) = X.row(rows[i]).cast<double>();
    const std::string cname = c ? "stable" : "unstable";
    EmOptions eo{1, covariance_, reg_, max_iter_, tol_, util::Rng::stream(opt.seed, c)()};
    if (components_ > 0) {
      if (static_cast<int>(rows.size()) < components_)
        throw DataError("training data", "class " + cname + " has " + std::to_string(rows.size()) +
                                             " samples, fewer than gmm.components = " + std::to_string(components_));
      eo.components = components_;
      mix_[c] = fit_gaussian_mixture(Xc, eo);
    } else {
      // BIC over K = 1 .. max_components (at most one component per sample).
      const int kmax = std::min<int>(max_components_, static_cast<int>(rows.size()));
      int since_best = 0;
      GaussianMixture last;
      for (int K = 1; K <= kmax; ++K) {
        eo.components = K;
        GaussianMixture g = fit_gaussian_mixture(Xc, eo, init_ == "split" && K > 1 ? &last : nullptr);
        if (init_ == "split") last = g;
        if (K == 1 || g.bic < mix_[c].bic) {
          mix_[c] = std::move(g);
          since_best = 0;
        } else if (++since_best >= patience_) {
          break;
        }
      }
    }
  }
  // Priors P(c): training frequencies, or equal (also under --balance weight,
  // whose intent is to give both classes the same say).
  const bool weighted = opt.class_weight[0] != 1.0 || opt.class_weight[1] != 1.0;
  if (priors_ == "equal") {
    prior_[0] = prior_[1] = 0.5;
  } else {
    const double a = count[0] * opt.class_weight[0], b = count[1] * opt.class_weight[1];
    prior_[0] = a / (a + b);
    prior_[1] = b / (a + b);
  }
  (void)weighted;
}

double GmmClassifier::probability(const float* x) const {
  const double l0 = mix_[0].log_density(x) + std::log(prior_[0]);
  const double l1 = mix_[1].log_density(x) + std::log(prior_[1]);
  // P(1|x) = 1 / (1 + exp(l0 - l1)), computed without overflow.
  const double t = l0 - l1;
  if (t > 0) {
    const double e = std::exp(-t);
    return e / (1.0 + e);
  }
  return 1.0 / (1.0 + std::exp(t));
}

nlohmann::json GmmClassifier::save_state() const {
  nlohmann::json classes = nlohmann::json::array();
  for (int c : {0, 1}) {
    const auto& g = mix_[c];
    const int K = g.components();
    const auto d = static_cast<std::int64_t>(g.means.cols());
    std::vector<double> w(g.weights.data(), g.weights.data() + K);
    std::vector<double> mu;
    for (int k = 0; k < K; ++k)
      for (Eigen::Index j = 0; j < d; ++j) mu.push_back(g.means(k, j));
    std::vector<double> cov;
    for (int k = 0; k < K; ++k)
      for (Eigen::Index i = 0; i < g.covariances[k].size(); ++i) cov.push_back(g.covariances[k].data()[i]);
    nlohmann::json cs = {{"class", c},          {"prior", prior_[c]}, {"components", K},
                         {"bic", g.bic},         {"iterations", g.iterations}, {"converged", g.converged},
                         {"weights", blob_f64(w)}, {"means", blob_f64(mu, {K, d})}};
    cs["covariances"] = g.covariance == "full" ? blob_f64(cov, {K, d, d}) : blob_f64(cov, {K, d});
    classes.push_back(cs);
  }
  return {{"dims", dims_}, {"covariance", covariance_}, {"classes", classes}};
}

void GmmClassifier::load_state(const nlohmann::json& st) {
  const std::string where = "gmm state";
  const int d = require(st, "dims", where).get<int>();
  const std::string cov = require(st, "covariance", where).get<std::string>();
  if (cov != "full" && cov != "diag") throw FormatError(where, "covariance must be full or diag");
  const auto& classes = require(st, "classes", where);
  if (!classes.is_array() || classes.size() != 2 || d <= 0) throw FormatError(where, "expected two classes");
  for (int c : {0, 1}) {
    const auto& cs = classes[c];
    const std::string w = where + " class " + std::to_string(c);
    const int K = require(cs, "components", w).get<int>();
    if (K < 1) throw FormatError(w, "no components");
    GaussianMixture g;
    g.covariance = cov;
    const auto wv = unblob_f64(require(cs, "weights", w), w + " weights", K);
    const auto mu = unblob_f64(require(cs, "means", w), w + " means", static_cast<long long>(K) * d);
    const long long per = cov == "full" ? static_cast<long long>(d) * d : d;
    const auto cv = unblob_f64(require(cs, "covariances", w), w + " covariances", K * per);
    g.weights = Eigen::Map<const Eigen::VectorXd>(wv.data(), K);
    g.means = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(mu.data(), K, d);
    for (int k = 0; k < K; ++k) {
      if (cov == "full")
        g.covariances.push_back(Eigen::Map<const Eigen::MatrixXd>(cv.data() + k * per, d, d));
      else
        g.covariances.push_back(Eigen::Map<const Eigen::VectorXd>(cv.data() + k * per, d));
    }
    g.bic = cs.value("bic", 0.0);
    g.iterations = cs.value("iterations", 0);
    g.converged = cs.value("converged", false);
    try {
      g.prepare();
    } catch (const DataError& e) {
      throw FormatError(w, e.detail());
    }
    prior_[c] = require(cs, "prior", w).get<double>();
    if (!(prior_[c] > 0 && prior_[c] < 1)) throw FormatError(w, "prior outside (0, 1)");
    mix_[c] = std::move(g);
  }
  dims_ = d;
}

}  // namespace graspml::learn
