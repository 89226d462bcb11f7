#pragma once
/// Two-sample statistics for sensor drift between sessions (issue #14):
/// Kolmogorov–Smirnov, standardised mean difference, Benjamini–Hochberg.
/// Reference values: tests/fixtures/drift/make_reference.py (SciPy).
#include <vector>

namespace graspml::drift {

/// Survival function of the Kolmogorov distribution, Q(x) = P[K > x] =
/// 2 sum_{j>=1} (-1)^{j-1} exp(-2 j^2 x^2) (SciPy's kstwobign.sf); for small x
/// the equivalent theta-function form 1 - sqrt(2 pi)/x sum exp(-(2j-1)^2 pi^2 / (8 x^2)).
double kolmogorov_sf(double x);

struct KsResult {
  double d = 0;  ///< sup |F_a - F_b| over all values (ties handled)
  double p = 1;  ///< asymptotic two-sided p: Q(sqrt(n m / (n + m)) d)
};
/// Two-sample KS test. An empty sample gives d = 0, p = 1.
KsResult ks_two_sample(std::vector<double> a, std::vector<double> b);

/// (mean(b) - mean(a)) / s_pooled, s_pooled^2 = ((na-1) va + (nb-1) vb) / (na + nb - 2)
/// with sample variances (Cohen's d). 0 when the means are equal; when the
/// pooled sd is 0 and the means differ, +/- `cap`. Fewer than 2 values in total: 0.
double standardized_mean_difference(const std::vector<double>& a, const std::vector<double>& b, double cap = 1e6);

/// Benjamini–Hochberg adjusted p-values (q-values), in the input order:
/// q_(i) = min_{j >= i} min(1, m p_(j) / j) over the ascending p_(j).
std::vector<double> benjamini_hochberg(const std::vector<double>& p);

double mean_of(const std::vector<double>& v);

}  // namespace graspml::drift
