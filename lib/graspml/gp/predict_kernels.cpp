#include "graspml/gp/predict_kernels.hpp"

#include <cmath>

namespace graspml::gp::kernels {

namespace {

// Cephes asin (see covariance.cpp), written as a plain loop body the compiler
// vectorises; both branches are computed and selected.
inline double asin_select(double x) {
  constexpr double P0 = 4.253011369004428248960E-3, P1 = -6.019598008014123785661E-1,
                   P2 = 5.444622390564711410273E0, P3 = -1.626247967210700244449E1,
                   P4 = 1.956261983317594739197E1, P5 = -8.198089802484824371615E0;
  constexpr double Q0 = -1.474091372988853791896E1, Q1 = 7.049610280856842141659E1,
                   Q2 = -1.471791292232726029859E2, Q3 = 1.395105614657485689735E2,
                   Q4 = -4.918853881490881290097E1;
  constexpr double R0 = 2.967721961301243206100E-3, R1 = -5.634242780008963776856E-1,
                   R2 = 6.968710824104713396794E0, R3 = -2.556901049652824852289E1,
                   R4 = 2.853665548261061424989E1;
  constexpr double S0 = -2.194779531642920639778E1, S1 = 1.470656354026814941758E2,
                   S2 = -3.838770957603691357202E2, S3 = 3.424398657913078477438E2;
  constexpr double kPio4 = 7.85398163397448309616E-1, kMoreBits = 6.123233995736765886130E-17;
  double a = std::fabs(x);
  a = a > 1.0 ? 1.0 : a;
  const bool big = a > 0.625;
  const double z = big ? 1.0 - a : a * a;
  const double ps = ((((P0 * z + P1) * z + P2) * z + P3) * z + P4) * z + P5;
  const double qs = ((((z + Q0) * z + Q1) * z + Q2) * z + Q3) * z + Q4;
  const double pl = (((R0 * z + R1) * z + R2) * z + R3) * z + R4;
  const double ql = (((z + S0) * z + S1) * z + S2) * z + S3;
  const double ratio = z * (big ? pl : ps) / (big ? ql : qs);
  const double s = std::sqrt(z + z);
  const double large = (kPio4 - s) - (s * ratio - kMoreBits) + kPio4;
  const double small = a + a * ratio;
  return std::copysign(big ? large : small, x);
}

}  // namespace

__attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
void nn_predict_block(std::size_t b, std::size_t m, std::size_t d1, const double* __restrict A,
                      const double* __restrict Bt, double sf2, const double* __restrict alpha,
                      const double* __restrict R, std::size_t r_stride, double* __restrict mean, double* __restrict quad,
                      double* __restrict scratch) {
  // four query rows at a time share every load of Bt and R
  double* __restrict k0 = scratch;
  double* __restrict k1 = scratch + m;
  double* __restrict k2 = scratch + 2 * m;
  double* __restrict k3 = scratch + 3 * m;
  for (std::size_t i0 = 0; i0 < b; i0 += 4) {
    const std::size_t rows = b - i0 < 4 ? b - i0 : 4;
    const double* a0 = A + i0 * d1;
    const double* a1 = rows > 1 ? a0 + d1 : a0;
    const double* a2 = rows > 2 ? a0 + 2 * d1 : a0;
    const double* a3 = rows > 3 ? a0 + 3 * d1 : a0;
    for (std::size_t k = 0; k < m; ++k) k0[k] = k1[k] = k2[k] = k3[k] = 0.0;
    for (std::size_t j = 0; j < d1; ++j) {
      const double* bt = Bt + j * m;
      const double x0 = a0[j], x1 = a1[j], x2 = a2[j], x3 = a3[j];
      for (std::size_t k = 0; k < m; ++k) {
        k0[k] += x0 * bt[k];
        k1[k] += x1 * bt[k];
        k2[k] += x2 * bt[k];
        k3[k] += x3 * bt[k];
      }
    }
    // (floating-point reductions vectorise only with the simd pragma: -fopenmp-simd)
#pragma omp simd
    for (std::size_t k = 0; k < 4 * m; ++k) k0[k] = sf2 * asin_select(k0[k]);
    double m0 = 0, m1 = 0, m2 = 0, m3 = 0;
#pragma omp simd reduction(+ : m0, m1, m2, m3)
    for (std::size_t k = 0; k < m; ++k) {
      m0 += k0[k] * alpha[k];
      m1 += k1[k] * alpha[k];
      m2 += k2[k] * alpha[k];
      m3 += k3[k] * alpha[k];
    }
    const double ms[4] = {m0, m1, m2, m3};
    for (std::size_t r = 0; r < rows; ++r) mean[i0 + r] = ms[r];
    if (!quad) continue;
    // t = K R with R lower triangular: t_j = Σ_{k ≥ j} K_k R_kj, in column
    // blocks of 8 kept in registers (R rows padded to r_stride ≥ round8(m),
    // zeros beyond the diagonal), so each R load feeds four rows' FMAs
    double q0 = 0, q1 = 0, q2 = 0, q3 = 0;
    for (std::size_t jb = 0; jb < m; jb += 8) {
      double acc0[8] = {}, acc1[8] = {}, acc2[8] = {}, acc3[8] = {};
      for (std::size_t k = jb; k < m; ++k) {
        const double* rk = R + k * r_stride + jb;
        const double c0 = k0[k], c1 = k1[k], c2 = k2[k], c3 = k3[k];
#pragma omp simd
        for (int l = 0; l < 8; ++l) {
          acc0[l] += c0 * rk[l];
          acc1[l] += c1 * rk[l];
          acc2[l] += c2 * rk[l];
          acc3[l] += c3 * rk[l];
        }
      }
      const std::size_t lanes = m - jb < 8 ? m - jb : 8;
      for (std::size_t l = 0; l < lanes; ++l) {
        q0 += acc0[l] * acc0[l];
        q1 += acc1[l] * acc1[l];
        q2 += acc2[l] * acc2[l];
        q3 += acc3[l] * acc3[l];
      }
    }
    const double qs[4] = {q0, q1, q2, q3};
    for (std::size_t r = 0; r < rows; ++r) quad[i0 + r] = qs[r];
  }
}

}  // namespace graspml::gp::kernels
