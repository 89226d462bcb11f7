#pragma once
/// The extraction spec: which representations, sensors, joints and samples
/// make up a feature vector. Saved as JSON in features.h5 and in model bundles
/// so that train, eval and predict rebuild the same columns from raw data.
/// Defaults (Table 4.1) live in configs/features.json.
///
///   {"version": 1,
///    "representations": ["moments", "histogram"],   // in column order
///    "joints": true,                                 // append joint angles
///    "sensors": [],                                  // [] = every sensor of the hand
///    "samples": {"mode": "last", "k": 1},            // last | first_last | all | every
///    "histogram": {"bins": 10, "full_scale": 0},     // 0 = hand spec's full_scale
///    "partition": {"rows": 2, "cols": 2},
///    "lbp": {"points": 8, "radius": 1},
///    "pca": {"components": 60, "variance": 0},       // used when "pca" is requested
///    "normalise": {"raw": "minmax", "default": "standardize"},
///    "compensation": {"baseline": false, "normalise": "none", ...}}  // drift (compensation.hpp)
///
/// "pca" is a fitted stage: requesting it writes the raw taxel columns, and
/// train/eval fit the PCA of spec["pca"] on each training fold (stages.hpp).
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "graspml/data/grasp_sequence.hpp"
#include "graspml/data/hand_spec.hpp"
#include "graspml/features/compensation.hpp"
#include "graspml/features/extractors.hpp"
#include "graspml/features/stages.hpp"

namespace graspml::features {

inline constexpr int kSpecVersion = 1;

/// The seven representations of Table 4.1, canonical names, in this order.
const std::vector<std::string>& representation_names();
/// Canonical name of a representation or alias ("hist", "part", "rc", "r&c",
/// "sums", "lbp", "moment"...). UsageError with a did-you-mean otherwise.
std::string canonical_representation(const std::string& name);

enum class SampleMode { Last, FirstLast, All, Every };

/// Which samples of each sequence become rows (thesis 4.3-4.4).
struct SampleSelection {
  SampleMode mode = SampleMode::Last;
  int k = 1;  ///< Every: t = 0, k, 2k, ... (and the last sample is not forced)
  /// "last", "first_last" / "first-last", "all", "every:K" / "every-K".
  static SampleSelection parse(const std::string& text);
  std::string to_string() const;
};

/// One selected row: sample t of a sequence with the label it gets. Last,
/// All and Every give the sequence label; FirstLast gives the first sample the
/// label unstable ("no contact yet", thesis 4.3) and the last the sequence
/// label (a one-sample sequence gives only its last sample).
struct SampleRef {
  std::int32_t t;
  std::int8_t label;
};
std::vector<SampleRef> select_samples(const data::GraspSequence& seq, const SampleSelection& sel);

struct ExtractSpec {
  std::vector<std::string> representations;  ///< canonical names, column order
  bool joints = true;
  std::vector<std::string> sensors;  ///< empty = all sensors of the hand
  SampleSelection samples;
  int hist_bins = 10;
  double hist_full_scale = 0;  ///< 0 = per sensor from the hand spec
  int part_rows = 2, part_cols = 2;
  int lbp_points = 8;
  double lbp_radius = 1;
  PcaSize pca = PcaSize::count(60);
  nlohmann::json normalise = {{"raw", "minmax"}, {"default", "standardize"}};
  /// Drift compensations (compensation.hpp); written to JSON only when one is on,
  /// so specs without them stay as they were.
  Compensation compensation;

  /// Parse a spec (as written by to_json, or configs/features.json with
  /// overrides). Unknown keys and names are UsageErrors with a suggestion.
  static ExtractSpec from_json(const nlohmann::json& j);
  nlohmann::json to_json() const;
  /// configs/features.json.
  static nlohmann::json default_json();

  bool uses(const std::string& representation) const;
  /// Indices of the sensors used, in hand-spec order.
  std::vector<std::size_t> sensor_indices(const data::HandSpec& hand) const;
  /// Refuse, before any work, a request that does not fit the hand: unknown
  /// sensors, LBP on a sensor smaller than (2R+1)x(2R+1), a partition grid
  /// larger than a sensor, a histogram without full scale, more PCA
  /// components than taxels, no columns at all. UsageError naming the sensor.
  void validate(const data::HandSpec& hand) const;
  /// Column names, e.g. "moments/distal_thumb/m20", "lbp/hand/b07", "joints/j3".
  std::vector<std::string> feature_names(const data::HandSpec& hand) const;
};

/// Extract the feature vector of sample t of `seq` into out (feature_names().size()
/// values). The spec must have been validated against the hand. Used by
/// extract_features and by predict/stream on live samples.
class Extractor {
 public:
  Extractor(const data::HandSpec& hand, const ExtractSpec& spec);
  std::size_t size() const { return size_; }
  const std::vector<std::string>& names() const { return names_; }
  void extract(const data::GraspSequence& seq, std::size_t t, float* out) const;
  /// As extract, with the pre-contact baseline of the grasp given by an online
  /// tracker (stream) instead of recomputed from seq's samples 0..t; both give
  /// the same values when the tracker has seen the same samples.
  void extract(const data::GraspSequence& seq, std::size_t t, float* out, const BaselineTracker* baseline) const;
  const ExtractSpec& spec() const { return spec_; }

 private:
  data::HandSpec hand_;
  ExtractSpec spec_;
  std::vector<std::size_t> sensors_;
  std::vector<std::string> names_;
  std::size_t size_ = 0;
  std::optional<TiledLbp> lbp_;
};

/// Extract with `threads` workers (0 = all cores); same result for any count.
FeatureTable extract_features(const data::HandSpec& hand, const std::vector<data::GraspSequence>& seqs,
                              const ExtractSpec& spec, int threads, std::int64_t first_sequence_index = 0);

}  // namespace graspml::features
