#include "graspml/learn/cross_validation.hpp"

#include <algorithm>
#include <cstdio>

#include "graspml/util/error.hpp"
#include "graspml/util/parallel.hpp"
#include "graspml/util/rng.hpp"

namespace graspml::learn {

std::vector<int> stratified_folds(const std::vector<int>& y, int k, std::uint64_t seed) {
  if (k < 2) throw UsageError("cross-validation needs at least 2 folds, got " + std::to_string(k));
  if (static_cast<std::size_t>(k) > y.size())
    throw DataError("training data", std::to_string(k) + "-fold cross-validation needs at least " + std::to_string(k) +
                                         " samples, found " + std::to_string(y.size()));
  std::vector<int> fold(y.size(), 0);
  util::Rng rng(seed);
  int next = 0;  // continue dealing where the previous class stopped: balanced fold sizes
  for (int cls : {0, 1}) {
    std::vector<std::size_t> idx;
    for (std::size_t i = 0; i < y.size(); ++i)
      if (y[i] == cls) idx.push_back(i);
    rng.shuffle(idx);
    for (std::size_t i : idx) {
      fold[i] = next;
      next = (next + 1) % k;
    }
  }
  return fold;
}

std::vector<int> cross_validation_predict(const std::function<std::unique_ptr<Classifier>()>& make, const Matrix& X,
                                          const std::vector<int>& y, const std::vector<int>& fold_of,
                                          const FitOptions& opt, int threads) {
  const int k = fold_of.empty() ? 0 : *std::max_element(fold_of.begin(), fold_of.end()) + 1;
  std::vector<int> pred(y.size(), -1);
  util::parallel_for(
      static_cast<std::size_t>(k),
      [&](std::size_t f) {
        std::vector<Eigen::Index> tr, te;
        for (std::size_t i = 0; i < y.size(); ++i) (fold_of[i] == static_cast<int>(f) ? te : tr).push_back(i);
        Matrix Xtr(tr.size(), X.cols());
        std::vector<int> ytr(tr.size());
        for (std::size_t i = 0; i < tr.size(); ++i) {
          Xtr.row(i) = X.row(tr[i]);
          ytr[i] = y[tr[i]];
        }
        auto c = make();
        c->fit(Xtr, ytr, opt);
        for (auto i : te) pred[i] = c->predict(X.row(i).data());
      },
      threads);
  return pred;
}

double cross_validation_accuracy(const std::function<std::unique_ptr<Classifier>()>& make, const Matrix& X,
                                 const std::vector<int>& y, const std::vector<int>& fold_of, const FitOptions& opt,
                                 int threads) {
  const auto pred = cross_validation_predict(make, X, y, fold_of, opt, threads);
  std::size_t ok = 0;
  for (std::size_t i = 0; i < y.size(); ++i) ok += pred[i] == y[i];
  return 100.0 * static_cast<double>(ok) / static_cast<double>(y.size());
}

std::string format_cv_accuracy(double percent) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "Cross Validation Accuracy = %g%%", percent);
  return buf;
}

}  // namespace graspml::learn
