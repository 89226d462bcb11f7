#pragma once
/// Filters and early decisions of continuous grasp stability (thesis 4.3).
///
/// The classifier of 4.2 is applied to every sample x_1 .. x_T of a grasp; its
/// outputs (0 unstable / 1 stable, or P(stable) with input = "probability")
/// are filtered and the grasp is decided stable at the first sample whose
/// filtered value reaches the threshold thr, otherwise unstable at T.
///
///   none         y(t) = x(t)
///   mean         y(t) = (1/w) * sum_{k=t-w+1..t} x(k), with x(k) = 0 for k < 1
///                (the hand is not in contact before the grasp starts, thesis
///                4.3, so a short prefix never counts as a full window of
///                "stable" votes)
///   exponential  y(t) = (1 - alpha) y(t - 1) + alpha x(t), y(0) = initial  (eq. 4.3)
///
/// "Crosses" means y(t) >= thr. Defaults (Tables 4.12-4.13: w = 25,
/// alpha = 0.056, thr = 0.61) live in configs/temporal.json.
#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace graspml::temporal {

enum class FilterKind { None, Mean, Exponential };

/// "none", "mean", "exponential" (aliases "no", "exp", "ema", "moving-average").
FilterKind parse_filter_kind(const std::string& name);
std::string filter_name(FilterKind k);

struct FilterParams {
  FilterKind kind = FilterKind::Exponential;
  int window = 25;         ///< mean: w >= 1
  double alpha = 0.056;    ///< exponential: 0 < alpha <= 1
  double initial = 0.0;    ///< exponential: y(0)
  double threshold = 0.61; ///< decide stable when y(t) >= threshold

  /// UsageError for w < 1, alpha outside (0, 1], non-finite threshold.
  void validate() const;
  nlohmann::json to_json() const;
  /// Parameters of `kind` from a configs/temporal.json "filters" section.
  static FilterParams from_config(const nlohmann::json& filters, FilterKind kind);
};

/// What the classifier output fed to the filter is (configs "filters.input").
enum class FilterInput { Label, Probability };
FilterInput parse_filter_input(const std::string& name);

/// The filter applied one sample at a time (the stream), O(1) per sample.
/// The mean filter keeps the last w inputs in a ring and a running sum that is
/// recomputed exactly every w samples so that rounding never accumulates.
class OnlineFilter {
 public:
  explicit OnlineFilter(const FilterParams& p);
  /// Start a new grasp: y(0), empty window.
  void reset();
  /// Feed x(t), get y(t).
  double push(double x);
  const FilterParams& params() const { return p_; }

 private:
  FilterParams p_;
  double y_ = 0;
  std::vector<double> ring_;
  std::size_t pos_ = 0, since_resum_ = 0;
  double sum_ = 0;
};

/// Filtered values of a whole sequence (same length as x).
std::vector<double> filter_sequence(const std::vector<double>& x, const FilterParams& p);

struct Decision {
  int label = 0;           ///< 1 stable, 0 unstable
  std::int64_t time = -1;  ///< 0-based index of the first sample with y >= thr; -1 if never (unstable at T)
  std::size_t length = 0;  ///< T
  /// Fraction of the sequence observed when the stable decision is made,
  /// (time + 1) / T (Table 4.15); 1 for an unstable decision.
  double fraction() const { return label == 1 && length ? double(time + 1) / double(length) : 1.0; }
};

/// Filter x and decide (thesis 4.3). An empty x decides unstable.
Decision decide(const std::vector<double>& x, const FilterParams& p);

/// Decision with the label for every sample latched: once stable, stays stable.
/// The same as decide() but also returns y(t) for plots.
Decision decide(const std::vector<double>& x, const FilterParams& p, std::vector<double>* filtered);

/// configs/temporal.json with `sets` applied (UsageError for unknown keys).
nlohmann::json load_temporal_config(const std::vector<std::string>& sets = {});

}  // namespace graspml::temporal
