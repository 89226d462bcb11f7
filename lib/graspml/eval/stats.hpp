#pragma once
/// Statistics of thesis 4.5.2: the Agresti–Coull interval of a classification
/// rate (Tables 4.3–4.5), McNemar's paired test, and the best / worst marking
/// of a result row. docs/eval.md states the rules with references.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace graspml::eval {

struct Interval {
  double lo = 0, hi = 0;
};

/// Standard normal quantile Phi^-1(p) for p in (0, 1) (Acklam's rational
/// approximation refined by one Halley step on erfc: |error| < 1e-15).
/// UsageError outside (0, 1).
double normal_quantile(double p);

/// Agresti–Coull interval (Agresti & Coull 1998, "Approximate is better than
/// 'exact' for interval estimation of binomial proportions", Am. Stat. 52(2)):
/// with z = Phi^-1(1 - (1 - confidence)/2), n~ = n + z^2, p~ = (x + z^2/2) / n~,
/// the interval is p~ -/+ z sqrt(p~ (1 - p~) / n~), clipped to [0, 1] (as
/// statsmodels' proportion_confint(method="agresti_coull")). UsageError if
/// x > n or confidence is outside (0, 1); n = 0 gives [0, 1].
Interval agresti_coull_interval(std::size_t successes, std::size_t n, double confidence = 0.95);

/// Two-sided exact McNemar test: b and c are the discordant pair counts
/// (classifier A right / B wrong and the reverse); p = min(1, 2 P[Bin(b + c, 1/2) <= min(b, c)]).
/// b + c = 0 gives 1.
double mcnemar_exact_p(std::size_t b, std::size_t c);

enum class Significance { Intervals, McNemar };
/// "intervals" or "mcnemar"; UsageError otherwise.
Significance parse_significance(const std::string& s);
std::string to_string(Significance s);

enum class Mark { None, Best, Worst };

/// One classifier's result in a row (absent = the cell is "-").
struct RowEntry {
  bool present = false;
  std::size_t correct = 0, n = 0;
  /// Per evaluated sample, 1 if classified correctly, in the same sample order
  /// for every entry of the row (McNemar only).
  const std::vector<std::uint8_t>* hits = nullptr;
};

/// Best (bold) and worst (italic) of a row, thesis 4.5.2:
///  - top = the entries with the highest rate; best = every entry not
///    significantly different from a top entry;
///  - bottom = the lowest rate; worst = every entry not significantly different
///    from a bottom entry, minus the best ones;
///  - nothing is marked when all present entries are best (no significant
///    difference in the row) or fewer than two are present.
/// "Significantly different": Intervals — the Agresti–Coull intervals at
/// `confidence` do not overlap (closed intervals); McNemar — the paired exact
/// test on the per-sample hits gives p < 1 - confidence.
std::vector<Mark> mark_row(const std::vector<RowEntry>& row, Significance sig, double confidence = 0.95);

}  // namespace graspml::eval
