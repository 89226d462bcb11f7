#pragma once
/// Classification rate of every feature dimension on its own (thesis Fig.
/// 4.11): k-NN (k = 3) on that one column, k-fold cross-validation (10 folds).
#include <cstdint>
#include <string>
#include <vector>

#include "graspml/features/feature_table.hpp"

namespace graspml::features {

struct FeatureRate {
  std::string name;
  std::size_t column = 0;
  std::size_t correct = 0;
  std::size_t total = 0;
  double rate() const { return total ? static_cast<double>(correct) / static_cast<double>(total) : 0.0; }
};

struct PerFeatureRateOptions {
  int k = 3;
  int folds = 10;
  std::uint64_t seed = 0;
  int threads = 0;
};

/// Folds are drawn over sequences (all rows of one grasp share a fold, so the
/// first and last sample of a grasp never sit on both sides), shuffled with
/// util::Rng(seed). Unlabelled rows are skipped. 1-D k-NN: the k nearest
/// training values by |x - v|; every training value at the k-th distance
/// joins the vote (ties in value are common in tactile data), and a tied vote
/// goes to the training fold's majority class (stable if equal).
/// UsageError if k < 1 or folds < 2; DataError if there are fewer labelled
/// sequences than folds.
std::vector<FeatureRate> per_feature_rate(const FeatureTable& t, const PerFeatureRateOptions& opt);

/// CSV "column,feature,rate,correct,total" (C locale), atomically.
void write_rate_csv(const std::string& path, const std::vector<FeatureRate>& rates);
/// Bar chart PNG of the rates (one bar per column, colour per representation,
/// dashed line at chance 0.5), atomically.
void write_rate_plot(const std::string& path, const std::vector<FeatureRate>& rates, const std::string& title);

}  // namespace graspml::features
