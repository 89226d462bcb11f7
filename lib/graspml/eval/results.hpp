#pragma once
/// Results of an evaluation grid (`grasp-ml eval`): one cell per
/// (evaluation unit, feature representation, classifier). A unit is one row
/// source of Tables 4.4–4.10: a data set under k-fold CV, one held-out object,
/// one training-set size, one node of the information hierarchy, or one test
/// file / group of a train-on-one / test-on-another experiment.
///
/// On disk (results.json and shard files), JSON:
///   {"format": "grasp-ml/eval-results", "format_version": 1,
///    "provenance": {tool_version, seed, config, data: [{name, path, kind, hash, rows}]},
///    "grid": {"features": [...], "classifiers": [...],
///             "units": [{"id", "label", "dataset", "part", "protocol", "n", "truth": "0101..."}]},
///    "shard": {"k", "n"}                   (shard files only)
///    "cells": [{"unit", "feature", "classifier", "status": "ok"|"skipped", "reason",
///               "n", "correct", "confusion": [[tn, fp], [fn, tp]],
///               "fold_n": [...], "fold_correct": [...],
///               "pred": "0110...", "prob": {blob f4} | null}]}
/// Everything in it is a deterministic function of the data, the seed and the
/// configuration (no times, no thread counts), so a merged set of shards is
/// byte-identical to an unsharded run. Readers refuse another format name or a
/// newer version (FormatError).
#include <array>
#include <utility>
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace graspml::eval {

inline constexpr const char* kResultsFormatName = "grasp-ml/eval-results";
inline constexpr int kResultsFormatVersion = 1;

struct UnitInfo {
  std::string id;       ///< unique, e.g. "D1", "D1/object=cone"
  std::string label;    ///< row label, e.g. "D1", "D1 [unknown object=cone]"
  std::string dataset;  ///< data set name
  std::string part;     ///< "" for a whole data set
  nlohmann::json protocol;  ///< how the unit splits its rows (kfold/folds, group/value, size ...)
  std::string truth;    ///< true label ('0'/'1') of each evaluated sample, in evaluation order
};

struct CellResult {
  bool ok = false;
  std::string reason;  ///< why a cell was skipped (e.g. GMM with too few samples): shown as "-"
  std::size_t n = 0, correct = 0;
  std::array<std::array<std::size_t, 2>, 2> confusion{};  ///< [true class][predicted class], 0 unstable, 1 stable
  std::vector<std::size_t> fold_n, fold_correct;
  std::string pred;          ///< predicted label per evaluated sample ('0'/'1'), unit order
  std::vector<float> prob;   ///< P(stable) per evaluated sample (empty if not kept)

  double rate() const { return n ? static_cast<double>(correct) / static_cast<double>(n) : 0.0; }
  nlohmann::json to_json() const;
  static CellResult from_json(const nlohmann::json& j, const std::string& where);
};

struct Results {
  nlohmann::json provenance;
  std::vector<std::string> features;     ///< canonical representation names, table order
  std::vector<std::string> classifiers;  ///< classifier types, column order
  std::vector<UnitInfo> units;
  std::map<std::size_t, CellResult> cells;  ///< by cell_index
  int shard_k = 0, shard_n = 0;             ///< 0 = not a shard

  std::size_t cell_count() const { return units.size() * features.size() * classifiers.size(); }
  /// Cells in table order (feature-major blocks as Tables 4.4/4.5):
  /// index = (feature * units + unit) * classifiers + classifier.
  std::size_t cell_index(std::size_t unit, std::size_t feature, std::size_t classifier) const {
    return (feature * units.size() + unit) * classifiers.size() + classifier;
  }
  const CellResult* cell(std::size_t unit, std::size_t feature, std::size_t classifier) const {
    auto it = cells.find(cell_index(unit, feature, classifier));
    return it == cells.end() ? nullptr : &it->second;
  }

  /// The JSON above (without "shard" unless shard_k > 0).
  nlohmann::json to_json() const;
  static Results from_json(const nlohmann::json& j, const std::string& where);
  /// The grid identity (provenance + grid without cells): shards of one run share it.
  nlohmann::json identity() const;
};

/// Shard K of N (1-based) owns cell i when i % N == K - 1: a round robin, so
/// every shard gets a mix of large and small data sets.
inline bool in_shard(std::size_t cell, int k, int n) { return n <= 0 || static_cast<int>(cell % n) == k - 1; }

/// "K/N" -> {K, N}; UsageError unless 1 <= K <= N.
std::pair<int, int> parse_shard(const std::string& s);

/// Read results.json or a shard file; FormatError for another format or version.
Results read_results(const std::string& path);
/// Serialise exactly as written to disk (2-space indent, newline at the end).
std::string results_text(const Results& r);

}  // namespace graspml::eval
