#include "graspml/learn/svm.hpp"

#include <libsvm/svm.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <mutex>

#include "graspml/learn/blob.hpp"
#include "graspml/learn/cross_validation.hpp"
#include "graspml/learn/params.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/parallel.hpp"

namespace graspml::learn {

namespace {
// libsvm prints progress to stdout by default; stdout carries results only.
void silent_print(const char*) {}

// libsvm's Platt estimate shuffles with rand(); srand + svm_train must not
// interleave between threads (grid search trains in parallel).
std::mutex& libsvm_mutex() {
  static std::mutex m;
  return m;
}
}  // namespace

struct SvmClassifier::Impl {
  int d = 0;
  // Model storage owned here (not by libsvm): dense SVs with index -1 ends.
  std::vector<svm_node> nodes;
  std::vector<svm_node*> sv;
  std::vector<double> coef, rho, probA, probB;
  std::vector<int> label, nSV;
  svm_parameter param{};
  svm_model model{};
  double* coef_ptr = nullptr;

  void link() {
    sv.resize(nSV[0] + nSV[1]);
    for (std::size_t i = 0; i < sv.size(); ++i) sv[i] = nodes.data() + i * (d + 1);
    coef_ptr = coef.data();
    model = svm_model{};
    model.param = param;
    model.nr_class = 2;
    model.l = static_cast<int>(sv.size());
    model.SV = sv.data();
    model.sv_coef = &coef_ptr;
    model.rho = rho.data();
    model.probA = probA.empty() ? nullptr : probA.data();
    model.probB = probB.empty() ? nullptr : probB.data();
    model.sv_indices = nullptr;
    model.label = label.data();
    model.nSV = nSV.data();
    model.free_sv = 0;
  }
};

SvmClassifier::SvmClassifier(const nlohmann::json& p) : params_(p), impl_(std::make_unique<Impl>()) {
  using namespace detail;
  auto& prm = impl_->param;
  prm.svm_type = C_SVC;
  prm.kernel_type = RBF;
  prm.degree = 3;
  prm.coef0 = 0;
  prm.C = param_number(p, "svm", "C", 0, 1e12, true);
  prm.gamma = param_number(p, "svm", "gamma", 0, 1e12, true);
  prm.eps = param_number(p, "svm", "eps", 0, 1, true);
  prm.cache_size = param_number(p, "svm", "cache_mb", 0, 1e6, true);
  prm.shrinking = param_bool(p, "svm", "shrinking") ? 1 : 0;
  prm.probability = param_bool(p, "svm", "probability") ? 1 : 0;
  prm.nr_weight = 0;
  prm.weight_label = nullptr;
  prm.weight = nullptr;
  prm.nu = 0.5;
  prm.p = 0.1;
  svm_problem dummy{};
  if (const char* err = svm_check_parameter(&dummy, &prm)) throw UsageError(std::string("svm: ") + err);
}

SvmClassifier::~SvmClassifier() = default;

void SvmClassifier::fit_impl(const Matrix& X, const std::vector<int>& y, const FitOptions& opt) {
  const int n = static_cast<int>(X.rows());
  const int d = static_cast<int>(X.cols());
  std::vector<svm_node> xs(static_cast<std::size_t>(n) * (d + 1));
  std::vector<svm_node*> rows(n);
  std::vector<double> ys(n);
  for (int i = 0; i < n; ++i) {
    svm_node* r = xs.data() + static_cast<std::size_t>(i) * (d + 1);
    for (int j = 0; j < d; ++j) r[j] = {j + 1, static_cast<double>(X(i, j))};
    r[d] = {-1, 0.0};
    rows[i] = r;
    ys[i] = y[i];
  }
  svm_problem prob{n, ys.data(), rows.data()};
  svm_parameter prm = impl_->param;
  int wl[2] = {0, 1};
  double w[2] = {opt.class_weight[0], opt.class_weight[1]};
  if (w[0] != 1.0 || w[1] != 1.0) {
    prm.nr_weight = 2;
    prm.weight_label = wl;
    prm.weight = w;
  }
  if (const char* err = svm_check_parameter(&prob, &prm)) throw UsageError(std::string("svm: ") + err);
  svm_model* m = nullptr;
  {
    std::lock_guard<std::mutex> lock(libsvm_mutex());
    svm_set_print_string_function(&silent_print);
    std::srand(static_cast<unsigned>(opt.seed ^ (opt.seed >> 32)));
    m = svm_train(&prob, &prm);
  }
  if (!m) throw Error("svm: libsvm failed to train");
  // Copy the model out of libsvm (its SVs point into `xs`, freed on return).
  Impl& s = *impl_;
  s.d = d;
  s.label.assign(m->label, m->label + 2);
  s.nSV.assign(m->nSV, m->nSV + 2);
  s.rho.assign(m->rho, m->rho + 1);
  s.coef.assign(m->sv_coef[0], m->sv_coef[0] + m->l);
  s.probA.clear();
  s.probB.clear();
  if (m->probA) s.probA.assign(m->probA, m->probA + 1);
  if (m->probB) s.probB.assign(m->probB, m->probB + 1);
  s.nodes.resize(static_cast<std::size_t>(m->l) * (d + 1));
  for (int i = 0; i < m->l; ++i) std::copy(m->SV[i], m->SV[i] + d + 1, s.nodes.data() + static_cast<std::size_t>(i) * (d + 1));
  svm_free_and_destroy_model(&m);
  s.link();
}

double SvmClassifier::decision_value(const float* x) const {
  const Impl& s = *impl_;
  std::vector<svm_node> q(s.d + 1);
  for (int j = 0; j < s.d; ++j) q[j] = {j + 1, static_cast<double>(x[j])};
  q[s.d] = {-1, 0.0};
  double dec = 0;
  svm_predict_values(&s.model, q.data(), &dec);
  // libsvm's decision value is positive towards label[0].
  return s.label[0] == 1 ? dec : -dec;
}

double SvmClassifier::probability(const float* x) const {
  const Impl& s = *impl_;
  if (!s.model.probA) return 1.0 / (1.0 + std::exp(-decision_value(x)));
  std::vector<svm_node> q(s.d + 1);
  for (int j = 0; j < s.d; ++j) q[j] = {j + 1, static_cast<double>(x[j])};
  q[s.d] = {-1, 0.0};
  double pr[2];
  svm_predict_probability(&s.model, q.data(), pr);
  return s.label[0] == 1 ? pr[0] : pr[1];
}

int SvmClassifier::predict(const float* x) const {
  const Impl& s = *impl_;
  std::vector<svm_node> q(s.d + 1);
  for (int j = 0; j < s.d; ++j) q[j] = {j + 1, static_cast<double>(x[j])};
  q[s.d] = {-1, 0.0};
  if (s.model.probA) {
    double pr[2];
    return static_cast<int>(svm_predict_probability(&s.model, q.data(), pr));
  }
  return static_cast<int>(svm_predict(&s.model, q.data()));
}

std::size_t SvmClassifier::support_vector_count() const { return impl_->sv.size(); }

nlohmann::json SvmClassifier::save_state() const {
  const Impl& s = *impl_;
  std::vector<double> svs;
  svs.reserve(s.sv.size() * s.d);
  for (auto* r : s.sv)
    for (int j = 0; j < s.d; ++j) svs.push_back(r[j].value);
  nlohmann::json j = {{"dims", s.d},
                      {"label", s.label},
                      {"nSV", s.nSV},
                      {"rho", blob_f64(s.rho)},
                      {"sv_coef", blob_f64(s.coef)},
                      {"SV", blob_f64(svs, {static_cast<std::int64_t>(s.sv.size()), s.d})}};
  if (!s.probA.empty()) {
    j["probA"] = blob_f64(s.probA);
    j["probB"] = blob_f64(s.probB);
  }
  return j;
}

void SvmClassifier::load_state(const nlohmann::json& st) {
  const std::string where = "svm state";
  Impl& s = *impl_;
  s.d = require(st, "dims", where).get<int>();
  s.label = require(st, "label", where).get<std::vector<int>>();
  s.nSV = require(st, "nSV", where).get<std::vector<int>>();
  if (s.d <= 0 || s.label.size() != 2 || s.nSV.size() != 2 || s.nSV[0] < 0 || s.nSV[1] < 0)
    throw FormatError(where, "bad dims/label/nSV");
  const long long l = s.nSV[0] + s.nSV[1];
  s.rho = unblob_f64(require(st, "rho", where), where + " rho", 1);
  s.coef = unblob_f64(require(st, "sv_coef", where), where + " sv_coef", l);
  const auto svs = unblob_f64(require(st, "SV", where), where + " SV", l * s.d);
  s.probA.clear();
  s.probB.clear();
  if (st.contains("probA")) {
    s.probA = unblob_f64(st["probA"], where + " probA", 1);
    s.probB = unblob_f64(require(st, "probB", where), where + " probB", 1);
  }
  s.nodes.resize(static_cast<std::size_t>(l) * (s.d + 1));
  for (long long i = 0; i < l; ++i) {
    svm_node* r = s.nodes.data() + i * (s.d + 1);
    for (int j = 0; j < s.d; ++j) r[j] = {j + 1, svs[i * s.d + j]};
    r[s.d] = {-1, 0.0};
  }
  s.link();
  dims_ = s.d;
}

void SvmClassifier::write_libsvm_model(const std::string& path) const {
  if (!fitted()) throw Error("svm: model is not fitted");
  if (svm_save_model(path.c_str(), &impl_->model) != 0) throw IoError("cannot write libsvm model " + path);
}

std::vector<GridCell> svm_grid_search(const nlohmann::json& svm_params, const Matrix& X, const std::vector<int>& y,
                                      const FitOptions& opt, GridCell* best, int threads,
                                      const ClassifierFactory& make_model) {
  using namespace detail;
  const auto& g = param(svm_params, "svm", "grid");
  auto range = [&](const char* key) {
    const auto& r = param(g, "svm.grid", key);
    if (!r.is_array() || r.size() != 3 || !r[0].is_number() || !r[1].is_number() || !r[2].is_number() ||
        r[2].get<double>() == 0)
      throw UsageError(std::string("svm.grid.") + key + " must be [begin, end, step] with step != 0");
    std::vector<double> v;
    const double b = r[0], e = r[1], s = r[2];
    for (double x = b; s > 0 ? x <= e + 1e-9 : x >= e - 1e-9; x += s) v.push_back(x);
    return v;
  };
  const auto cs = range("log2c");
  const auto gs = range("log2g");
  const int folds = param_int(g, "svm.grid", "folds", 2, 100);
  const auto fold_of = stratified_folds(y, folds, opt.seed);
  std::vector<GridCell> cells;
  for (double c : cs)
    for (double gm : gs) cells.push_back({c, gm, 0.0});
  util::parallel_for(
      cells.size(),
      [&](std::size_t i) {
        nlohmann::json p = svm_params;
        p["C"] = std::exp2(cells[i].log2c);
        p["gamma"] = std::exp2(cells[i].log2g);
        p["probability"] = false;  // as grid.py: svm-train -v without -b
        auto make = [&] {
          return make_model ? make_model(p) : std::unique_ptr<Classifier>(new SvmClassifier(p));
        };
        cells[i].accuracy = cross_validation_accuracy(make, X, y, fold_of, opt, 1);
      },
      threads);
  if (best) {
    *best = cells.front();
    for (const auto& c : cells)
      if (c.accuracy > best->accuracy) *best = c;
  }
  return cells;
}

}  // namespace graspml::learn
