#include "graspml/gp/covariance.hpp"

#include <Eigen/Dense>
#include <cmath>

#include "graspml/util/error.hpp"

namespace graspml::gp {

using Eigen::ArrayXd;
using Eigen::MatrixXd;
using Eigen::VectorXd;

// ---------------------------------------------------------------- asin

void asin_inplace(double* u, std::size_t n) {
  // Cephes asin.c (S. Moshier): |x| <= 0.625 uses x + x·z·P(z)/Q(z), z = x²;
  // larger |x| uses asin(x) = π/2 - 2 asin(sqrt((1-x)/2)) with R/S in 1-x.
  // Both branches are evaluated and selected so the loop vectorises; the
  // planner evaluates ~10⁹ of these per experiment.
  constexpr double P0 = 4.253011369004428248960E-3, P1 = -6.019598008014123785661E-1,
                   P2 = 5.444622390564711410273E0, P3 = -1.626247967210700244449E1,
                   P4 = 1.956261983317594739197E1, P5 = -8.198089802484824371615E0;
  constexpr double Q0 = -1.474091372988853791896E1, Q1 = 7.049610280856842141659E1,
                   Q2 = -1.471791292232726029859E2, Q3 = 1.395105614657485689735E2,
                   Q4 = -4.918853881490881290097E1;
  constexpr double R0 = 2.967721961301243206100E-3, R1 = -5.634242780008963776856E-1,
                   R2 = 6.968710824104713396794E0, R3 = -2.556901049652824852289E1,
                   R4 = 2.853665548261061424989E1;
  constexpr double S0 = -2.194779531642920639778E1, S1 = 1.470656354026814941758E2,
                   S2 = -3.838770957603691357202E2, S3 = 3.424398657913078477438E2;
  constexpr double kPio4 = 7.85398163397448309616E-1, kMoreBits = 6.123233995736765886130E-17;
  Eigen::Map<ArrayXd> x(u, static_cast<Eigen::Index>(n));
  const Eigen::Index block = 256;
  ArrayXd a(block), zz(block), small(block), large(block), s(block);
  for (Eigen::Index i0 = 0; i0 < x.size(); i0 += block) {
    const Eigen::Index m = std::min(block, x.size() - i0);
    auto xs = x.segment(i0, m);
    auto A = a.head(m);
    auto Z = zz.head(m);
    A = xs.abs().min(1.0);
    // small branch
    Z = A * A;
    small.head(m) = A + A * Z * (((((P0 * Z + P1) * Z + P2) * Z + P3) * Z + P4) * Z + P5) /
                            (((((Z + Q0) * Z + Q1) * Z + Q2) * Z + Q3) * Z + Q4);
    // large branch
    Z = 1.0 - A;
    auto p = Z * ((((R0 * Z + R1) * Z + R2) * Z + R3) * Z + R4) / ((((Z + S0) * Z + S1) * Z + S2) * Z + S3);
    s.head(m) = (Z + Z).sqrt();
    large.head(m) = (kPio4 - s.head(m)) - (s.head(m) * p - kMoreBits) + kPio4;
    xs = (A > 0.625).select(large.head(m), small.head(m)) * (xs < 0.0).select(-1.0, ArrayXd::Ones(m));
  }
}

// ---------------------------------------------------------------- base

nlohmann::json Covariance::to_json() const {
  nlohmann::json j;
  j["type"] = type();
  const VectorXd p = params();
  j["params"] = std::vector<double>(p.data(), p.data() + p.size());
  j["param_names"] = param_names();
  return j;
}

namespace {

void check_params(const VectorXd& p, int expected, const std::string& type) {
  if (p.size() != expected)
    throw UsageError(type + " covariance takes " + std::to_string(expected) + " hyperparameters, got " +
                     std::to_string(p.size()));
}

/// [1, A] with column j scaled by s_j.
MatrixXd augmented(const MatrixXd& A, const VectorXd& sqrt_p) {
  MatrixXd T(A.rows(), A.cols() + 1);
  T.col(0).setConstant(sqrt_p(0));
  for (Eigen::Index j = 0; j < A.cols(); ++j) T.col(j + 1) = A.col(j) * sqrt_p(j + 1);
  return T;
}

}  // namespace

// ---------------------------------------------------------------- NN

NeuralNetworkCovariance::NeuralNetworkCovariance(int input_dim, bool ard)
    : d_(input_dim), ard_(ard), p_(VectorXd::Zero(ard ? input_dim + 2 : 2)) {}

std::vector<std::string> NeuralNetworkCovariance::param_names() const {
  std::vector<std::string> n;
  if (ard_) {
    n.push_back("log_ell_bias");
    for (int j = 0; j < d_; ++j) n.push_back("log_ell_" + std::to_string(j));
  } else {
    n.push_back("log_ell");
  }
  n.push_back("log_sf");
  return n;
}

void NeuralNetworkCovariance::set_params(const VectorXd& p) {
  check_params(p, param_count(), type());
  p_ = p;
}

VectorXd NeuralNetworkCovariance::precision() const {
  VectorXd P(d_ + 1);
  if (ard_)
    P = (-2.0 * p_.head(d_ + 1).array()).exp();
  else
    P.setConstant(std::exp(-2.0 * p_(0)));
  return P;
}

double NeuralNetworkCovariance::signal_variance() const { return std::exp(2.0 * p_(param_count() - 1)); }

void NeuralNetworkCovariance::cross(const MatrixXd& A, const MatrixXd& B, MatrixXd& K) const {
  // K = sf² asin(diag(sA) Ã P B̃ᵀ diag(sB)), one GEMM with inner dimension d + 1.
  const VectorXd sp = precision().array().sqrt();
  MatrixXd As = augmented(A, sp), Bs = augmented(B, sp);
  const ArrayXd sa = (1.0 + As.rowwise().squaredNorm().array()).rsqrt();
  const ArrayXd sb = (1.0 + Bs.rowwise().squaredNorm().array()).rsqrt();
  As = sa.matrix().asDiagonal() * As;
  Bs = sb.matrix().asDiagonal() * Bs;
  K.noalias() = As * Bs.transpose();
  asin_inplace(K.data(), static_cast<std::size_t>(K.size()));
  K *= signal_variance();
}

void NeuralNetworkCovariance::diag(const MatrixXd& A, VectorXd& d) const {
  const VectorXd sp = precision().array().sqrt();
  const ArrayXd a = augmented(A, sp).rowwise().squaredNorm().array();
  d = (a / (1.0 + a)).asin().matrix() * signal_variance();
}

void NeuralNetworkCovariance::add_cross_gradient(const MatrixXd& A, const MatrixXd& B, const MatrixXd& W,
                                                 Eigen::Ref<VectorXd> g) const {
  const VectorXd P = precision();
  const VectorXd sp = P.array().sqrt();
  const double sf2 = signal_variance();
  const MatrixXd At = augmented(A, VectorXd::Ones(d_ + 1)), Bt = augmented(B, VectorXd::Ones(d_ + 1));
  const ArrayXd ba = 1.0 + (At * P.asDiagonal()).cwiseProduct(At).rowwise().sum().array();
  const ArrayXd cb = 1.0 + (Bt * P.asDiagonal()).cwiseProduct(Bt).rowwise().sum().array();
  const ArrayXd sa = ba.rsqrt(), sb = cb.rsqrt();
  MatrixXd U = sa.matrix().asDiagonal() * (At * P.asDiagonal() * Bt.transpose()) * sb.matrix().asDiagonal();
  // G = W ∘ sf² / sqrt(1 - u²): the chain rule through asin.
  const MatrixXd G = (W.array() * sf2 * (1.0 - U.array().square()).max(1e-300).rsqrt()).matrix();
  const VectorXd gu_row = G.cwiseProduct(U).rowwise().sum(), gu_col = G.cwiseProduct(U).colwise().sum().transpose();
  const MatrixXd As = sa.matrix().asDiagonal() * At, Bs = sb.matrix().asDiagonal() * Bt;
  const MatrixXd GB = G * Bs;  // na × (d+1)
  VectorXd dP(d_ + 1);         // Σ W ∂K/∂p_j
  for (int j = 0; j <= d_; ++j) {
    const double t1 = As.col(j).dot(GB.col(j));
    const double t2 = 0.5 * (At.col(j).array().square() / ba).matrix().dot(gu_row);
    const double t3 = 0.5 * (Bt.col(j).array().square() / cb).matrix().dot(gu_col);
    dP(j) = t1 - t2 - t3;
  }
  // p_j = exp(-2 log ℓ_j): ∂p_j/∂log ℓ_j = -2 p_j.
  if (ard_) {
    for (int j = 0; j <= d_; ++j) g(j) += -2.0 * P(j) * dP(j);
  } else {
    g(0) += -2.0 * P(0) * dP.sum();
  }
  // ∂K/∂log sf = 2K; K = sf² asin(U).
  asin_inplace(U.data(), static_cast<std::size_t>(U.size()));
  g(param_count() - 1) += 2.0 * sf2 * W.cwiseProduct(U).sum();
}

void NeuralNetworkCovariance::add_diag_gradient(const MatrixXd& A, const VectorXd& w,
                                                Eigen::Ref<VectorXd> g) const {
  const VectorXd P = precision();
  const double sf2 = signal_variance();
  const MatrixXd At = augmented(A, VectorXd::Ones(d_ + 1));
  const ArrayXd a = (At * P.asDiagonal()).cwiseProduct(At).rowwise().sum().array();
  // k = sf² asin(a / (1 + a)); dk/da = sf² / ((1 + a) sqrt(1 + 2a)), da/dp_j = x̃_j².
  const VectorXd c = (w.array() * sf2 / ((1.0 + a) * (1.0 + 2.0 * a).sqrt())).matrix();
  VectorXd dP = At.array().square().matrix().transpose() * c;
  if (ard_) {
    for (int j = 0; j <= d_; ++j) g(j) += -2.0 * P(j) * dP(j);
  } else {
    g(0) += -2.0 * P(0) * dP.sum();
  }
  g(param_count() - 1) += 2.0 * sf2 * w.dot((a / (1.0 + a)).asin().matrix());
}

// ---------------------------------------------------------------- SE ARD

SquaredExponentialArd::SquaredExponentialArd(int input_dim) : d_(input_dim), p_(VectorXd::Zero(input_dim + 1)) {}

std::vector<std::string> SquaredExponentialArd::param_names() const {
  std::vector<std::string> n;
  for (int j = 0; j < d_; ++j) n.push_back("log_ell_" + std::to_string(j));
  n.push_back("log_sf");
  return n;
}

void SquaredExponentialArd::set_params(const VectorXd& p) {
  check_params(p, param_count(), type());
  p_ = p;
}

namespace {
MatrixXd scaled_sqdist(const MatrixXd& As, const MatrixXd& Bs) {
  MatrixXd D = -2.0 * As * Bs.transpose();
  D.colwise() += As.rowwise().squaredNorm();
  D.rowwise() += Bs.rowwise().squaredNorm().transpose();
  return D.cwiseMax(0.0);
}
}  // namespace

void SquaredExponentialArd::cross(const MatrixXd& A, const MatrixXd& B, MatrixXd& K) const {
  const VectorXd inv_ell = (-p_.head(d_).array()).exp();
  const MatrixXd As = A * inv_ell.asDiagonal(), Bs = B * inv_ell.asDiagonal();
  K = (std::exp(2.0 * p_(d_)) * (-0.5 * scaled_sqdist(As, Bs).array()).exp()).matrix();
}

void SquaredExponentialArd::diag(const MatrixXd& A, VectorXd& d) const {
  d = VectorXd::Constant(A.rows(), std::exp(2.0 * p_(d_)));
}

void SquaredExponentialArd::add_cross_gradient(const MatrixXd& A, const MatrixXd& B, const MatrixXd& W,
                                               Eigen::Ref<VectorXd> g) const {
  MatrixXd K;
  cross(A, B, K);
  const VectorXd inv_ell = (-p_.head(d_).array()).exp();
  const MatrixXd As = A * inv_ell.asDiagonal(), Bs = B * inv_ell.asDiagonal();
  const MatrixXd M = W.cwiseProduct(K);
  const VectorXd mr = M.rowwise().sum(), mc = M.colwise().sum().transpose();
  const MatrixXd MB = M * Bs;
  // ∂k/∂log ℓ_j = k (x_j - x'_j)² / ℓ_j²
  for (int j = 0; j < d_; ++j)
    g(j) += As.col(j).array().square().matrix().dot(mr) + Bs.col(j).array().square().matrix().dot(mc) -
            2.0 * As.col(j).dot(MB.col(j));
  g(d_) += 2.0 * M.sum();
}

void SquaredExponentialArd::add_diag_gradient(const MatrixXd& A, const VectorXd& w, Eigen::Ref<VectorXd> g) const {
  g(d_) += 2.0 * std::exp(2.0 * p_(d_)) * w.sum();
}

// ---------------------------------------------------------------- sum

SumCovariance::SumCovariance(std::vector<std::unique_ptr<Covariance>> terms) : terms_(std::move(terms)) {
  if (terms_.empty()) throw UsageError("a sum covariance needs at least one term");
}

SumCovariance::SumCovariance(const SumCovariance& o) {
  for (const auto& t : o.terms_) terms_.push_back(t->clone());
}

int SumCovariance::param_count() const {
  int n = 0;
  for (const auto& t : terms_) n += t->param_count();
  return n;
}

std::vector<std::string> SumCovariance::param_names() const {
  std::vector<std::string> n;
  for (std::size_t i = 0; i < terms_.size(); ++i)
    for (const auto& s : terms_[i]->param_names()) n.push_back(std::to_string(i) + "." + terms_[i]->type() + "." + s);
  return n;
}

VectorXd SumCovariance::params() const {
  VectorXd p(param_count());
  int o = 0;
  for (const auto& t : terms_) {
    p.segment(o, t->param_count()) = t->params();
    o += t->param_count();
  }
  return p;
}

void SumCovariance::set_params(const VectorXd& p) {
  check_params(p, param_count(), type());
  int o = 0;
  for (auto& t : terms_) {
    t->set_params(p.segment(o, t->param_count()));
    o += t->param_count();
  }
}

void SumCovariance::cross(const MatrixXd& A, const MatrixXd& B, MatrixXd& K) const {
  terms_[0]->cross(A, B, K);
  MatrixXd T;
  for (std::size_t i = 1; i < terms_.size(); ++i) {
    terms_[i]->cross(A, B, T);
    K += T;
  }
}

void SumCovariance::diag(const MatrixXd& A, VectorXd& d) const {
  terms_[0]->diag(A, d);
  VectorXd t;
  for (std::size_t i = 1; i < terms_.size(); ++i) {
    terms_[i]->diag(A, t);
    d += t;
  }
}

void SumCovariance::add_cross_gradient(const MatrixXd& A, const MatrixXd& B, const MatrixXd& W,
                                       Eigen::Ref<VectorXd> g) const {
  int o = 0;
  for (const auto& t : terms_) {
    t->add_cross_gradient(A, B, W, g.segment(o, t->param_count()));
    o += t->param_count();
  }
}

void SumCovariance::add_diag_gradient(const MatrixXd& A, const VectorXd& w, Eigen::Ref<VectorXd> g) const {
  int o = 0;
  for (const auto& t : terms_) {
    t->add_diag_gradient(A, w, g.segment(o, t->param_count()));
    o += t->param_count();
  }
}

nlohmann::json SumCovariance::to_json() const {
  nlohmann::json j;
  j["type"] = "sum";
  j["terms"] = nlohmann::json::array();
  for (const auto& t : terms_) j["terms"].push_back(t->to_json());
  return j;
}

// ---------------------------------------------------------------- factories

namespace {
std::unique_ptr<Covariance> make_term(const std::string& name, int d) {
  if (name == "nn_iso") return std::make_unique<NeuralNetworkCovariance>(d, false);
  if (name == "nn_ard" || name == "nn") return std::make_unique<NeuralNetworkCovariance>(d, true);
  if (name == "se_ard" || name == "se") return std::make_unique<SquaredExponentialArd>(d);
  throw UsageError("unknown covariance function '" + name + "' (expected nn_iso, nn_ard, se_ard or a sum like nn_ard+se_ard)");
}
}  // namespace

std::unique_ptr<Covariance> make_covariance(const std::string& spec, int input_dim) {
  std::vector<std::unique_ptr<Covariance>> terms;
  std::size_t start = 0;
  while (true) {
    const std::size_t plus = spec.find('+', start);
    terms.push_back(make_term(spec.substr(start, plus == std::string::npos ? std::string::npos : plus - start), input_dim));
    if (plus == std::string::npos) break;
    start = plus + 1;
  }
  if (terms.size() == 1) return std::move(terms[0]);
  return std::make_unique<SumCovariance>(std::move(terms));
}

std::unique_ptr<Covariance> covariance_from_json(const nlohmann::json& j, int input_dim, const std::string& where) {
  try {
    const std::string type = j.at("type").get<std::string>();
    if (type == "sum") {
      std::vector<std::unique_ptr<Covariance>> terms;
      for (const auto& t : j.at("terms")) terms.push_back(covariance_from_json(t, input_dim, where));
      return std::make_unique<SumCovariance>(std::move(terms));
    }
    auto c = make_term(type, input_dim);
    const auto p = j.at("params").get<std::vector<double>>();
    if (static_cast<int>(p.size()) != c->param_count())
      throw DataError(where, "covariance '" + type + "' needs " + std::to_string(c->param_count()) +
                                 " params, file has " + std::to_string(p.size()));
    c->set_params(Eigen::Map<const VectorXd>(p.data(), static_cast<Eigen::Index>(p.size())));
    return c;
  } catch (const nlohmann::json::exception& e) {
    throw DataError(where, std::string("bad covariance: ") + e.what());
  } catch (const UsageError& e) {
    throw DataError(where, e.what());
  }
}

}  // namespace graspml::gp
