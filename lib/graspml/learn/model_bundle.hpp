#pragma once
/// The model bundle (.gmb): everything needed to classify raw grasp data from
/// one hand. A JSON document whose first members are the format name and its
/// integer version, so `head -c 60 model.gmb` identifies it:
///
///   {"format": "grasp-ml/model", "format_version": 1,
///    "hand": {...HandSpec...},            the hand the model was trained for
///    "extraction": {...},                 extraction spec (features/spec.hpp) of the input columns
///    "feature_names": [...],              input columns, in order
///    "preprocess": {...},                 fitted normalisers and PCA (preprocess.hpp)
///    "classifier": {"type", "params", "state"},  state arrays as base64 blobs (blob.hpp)
///    "training": {...},                   balance, class weights, grid / CV results
///    "provenance": {...}}                 training data hash, counts, label balance, seed, tool version, date
///
/// Version history: 1 (this tool). Loaders refuse another format name, any
/// other version, and truncated or malformed files, with FormatError naming
/// the file and what is wrong.
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "graspml/data/hand_spec.hpp"
#include "graspml/learn/classifier.hpp"
#include "graspml/learn/preprocess.hpp"

namespace graspml::learn {

inline constexpr const char* kModelFormatName = "grasp-ml/model";
inline constexpr int kModelFormatVersion = 1;

/// Preprocessing + classifier as one Classifier on raw feature columns, so that
/// cross-validation fits the normalisers and PCA inside each fold (no leakage).
class Pipeline : public Classifier {
 public:
  Pipeline(std::vector<std::string> names, nlohmann::json spec, std::string type, nlohmann::json params);
  Pipeline(Preprocessor pre, std::unique_ptr<Classifier> clf);
  std::string type() const override { return inner_type_; }
  nlohmann::json params() const override { return inner_params_; }
  double probability(const float* x) const override;
  int predict(const float* x) const override;
  nlohmann::json save_state() const override;
  void load_state(const nlohmann::json& state) override;
  const Preprocessor& preprocessor() const { return pre_; }
  const Classifier& classifier() const { return *clf_; }

 protected:
  void fit_impl(const Matrix& X, const std::vector<int>& y, const FitOptions& opt) override;

 private:
  std::vector<std::string> names_;
  nlohmann::json spec_;
  std::string inner_type_;
  nlohmann::json inner_params_;
  Preprocessor pre_;
  std::unique_ptr<Classifier> clf_;
};

struct ModelBundle {
  data::HandSpec hand;
  nlohmann::json extraction;
  std::vector<std::string> feature_names;
  std::unique_ptr<Pipeline> model;
  nlohmann::json training = nlohmann::json::object();
  nlohmann::json provenance = nlohmann::json::object();

  /// Refuse data from another hand or with other feature columns: DataError
  /// (where, ...) saying what differs (first differing sensor / joint / column).
  void check_hand(const data::HandSpec& data_hand, const std::string& where) const;
  void check_columns(const std::vector<std::string>& names, const std::string& where) const;
};

/// Write atomically (no partial file on failure). "-" writes to stdout.
void save_model_bundle(const ModelBundle& b, const std::string& path);
/// Read and validate. DataError for an empty file; FormatError for a truncated
/// or malformed file, another format, or an unknown format_version.
ModelBundle load_model_bundle(const std::string& path);
/// Summary for `grasp-ml info`: format, version, hand, classifier type and
/// parameters, feature count, preprocessing, training, provenance, file size.
nlohmann::json describe_model_file(const std::string& path);

/// Write `b`'s SVM in libsvm's model format to `model_path` and the scaling to
/// `scale_path` in svm-scale's restore format (-r), so that
/// `svm-scale -r scale data | svm-predict -b 1 - model out` reproduces
/// grasp-ml's predictions on data in the bundle's column order. UsageError if
/// the classifier is not an SVM or the bundle uses PCA (not affine per column).
void export_libsvm(const ModelBundle& b, const std::string& model_path, const std::string& scale_path);
/// The bundle as readable JSON: blobs decoded to plain arrays.
nlohmann::json export_json(const ModelBundle& b);

}  // namespace graspml::learn
