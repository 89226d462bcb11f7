#include "graspml/eval/stats.hpp"

#include <algorithm>
#include <cmath>

#include "graspml/util/error.hpp"

namespace graspml::eval {

double normal_quantile(double p) {
  if (!(p > 0.0 && p < 1.0)) throw UsageError("normal quantile needs p in (0, 1), got " + std::to_string(p));
  // Acklam (2003) rational approximation, relative error < 1.2e-9 ...
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02, -2.759285104469687e+02,
                             1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01,  -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                             -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                             3.754408661907416e+00};
  const double plow = 0.02425;
  double x;
  if (p < plow) {
    const double q = std::sqrt(-2 * std::log(p));
    x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  } else if (p <= 1 - plow) {
    const double q = p - 0.5, r = q * q;
    x = (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
        (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
  } else {
    const double q = std::sqrt(-2 * std::log1p(-p));
    x = -(((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  // ... then one Halley step on Phi(x) = erfc(-x/sqrt 2)/2 brings it to full double precision.
  const double e = 0.5 * std::erfc(-x / std::sqrt(2.0)) - p;
  const double u = e * std::sqrt(2 * M_PI) * std::exp(x * x / 2);
  return x - u / (1 + x * u / 2);
}

Interval agresti_coull_interval(std::size_t successes, std::size_t n, double confidence) {
  if (successes > n)
    throw UsageError("Agresti-Coull interval: " + std::to_string(successes) + " successes out of " +
                     std::to_string(n) + " trials");
  if (!(confidence > 0.0 && confidence < 1.0))
    throw UsageError("confidence must be in (0, 1), got " + std::to_string(confidence));
  if (n == 0) return {0.0, 1.0};
  const double z = normal_quantile(1.0 - (1.0 - confidence) / 2.0);
  const double z2 = z * z;
  const double nt = static_cast<double>(n) + z2;
  const double pt = (static_cast<double>(successes) + z2 / 2.0) / nt;
  const double half = z * std::sqrt(pt * (1.0 - pt) / nt);
  return {std::max(0.0, pt - half), std::min(1.0, pt + half)};
}

double mcnemar_exact_p(std::size_t b, std::size_t c) {
  const std::size_t n = b + c;
  if (n == 0) return 1.0;
  const std::size_t k = std::min(b, c);
  // P[Bin(n, 1/2) <= k] summed in log space (n may be thousands).
  double sum = 0.0;
  const double log_half_n = -static_cast<double>(n) * std::log(2.0);
  for (std::size_t i = 0; i <= k; ++i) {
    const double lc = std::lgamma(n + 1.0) - std::lgamma(i + 1.0) - std::lgamma(n - i + 1.0);
    sum += std::exp(lc + log_half_n);
  }
  return std::min(1.0, 2.0 * sum);
}

Significance parse_significance(const std::string& s) {
  if (s == "intervals" || s == "agresti-coull" || s == "agresti_coull") return Significance::Intervals;
  if (s == "mcnemar") return Significance::McNemar;
  throw UsageError("significance '" + s + "': expected intervals (Agresti-Coull, the thesis rule) or mcnemar");
}

std::string to_string(Significance s) { return s == Significance::McNemar ? "mcnemar" : "intervals"; }

namespace {

bool differ(const RowEntry& a, const RowEntry& b, Significance sig, double confidence) {
  if (sig == Significance::Intervals) {
    const Interval ia = agresti_coull_interval(a.correct, a.n, confidence);
    const Interval ib = agresti_coull_interval(b.correct, b.n, confidence);
    return ia.hi < ib.lo || ib.hi < ia.lo;
  }
  if (!a.hits || !b.hits || a.hits->size() != b.hits->size())
    throw DataError("", "McNemar's test needs per-sample results of the same samples for every classifier of a row");
  std::size_t nb = 0, nc = 0;
  for (std::size_t i = 0; i < a.hits->size(); ++i) {
    const bool ra = (*a.hits)[i] != 0, rb = (*b.hits)[i] != 0;
    nb += ra && !rb;
    nc += !ra && rb;
  }
  return mcnemar_exact_p(nb, nc) < 1.0 - confidence;
}

// Compare rates exactly with integers: a.correct / a.n vs b.correct / b.n.
int compare_rate(const RowEntry& a, const RowEntry& b) {
  const unsigned __int128 l = static_cast<unsigned __int128>(a.correct) * b.n;
  const unsigned __int128 r = static_cast<unsigned __int128>(b.correct) * a.n;
  return l < r ? -1 : (l > r ? 1 : 0);
}

}  // namespace

std::vector<Mark> mark_row(const std::vector<RowEntry>& row, Significance sig, double confidence) {
  std::vector<Mark> marks(row.size(), Mark::None);
  std::vector<std::size_t> present;
  for (std::size_t i = 0; i < row.size(); ++i)
    if (row[i].present && row[i].n > 0) present.push_back(i);
  if (present.size() < 2) return marks;
  std::size_t top = present[0], bottom = present[0];
  for (std::size_t i : present) {
    if (compare_rate(row[i], row[top]) > 0) top = i;
    if (compare_rate(row[i], row[bottom]) < 0) bottom = i;
  }
  std::vector<bool> best(row.size(), false);
  std::size_t n_best = 0;
  for (std::size_t i : present) {
    // Every entry tied with the top rate is a top entry; the rest are best if
    // not significantly different from some top entry.
    bool b = false;
    for (std::size_t t : present)
      if (compare_rate(row[t], row[top]) == 0 && (t == i || !differ(row[i], row[t], sig, confidence))) b = true;
    best[i] = b;
    n_best += b;
  }
  if (n_best == present.size()) return marks;
  for (std::size_t i : present) {
    if (best[i]) {
      marks[i] = Mark::Best;
      continue;
    }
    for (std::size_t t : present)
      if (compare_rate(row[t], row[bottom]) == 0 && (t == i || !differ(row[i], row[t], sig, confidence)))
        marks[i] = Mark::Worst;
  }
  return marks;
}

}  // namespace graspml::eval
