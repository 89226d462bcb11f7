#pragma once
/// The continuous-stability protocol of thesis 4.3 / 4.5.4, behind
/// `grasp-ml eval --continuous`.
///
/// Training (4.3): from each training sequence the first sample, labelled
/// unstable ("the hand has not achieved contact yet"), and the last sample,
/// labelled by the grasp outcome. The fitted classifier is then applied to
/// every sample x_1 .. x_T of each test sequence; the per-sample outputs are
/// decided four ways: last sample only (Table 4.11), mean filter (4.12),
/// exponential filter (4.13), no filter (4.14); Table 4.15 is the fraction of
/// the sequence observed when a stable decision is made.
///
/// Folds are over sequences (never samples of one grasp on both sides),
/// stratified by the sequence label and seeded (learn::stratified_folds on the
/// sequence labels; the eval module is not needed). The filter search over
/// (w, thr) and (alpha, thr) sees the training folds only: an inner CV on the
/// training sequences gives out-of-fold per-sample outputs, the best pair
/// there (balanced accuracy of the sequence decisions) is applied to the test fold.
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "graspml/data/dataset.hpp"
#include "graspml/features/feature_table.hpp"
#include "graspml/learn/model_bundle.hpp"
#include "graspml/temporal/filters.hpp"

namespace graspml::temporal {

/// One training row of 4.3: sample t of sequence `seq` (index into the data set) with its label.
struct TrainingRow {
  std::size_t seq;
  std::int32_t t;
  int label;
};
/// First sample labelled unstable + last sample labelled by outcome, for each
/// labelled sequence in `which` (features::select_samples, mode first_last);
/// unlabelled sequences are skipped. A one-sample sequence gives its last sample only.
std::vector<TrainingRow> continuous_training_rows(const std::vector<data::GraspSequence>& seqs,
                                                  const std::vector<std::size_t>& which);

/// Feature vectors of every sample of every sequence: the rows of sequence i
/// are [offset[i], offset[i] + T_i) of X, in time order.
struct SampleFeatures {
  features::FeatureMatrix X;
  std::vector<std::size_t> offset;
  std::vector<std::string> names;
  nlohmann::json spec;  ///< the extraction spec (samples mode "first_last": what training uses)
};
/// `spec`: an extraction spec JSON (features/spec.hpp); its samples mode is ignored.
SampleFeatures all_sample_features(const data::HandSpec& hand, const std::vector<data::GraspSequence>& seqs,
                                   const nlohmann::json& spec, int threads);

/// Classifier choice for the protocol.
struct ModelChoice {
  std::string type = "svm";
  nlohmann::json params;        ///< the classifier's section, validated
  std::string balance = "weight";  ///< weight | none
  std::uint64_t seed = 1;
};

/// Fit the preprocessing + classifier on the 4.3 training rows of `train`.
/// DataError if the rows hold only one class.
std::unique_ptr<learn::Pipeline> fit_continuous(const SampleFeatures& F, const std::vector<data::GraspSequence>& seqs,
                                                const std::vector<std::size_t>& train, const ModelChoice& m);

/// Per-sample classifier outputs of one sequence.
struct SequenceOutputs {
  std::size_t seq = 0;               ///< index in the data set
  std::string id;
  int truth = -1;                    ///< 1 stable, 0 unstable
  std::vector<double> probability;   ///< P(stable) per sample
  std::vector<double> label;         ///< predicted label (0/1) per sample
  const std::vector<double>& input(FilterInput in) const { return in == FilterInput::Label ? label : probability; }
};
/// Apply `clf` to every sample of the sequences `which` (threads: 0 = all cores).
std::vector<SequenceOutputs> apply_continuous(const learn::Classifier& clf, const SampleFeatures& F,
                                              const std::vector<data::GraspSequence>& seqs,
                                              const std::vector<std::size_t>& which, int threads);

/// Counts n[truth][predicted] (index 1 = stable) and the row-normalised rates.
struct Confusion {
  std::array<std::array<std::size_t, 2>, 2> n{};
  void add(int truth, int predicted) { ++n[truth][predicted]; }
  /// n[truth][pred] / row total (0 for an empty row).
  double rate(int truth, int predicted) const;
  double accuracy() const;
  /// Mean of the two row rates on the diagonal (the search objective).
  double balanced_accuracy() const;
  nlohmann::json to_json() const;
};

/// Result of one decision method over a set of sequences.
struct MethodResult {
  std::string method;  ///< "last", "none", "mean", "exponential"
  Confusion confusion;
  std::size_t stable_decisions = 0;
  double fraction_sum = 0, fraction_tp_sum = 0;  ///< sums of Decision::fraction() over stable decisions (all / true stable)
  std::size_t tp = 0;
  /// Table 4.15: mean fraction of the sequence observed at a stable decision.
  double mean_fraction() const { return stable_decisions ? fraction_sum / double(stable_decisions) : 0.0; }
  double mean_fraction_tp() const { return tp ? fraction_tp_sum / double(tp) : 0.0; }
  void add(int truth, const Decision& d);
  nlohmann::json to_json() const;
};

/// Last-sample-only decision (Table 4.11): the classifier label at t = T.
Decision decide_last(const SequenceOutputs& o);

/// Grid of one filter's parameters for the search.
struct SearchGrid {
  std::vector<int> windows;
  std::vector<double> alphas, thresholds;
  static SearchGrid from_config(const nlohmann::json& search);
};
struct SearchResult {
  FilterParams best;
  double score = -1;  ///< balanced accuracy of the best cell
  /// One entry per cell: {w or alpha, thr, balanced accuracy}.
  std::vector<std::array<double, 3>> cells;
};
/// Best (w, thr) for Mean or (alpha, thr) for Exponential on `outputs` by
/// balanced accuracy of the sequence decisions; ties keep the first cell in
/// grid order (parameters ascending). `base` gives the filter kind and the
/// exponential's initial value.
SearchResult search_filter(const std::vector<SequenceOutputs>& outputs, const FilterParams& base, const SearchGrid& grid,
                           FilterInput input);

struct ContinuousOptions {
  std::string input;           ///< grasps.h5 (training data; and test data with CV)
  std::string validate;        ///< grasps.h5: train on all of `input`, test on this (Table 4.16)
  std::string train_session;   ///< with test_session: cross-session validation within `input`
  std::string test_session;
  std::string session;         ///< cross-validation on the sequences of this session only ("" = all)
  std::string classifier;      ///< "" = evaluation.classifier of configs/temporal.json
  std::string features;        ///< "moments,joints" or a spec .json; "" = evaluation.features
  std::vector<std::string> sets;  ///< --set for configs/temporal.json or configs/classifiers.json ("svm.C=1")
  int folds = 0;               ///< 0 = evaluation.folds
  std::optional<std::uint64_t> seed;
  bool search = false;         ///< search (w, thr) and (alpha, thr) on training folds
  int threads = 0;
  std::string plots_dir;       ///< write Figs 4.6-4.7 style PNGs here
  std::vector<std::string> plot_ids;  ///< sequences to plot ("" = first stable and first unstable)
  std::string save_model;      ///< also fit on all of the training data and write a .gmb for `stream`
  std::string per_sample_csv;  ///< per-sample outputs (sequence, t, probability, label, mean, exp)
};

struct ContinuousReport {
  nlohmann::json json;         ///< everything (machine-readable)
  std::string markdown;        ///< Tables 4.11-4.16 style
};

/// Run the protocol. UsageError for bad options (before data is read where
/// possible), DataError naming the file for unusable data. Output files are
/// written atomically; nothing is written on error.
ContinuousReport run_continuous(const ContinuousOptions& opt);

}  // namespace graspml::temporal
