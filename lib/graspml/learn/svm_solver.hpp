#pragma once
/// libsvm 3.24's C-SVC training (svm_train for two classes: svm_group_classes,
/// solve_c_svc, Solver::Solve with WSS3 of Fan, Chen & Lin 2005, JMLR 6,
/// shrinking and gradient reconstruction) on a dense kernel matrix held in
/// memory, instead of libsvm's row cache filled through svm_node lists.
///
/// Reference: libsvm 3.24 svm.cpp (Chang & Lin), the version Debian 12 ships
/// and svm.cpp links. Every floating-point operation that libsvm performs on
/// the way to alpha and rho is performed here in the same order on the same
/// values: Q_ij = (float)(y_i y_j K_ij) as libsvm's Qfloat cache holds it,
/// QD_i = K_ii in double, the same working-set selection with the same
/// tie-breaking (>=, last index wins), the same shrinking order (libsvm's
/// swap_index permutation is reproduced, because it decides the order of the
/// sums in calculate_rho and reconstruct_gradient). So, given the kernel values
/// libsvm's PRECOMPUTED kernel would read, the support vectors, coefficients
/// and rho are bit-identical to libsvm's (unit tests SvmSolver.*).
///
/// The kernel matrix is not copied: entries are read from K (double, row-major,
/// K[a * ld + b] = K(x_a, x_b), row a as libsvm's kernel_precomputed reads row
/// x[i]) through a list of row numbers, so Platt's five sub-problems use the
/// Gram matrix of the whole training set.
#include <cstddef>
#include <vector>

namespace graspml::learn::smo {

struct Gram {
  const double* K = nullptr;
  std::size_t ld = 0;
};

/// A trained two-class model as svm_train returns it: labels in libsvm's order
/// (first occurrence; -1/+1 swapped so that +1 is label[0]), support vectors
/// (as Gram rows) grouped by class in training order, coefficients y_i alpha_i.
struct BinaryModel {
  int label[2] = {0, 0};
  int nSV[2] = {0, 0};
  std::vector<int> sv;
  std::vector<double> coef;
  double rho = 0;
  int iterations = 0;
  /// svm_predict_values for the PRECOMPUTED kernel: Σ coef_k K(row, sv_k) - rho,
  /// summed in SV order as libsvm (positive towards label[0]).
  double decision(const Gram& g, int row) const;
};

/// solve_c_svc: the dual of C-SVC on the problem of Gram rows rows[0..l) with
/// y_i = ±1; returns y_i alpha_i in problem order and rho.
struct Solution {
  std::vector<double> alpha;
  double rho = 0;
  double obj = 0;
  int iterations = 0;
};
Solution solve_c_svc(const Gram& g, const int* rows, const signed char* y, int l, double Cp, double Cn, double eps,
                     bool shrinking);

/// svm_train for C-SVC with two classes (labels as libsvm's prob.y, any two
/// integer values): C, class weights as svm_parameter's nr_weight /
/// weight_label / weight. Throws std::invalid_argument unless there are
/// exactly two classes.
BinaryModel train_binary(const Gram& g, const int* rows, const double* labels, int l, double C, int nr_weight,
                         const int* weight_label, const double* weight, double eps, bool shrinking);

}  // namespace graspml::learn::smo
