#pragma once
/// C-SVC with the RBF kernel K(x_i, x_j) = exp(-γ ||x_i - x_j||²) (thesis
/// eq. 4.2) trained by libsvm (Chang & Lin), with Platt probability outputs
/// (Platt 1999; libsvm's 5-fold internal estimate of A, B). Table 4.2:
/// C = 0.4, γ = 0.03 (configs/classifiers.json "svm"). libsvm stays behind this
/// adapter; its print hook is silenced.
#include <functional>
#include <memory>

#include "graspml/learn/classifier.hpp"

namespace graspml::learn {

class SvmClassifier : public Classifier {
 public:
  /// params: C > 0, gamma > 0, probability (bool), eps > 0, cache_mb > 0,
  /// shrinking (bool), kernel_matrix_mb >= 0 (optional; training hands libsvm
  /// the precomputed Gram matrix when it fits in this many MB), platt_cv
  /// own|libsvm (optional; see svm.cpp), solver own|libsvm (optional; "own":
  /// libsvm's SMO on the dense Gram matrix, svm_solver.hpp), grid {...}
  /// (used by grid_search only). UsageError otherwise.
  explicit SvmClassifier(const nlohmann::json& params);
  ~SvmClassifier() override;

  std::string type() const override { return "svm"; }
  nlohmann::json params() const override { return params_; }
  /// P(stable) from Platt's sigmoid exactly as libsvm's svm_predict_probability
  /// (clamped to [1e-7, 1 - 1e-7]); without probability outputs, the logistic
  /// of the decision value.
  double probability(const float* x) const override;
  /// svm-predict -b 1's label (argmax of the probabilities), or the sign of the
  /// decision value when probability outputs are off (svm-predict -b 0).
  int predict(const float* x) const override;
  /// Decision value f(x) = Σ α_i y_i K(x_i, x) - ρ, positive towards stable.
  /// probability, predict and decision_value use a dense evaluation of the
  /// libsvm model (support vectors in one contiguous array, libsvm's own Platt
  /// sigmoid and pairwise coupling); it agrees with libsvm's to ~1e-15.
  double decision_value(const float* x) const;
  /// The same through libsvm itself (svm_predict_probability / svm_predict on
  /// the sparse model) — the reference the dense path is tested against.
  double libsvm_probability(const float* x) const;
  int libsvm_predict(const float* x) const;

  nlohmann::json save_state() const override;
  void load_state(const nlohmann::json& state) override;

  /// Write the model in libsvm's own text format (svm_save_model), readable by
  /// svm-predict. IoError if it cannot be written.
  void write_libsvm_model(const std::string& path) const;
  std::size_t support_vector_count() const;
  /// Platt's sigmoid parameters (A, B) of the model; empty without probabilities.
  std::vector<double> platt_parameters() const;

 protected:
  void fit_impl(const Matrix& X, const std::vector<int>& y, const FitOptions& opt) override;

 private:
  struct Impl;
  nlohmann::json params_;
  double kernel_matrix_mb_ = 1536;
  std::string platt_cv_ = "own";
  std::string solver_ = "own";
  std::unique_ptr<Impl> impl_;
};

/// One cell of the C, γ grid (libsvm's grid.py): log2 values and the inner
/// cross-validation accuracy in percent.
struct GridCell {
  double log2c, log2g, accuracy;
};
/// The log2 grid of `svm.grid` ({"log2c": [begin, end, step], "log2g": [...],
/// "folds": k}) evaluated with stratified k-fold CV on (X, y); returns all
/// cells in grid.py's order; `best` receives the cell with the highest accuracy
/// (ties: the first, as grid.py). Threads parallelise over cells. `make`
/// builds the model for one parameter set (default: a bare SvmClassifier; the
/// trainer passes a Pipeline so normalisers are fitted inside each fold).
using ClassifierFactory = std::function<std::unique_ptr<Classifier>(const nlohmann::json& svm_params)>;
std::vector<GridCell> svm_grid_search(const nlohmann::json& svm_params, const Matrix& X, const std::vector<int>& y,
                                      const FitOptions& opt, GridCell* best, int threads = 0,
                                      const ClassifierFactory& make = nullptr);

}  // namespace graspml::learn
