#pragma once
/// Drift compensations (issue #14; thesis 4.5.4, Table 4.16 and chapter 6:
/// "one of the greatest challenges is sensor hysteresis ... required new
/// training grasps"). Compensations that need no new labelled grasps:
///
///  - baseline: per-sequence tare. Every recorded grasp starts before contact;
///    the mean of its pre-contact samples is subtracted from every later frame
///    (removes a per-taxel offset drift exactly). Causal: at sample t only
///    samples 0..t are used, so `extract` (offline) and `stream` (online) give
///    identical features.
///  - normalise "sensor" / "hand": each (tared) frame is divided by the total
///    reading of its sensor / of all selected sensors, which cancels a gain
///    common to that sensor / to the hand (drift-robust images).
///  - session_standardize: each tactile feature column is standardised per
///    recording session on that session's rows, labels unused. TRANSDUCTIVE:
///    it needs the unlabelled data of the session being classified.
///
/// The first two happen at extraction (stateless per sequence: they carry only
/// their settings, which the extraction spec stores in features.h5 and in the
/// bundle); the third is fitted on a session's rows (SessionStandardizer).
/// docs/drift.md states what each assumes.
#include <cstddef>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "graspml/data/grasp_sequence.hpp"
#include "graspml/data/hand_spec.hpp"
#include "graspml/features/feature_table.hpp"

namespace graspml::features {

/// Contact detection for the pre-contact baseline. Sample 0 is always taken as
/// pre-contact (every recorded sequence starts before contact). Sample t >= 1
/// is "in contact" when some taxel of some sensor of the hand reads more than
/// `threshold` x (sensor full scale, or 1 when the spec gives none) above its
/// sample-0 value. The baseline is the mean of samples 0..m-1 with
/// m = min(first contact sample, max_samples, t + 1).
struct ContactParams {
  double threshold = 0.02;
  int max_samples = 10;
  /// {"threshold": f, "max_samples": n}; UsageError for a bad value.
  static ContactParams from_json(const nlohmann::json& j, const std::string& ctx);
  nlohmann::json to_json() const;
};

enum class GainNormalise { None, Sensor, Hand };
/// "none" | "sensor" | "hand"; UsageError otherwise.
GainNormalise parse_gain_normalise(const std::string& s);
std::string to_string(GainNormalise g);

/// The "compensation" section of an extraction spec:
///   {"baseline": false, "normalise": "none", "session_standardize": false,
///    "contact": {"threshold": 0.02, "max_samples": 10}, "min_total": 1e-6}
struct Compensation {
  bool baseline = false;
  GainNormalise normalise = GainNormalise::None;
  bool session_standardize = false;
  ContactParams contact;
  /// normalise: a total at or below this (in sensor units) gives an all-zero frame.
  double min_total = 1e-6;

  /// Any change to the frames at extraction (baseline or normalise).
  bool frames() const { return baseline || normalise != GainNormalise::None; }
  bool any() const { return frames() || session_standardize; }
  static Compensation from_json(const nlohmann::json& j);
  nlohmann::json to_json() const;
  /// Parses a list such as "baseline+robust", "session", "none", "baseline+robust-sensor"
  /// (robust = normalise hand, robust-sensor = normalise sensor) into `base`.
  /// UsageError for an unknown name.
  static Compensation parse_list(const std::string& text, Compensation base);
  /// Short name: "none", "baseline", "baseline+robust", ... (as parse_list reads).
  std::string name() const;
};

/// Online pre-contact baseline of one grasp (also used offline, so both agree
/// bit for bit). Feed samples in order with push(); baseline() is the current
/// per-sensor, per-taxel mean of the pre-contact samples seen so far.
class BaselineTracker {
 public:
  BaselineTracker(const data::HandSpec& hand, ContactParams p);
  void reset();
  /// frames[s] points at the rows*cols values of sensor s (all sensors of the hand).
  void push(const std::vector<const float*>& frames);
  /// [sensor][taxel]; all zero before the first push.
  const std::vector<std::vector<double>>& baseline() const { return mean_; }
  std::size_t count() const { return n_; }  ///< pre-contact samples averaged
  bool contact() const { return contact_; }  ///< contact seen (baseline frozen)
  std::size_t samples() const { return seen_; }

 private:
  data::HandSpec hand_;
  ContactParams p_;
  std::vector<std::vector<double>> sum_, mean_, first_;
  std::size_t n_ = 0, seen_ = 0;
  bool contact_ = false;
};

/// Index of the first in-contact sample of `seq` by ContactParams's rule
/// (seq.length() when none; always >= 1 for a non-empty sequence).
std::size_t contact_index(const data::HandSpec& hand, const data::GraspSequence& seq, const ContactParams& p);

/// The baseline of `seq` as seen at sample t (feeds samples 0..min(t, max_samples-1)).
BaselineTracker baseline_at(const data::HandSpec& hand, const data::GraspSequence& seq, std::size_t t,
                            const ContactParams& p);

/// Apply the frame compensations to sample t of `seq` for the sensors `sensors`
/// (hand-spec indices): out[i] gets the compensated rows*cols frame of sensors[i].
/// `baseline` is the tracker state to use (nullptr: computed from seq's samples
/// 0..t). The hand total for GainNormalise::Hand runs over `sensors`.
void compensate_frames(const data::HandSpec& hand, const data::GraspSequence& seq, std::size_t t,
                       const std::vector<std::size_t>& sensors, const Compensation& c, const BaselineTracker* baseline,
                       std::vector<std::vector<float>>& out);

/// Per-session re-standardisation of the tactile columns (every column whose
/// name does not start with "joints/"), TRANSDUCTIVE: fitted on the rows of
/// each session, labels never seen. Within a session a column maps to
/// (x - mean) / sd with the population sd (a constant column: sd 1), so a
/// per-column affine drift between sessions (x -> g x + o, g > 0) disappears
/// exactly.
class SessionStandardizer {
 public:
  /// Fit on the rows of X with their session names (same length as X.rows()).
  void fit(const FeatureMatrix& X, const std::vector<std::string>& names, const std::vector<std::string>& session);
  /// Transform rows of known sessions; DataError naming the session otherwise.
  FeatureMatrix transform(const FeatureMatrix& X, const std::vector<std::string>& session) const;
  /// fit + transform on the same rows.
  FeatureMatrix fit_transform(const FeatureMatrix& X, const std::vector<std::string>& names,
                              const std::vector<std::string>& session);
  bool has(const std::string& session) const { return stats_.count(session) > 0; }
  std::vector<std::string> sessions() const;
  /// {"type": "session_standardizer", "version": 1, "transductive": true,
  ///  "columns": [i...], "sessions": {name: {"rows": n, "mean": [...], "scale": [...]}}}
  nlohmann::json to_json() const;
  static SessionStandardizer from_json(const nlohmann::json& j);

 private:
  struct Stats {
    std::size_t rows = 0;
    std::vector<double> mean, scale;
  };
  std::vector<int> cols_;
  int width_ = 0;
  std::map<std::string, Stats> stats_;
};

}  // namespace graspml::features
