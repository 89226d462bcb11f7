#pragma once
/// k-fold cross-validation on samples (libsvm's `svm-train -v k` and grid.py's
/// inner CV). Folds are stratified by label and seeded, as libsvm's
/// svm_cross_validation for classification. Grouped / leave-object-out
/// evaluation belongs to the eval module.
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "graspml/learn/classifier.hpp"

namespace graspml::learn {

/// Fold index in [0, k) for every sample: each class is shuffled with
/// util::Rng(seed) and dealt round-robin, so fold sizes differ by at most one
/// per class. UsageError if k < 2 or k > number of samples.
std::vector<int> stratified_folds(const std::vector<int>& y, int k, std::uint64_t seed);

/// Out-of-fold predicted labels: for each fold a fresh classifier from `make`
/// is fitted on the other folds. Folds run on `threads` threads (0 = all).
std::vector<int> cross_validation_predict(const std::function<std::unique_ptr<Classifier>()>& make, const Matrix& X,
                                          const std::vector<int>& y, const std::vector<int>& fold_of,
                                          const FitOptions& opt, int threads = 0);

/// 100 * (correct out-of-fold predictions) / n, as svm-train -v reports it.
double cross_validation_accuracy(const std::function<std::unique_ptr<Classifier>()>& make, const Matrix& X,
                                 const std::vector<int>& y, const std::vector<int>& fold_of, const FitOptions& opt,
                                 int threads = 0);

/// "Cross Validation Accuracy = 97.5%" exactly as svm-train prints it (%g).
std::string format_cv_accuracy(double percent);

}  // namespace graspml::learn
