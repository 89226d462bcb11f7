#pragma once
/// Hot loops of batched prediction with the neural-network covariance (the
/// planner's inner loop: ~10⁹ covariance evaluations per experiment). Plain
/// loops over raw row-major arrays, compiled for x86-64-v4 (AVX-512), v3 (AVX2+FMA) and
/// baseline x86-64 (GCC target_clones, chosen at load time), so the rest of
/// the project keeps its portable flags and Eigen's ABI is untouched.
#include <cstddef>

namespace graspml::gp::kernels {

/// For b query rows: K_ik = sf² asin(Σ_j A_ij Bt_jk) (k < m, j < d1), then
/// mean_i = Σ_k K_ik α_k and, if R is non-null, quad_i = ‖(K R)_i‖² with R the
/// m × m lower-triangular factor of the variance matrix (row-major, row
/// stride r_stride ≥ m rounded up to 8, zero beyond the diagonal).
/// A: b × d1 row-major (inputs augmented, scaled); Bt: d1 × m row-major.
/// scratch: at least 4·m doubles.
void nn_predict_block(std::size_t b, std::size_t m, std::size_t d1, const double* A, const double* Bt, double sf2,
                      const double* alpha, const double* R, std::size_t r_stride, double* mean, double* quad, double* scratch);

}  // namespace graspml::gp::kernels
