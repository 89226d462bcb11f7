#include "graspml/drift/stats.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace graspml::drift {

double kolmogorov_sf(double x) {
  if (!(x > 0)) return 1.0;
  constexpr double kPi = 3.14159265358979323846;
  if (x < 1.18) {
    // Theta-function form: converges fast for small x.
    const double w = std::sqrt(2 * kPi) / x;
    double s = 0;
    for (int j = 1; j <= 50; ++j) {
      const double k = 2 * j - 1;
      const double term = std::exp(-k * k * kPi * kPi / (8 * x * x));
      s += term;
      if (term < 1e-300) break;
    }
    return std::clamp(1.0 - w * s, 0.0, 1.0);
  }
  double s = 0;
  for (int j = 1; j <= 100; ++j) {
    const double term = std::exp(-2.0 * j * j * x * x);
    s += (j % 2 ? 1.0 : -1.0) * term;
    if (term < 1e-300) break;
  }
  return std::clamp(2 * s, 0.0, 1.0);
}

KsResult ks_two_sample(std::vector<double> a, std::vector<double> b) {
  KsResult r;
  if (a.empty() || b.empty()) return r;
  std::sort(a.begin(), a.end());
  std::sort(b.begin(), b.end());
  const double na = static_cast<double>(a.size()), nb = static_cast<double>(b.size());
  std::size_t i = 0, j = 0;
  double d = 0;
  // Step through the distinct values of the merged sample: both ECDFs are
  // evaluated after all copies of a value (ties count once).
  while (i < a.size() || j < b.size()) {
    double v;
    if (j >= b.size() || (i < a.size() && a[i] <= b[j])) v = a[i];
    else v = b[j];
    while (i < a.size() && a[i] <= v) ++i;
    while (j < b.size() && b[j] <= v) ++j;
    d = std::max(d, std::abs(static_cast<double>(i) / na - static_cast<double>(j) / nb));
  }
  r.d = d;
  r.p = kolmogorov_sf(std::sqrt(na * nb / (na + nb)) * d);
  return r;
}

double mean_of(const std::vector<double>& v) {
  if (v.empty()) return 0;
  return std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}

double standardized_mean_difference(const std::vector<double>& a, const std::vector<double>& b, double cap) {
  if (a.empty() || b.empty() || a.size() + b.size() < 3) return 0;
  const double ma = mean_of(a), mb = mean_of(b);
  if (ma == mb) return 0;
  auto ss = [](const std::vector<double>& v, double m) {
    double s = 0;
    for (double x : v) s += (x - m) * (x - m);
    return s;
  };
  const double sp = std::sqrt((ss(a, ma) + ss(b, mb)) / static_cast<double>(a.size() + b.size() - 2));
  if (!(sp > 0)) return mb > ma ? cap : -cap;
  return std::clamp((mb - ma) / sp, -cap, cap);
}

std::vector<double> benjamini_hochberg(const std::vector<double>& p) {
  const std::size_t m = p.size();
  std::vector<std::size_t> idx(m);
  std::iota(idx.begin(), idx.end(), 0);
  std::stable_sort(idx.begin(), idx.end(), [&](std::size_t x, std::size_t y) { return p[x] < p[y]; });
  std::vector<double> q(m, 1.0);
  double run = 1.0;
  for (std::size_t k = m; k-- > 0;) {
    const double v = std::min(1.0, p[idx[k]] * static_cast<double>(m) / static_cast<double>(k + 1));
    run = std::min(run, v);
    q[idx[k]] = run;
  }
  return q;
}

}  // namespace graspml::drift
