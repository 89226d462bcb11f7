#pragma once
/// Covariance functions of the GP object models (thesis 5.3.2). Every
/// hyperparameter is held in log space, as in GPML (the toolbox the thesis
/// used), so that the optimiser works on an unbounded scale and positive
/// quantities stay positive.
///
/// Input matrices hold one point per row (n × d). Gradients are never formed as
/// n × n matrices per hyperparameter: inference asks for the contraction
/// g_i += Σ_ab W_ab ∂K_ab/∂θ_i with the weight matrix W its own formula needs,
/// which costs one or two matrix products per covariance.
#include <Eigen/Core>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace graspml::gp {

class Covariance {
 public:
  virtual ~Covariance() = default;
  /// "nn_iso", "nn_ard", "se_ard" or "sum".
  virtual std::string type() const = 0;
  virtual int input_dim() const = 0;
  virtual int param_count() const = 0;
  virtual std::vector<std::string> param_names() const = 0;
  /// Hyperparameters in log space (param_count()).
  virtual Eigen::VectorXd params() const = 0;
  virtual void set_params(const Eigen::VectorXd& p) = 0;
  /// K(A, B), na × nb.
  virtual void cross(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, Eigen::MatrixXd& K) const = 0;
  /// diag K(A, A), na.
  virtual void diag(const Eigen::MatrixXd& A, Eigen::VectorXd& d) const = 0;
  /// g_i += Σ_ab W_ab ∂K(A,B)_ab / ∂θ_i, W na × nb, g param_count().
  virtual void add_cross_gradient(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& W,
                                  Eigen::Ref<Eigen::VectorXd> g) const = 0;
  /// g_i += Σ_a w_a ∂K(A,A)_aa / ∂θ_i.
  virtual void add_diag_gradient(const Eigen::MatrixXd& A, const Eigen::VectorXd& w,
                                 Eigen::Ref<Eigen::VectorXd> g) const = 0;
  virtual std::unique_ptr<Covariance> clone() const = 0;
  /// {"type": ..., "params": [...]} (sum: {"type": "sum", "terms": [...]}).
  virtual nlohmann::json to_json() const;
};

/// Neural-network covariance, thesis eq. 5.7 (Williams 1998) in the
/// parameterisation of GPML's covNNone:
///   k(x, x') = sf² · asin( x̃ᵀ P x̃' / sqrt((1 + x̃ᵀ P x̃)(1 + x̃'ᵀ P x̃')) ),
/// x̃ = (1, x_1 .. x_d), P = diag(ℓ_0⁻², ℓ_1⁻², .., ℓ_d⁻²) = 2Σ of eq. 5.7, and
/// sf² = (2/π) · (signal scale), so eq. 5.7 is the case sf² = 2/π.
/// Isotropic: one ℓ for the bias and all inputs (params: log ℓ, log sf);
/// ARD: ℓ_0 (bias), ℓ_1..ℓ_d (params: log ℓ_0 .. log ℓ_d, log sf).
class NeuralNetworkCovariance final : public Covariance {
 public:
  NeuralNetworkCovariance(int input_dim, bool ard);
  std::string type() const override { return ard_ ? "nn_ard" : "nn_iso"; }
  int input_dim() const override { return d_; }
  int param_count() const override { return ard_ ? d_ + 2 : 2; }
  std::vector<std::string> param_names() const override;
  Eigen::VectorXd params() const override { return p_; }
  void set_params(const Eigen::VectorXd& p) override;
  void cross(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, Eigen::MatrixXd& K) const override;
  void diag(const Eigen::MatrixXd& A, Eigen::VectorXd& d) const override;
  void add_cross_gradient(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& W,
                          Eigen::Ref<Eigen::VectorXd> g) const override;
  void add_diag_gradient(const Eigen::MatrixXd& A, const Eigen::VectorXd& w,
                         Eigen::Ref<Eigen::VectorXd> g) const override;
  std::unique_ptr<Covariance> clone() const override { return std::make_unique<NeuralNetworkCovariance>(*this); }

  /// P's diagonal (d + 1: bias first) and sf².
  Eigen::VectorXd precision() const;
  double signal_variance() const;

 private:
  int d_;
  bool ard_;
  Eigen::VectorXd p_;
};

/// Squared exponential with automatic relevance determination:
///   k(x, x') = sf² exp(-½ Σ_j (x_j - x'_j)² / ℓ_j²); params log ℓ_1..ℓ_d, log sf.
class SquaredExponentialArd final : public Covariance {
 public:
  explicit SquaredExponentialArd(int input_dim);
  std::string type() const override { return "se_ard"; }
  int input_dim() const override { return d_; }
  int param_count() const override { return d_ + 1; }
  std::vector<std::string> param_names() const override;
  Eigen::VectorXd params() const override { return p_; }
  void set_params(const Eigen::VectorXd& p) override;
  void cross(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, Eigen::MatrixXd& K) const override;
  void diag(const Eigen::MatrixXd& A, Eigen::VectorXd& d) const override;
  void add_cross_gradient(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& W,
                          Eigen::Ref<Eigen::VectorXd> g) const override;
  void add_diag_gradient(const Eigen::MatrixXd& A, const Eigen::VectorXd& w,
                         Eigen::Ref<Eigen::VectorXd> g) const override;
  std::unique_ptr<Covariance> clone() const override { return std::make_unique<SquaredExponentialArd>(*this); }

 private:
  int d_;
  Eigen::VectorXd p_;
};

/// k = k_1 + k_2 + ...; params are the terms' params concatenated.
class SumCovariance final : public Covariance {
 public:
  explicit SumCovariance(std::vector<std::unique_ptr<Covariance>> terms);
  SumCovariance(const SumCovariance& o);
  std::string type() const override { return "sum"; }
  int input_dim() const override { return terms_.front()->input_dim(); }
  int param_count() const override;
  std::vector<std::string> param_names() const override;
  Eigen::VectorXd params() const override;
  void set_params(const Eigen::VectorXd& p) override;
  void cross(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, Eigen::MatrixXd& K) const override;
  void diag(const Eigen::MatrixXd& A, Eigen::VectorXd& d) const override;
  void add_cross_gradient(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& W,
                          Eigen::Ref<Eigen::VectorXd> g) const override;
  void add_diag_gradient(const Eigen::MatrixXd& A, const Eigen::VectorXd& w,
                         Eigen::Ref<Eigen::VectorXd> g) const override;
  std::unique_ptr<Covariance> clone() const override { return std::make_unique<SumCovariance>(*this); }
  nlohmann::json to_json() const override;
  const std::vector<std::unique_ptr<Covariance>>& terms() const { return terms_; }

 private:
  std::vector<std::unique_ptr<Covariance>> terms_;
};

/// "nn_iso", "nn_ard", "se_ard" or a sum such as "nn_ard+se_ard"; params start at
/// 0 (unit length-scales and signal). UsageError naming the unknown term.
std::unique_ptr<Covariance> make_covariance(const std::string& spec, int input_dim);
/// Inverse of Covariance::to_json; DataError naming `where` on bad contents.
std::unique_ptr<Covariance> covariance_from_json(const nlohmann::json& j, int input_dim, const std::string& where);

/// asin for |u| < 1, branch-free so loops over arrays vectorise (Cephes'
/// rational approximations, |error| < 3e-16 relative).
void asin_inplace(double* u, std::size_t n);

}  // namespace graspml::gp
