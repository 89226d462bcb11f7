#pragma once
/// The library side of `grasp-ml train`, `predict` and `export`: everything
/// except option parsing and printing (apps/grasp-ml/commands/*.cpp).
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "graspml/features/feature_table.hpp"
#include "graspml/learn/model_bundle.hpp"
#include "graspml/learn/svm.hpp"

namespace graspml::learn {

struct TrainOptions {
  std::string input;                ///< features.h5, or grasps.h5 with `features`
  std::string output;               ///< model bundle; may be empty only with cv_folds > 0
  std::string classifier = "svm";
  std::string features;             ///< grasps.h5 input: representations ("moments,joints"?) or a spec file
  std::vector<std::string> sets;    ///< --set overrides of configs/classifiers.json ("svm.C=1")
  std::string balance;              ///< subsample | weight | none; "" = training.balance of the config
  std::optional<std::uint64_t> seed;  ///< "" = training.seed of the config
  bool grid = false;                ///< libsvm grid.py search of C, γ (SVM only)
  int cv_folds = 0;                 ///< > 0: svm-train -v K
  int threads = 0;
};

struct TrainReport {
  nlohmann::json summary;                 ///< what was done (also stored as the bundle's "training")
  std::optional<double> cv_accuracy;      ///< percent, when cv_folds > 0
  std::vector<GridCell> grid;             ///< all cells, when grid
  std::optional<GridCell> best;
  bool wrote_model = false;
};

/// Train and (if output is set) write the bundle atomically. UsageError for
/// bad options; DataError naming the input for data that cannot train (one
/// class, too few samples, NaN, empty); no output file on any error.
TrainReport run_training(const TrainOptions& opt);

/// Load the table to classify: a features.h5 as is, or a grasps.h5 extracted
/// with the bundle's spec after checking its hand.
features::FeatureTable load_table_for_model(const ModelBundle& b, const std::string& path, int threads);

struct PredictOptions {
  std::string model;
  std::string input;
  bool all_samples = false;  ///< one row per sample instead of per sequence
  int threads = 0;
};

struct PredictionRow {
  std::string sequence_id;
  std::int64_t sequence = 0;
  std::int32_t time_index = 0;
  int label = 0;             ///< predicted: 1 stable, 0 unstable
  double probability = 0;    ///< P(stable)
  int true_label = -1;       ///< from the data, -1 unlabelled
};

/// Per-sequence predictions: the classifier's answer for the final sample x_T
/// of each sequence (the sample the stability label refers to, thesis 4.2), or
/// every sample with all_samples. `summary` gets counts and accuracy.
std::vector<PredictionRow> run_prediction(const PredictOptions& opt, nlohmann::json* summary);

}  // namespace graspml::learn
