#pragma once
/// features.h5: feature vectors extracted from grasps.h5 (thesis 4.4, Table 4.1).
/// docs/features.md is the contract; this header declares its implementation.
///
///   /                     attrs: format = "grasp-ml/features", format_version = 1 (int),
///                                hand_spec (JSON), spec (JSON: the extraction spec),
///                                sample_count, feature_count (int64)
///   /X                    float32 [N, F]  samples x features, row-major, never NaN
///   /feature_names        vlen UTF-8 [F]  e.g. "moments/distal_thumb/m20", "joints/j3"
///   /label                int8    [N]     1 stable, 0 unstable, -1 unlabelled
///   /sequence             int64   [N]     index of the source sequence in grasps.h5
///   /sequence_id          vlen UTF-8 [N]  id of the source sequence
///   /time_index           int32   [N]     sample index t within its sequence (0-based)
///   /groups/<name>        vlen UTF-8 [N]  "object", "object_class", "strategy", "session"
///
/// Readers refuse another `format` and a `format_version` newer than theirs.
#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "graspml/data/grasp_sequence.hpp"
#include "graspml/data/hand_spec.hpp"

namespace graspml::features {

inline constexpr const char* kFeatureFormatName = "grasp-ml/features";
inline constexpr int kFeatureFormatVersion = 1;  ///< readers refuse newer versions

/// Row-major float matrix (samples x features) used by every stage.
using FeatureMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

/// Contents of features.h5 (ARCHITECTURE.md "features.h5").
struct FeatureTable {
  data::HandSpec hand;                       // hand the features came from
  nlohmann::json spec;                       // the extraction spec that made them (reproducible on new raw data)
  std::vector<std::string> feature_names;    // one per column, e.g. "moments/distal_thumb/m20", "joints/j3"
  Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> X;  // samples x features
  std::vector<std::int8_t> label;            // 1 stable, 0 unstable, -1 unlabelled
  std::vector<std::int64_t> sequence;        // index of the source sequence
  std::vector<std::string> sequence_id;      // id of the source sequence, per row
  std::vector<std::int32_t> time_index;      // sample index within its sequence
  std::map<std::string, std::vector<std::string>> groups;  // "object", "object_class", "strategy", "session" -> per row

  std::size_t rows() const { return static_cast<std::size_t>(X.rows()); }
  std::size_t cols() const { return static_cast<std::size_t>(X.cols()); }
};

/// Read features.h5 ("-" reads an HDF5 image from stdin). FormatError for a file
/// of another kind or a newer format_version, DataError naming the HDF5 path
/// for inconsistent contents (length mismatch, NaN in X), IoError if unreadable.
FeatureTable read_feature_table(const std::string& path);
/// Write features.h5 atomically (AtomicOutput; "-" writes to stdout). Throws
/// DataError if the columns have inconsistent lengths or X holds NaN/Inf.
void write_feature_table(const std::string& path, const FeatureTable& t);

/// Rebuild features from raw grasps with a spec saved in a table or model bundle.
/// The spec is validated against the hand first (UsageError before any work);
/// the output never holds NaN (DataError naming the sequence otherwise).
FeatureTable extract_features(const data::HandSpec& hand, const std::vector<data::GraspSequence>& seqs,
                              const nlohmann::json& spec);

/// Summary of a features.h5 for `grasp-ml info`: format, version, hand, sample
/// and feature counts, columns per representation, label counts, spec.
nlohmann::json describe_feature_file(const std::string& path);
/// Human-readable text of a describe_feature_file() description (for `info`
/// without --json): counts, columns per representation, spec summary.
std::string format_feature_description(const nlohmann::json& d);

}  // namespace graspml::features
