#pragma once
/// One interface for the four classifiers of thesis 4.2 (Table 4.2): SVM,
/// AdaBoost, k-NN and the GMM Bayes classifier. Eval, stream and action use any
/// of them the same way through `make_classifier(type, params)`.
///
/// Labels are binary as in the thesis: 1 stable, 0 unstable. Inputs are
/// row-major float matrices (samples x features), already normalised.
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace graspml::learn {

/// Row-major float samples x features (the same layout as features::FeatureMatrix).
using Matrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct FitOptions {
  /// Weight of class 0 (unstable) and class 1 (stable); {1, 1} = unweighted.
  /// `--balance weight` sets them inversely proportional to the class counts.
  std::array<double, 2> class_weight{1.0, 1.0};
  std::uint64_t seed = 1;  ///< every random choice inside fit (Platt CV folds, EM init)
};

class Classifier {
 public:
  virtual ~Classifier() = default;

  /// "svm", "adaboost", "knn" or "gmm".
  virtual std::string type() const = 0;
  /// The effective parameters (the config section, validated, defaults filled in).
  virtual nlohmann::json params() const = 0;

  /// Train on X (n x d) with labels y[i] in {0, 1}. Throws DataError if X is
  /// empty, holds a non-finite value, y has another length, only one class is
  /// present, or the classifier needs more samples (k-NN: n >= k; GMM: a class
  /// with fewer samples than components). A failed fit leaves the model unfitted.
  void fit(const Matrix& X, const std::vector<int>& y, const FitOptions& opt = {});

  /// P(stable | x) for one sample of dims() floats. SVM: Platt probability
  /// (libsvm -b 1); GMM: Bayes posterior; k-NN: (weighted) vote fraction;
  /// AdaBoost: logistic of the boosted margin, 1 / (1 + exp(-2 F(x)))
  /// (Friedman, Hastie & Tibshirani 2000) — a score, not calibrated.
  virtual double probability(const float* x) const = 0;
  /// Predicted label (0 or 1). Consistent with probability(): for every
  /// classifier label 1 exactly when the classifier's own decision says so
  /// (SVM: argmax of the Platt probabilities as svm-predict -b 1).
  virtual int predict(const float* x) const { return probability(x) > 0.5 ? 1 : 0; }

  /// Row-wise versions over a matrix (threads: 0 = all cores).
  std::vector<double> probability(const Matrix& X, int threads = 1) const;
  std::vector<int> predict(const Matrix& X, int threads = 1) const;

  /// Trained state as JSON (large arrays as base64 blobs); load_state(save_state())
  /// gives bit-identical predictions. FormatError from load_state on a malformed state.
  virtual nlohmann::json save_state() const = 0;
  virtual void load_state(const nlohmann::json& state) = 0;

  bool fitted() const { return dims_ > 0; }
  int dims() const { return dims_; }

 protected:
  virtual void fit_impl(const Matrix& X, const std::vector<int>& y, const FitOptions& opt) = 0;
  int dims_ = 0;
};

/// Names in the registry, in thesis order: svm, adaboost, knn, gmm.
const std::vector<std::string>& classifier_names();
/// A new unfitted classifier; `params` are merged over the defaults from
/// configs/classifiers.json (section `type`) and validated. UsageError for an
/// unknown type (with a did-you-mean) or an invalid parameter value.
std::unique_ptr<Classifier> make_classifier(const std::string& type, const nlohmann::json& params = nlohmann::json::object());
/// Build a classifier from saved {type, params, state} (a bundle's "classifier").
std::unique_ptr<Classifier> load_classifier(const nlohmann::json& j, const std::string& where);
/// {type, params, state} of a fitted classifier.
nlohmann::json save_classifier(const Classifier& c);

/// configs/classifiers.json (all sections).
nlohmann::json load_classifier_config();

}  // namespace graspml::learn
