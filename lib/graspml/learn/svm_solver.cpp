#include "graspml/learn/svm_solver.hpp"

#include <algorithm>
#include <climits>
#include <cmath>
#include <stdexcept>

// Compiled with -ffp-contract=off (CMakeLists.txt): a fused multiply-add in the
// gradient updates would round differently from libsvm's (Debian builds it
// without FMA), and the alphas would drift apart after a few iterations.

namespace graspml::learn::smo {

namespace {

constexpr double kInf = HUGE_VAL;  // libsvm's INF
constexpr double kTau = 1e-12;     // libsvm's TAU

// libsvm 3.24 svm.cpp, class Solver, specialised to C-SVC (p_i = -1, alpha
// starts at 0) and to a kernel matrix in memory. Names follow libsvm's so the
// two can be read side by side. Positions (0..l) are libsvm's: shrinking
// permutes them with swap_index exactly as libsvm does; row_[pos] is the Gram
// row of the sample now at pos (libsvm's swapped x[] pointers of
// kernel_precomputed), active_set[pos] its index in the problem.
class Solver {
 public:
  Solver(const Gram& g, const int* rows, const signed char* y, int l, double Cp, double Cn, double eps)
      : K_(g.K), ld_(g.ld), l_(l), Cp_(Cp), Cn_(Cn), eps_(eps) {
    y_.assign(y, y + l);
    row_.assign(rows, rows + l);
    QD_.resize(l);
    // SVC_Q's QD[i] = kernel_function(i, i), the double diagonal (not rounded
    // to Qfloat, and without y_i² = 1).
    for (int i = 0; i < l; ++i) QD_[i] = K_[static_cast<std::size_t>(row_[i]) * ld_ + row_[i]];
    qi_.resize(l);
    qj_.resize(l);
  }

  Solution solve(bool shrinking);

 private:
  enum : char { LOWER_BOUND, UPPER_BOUND, FREE };

  const double* K_;
  std::size_t ld_;
  int l_;
  double Cp_, Cn_, eps_;
  int active_size_ = 0;
  bool unshrink_ = false;
  std::vector<signed char> y_;
  std::vector<int> row_, active_set_;
  std::vector<double> QD_, G_, G_bar_, alpha_, p_;
  std::vector<char> alpha_status_;
  // Q_i of the last select_working_set, reused by the update of the same
  // iteration (libsvm's cache hit): valid while positions are not swapped.
  std::vector<float> qi_, qj_;
  int qi_index_ = -1, qi_len_ = 0;
  long swaps_ = 0, qi_swaps_ = -1;

  double get_C(int i) const { return y_[i] > 0 ? Cp_ : Cn_; }
  void update_alpha_status(int i) {
    if (alpha_[i] >= get_C(i))
      alpha_status_[i] = UPPER_BOUND;
    else if (alpha_[i] <= 0)
      alpha_status_[i] = LOWER_BOUND;
    else
      alpha_status_[i] = FREE;
  }
  bool is_upper_bound(int i) const { return alpha_status_[i] == UPPER_BOUND; }
  bool is_lower_bound(int i) const { return alpha_status_[i] == LOWER_BOUND; }
  bool is_free(int i) const { return alpha_status_[i] == FREE; }

  // SVC_Q::get_Q's value: (Qfloat)(y_i y_j K(i, j)) with K read from row i, as
  // kernel_precomputed(i, j) = x[i][x[j][0].value].value. Rounding to float is
  // symmetric, so the sign can be applied after the rounding.
  float q(int i, int j) const {
    const float v = static_cast<float>(K_[static_cast<std::size_t>(row_[i]) * ld_ + row_[j]]);
    return y_[i] == y_[j] ? v : -v;
  }
  void fill_q(int i, int len, float* out) const {
    const double* Kr = K_ + static_cast<std::size_t>(row_[i]) * ld_;
    const signed char yi = y_[i];
    const int* rw = row_.data();
    const signed char* yy = y_.data();
    for (int k = 0; k < len; ++k) {
      const float v = static_cast<float>(Kr[rw[k]]);
      out[k] = yy[k] == yi ? v : -v;
    }
  }
  const float* get_Qi(int i, int len) {
    if (!(i == qi_index_ && len <= qi_len_ && swaps_ == qi_swaps_)) {
      fill_q(i, len, qi_.data());
      qi_index_ = i;
      qi_len_ = len;
      qi_swaps_ = swaps_;
    }
    return qi_.data();
  }

