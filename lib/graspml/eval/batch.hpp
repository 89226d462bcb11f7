#pragma once
/// The library side of `grasp-ml eval`: load data sets (grasps.h5, extracted
/// per spec, or features.h5), build the evaluation units of the chosen
/// protocol, run every (unit, feature, classifier) cell fold by fold in
/// parallel, cache finished cells, and write the thesis-style tables
/// (report.hpp). Defaults live in configs/eval.json; docs/eval.md is the manual.
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "graspml/eval/results.hpp"
#include "graspml/eval/splits.hpp"

namespace graspml::eval {

struct EvalOptions {
  std::vector<std::string> data;       ///< grasps.h5 / features.h5 files ("-" = stdin, once)
  std::vector<std::string> names;      ///< row names of the data sets; empty = file stems
  std::vector<std::string> test_data;  ///< train-test by files: the test files (data = one training file)
  std::string features;                ///< "all" or comma-separated representations; "" = config
  std::string classifiers;             ///< "all" or comma-separated types; "" = config
  std::string protocol;                ///< kfold | loo | train-test | curve | hierarchy; "" = config
  std::optional<int> folds;
  std::optional<std::uint64_t> seed;
  std::string group;                   ///< loo / train-test: group column (object, session, ...)
  std::string train_on;                ///< train-test by group: the training value(s), comma-separated
  std::string test_on;                 ///< train-test by group: the test value(s); "" = every other value
  /// Cross-session protocols (issue #14, Table 4.16): train on these sessions and
  /// test on those (train-test with group "session"), or leave one session out.
  std::vector<std::string> train_sessions, test_sessions;
  bool leave_one_session_out = false;
  /// Drift compensations to compare, one evaluation row each (features/compensation.hpp
  /// names: none, baseline, robust, robust-sensor, session, combined with '+').
  /// Empty = the data as given. "session" is transductive (fitted on each
  /// session's unlabelled rows) and marked so in the row names.
  std::vector<std::string> compensations;
  std::vector<std::size_t> sizes;      ///< curve: balanced training-set sizes (Table 4.6)
  std::vector<std::string> levels;     ///< hierarchy: group keys per level, "" = root (Table 4.9)
  std::vector<std::string> where;      ///< "column=value" row filters applied first
  std::optional<std::size_t> max_samples;  ///< balanced cap per unit (Table 4.9 root: 12000)
  std::string significance;            ///< intervals | mcnemar; "" = config
  std::vector<std::string> sets;       ///< --set overrides: svm.C=1, features.histogram.bins=20, folds=5
  std::string output;                  ///< output folder ("" = tables only on stdout)
  std::string cache;                   ///< cache folder; "" = <output>/cache (none without output)
  bool no_cache = false;
  int shard_k = 0, shard_n = 0;        ///< 1-based shard; 0 = the whole grid
  bool histograms = false;             ///< Fig. 4.15 PNGs for probabilistic classifiers
  int threads = 0;                     ///< 0 = all cores
  bool keep_models = false;            ///< tests: keep the fitted pipelines (no-leakage check)
  /// Receives warnings (corrupt cache entries, ...); default prints to stderr.
  std::function<void(const std::string&)> warn;
};

struct EvalReport {
  Results results;
  std::size_t cells_total = 0, cells_in_shard = 0, from_cache = 0, computed = 0, corrupt = 0;
  double seconds = 0;
  std::vector<std::string> written;  ///< files written
  std::string markdown;              ///< the matrix (empty for a shard)
  nlohmann::json config;             ///< the effective configuration
  /// With keep_models: for each computed cell index, per fold, the fitted
  /// preprocessor as JSON and the training rows (tests only).
  std::map<std::size_t, std::vector<std::pair<nlohmann::json, std::vector<std::size_t>>>> models;
};

/// Run the grid. UsageError for bad options (before reading data); DataError
/// naming the file for data that cannot be evaluated (a class with fewer
/// samples than folds, unknown group column, train/test from other hands or
/// feature specs). Writes only complete files (atomic), nothing on error.
EvalReport run_eval(const EvalOptions& opt);

/// One evaluation unit as planned: its splits over the rows of its data set.
struct PlannedUnit {
  UnitInfo info;
  std::size_t dataset = 0;             ///< index into Plan::labels / groups
  std::vector<Split> splits;
  std::vector<std::size_t> eval_rows;  ///< ascending; the order of per-sample results
};
struct Plan {
  nlohmann::json config;
  std::vector<std::string> features;
  std::vector<PlannedUnit> units;
  std::vector<std::vector<int>> labels;  ///< per data set, per row (-1 unlabelled)
  std::vector<std::map<std::string, std::vector<std::string>>> groups;  ///< per data set
};
/// Load the data and build the units without training anything (what
/// run_eval would evaluate; for tests and --plan).
Plan plan_eval(const EvalOptions& opt);

/// The effective configuration (configs/eval.json + classifiers + features,
/// with --set applied) without running anything.
nlohmann::json effective_config(const EvalOptions& opt);

struct MergeOptions {
  std::vector<std::string> inputs;  ///< shard files (or results.json files) of one grid
  std::string output;               ///< output folder
  bool histograms = false;
};

/// Join shards into the tables of the whole grid, identical to an unsharded
/// run. DataError if the shards come from different grids (configuration,
/// data hashes, tool version), disagree on a cell, or leave cells missing.
EvalReport run_eval_merge(const MergeOptions& opt);

/// Write results.json, matrix.md/.csv, summary.md, confusion.md (and with
/// `histograms` the PNGs) into `folder`; returns the paths written.
std::vector<std::string> write_outputs(const Results& r, const std::string& folder, bool histograms);

}  // namespace graspml::eval
