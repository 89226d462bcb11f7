#pragma once
/// Gaussian-mixture Bayes classifier (thesis 4.2; Table 4.2: up to 19
/// components): one Gaussian mixture p(x | c) per class fitted by EM, and
/// P(stable | x) = p(x | 1) P(1) / Σ_c p(x | c) P(c) with the class priors.
/// The number of components of each class is chosen by BIC over 1 ..
/// max_components (stopping after `patience` non-improving sizes), or fixed by
/// "components" > 0. Covariances are "full" (as the GMMBayes toolbox the thesis
/// used) or "diag", regularised by adding reg_covar to the diagonal.
///
/// EM is written here on Eigen rather than using cv::ml::EM: OpenCV's EM has no
/// covariance regularisation, draws its k-means initialisation from OpenCV's
/// global RNG (not our seed), and trains in float-converted double copies.
#include "graspml/learn/classifier.hpp"

namespace graspml::learn {

/// One fitted mixture: K weights, K x d means, K covariances (d x d or diagonal).
struct GaussianMixture {
  std::string covariance = "full";  ///< "full" | "diag"
  Eigen::VectorXd weights;          ///< [K], sum 1
  Eigen::MatrixXd means;            ///< K x d
  std::vector<Eigen::MatrixXd> covariances;  ///< full: K of d x d; diag: K of d x 1
  double bic = 0;                   ///< BIC on the training samples (lower is better)
  int iterations = 0;
  bool converged = false;
  /// Mean log-likelihood of the training rows after each E-step (not saved;
  /// EM guarantees it never decreases, which the tests check).
  std::vector<double> trace;

  int components() const { return static_cast<int>(weights.size()); }
  /// Factorise the covariances; call after changing them. FormatError if one is
  /// not positive definite.
  void prepare();
  /// log p(x) for one sample of `means.cols()` values.
  double log_density(const float* x) const;
  /// Mean log-likelihood of the rows of X.
  double mean_log_likelihood(const Eigen::MatrixXd& X) const;

  // Derived by prepare(): per component the lower Cholesky factor L (Σ = L Lᵀ)
  // or the diagonal inverse standard deviations, and log normalising constants.
  std::vector<Eigen::MatrixXd> chol_;
  std::vector<Eigen::MatrixXd> prec_chol_;  ///< full: L⁻¹ (lower), for the batch E-step
  Eigen::VectorXd log_norm_;
};

struct EmOptions {
  int components = 1;
  std::string covariance = "full";
  double reg_covar = 1e-6;
  int max_iter = 100;
  double tol = 1e-3;  ///< stop when the mean log-likelihood changes less than this
  std::uint64_t seed = 1;
};

/// Fit one mixture by EM from a seeded k-means++ / Lloyd initialisation.
/// DataError if X has fewer rows than components.
/// With `from` (a fitted mixture of components − 1 components), EM starts
/// instead from `from` with one component split in two
/// (split_largest_component).
GaussianMixture fit_gaussian_mixture(const Eigen::MatrixXd& X, const EmOptions& opt,
                                     const GaussianMixture* from = nullptr);

/// `from` with one component replaced by the two halves of it cut through its
/// mean perpendicular to its principal axis (moment-matched): the component of
/// largest weight × principal variance, i.e. whose cut removes most scatter.
GaussianMixture split_largest_component(const GaussianMixture& from);

class GmmClassifier : public Classifier {
 public:
  /// params: components (0 = choose by BIC), max_components in [1, 100],
  /// covariance full|diag, reg_covar >= 0, max_iter >= 1, tol > 0,
  /// patience >= 1, priors empirical|equal, init kmeans|split (how EM starts
  /// each K of the BIC search; absent in older bundles = kmeans).
  explicit GmmClassifier(const nlohmann::json& params);

  std::string type() const override { return "gmm"; }
  nlohmann::json params() const override { return params_; }
  double probability(const float* x) const override;
  /// Components chosen for class c (0 unstable, 1 stable).
  int components(int c) const { return mix_[c].components(); }
  const GaussianMixture& mixture(int c) const { return mix_[c]; }
  double prior(int c) const { return prior_[c]; }

  nlohmann::json save_state() const override;
  void load_state(const nlohmann::json& state) override;

 protected:
  void fit_impl(const Matrix& X, const std::vector<int>& y, const FitOptions& opt) override;

 private:
  nlohmann::json params_;
  int components_ = 0, max_components_ = 19, max_iter_ = 100, patience_ = 2;
  std::string covariance_, priors_, init_ = "kmeans";
  double reg_ = 1e-6, tol_ = 1e-3;
  GaussianMixture mix_[2];
  double prior_[2] = {0.5, 0.5};
};

}  // namespace graspml::learn
