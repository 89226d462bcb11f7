#pragma once
/// The evaluation protocols of thesis 4.5.2–4.5.3 as index sets: balancing by
/// seeded subsampling, stratified k-fold, leave-one-group-out and grouped
/// train/test splits, learning-curve subsets. Pure functions of the labels,
/// groups and seed, so every classifier of a row sees the same folds.
#include <cstdint>
#include <string>
#include <vector>

namespace graspml::eval {

/// Indices (ascending) of a class-balanced subset of `rows`: the larger class
/// is subsampled to the size of the smaller one, chosen with util::Rng(seed)
/// ("balanced, so that each data set has an equal amount of stable and
/// unstable grasp samples", 4.5.2). y[r] in {0, 1}.
std::vector<std::size_t> balance_subsample(const std::vector<int>& y, const std::vector<std::size_t>& rows,
                                           std::uint64_t seed);

/// Balanced subset of at most `total` rows (total/2 per class), for learning
/// curves (Table 4.6) and capped root nodes (Table 4.9). The rows are chosen
/// with util::Rng(seed); DataError(where) if a class has fewer than total/2.
std::vector<std::size_t> balanced_sample(const std::vector<int>& y, const std::vector<std::size_t>& rows,
                                         std::size_t total, std::uint64_t seed, const std::string& where);

/// Stratified k-fold over `rows`: fold index in [0, k) per row (same order as
/// rows). Each class is shuffled with util::Rng(seed) and dealt round robin, so
/// every fold holds floor or ceil of (class count)/k of each class. UsageError
/// if k < 2; DataError(where) if a class has fewer rows than folds (a fold
/// would lack that class).
std::vector<int> stratified_kfold(const std::vector<int>& y, const std::vector<std::size_t>& rows, int k,
                                  std::uint64_t seed, const std::string& where);

/// A train/test split: ascending row indices.
struct Split {
  std::vector<std::size_t> train, test;
};

/// The k splits of a fold assignment (fold_of aligned with rows).
std::vector<Split> folds_to_splits(const std::vector<std::size_t>& rows, const std::vector<int>& fold_of, int k);

/// Distinct values of a group column over `rows`, sorted.
std::vector<std::string> group_values(const std::vector<std::string>& column, const std::vector<std::size_t>& rows);

/// Rows of `rows` whose group equals `value` (or differs, with `equal` false).
std::vector<std::size_t> rows_where(const std::vector<std::string>& column, const std::vector<std::size_t>& rows,
                                    const std::string& value, bool equal = true);

}  // namespace graspml::eval
