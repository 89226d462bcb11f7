#pragma once
/// Gaussian-process regression with a constant mean, a Gaussian likelihood and
/// exact or FITC inference (thesis 5.3.2; Rasmussen & Williams 2006 ch. 2 and
/// 5; Snelson & Ghahramani 2006 for FITC, in the formulation of GPML's
/// infFITC, the toolbox the thesis used).
///
/// Hyperparameter vector θ (what the optimiser sees): the covariance's log
/// parameters, then log σ_n (noise standard deviation), then the constant mean m.
///
/// Jitter. A Cholesky factorisation that fails is retried with
/// ε·mean(diag) added to the diagonal, ε = 1e-10, 1e-9, ..., 1e-4 (exact:
/// starting from no jitter; FITC's K_uu, which has no noise term, always gets at
/// least ε = 1e-8, as GPML adds 1e-6·σ_n²). The jitter used is recorded and its
/// dependence on θ is included in the gradients. If ε = 1e-4 still fails the
/// matrix is not a covariance (duplicated inducing inputs, overflow) and
/// DataError is thrown naming the step.
#include <Eigen/Core>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "graspml/gp/covariance.hpp"

namespace graspml::gp {

enum class Inference { Exact, Fitc };
std::string inference_name(Inference i);
Inference parse_inference(const std::string& s);  ///< "exact" or "fitc"; UsageError otherwise

class GaussianProcess {
 public:
  GaussianProcess(std::unique_ptr<Covariance> cov, Inference inference);
  GaussianProcess(const GaussianProcess& o);
  GaussianProcess& operator=(const GaussianProcess& o);
  GaussianProcess(GaussianProcess&&) noexcept = default;
  GaussianProcess& operator=(GaussianProcess&&) noexcept = default;

  Inference inference() const { return inference_; }
  const Covariance& covariance() const { return *cov_; }
  int hyperparameter_count() const { return cov_->param_count() + 2; }
  Eigen::VectorXd hyperparameters() const;
  /// Sets θ; a conditioned GP forgets its posterior (condition again).
  void set_hyperparameters(const Eigen::VectorXd& theta);
  std::vector<std::string> hyperparameter_names() const;
  double noise_variance() const { return std::exp(2.0 * log_sn_); }
  double mean_value() const { return mean_; }

  /// log p(y | X, θ) (exact) or the FITC approximation with inducing inputs U
  /// (ignored for exact); fills ∂/∂θ into grad if non-null. `what` names the
  /// output and step for errors ("output joint0, optimiser evaluation 12").
  double log_marginal_likelihood(const Eigen::MatrixXd& X, const Eigen::VectorXd& y, const Eigen::MatrixXd& U,
                                 Eigen::VectorXd* grad, const std::string& what = "") const;

  /// Condition on data at the current θ: stores the support set (X for exact,
  /// U for FITC), α and the variance matrix so predict() needs neither X nor y.
  void condition(const Eigen::MatrixXd& X, const Eigen::VectorXd& y, const Eigen::MatrixXd& U,
                 const std::string& what = "");
  bool conditioned() const { return support_.rows() > 0; }

  /// Predictive mean and variance at the rows of Xs (either may be null), in
  /// blocks of rows over `threads` threads (0 = all cores): mean = m + K_*s α,
  /// var = k_** - rowsum((K_*s Pv) ∘ K_*s) (+ σ_n² if include_noise).
  void predict(const Eigen::MatrixXd& Xs, Eigen::VectorXd* mean, Eigen::VectorXd* var, bool include_noise = false,
               int threads = 0) const;

  const Eigen::MatrixXd& support() const { return support_; }
  const Eigen::VectorXd& alpha() const { return alpha_; }
  /// Pv = K⁻¹ (exact: (K + σ²I)⁻¹) or K_uu⁻¹ - (K_uu + K_uf Λ⁻¹ K_fu)⁻¹ (FITC).
  const Eigen::MatrixXd& variance_matrix() const { return pv_; }
  double jitter() const { return jitter_; }

  /// Hyperparameters, support, α and Pv. The exact GP's Pv is n × n, so for it
  /// `with_variance_matrix=false` stores the training targets instead and
  /// from_json re-conditions.
  nlohmann::json to_json(bool with_variance_matrix = true) const;
  static GaussianProcess from_json(const nlohmann::json& j, int input_dim, const std::string& where);

 private:
  std::unique_ptr<Covariance> cov_;
  Inference inference_;
  double log_sn_ = std::log(0.1);
  double mean_ = 0.0;
  Eigen::MatrixXd support_;
  Eigen::VectorXd alpha_;
  Eigen::MatrixXd pv_;
  Eigen::VectorXd y_;  // exact only: training targets (kept for to_json without Pv)
  double jitter_ = 0.0;
  // Fast NN prediction path (predict_kernels.hpp), set up by prepare():
  // support augmented, scaled and transposed; lower Cholesky factor of Pv.
  using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  bool nn_fast_ = false;
  RowMatrix nn_bt_, pv_chol_;
  void prepare();
  void clear_posterior();
};

}  // namespace graspml::gp
