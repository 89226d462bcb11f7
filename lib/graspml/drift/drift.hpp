#pragma once
/// `grasp-ml drift`: how much the tactile sensors moved between two recording
/// sessions (issue #14; thesis 4.5.4 / Table 4.16, chapter 6 on hysteresis).
///
/// Per sequence, contact is detected with features::ContactParams (configs/drift.json
/// "contact", the same rule as the baseline compensation). Each sequence gives,
/// per taxel, (a) its pre-contact baseline: the mean of samples
/// 0..min(contact, max_samples)-1, and (b) its in-contact level: the mean of
/// the samples from contact on (sequences without contact are left out of (b)).
/// One value per sequence keeps the samples independent, so the two-sample
/// statistics are honest: Kolmogorov–Smirnov D and p, Benjamini–Hochberg q over
/// all taxels of the hand, and the standardised mean difference. Per sensor a
/// gain / offset estimate for the model x_B = g x_A + o:
///   g = sum_k (c_B,k - b_B,k) / sum_k (c_A,k - b_A,k)   (tared in-contact levels)
///   o = mean_k (b_B,k - g b_A,k)                           (baselines)
/// with c, b the session means of (b) and (a). The drift score is the mean KS D
/// over the active taxels (those not constant and equal in both sessions) of
/// (a) and (b) together: 0 for identical sessions, up to 1.
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "graspml/data/grasp_sequence.hpp"
#include "graspml/data/hand_spec.hpp"
#include "graspml/features/compensation.hpp"

namespace graspml::drift {

struct DriftConfig {
  features::ContactParams contact;
  double alpha = 0.05;   ///< BH false discovery rate for "significant" taxels
  int cell_px = 24;      ///< heat map: pixels per taxel
  double clip = 3.0;     ///< heat map: |standardised mean difference| shown at full colour
  /// configs/drift.json with --set overrides applied. UsageError for bad values.
  static DriftConfig load(const std::vector<std::string>& sets);
  nlohmann::json to_json() const;
};

struct TaxelShift {
  double ks_d = 0, p = 1, q = 1, smd = 0, mean_a = 0, mean_b = 0;
  bool active = false;
};

struct SensorDrift {
  std::string name;
  int rows = 0, cols = 0;
  std::vector<TaxelShift> baseline, contact;  ///< [r*cols + c]
  std::optional<double> gain;  ///< none when session A has no tared in-contact reading
  double offset = 0;
  double score = 0;
  std::size_t significant_baseline = 0, significant_contact = 0, active = 0;
};

struct DriftReport {
  std::string a_name, b_name;
  std::size_t sequences_a = 0, sequences_b = 0, contact_a = 0, contact_b = 0;
  std::vector<SensorDrift> sensors;
  double score = 0;
  DriftConfig config;
  nlohmann::json to_json() const;
  std::string markdown() const;
};

/// Compare session A with session B (same hand). DataError(where) if a side is empty.
DriftReport measure_drift(const data::HandSpec& hand, const std::vector<data::GraspSequence>& a,
                          const std::vector<data::GraspSequence>& b, const DriftConfig& cfg,
                          const std::string& a_name = "A", const std::string& b_name = "B");

/// Heat map of one sensor: baseline and in-contact standardised mean
/// differences side by side (blue: lower in B, red: higher), PNG bytes.
std::string render_heatmap_png(const DriftReport& r, std::size_t sensor);

struct DriftOptions {
  std::vector<std::string> inputs;    ///< A.h5 B.h5, or one file with `sessions`
  std::vector<std::string> sessions;  ///< two session names (within the inputs)
  std::string output;                 ///< folder for drift.json, drift.md, heatmap_<sensor>.png ("" = none)
  std::vector<std::string> sets;      ///< configs/drift.json overrides
};

/// Load, measure and write (atomically). UsageError for bad options, DataError
/// for unknown sessions / other hands / empty sides.
DriftReport run_drift(const DriftOptions& opt, std::vector<std::string>* written = nullptr);

}  // namespace graspml::drift
