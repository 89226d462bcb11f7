#include "graspml/gp/gp.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <cmath>
#include <numbers>

#include "graspml/util/error.hpp"
#include "graspml/gp/predict_kernels.hpp"
#include "graspml/util/parallel.hpp"

namespace graspml::gp {

using Eigen::MatrixXd;
using Eigen::VectorXd;

std::string inference_name(Inference i) { return i == Inference::Exact ? "exact" : "fitc"; }

Inference parse_inference(const std::string& s) {
  if (s == "exact") return Inference::Exact;
  if (s == "fitc") return Inference::Fitc;
  throw UsageError("unknown inference '" + s + "' (expected exact or fitc)");
}

namespace {

std::string prefix(const std::string& what) { return what.empty() ? "" : what + ": "; }

/// Cholesky of K, adding ε·scale to the diagonal for ε = first_eps, 10·first_eps,
/// ..., 1e-4 when it fails (first_eps = 0 tries without jitter first, then
/// 1e-10). Returns the ε used.
double cholesky_with_jitter(MatrixXd& K, double scale, double first_eps, Eigen::LLT<MatrixXd>& llt,
                            const std::string& what, const std::string& matrix_name) {
  if (!K.allFinite())
    throw DataError("", prefix(what) + matrix_name + " has non-finite entries (hyperparameters overflow?)");
  double eps = first_eps;
  double added = 0.0;
  while (true) {
    if (eps > added) {
      K.diagonal().array() += (eps - added) * scale;
      added = eps;
    }
    llt.compute(K);
    if (llt.info() == Eigen::Success) return eps;
    eps = eps == 0.0 ? 1e-10 : eps * 10.0;
    if (eps > 1.0001e-4)
      throw DataError("", prefix(what) + "Cholesky factorisation of " + matrix_name +
                              " failed even with jitter 1e-4·mean(diag); duplicate inputs or degenerate hyperparameters");
  }
}

double lower_logdet_half(const Eigen::LLT<MatrixXd>& llt) {
  return llt.matrixLLT().diagonal().array().log().sum();
}

constexpr double kFitcFirstJitter = 1e-8;

/// Everything FITC's likelihood, gradient and conditioning share.
struct FitcState {
  Eigen::LLT<MatrixXd> luu, lc;
  double eps = 0, scale = 0;
  MatrixXd V;        // Luu⁻¹ K_uf, m × n
  VectorXd lambda;   // diag(K_ff - Q_ff) + σ_n²
  VectorXd r;        // y - m
  VectorXd beta;     // Lc⁻¹ V Λ⁻¹ r
  MatrixXd H;        // Lc⁻¹ V, m × n
};

FitcState fitc_state(const Covariance& cov, double sn2, double mean, const MatrixXd& X, const VectorXd& y,
                     const MatrixXd& U, const std::string& what) {
  FitcState s;
  const Eigen::Index m = U.rows();
  MatrixXd Kuu;
  cov.cross(U, U, Kuu);
  s.scale = Kuu.diagonal().mean();
  s.eps = cholesky_with_jitter(Kuu, s.scale, kFitcFirstJitter, s.luu, what, "K_uu (inducing inputs)");
  MatrixXd Kuf;
  cov.cross(U, X, Kuf);
  s.V = s.luu.matrixL().solve(Kuf);
  VectorXd dg;
  cov.diag(X, dg);
  s.lambda = dg - s.V.colwise().squaredNorm().transpose();
  s.lambda.array() += sn2;
  if (!(s.lambda.array() > 0.0).all())
    throw DataError("", prefix(what) + "FITC diagonal Λ is not positive (K_uu ill-conditioned)");
  const VectorXd il = s.lambda.cwiseInverse();
  MatrixXd C = s.V * il.asDiagonal() * s.V.transpose();
  C.diagonal().array() += 1.0;
  s.lc.compute(C);
  if (s.lc.info() != Eigen::Success)
    throw DataError("", prefix(what) + "Cholesky of I + V Λ⁻¹ Vᵀ failed (non-finite covariance?)");
  s.r = y.array() - mean;
  s.H = s.lc.matrixL().solve(s.V);
  s.beta = s.H * il.cwiseProduct(s.r);
  (void)m;
  return s;
}

void check_shapes(const Covariance& cov, const MatrixXd& X, const VectorXd& y, const MatrixXd& U, Inference inf) {
  if (X.cols() != cov.input_dim())
    throw UsageError("GP inputs have " + std::to_string(X.cols()) + " columns, covariance expects " +
                     std::to_string(cov.input_dim()));
  if (X.rows() != y.size()) throw UsageError("GP inputs and targets differ in length");
  if (X.rows() == 0) throw UsageError("GP needs at least one training point");
  if (inf == Inference::Fitc && (U.rows() == 0 || U.cols() != X.cols()))
    throw UsageError("FITC needs inducing inputs with the same columns as the training inputs");
}

}  // namespace

GaussianProcess::GaussianProcess(std::unique_ptr<Covariance> cov, Inference inference)
    : cov_(std::move(cov)), inference_(inference) {}

GaussianProcess::GaussianProcess(const GaussianProcess& o)
    : cov_(o.cov_->clone()), inference_(o.inference_), log_sn_(o.log_sn_), mean_(o.mean_), support_(o.support_),
      alpha_(o.alpha_), pv_(o.pv_), y_(o.y_), jitter_(o.jitter_), nn_fast_(o.nn_fast_), nn_bt_(o.nn_bt_),
      pv_chol_(o.pv_chol_) {}

GaussianProcess& GaussianProcess::operator=(const GaussianProcess& o) {
  if (this != &o) *this = GaussianProcess(o);
  return *this;
}

VectorXd GaussianProcess::hyperparameters() const {
  VectorXd t(hyperparameter_count());
  const int c = cov_->param_count();
  t.head(c) = cov_->params();
  t(c) = log_sn_;
  t(c + 1) = mean_;
  return t;
}

void GaussianProcess::set_hyperparameters(const VectorXd& t) {
  if (t.size() != hyperparameter_count())
    throw UsageError("GP takes " + std::to_string(hyperparameter_count()) + " hyperparameters, got " +
                     std::to_string(t.size()));
  const int c = cov_->param_count();
  cov_->set_params(t.head(c));
  log_sn_ = t(c);
  mean_ = t(c + 1);
  clear_posterior();
}

void GaussianProcess::clear_posterior() {
  support_.resize(0, 0);
  alpha_.resize(0);
  pv_.resize(0, 0);
  y_.resize(0);
  nn_fast_ = false;
  nn_bt_.resize(0, 0);
  pv_chol_.resize(0, 0);
}

void GaussianProcess::prepare() {
  nn_fast_ = false;
  const auto* nn = dynamic_cast<const NeuralNetworkCovariance*>(cov_.get());
  if (!nn) return;
  // Pv = R Rᵀ. Pv is positive semidefinite in exact arithmetic (exact: K⁻¹;
  // FITC: K_uu⁻¹ - A⁻¹ with A ⪰ K_uu); rounding may need a little jitter,
  // which only adds ≤ 1e-10·mean(diag Pv)·‖k‖² to the reduction of variance.
  const Eigen::Index m = support_.rows();
  MatrixXd P = pv_;
  const double scale = std::max(P.diagonal().cwiseAbs().mean(), 1e-300);
  Eigen::LLT<MatrixXd> llt;
  for (double eps : {0.0, 1e-14, 1e-12, 1e-10}) {
    if (eps > 0) P.diagonal().array() += eps * scale;
    llt.compute(P);
    if (llt.info() == Eigen::Success) break;
  }
  if (llt.info() != Eigen::Success) return;  // generic path
  const Eigen::Index stride = (m + 7) / 8 * 8;
  pv_chol_ = RowMatrix::Zero(m, stride);
  pv_chol_.leftCols(m) = llt.matrixL().toDenseMatrix();
  const VectorXd sp = nn->precision().array().sqrt();
  MatrixXd S(m, support_.cols() + 1);
  S.col(0).setConstant(sp(0));
  for (Eigen::Index j = 0; j < support_.cols(); ++j) S.col(j + 1) = support_.col(j) * sp(j + 1);
  const VectorXd sb = (1.0 + S.rowwise().squaredNorm().array()).rsqrt();
  S = sb.asDiagonal() * S;
  nn_bt_ = S.transpose();
  nn_fast_ = true;
}

std::vector<std::string> GaussianProcess::hyperparameter_names() const {
  auto n = cov_->param_names();
  n.push_back("log_sn");
  n.push_back("mean");
  return n;
}

double GaussianProcess::log_marginal_likelihood(const MatrixXd& X, const VectorXd& y, const MatrixXd& U,
                                                VectorXd* grad, const std::string& what) const {
  check_shapes(*cov_, X, y, U, inference_);
  const double sn2 = noise_variance();
  const double n = static_cast<double>(X.rows());
  const int c = cov_->param_count();
  if (inference_ == Inference::Exact) {
    MatrixXd K;
    cov_->cross(X, X, K);
    const double scale = K.diagonal().mean();
    K.diagonal().array() += sn2;
    Eigen::LLT<MatrixXd> llt;
    const double eps = cholesky_with_jitter(K, scale, 0.0, llt, what, "K + σ_n²I");
    const VectorXd r = y.array() - mean_;
    const VectorXd alpha = llt.solve(r);
    const double lml = -0.5 * r.dot(alpha) - lower_logdet_half(llt) - 0.5 * n * std::log(2.0 * std::numbers::pi);
    if (grad) {
      grad->setZero(hyperparameter_count());
      // ∂lml/∂θ = ½ tr((ααᵀ - K⁻¹) ∂K/∂θ) (Rasmussen & Williams eq. 5.9).
      MatrixXd W = llt.solve(MatrixXd::Identity(X.rows(), X.rows()));
      W = 0.5 * (alpha * alpha.transpose() - W);
      cov_->add_cross_gradient(X, X, W, grad->head(c));
      const double trW = W.trace();
      if (eps > 0) cov_->add_diag_gradient(X, VectorXd::Constant(X.rows(), eps * trW / n), grad->head(c));
      (*grad)(c) = 2.0 * sn2 * trW;
      (*grad)(c + 1) = alpha.sum();
    }
    return lml;
  }

  // FITC (GPML infFITC): y ~ N(m, Q_ff + Λ), Q_ff = K_fu K_uu⁻¹ K_uf,
  // Λ = diag(K_ff - Q_ff) + σ_n² I.
  const FitcState s = fitc_state(*cov_, sn2, mean_, X, y, U, what);
  const VectorXd il = s.lambda.cwiseInverse();
  const double nlz = lower_logdet_half(s.lc) +
                     0.5 * (s.lambda.array().log().sum() + n * std::log(2.0 * std::numbers::pi) +
                            s.r.dot(il.cwiseProduct(s.r)) - s.beta.squaredNorm());
  if (grad) {
    grad->setZero(hyperparameter_count());
    const Eigen::Index m = U.rows();
    // al = Σ⁻¹ r by Woodbury; B = K_uu⁻¹ K_uf; F = Σ⁻¹ - al alᵀ, f = diag F.
    const VectorXd al = il.cwiseProduct(s.r) - il.cwiseProduct(s.H.transpose() * s.beta);
    const MatrixXd B = s.luu.matrixU().solve(s.V);
    const VectorXd w = B * al;
    const VectorXd f = il - s.H.colwise().squaredNorm().transpose().cwiseProduct(il.cwiseAbs2()) - al.cwiseAbs2();
    // ∂nlZ = Σ C_uf∘∂K_uf + Σ C_uu∘∂K_uu + Σ c_d∘∂diag K_ff + ½ Σf ∂σ_n² (derived in docs/gp.md).
    MatrixXd Cuf = s.luu.matrixU().solve(s.lc.matrixU().solve(s.H * il.asDiagonal()));
    Cuf -= w * al.transpose();
    const MatrixXd Bf = B * f.asDiagonal();
    Cuf -= Bf;
    MatrixXd Ci = s.lc.solve(MatrixXd::Identity(m, m));  // C⁻¹
    Ci = MatrixXd::Identity(m, m) - Ci;
    const MatrixXd Linv = s.luu.matrixL().solve(MatrixXd::Identity(m, m));
    const MatrixXd Kinv_minus_Ainv = Linv.transpose() * Ci * Linv;  // K_uu⁻¹ - A⁻¹
    MatrixXd Cuu = -0.5 * (Kinv_minus_Ainv - w * w.transpose() - Bf * B.transpose());
    const VectorXd cd = 0.5 * f;
    VectorXd g = VectorXd::Zero(hyperparameter_count());
    cov_->add_cross_gradient(U, X, Cuf, g.head(c));
    cov_->add_cross_gradient(U, U, Cuu, g.head(c));
    cov_->add_diag_gradient(X, cd, g.head(c));
    // the jitter ε·mean(diag K_uu) depends on θ too
    cov_->add_diag_gradient(U, VectorXd::Constant(m, s.eps * Cuu.trace() / static_cast<double>(m)), g.head(c));
    g(c) = sn2 * f.sum();
    g(c + 1) = -al.sum();
    *grad = -g;
  }
  return -nlz;
}

void GaussianProcess::condition(const MatrixXd& X, const VectorXd& y, const MatrixXd& U, const std::string& what) {
  check_shapes(*cov_, X, y, U, inference_);
  const double sn2 = noise_variance();
  if (inference_ == Inference::Exact) {
    MatrixXd K;
    cov_->cross(X, X, K);
    const double scale = K.diagonal().mean();
    K.diagonal().array() += sn2;
    Eigen::LLT<MatrixXd> llt;
    jitter_ = cholesky_with_jitter(K, scale, 0.0, llt, what, "K + σ_n²I");
    const VectorXd r = y.array() - mean_;
    alpha_ = llt.solve(r);
    pv_ = llt.solve(MatrixXd::Identity(X.rows(), X.rows()));
    support_ = X;
    y_ = y;
    prepare();
    return;
  }
  const FitcState s = fitc_state(*cov_, sn2, mean_, X, y, U, what);
  jitter_ = s.eps;
  // mean weights α_u = A⁻¹ K_uf Λ⁻¹ r, A = K_uu + K_uf Λ⁻¹ K_fu = Luu C Luuᵀ
  alpha_ = s.luu.matrixU().solve(s.lc.matrixU().solve(s.beta));
  const Eigen::Index m = U.rows();
  MatrixXd Ci = MatrixXd::Identity(m, m) - s.lc.solve(MatrixXd::Identity(m, m));
  MatrixXd Linv = s.luu.matrixL().solve(MatrixXd::Identity(m, m));
  pv_ = Linv.transpose() * Ci * Linv;
  pv_ = 0.5 * (pv_ + pv_.transpose()).eval();
  support_ = U;
  y_.resize(0);
  prepare();
}

void GaussianProcess::predict(const MatrixXd& Xs, VectorXd* mean, VectorXd* var, bool include_noise,
                              int threads) const {
  if (!conditioned()) throw UsageError("GP predict() before condition()");
  if (Xs.cols() != support_.cols())
    throw UsageError("GP prediction inputs have " + std::to_string(Xs.cols()) + " columns, model has " +
                     std::to_string(support_.cols()));
  const Eigen::Index n = Xs.rows();
  if (mean) mean->resize(n);
  if (var) var->resize(n);
  if (n == 0) return;
  // Blocks of rows small enough that K_*s stays in cache-friendly memory
  // (≈ 2 MB per thread), large enough that the products are GEMMs.
  const Eigen::Index s = support_.rows();
  const Eigen::Index block = std::clamp<Eigen::Index>(262144 / std::max<Eigen::Index>(s, 1), 64, 4096);
  const Eigen::Index nblocks = (n + block - 1) / block;
  const double noise = include_noise ? noise_variance() : 0.0;
  if (nn_fast_) {
    const auto& nn = static_cast<const NeuralNetworkCovariance&>(*cov_);
    const VectorXd sp = nn.precision().array().sqrt();
    const double sf2 = nn.signal_variance();
    const Eigen::Index fb = 256;
    const Eigen::Index nb = (n + fb - 1) / fb;
    const std::size_t m = static_cast<std::size_t>(s), d1 = static_cast<std::size_t>(Xs.cols() + 1);
    util::parallel_for(
        static_cast<std::size_t>(nb),
        [&](std::size_t b) {
          const Eigen::Index r0 = static_cast<Eigen::Index>(b) * fb;
          const Eigen::Index rn = std::min(fb, n - r0);
          RowMatrix A(rn, Xs.cols() + 1);
          A.col(0).setConstant(sp(0));
          for (Eigen::Index j = 0; j < Xs.cols(); ++j) A.col(j + 1) = Xs.col(j).segment(r0, rn) * sp(j + 1);
          const Eigen::ArrayXd a2 = A.rowwise().squaredNorm().array();
          A = (1.0 + a2).rsqrt().matrix().asDiagonal() * A;
          VectorXd mu(rn), quad(var ? rn : 0);
          std::vector<double> scratch(8 * m);
          kernels::nn_predict_block(static_cast<std::size_t>(rn), m, d1, A.data(), nn_bt_.data(), sf2, alpha_.data(),
                                    var ? pv_chol_.data() : nullptr,
                                    static_cast<std::size_t>(pv_chol_.cols()), mu.data(), var ? quad.data() : nullptr,
                                    scratch.data());
          if (mean) mean->segment(r0, rn) = mu.array() + mean_;
          if (var) {
            // k(x, x) = sf² asin(a / (1 + a)), a = x̃ᵀ P x̃
            const VectorXd kss = ((a2 / (1.0 + a2)).asin() * sf2).matrix();
            var->segment(r0, rn) = (kss - quad).cwiseMax(0.0).array() + noise;
          }
        },
        threads);
    return;
  }
  util::parallel_for(
      static_cast<std::size_t>(nblocks),
      [&](std::size_t b) {
        const Eigen::Index r0 = static_cast<Eigen::Index>(b) * block;
        const Eigen::Index rn = std::min(block, n - r0);
        const MatrixXd Xb = Xs.middleRows(r0, rn);
        MatrixXd Ks;
        cov_->cross(Xb, support_, Ks);
        if (mean) mean->segment(r0, rn).noalias() = Ks * alpha_, mean->segment(r0, rn).array() += mean_;
        if (var) {
          VectorXd kss;
          cov_->diag(Xb, kss);
          const MatrixXd T = Ks * pv_;
          var->segment(r0, rn) = (kss - T.cwiseProduct(Ks).rowwise().sum()).cwiseMax(0.0).array() + noise;
        }
      },
      threads);
}

namespace {
nlohmann::json matrix_json(const MatrixXd& M) {
  nlohmann::json rows = nlohmann::json::array();
  for (Eigen::Index i = 0; i < M.rows(); ++i) {
    std::vector<double> r(static_cast<std::size_t>(M.cols()));
    for (Eigen::Index j = 0; j < M.cols(); ++j) r[static_cast<std::size_t>(j)] = M(i, j);
    rows.push_back(r);
  }
  return rows;
}
MatrixXd json_matrix(const nlohmann::json& j, Eigen::Index cols, const std::string& where, const std::string& key) {
  if (!j.is_array()) throw DataError(where, "'" + key + "' is not an array of rows");
  MatrixXd M(static_cast<Eigen::Index>(j.size()), cols);
  for (std::size_t i = 0; i < j.size(); ++i) {
    const auto r = j[i].get<std::vector<double>>();
    if (static_cast<Eigen::Index>(r.size()) != cols)
      throw DataError(where, "'" + key + "' row " + std::to_string(i) + " has " + std::to_string(r.size()) +
                                 " values, expected " + std::to_string(cols));
    for (Eigen::Index c = 0; c < cols; ++c) M(static_cast<Eigen::Index>(i), c) = r[static_cast<std::size_t>(c)];
  }
  return M;
}
VectorXd json_vector(const nlohmann::json& j) {
  const auto v = j.get<std::vector<double>>();
  return Eigen::Map<const VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}
}  // namespace

nlohmann::json GaussianProcess::to_json(bool with_variance_matrix) const {
  nlohmann::json j;
  j["inference"] = inference_name(inference_);
  j["covariance"] = cov_->to_json();
  j["log_sn"] = log_sn_;
  j["mean"] = mean_;
  j["jitter"] = jitter_;
  j["support"] = matrix_json(support_);
  j["alpha"] = std::vector<double>(alpha_.data(), alpha_.data() + alpha_.size());
  if (with_variance_matrix || inference_ == Inference::Fitc) {
    j["variance_matrix"] = matrix_json(pv_);
  } else {
    j["targets"] = std::vector<double>(y_.data(), y_.data() + y_.size());
  }
  return j;
}

GaussianProcess GaussianProcess::from_json(const nlohmann::json& j, int input_dim, const std::string& where) {
  try {
    GaussianProcess gp(covariance_from_json(j.at("covariance"), input_dim, where),
                       parse_inference(j.at("inference").get<std::string>()));
    gp.log_sn_ = j.at("log_sn").get<double>();
    gp.mean_ = j.at("mean").get<double>();
    gp.jitter_ = j.value("jitter", 0.0);
    const MatrixXd S = json_matrix(j.at("support"), input_dim, where, "support");
    const VectorXd alpha = json_vector(j.at("alpha"));
    if (alpha.size() != S.rows()) throw DataError(where, "'alpha' length differs from the support rows");
    if (j.contains("variance_matrix")) {
      gp.pv_ = json_matrix(j.at("variance_matrix"), S.rows(), where, "variance_matrix");
      if (gp.pv_.rows() != S.rows()) throw DataError(where, "'variance_matrix' is not square over the support");
      gp.support_ = S;
      gp.alpha_ = alpha;
      gp.prepare();
    } else {
      if (gp.inference_ != Inference::Exact) throw DataError(where, "FITC GP without 'variance_matrix'");
      const VectorXd y = json_vector(j.at("targets"));
      if (y.size() != S.rows()) throw DataError(where, "'targets' length differs from the support rows");
      gp.condition(S, y, MatrixXd(), where);
    }
    if (!gp.alpha_.allFinite() || !gp.pv_.allFinite() || !gp.support_.allFinite())
      throw DataError(where, "non-finite numbers in the GP");
    return gp;
  } catch (const nlohmann::json::exception& e) {
    throw DataError(where, std::string("bad GP entry: ") + e.what());
  } catch (const UsageError& e) {
    throw DataError(where, e.what());
  }
}

}  // namespace graspml::gp