  void swap_index(int i, int j) {
    // Solver::swap_index + SVC_Q::swap_index (y, QD, x pointers; the cache
    // follows the permutation, so cached values stay those of the new order).
    std::swap(y_[i], y_[j]);
    std::swap(G_[i], G_[j]);
    std::swap(alpha_status_[i], alpha_status_[j]);
    std::swap(alpha_[i], alpha_[j]);
    std::swap(p_[i], p_[j]);
    std::swap(active_set_[i], active_set_[j]);
    std::swap(G_bar_[i], G_bar_[j]);
    std::swap(row_[i], row_[j]);
    std::swap(QD_[i], QD_[j]);
    ++swaps_;
  }
  void reconstruct_gradient();
  int select_working_set(int& out_i, int& out_j);
  bool be_shrunk(int i, double Gmax1, double Gmax2) const;
  void do_shrinking();
  double calculate_rho() const;
};

void Solver::reconstruct_gradient() {
  // reconstruct inactive elements of G from G_bar and free variables
  if (active_size_ == l_) return;
  int nr_free = 0;
  for (int j = active_size_; j < l_; ++j) G_[j] = G_bar_[j] + p_[j];
  for (int j = 0; j < active_size_; ++j)
    if (is_free(j)) nr_free++;
  // libsvm's choice between the two loop orders (int arithmetic as libsvm's);
  // both add the free terms in increasing position order, but they read Q from
  // different rows (Q_i of the inactive i, or of the free i), which matters
  // if K is not exactly symmetric.
  if (nr_free * l_ > 2 * active_size_ * (l_ - active_size_)) {
    for (int i = active_size_; i < l_; ++i)
      for (int j = 0; j < active_size_; ++j)
        if (is_free(j)) G_[i] += alpha_[j] * q(i, j);
  } else {
    for (int i = 0; i < active_size_; ++i)
      if (is_free(i)) {
        const double alpha_i = alpha_[i];
        for (int j = active_size_; j < l_; ++j) G_[j] += alpha_i * q(i, j);
      }
  }
}

// WSS3 (Fan, Chen & Lin 2005, JMLR 6, section 3): i maximises -y_i grad_i over
// I_up, j minimises the second-order decrease -(b_ij²)/a_ij over I_low.
// return 1 if already optimal, return 0 otherwise
int Solver::select_working_set(int& out_i, int& out_j) {
  double Gmax = -kInf;
  double Gmax2 = -kInf;
  int Gmax_idx = -1;
  int Gmin_idx = -1;
  double obj_diff_min = kInf;
  for (int t = 0; t < active_size_; ++t)
    if (y_[t] == +1) {
      if (!is_upper_bound(t))
        if (-G_[t] >= Gmax) {
          Gmax = -G_[t];
          Gmax_idx = t;
        }
    } else {
      if (!is_lower_bound(t))
        if (G_[t] >= Gmax) {
          Gmax = G_[t];
          Gmax_idx = t;
        }
    }
  const int i = Gmax_idx;
  const float* Q_i = nullptr;
  if (i != -1) Q_i = get_Qi(i, active_size_);  // NULL Q_i not accessed (grad_diff <= 0)
  for (int j = 0; j < active_size_; ++j) {
    if (y_[j] == +1) {
      if (!is_lower_bound(j)) {
        const double grad_diff = Gmax + G_[j];
        if (G_[j] >= Gmax2) Gmax2 = G_[j];
        if (grad_diff > 0) {
          double obj_diff;
          const double quad_coef = QD_[i] + QD_[j] - 2.0 * y_[i] * Q_i[j];
          if (quad_coef > 0)
            obj_diff = -(grad_diff * grad_diff) / quad_coef;
          else
            obj_diff = -(grad_diff * grad_diff) / kTau;
          if (obj_diff <= obj_diff_min) {
            Gmin_idx = j;
            obj_diff_min = obj_diff;
          }
        }
      }
    } else {
      if (!is_upper_bound(j)) {
        const double grad_diff = Gmax - G_[j];
        if (-G_[j] >= Gmax2) Gmax2 = -G_[j];
        if (grad_diff > 0) {
          double obj_diff;
          const double quad_coef = QD_[i] + QD_[j] + 2.0 * y_[i] * Q_i[j];
          if (quad_coef > 0)
            obj_diff = -(grad_diff * grad_diff) / quad_coef;
          else
            obj_diff = -(grad_diff * grad_diff) / kTau;
          if (obj_diff <= obj_diff_min) {
            Gmin_idx = j;
            obj_diff_min = obj_diff;
          }
        }
      }
    }
  }
  if (Gmax + Gmax2 < eps_ || Gmin_idx == -1) return 1;
  out_i = Gmax_idx;
  out_j = Gmin_idx;
  return 0;
}

bool Solver::be_shrunk(int i, double Gmax1, double Gmax2) const {
  if (is_upper_bound(i)) {
    if (y_[i] == +1) return -G_[i] > Gmax1;
    return -G_[i] > Gmax2;
  }
  if (is_lower_bound(i)) {
    if (y_[i] == +1) return G_[i] > Gmax2;
    return G_[i] > Gmax1;
  }
  return false;
}

void Solver::do_shrinking() {
  double Gmax1 = -kInf;  // max { -y_i * grad(f)_i | i in I_up(\alpha) }
  double Gmax2 = -kInf;  // max { y_i * grad(f)_i | i in I_low(\alpha) }
  // find maximal violating pair first
  for (int i = 0; i < active_size_; ++i) {
    if (y_[i] == +1) {
      if (!is_upper_bound(i))
        if (-G_[i] >= Gmax1) Gmax1 = -G_[i];
      if (!is_lower_bound(i))
        if (G_[i] >= Gmax2) Gmax2 = G_[i];
    } else {
      if (!is_upper_bound(i))
        if (-G_[i] >= Gmax2) Gmax2 = -G_[i];
      if (!is_lower_bound(i))
        if (G_[i] >= Gmax1) Gmax1 = G_[i];
    }
  }
  if (!unshrink_ && Gmax1 + Gmax2 <= eps_ * 10) {
    unshrink_ = true;
    reconstruct_gradient();
    active_size_ = l_;
  }
  for (int i = 0; i < active_size_; ++i)
    if (be_shrunk(i, Gmax1, Gmax2)) {
      active_size_--;
      while (active_size_ > i) {
        if (!be_shrunk(active_size_, Gmax1, Gmax2)) {
          swap_index(i, active_size_);
          break;
        }
        active_size_--;
      }
    }
}

double Solver::calculate_rho() const {
  double r;
  int nr_free = 0;
  double ub = kInf, lb = -kInf, sum_free = 0;
  for (int i = 0; i < active_size_; ++i) {
    const double yG = y_[i] * G_[i];
    if (is_upper_bound(i)) {
      if (y_[i] == -1)
        ub = ub < yG ? ub : yG;  // libsvm's min(x, y) = x < y ? x : y
      else
        lb = lb > yG ? lb : yG;
    } else if (is_lower_bound(i)) {
      if (y_[i] == +1)
        ub = ub < yG ? ub : yG;
      else
        lb = lb > yG ? lb : yG;
    } else {
      ++nr_free;
      sum_free += yG;
    }
  }
  if (nr_free > 0)
    r = sum_free / nr_free;
  else
    r = (ub + lb) / 2;
  return r;
}

Solution Solver::solve(bool shrinking) {
  const int l = l_;
  p_.assign(l, -1.0);  // solve_c_svc's minus_ones
  alpha_.assign(l, 0.0);
  unshrink_ = false;
  alpha_status_.resize(l);
  for (int i = 0; i < l; ++i) update_alpha_status(i);
  active_set_.resize(l);
  for (int i = 0; i < l; ++i) active_set_[i] = i;
  active_size_ = l;
  // initialize gradient (alpha = 0: every variable at its lower bound, so the
  // loop over non-lower-bound variables of libsvm adds nothing)
  G_.assign(p_.begin(), p_.end());
  G_bar_.assign(l, 0.0);

  int iter = 0;
  const int max_iter = std::max(10000000, l > INT_MAX / 100 ? INT_MAX : 100 * l);
  int counter = std::min(l, 1000) + 1;
  std::vector<float> qfull(l);
  while (iter < max_iter) {
    // show progress and do shrinking
    if (--counter == 0) {
      counter = std::min(l, 1000);
      if (shrinking) do_shrinking();
    }
    int i, j;
    if (select_working_set(i, j) != 0) {
      // reconstruct the whole gradient
      reconstruct_gradient();
      // reset active set size and check
      active_size_ = l;
      if (select_working_set(i, j) != 0)
        break;
      else
        counter = 1;  // do shrinking next iteration
    }
    ++iter;
    // update alpha[i] and alpha[j], handle bounds carefully
    const float* Q_i = get_Qi(i, active_size_);
    fill_q(j, active_size_, qj_.data());
    const float* Q_j = qj_.data();
    const double C_i = get_C(i);
    const double C_j = get_C(j);
    const double old_alpha_i = alpha_[i];
    const double old_alpha_j = alpha_[j];
    double* alpha = alpha_.data();
    if (y_[i] != y_[j]) {
      double quad_coef = QD_[i] + QD_[j] + 2 * Q_i[j];
      if (quad_coef <= 0) quad_coef = kTau;
      const double delta = (-G_[i] - G_[j]) / quad_coef;
      const double diff = alpha[i] - alpha[j];
      alpha[i] += delta;
      alpha[j] += delta;
      if (diff > 0) {
        if (alpha[j] < 0) {
          alpha[j] = 0;
          alpha[i] = diff;
        }
      } else {
        if (alpha[i] < 0) {
          alpha[i] = 0;
          alpha[j] = -diff;
        }
      }
      if (diff > C_i - C_j) {
        if (alpha[i] > C_i) {
          alpha[i] = C_i;
          alpha[j] = C_i - diff;
        }
      } else {
        if (alpha[j] > C_j) {
          alpha[j] = C_j;
          alpha[i] = C_j + diff;
        }
      }
    } else {
      double quad_coef = QD_[i] + QD_[j] - 2 * Q_i[j];
      if (quad_coef <= 0) quad_coef = kTau;
      const double delta = (G_[i] - G_[j]) / quad_coef;
      const double sum = alpha[i] + alpha[j];
      alpha[i] -= delta;
      alpha[j] += delta;
      if (sum > C_i) {
        if (alpha[i] > C_i) {
          alpha[i] = C_i;
          alpha[j] = sum - C_i;
        }
      } else {
        if (alpha[j] < 0) {
          alpha[j] = 0;
          alpha[i] = sum;
        }
      }
      if (sum > C_j) {
        if (alpha[j] > C_j) {
          alpha[j] = C_j;
          alpha[i] = sum - C_j;
        }
      } else {
        if (alpha[i] < 0) {
          alpha[i] = 0;
          alpha[j] = sum;
        }
      }
    }
    // update G
    const double delta_alpha_i = alpha[i] - old_alpha_i;
    const double delta_alpha_j = alpha[j] - old_alpha_j;
    double* G = G_.data();
    for (int k = 0; k < active_size_; ++k) G[k] += Q_i[k] * delta_alpha_i + Q_j[k] * delta_alpha_j;
    // update alpha_status and G_bar
    {
      const bool ui = is_upper_bound(i);
      const bool uj = is_upper_bound(j);
      update_alpha_status(i);
      update_alpha_status(j);
      double* G_bar = G_bar_.data();
      if (ui != is_upper_bound(i)) {
        fill_q(i, l, qfull.data());
        if (ui)
          for (int k = 0; k < l; ++k) G_bar[k] -= C_i * qfull[k];
        else
          for (int k = 0; k < l; ++k) G_bar[k] += C_i * qfull[k];
      }
      if (uj != is_upper_bound(j)) {
        fill_q(j, l, qfull.data());
        if (uj)
          for (int k = 0; k < l; ++k) G_bar[k] -= C_j * qfull[k];
        else
          for (int k = 0; k < l; ++k) G_bar[k] += C_j * qfull[k];
      }
    }
  }
  if (iter >= max_iter) {
    if (active_size_ < l) {
      // reconstruct the whole gradient to calculate objective value
      reconstruct_gradient();
      active_size_ = l;
    }
    // libsvm warns "reaching max number of iterations" on stderr and returns
    // the current point; so does this (silently: stdout/stderr carry results).
  }
  Solution s;
  s.rho = calculate_rho();
  double v = 0;
  for (int i = 0; i < l; ++i) v += alpha_[i] * (G_[i] + p_[i]);
  s.obj = v / 2;
  s.iterations = iter;
  // put back the solution
  s.alpha.resize(l);
  for (int i = 0; i < l; ++i) s.alpha[active_set_[i]] = alpha_[i];
  return s;
}

}  // namespace

Solution solve_c_svc(const Gram& g, const int* rows, const signed char* y, int l, double Cp, double Cn, double eps,
                     bool shrinking) {
  Solver solver(g, rows, y, l, Cp, Cn, eps);
  Solution s = solver.solve(shrinking);
  for (int i = 0; i < l; ++i) s.alpha[i] *= y[i];  // solve_c_svc: alpha[i] *= y[i]
  return s;
}

double BinaryModel::decision(const Gram& g, int row) const {
  // svm_predict_values, two classes: the sum over class label[0]'s SVs, then
  // label[1]'s, each term coef * k_function(x, SV) (kernel_precomputed reads
  // the query's row at the SV's serial number), minus rho.
  const double* Kr = g.K + static_cast<std::size_t>(row) * g.ld;
  double sum = 0;
  for (std::size_t k = 0; k < sv.size(); ++k) sum += coef[k] * Kr[sv[k]];
  sum -= rho;
  return sum;
}

BinaryModel train_binary(const Gram& g, const int* rows, const double* labels, int l, double C, int nr_weight,
                         const int* weight_label, const double* weight, double eps, bool shrinking) {
  // svm_group_classes: labels in order of first occurrence; for -1/+1 data
  // with -1 first they are swapped so that +1 is label[0] (libsvm >= 3.17).
  int label[2] = {0, 0}, count[2] = {0, 0}, nr_class = 0;
  std::vector<int> data_label(l);
  for (int i = 0; i < l; ++i) {
    const int this_label = static_cast<int>(labels[i]);
    int j;
    for (j = 0; j < nr_class; ++j)
      if (this_label == label[j]) {
        ++count[j];
        break;
      }
    data_label[i] = j;
    if (j == nr_class) {
      if (nr_class == 2) throw std::invalid_argument("smo::train_binary: more than two classes");
      label[nr_class] = this_label;
      count[nr_class] = 1;
      ++nr_class;
    }
  }
  if (nr_class != 2) throw std::invalid_argument("smo::train_binary: needs two classes");
  if (label[0] == -1 && label[1] == 1) {
    std::swap(label[0], label[1]);
    std::swap(count[0], count[1]);
    for (int i = 0; i < l; ++i) data_label[i] = data_label[i] == 0 ? 1 : 0;
  }
  std::vector<int> grouped(l);  // x[i] = prob->x[perm[i]]
  {
    int start[2] = {0, count[0]};
    for (int i = 0; i < l; ++i) grouped[start[data_label[i]]++] = rows[i];
  }
  // weighted_C, as svm_train (an unknown weight label is ignored with a warning)
  double weighted_C[2] = {C, C};
  for (int i = 0; i < nr_weight; ++i)
    for (int j = 0; j < 2; ++j)
      if (weight_label[i] == label[j]) weighted_C[j] *= weight[i];
  std::vector<signed char> y(l);
  for (int k = 0; k < l; ++k) y[k] = k < count[0] ? +1 : -1;
  const Solution s = solve_c_svc(g, grouped.data(), y.data(), l, weighted_C[0], weighted_C[1], eps, shrinking);
  BinaryModel m;
  m.label[0] = label[0];
  m.label[1] = label[1];
  m.rho = s.rho;
  m.iterations = s.iterations;
  // nonzero: fabs(alpha) > 0; SVs and coefficients in grouped order.
  for (int k = 0; k < l; ++k)
    if (std::fabs(s.alpha[k]) > 0) {
      m.sv.push_back(grouped[k]);
      m.coef.push_back(s.alpha[k]);
      ++m.nSV[k < count[0] ? 0 : 1];
    }
  return m;
}

}  // namespace graspml::learn::smo
