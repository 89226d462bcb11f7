#include "graspml/learn/adaboost.hpp"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <numeric>
#include <opencv2/core.hpp>
#include <opencv2/ml.hpp>

#include "graspml/learn/blob.hpp"
#include "graspml/learn/params.hpp"
#include "graspml/util/error.hpp"

namespace graspml::learn {

AdaBoostClassifier::AdaBoostClassifier(const nlohmann::json& p) : params_(p) {
  using namespace detail;
  variant_ = param_choice(p, "adaboost", "variant", {"real", "discrete", "gentle", "logit"});
  rounds_ = param_int(p, "adaboost", "rounds", 1, 100000);
  max_depth_ = param_int(p, "adaboost", "max_depth", 1, 64);
  trim_ = param_number(p, "adaboost", "weight_trim_rate", 0, 1);
  if (trim_ >= 1) throw UsageError("adaboost.weight_trim_rate must be < 1");
  // Optional (bundles written before it existed lack it).
  implementation_ = p.contains("implementation") ? param_choice(p, "adaboost", "implementation", {"auto", "opencv"})
                                                 : std::string("auto");
}

bool AdaBoostClassifier::uses_own_stumps(const FitOptions& opt) const {
  return implementation_ == "auto" && variant_ == "real" && max_depth_ == 1 && trim_ == 0 &&
         opt.class_weight[0] == 1.0 && opt.class_weight[1] == 1.0;
}

namespace {
// OpenCV's log_ratio (ml/src/boost.cpp): log(p / (1 - p)) with p clamped to
// [1e-5, 1 - 1e-5].
double log_ratio(double p) {
  const double eps = 1e-5;
  p = std::min(std::max(p, eps), 1. - eps);
  return std::log(p / (1. - p));
}
}  // namespace

// Real AdaBoost with stumps, step for step as cv::ml::Boost (OpenCV 4.6,
// ml/src/boost.cpp + tree.cpp) trains it: responses ±1, every round a
// regression stump fitted to the weighted responses (split maximising
// (Σ_L wr)²/W_L + (Σ_R wr)²/W_R, threshold halfway between neighbouring
// values in float, split qualities compared as float, the first feature wins a
// tie), leaf value ½ log(p / (1 - p)) with p = (mean response + 1) / 2, then
// w_i *= exp(-y_i f(x_i)) and renormalise. OpenCV re-sorts every feature at
// every node of every round; here each feature is sorted once, so a round is
// one O(n d) scan. Same sums in the same order: equal to OpenCV's trees unless
// a feature has tied values (then OpenCV's unstable sort may add the tied
// weights in another order). Unit test AdaBoost.OwnStumpsEqualOpenCv;
// benchmark in docs/classifiers.md.
void AdaBoostClassifier::fit_stumps(const Matrix& X, const std::vector<int>& y) {
  const int n = static_cast<int>(X.rows()), d = static_cast<int>(X.cols());
  std::vector<std::vector<std::int32_t>> order(d, std::vector<std::int32_t>(n));
  std::vector<float> col(static_cast<std::size_t>(n) * d);  // dimension-major copy of X
  for (int j = 0; j < d; ++j) {
    float* c = col.data() + static_cast<std::size_t>(j) * n;
    for (int i = 0; i < n; ++i) c[i] = X(i, j);
    auto& o = order[j];
    std::iota(o.begin(), o.end(), 0);
    std::stable_sort(o.begin(), o.end(), [c](std::int32_t a, std::int32_t b) { return c[a] < c[b]; });
  }
  std::vector<double> r(n), w(n, 1.0), f(n);
  for (int i = 0; i < n; ++i) r[i] = y[i] > 0 ? 1.0 : -1.0;
  auto normalise = [&] {
    double sumw = 0;
    for (int i = 0; i < n; ++i) sumw += w[i];
    const double a = sumw > DBL_EPSILON ? 1. / sumw : 0, b = sumw > DBL_EPSILON ? 0 : 1;
    for (int i = 0; i < n; ++i) w[i] = w[i] * a + b;
  };
  normalise();
  roots_.clear(); var_.clear(); left_.clear(); right_.clear(); inv_.clear(); thr_.clear(); value_.clear();
  auto node_value = [&](double sum, double sumw) { return 0.5 * log_ratio((sum / sumw + 1) * 0.5); };
  for (int t = 0; t < rounds_; ++t) {
    double W = 0, S = 0;
    for (int i = 0; i < n; ++i) {
      W += w[i];
      S += w[i] * r[i];
    }
    float best_q = 0;
    int best_var = -1;
    float best_thr = 0;
    for (int j = 0; j < d; ++j) {
      const float* c = col.data() + static_cast<std::size_t>(j) * n;
      const std::int32_t* o = order[j].data();
      double L = 0, R = W, lsum = 0, rsum = S, best_val = 0;
      int best_i = -1;
      for (int k = 0; k < n - 1; ++k) {
        const int cur = o[k], next = o[k + 1];
        const double wv = w[cur], tv = r[cur] * wv;
        L += wv;
        R -= wv;
        lsum += tv;
        rsum -= tv;
        const float between = (c[next] + c[cur]) * 0.5f;
        if (between > c[cur] && between < c[next]) {
          const double val = (lsum * lsum * R + rsum * rsum * L) / (L * R);
          if (best_val < val) {
            best_val = val;
            best_i = k;
          }
        }
      }
      if (best_i >= 0 && best_q < static_cast<float>(best_val)) {
        best_q = static_cast<float>(best_val);
        best_var = j;
        best_thr = (c[o[best_i]] + c[o[best_i + 1]]) * 0.5f;
      }
    }
    const auto root = static_cast<std::int32_t>(var_.size());
    roots_.push_back(root);
    if (best_var < 0) {  // nothing to split (all values equal): a single leaf
      var_.push_back(-1); left_.push_back(-1); right_.push_back(-1); inv_.push_back(0); thr_.push_back(0.f);
      value_.push_back(node_value(S, W));
      std::fill(f.begin(), f.end(), static_cast<float>(value_.back()));
    } else {
      const float* c = col.data() + static_cast<std::size_t>(best_var) * n;
      double sl = 0, wl = 0, sr = 0, wr = 0;
      for (int i = 0; i < n; ++i) {
        if (c[i] <= best_thr) {
          sl += r[i] * w[i];
          wl += w[i];
        } else {
          sr += r[i] * w[i];
          wr += w[i];
        }
      }
      const double vl = node_value(sl, wl), vr = node_value(sr, wr);
      var_.insert(var_.end(), {best_var, -1, -1});
      left_.insert(left_.end(), {root + 1, -1, -1});
      right_.insert(right_.end(), {root + 2, -1, -1});
      inv_.insert(inv_.end(), {0, 0, 0});
      thr_.insert(thr_.end(), {best_thr, 0.f, 0.f});
      value_.insert(value_.end(), {node_value(S, W), vl, vr});
      // OpenCV updates the weights with the tree's prediction, which
      // predictTrees returns as float.
      const float fl = static_cast<float>(vl), fr = static_cast<float>(vr);
      for (int i = 0; i < n; ++i) f[i] = c[i] <= best_thr ? fl : fr;
    }
    for (int i = 0; i < n; ++i) w[i] = w[i] * std::exp(-f[i] * r[i]);
    normalise();
  }
}

void AdaBoostClassifier::fit_impl(const Matrix& X, const std::vector<int>& y, const FitOptions& opt) {
  if (uses_own_stumps(opt)) {
    fit_stumps(X, y);
    return;
  }
  const int n = static_cast<int>(X.rows()), d = static_cast<int>(X.cols());
  cv::Mat samples(n, d, CV_32F);
  cv::Mat responses(n, 1, CV_32S);
  for (int i = 0; i < n; ++i) {
    std::copy(X.row(i).data(), X.row(i).data() + d, samples.ptr<float>(i));
    responses.at<int>(i) = y[i];
  }
  auto boost = cv::ml::Boost::create();
  boost->setBoostType(variant_ == "real"       ? cv::ml::Boost::REAL
                      : variant_ == "discrete" ? cv::ml::Boost::DISCRETE
                      : variant_ == "gentle"   ? cv::ml::Boost::GENTLE
                                               : cv::ml::Boost::LOGIT);
  boost->setWeakCount(rounds_);
  boost->setMaxDepth(max_depth_);
  boost->setWeightTrimRate(trim_);
  boost->setUseSurrogates(false);
  boost->setCVFolds(0);
  boost->setMinSampleCount(2);
  if (opt.class_weight[0] != 1.0 || opt.class_weight[1] != 1.0) {
    cv::Mat priors = (cv::Mat_<double>(1, 2) << opt.class_weight[0], opt.class_weight[1]);
    boost->setPriors(priors);
  }
  // Boost itself is deterministic (no random choices); the seed is unused.
  auto td = cv::ml::TrainData::create(samples, cv::ml::ROW_SAMPLE, responses);
  if (!boost->train(td)) throw Error("adaboost: OpenCV Boost failed to train");

  // Copy the trees out. OpenCV maps labels to class indices in sorted order,
  // so with labels {0, 1} a positive sum means class 1 (stable).
  const auto& roots = boost->getRoots();
  const auto& nodes = boost->getNodes();
  const auto& splits = boost->getSplits();
  roots_.clear(); var_.clear(); left_.clear(); right_.clear(); inv_.clear(); thr_.clear(); value_.clear();
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const auto& nd = nodes[i];
    value_.push_back(nd.value);
    left_.push_back(nd.left);
    right_.push_back(nd.right);
    if (nd.split >= 0) {
      const auto& s = splits[nd.split];
      var_.push_back(s.varIdx);
      thr_.push_back(s.c);
      inv_.push_back(s.inversed ? 1 : 0);
    } else {
      var_.push_back(-1);
      thr_.push_back(0.f);
      inv_.push_back(0);
    }
  }
  for (int r : roots) roots_.push_back(r);
  // Self-check of the copy: our tree walk must reproduce OpenCV's own labels
  // on the training samples (cheap: n x rounds comparisons).
  for (int i = 0; i < n; ++i) {
    const float cv_label = boost->predict(samples.row(i));
    if (static_cast<int>(cv_label) != (margin(X.row(i).data()) > 0 ? 1 : 0) && std::abs(margin(X.row(i).data())) > 1e-6)
      throw Error("adaboost: copied trees disagree with OpenCV at training sample " + std::to_string(i));
  }
}

double AdaBoostClassifier::margin(const float* x) const {
  double sum = 0;
  for (std::int32_t r : roots_) {
    std::int32_t i = r;
    while (var_[i] >= 0) {
      const bool go_left = (x[var_[i]] <= thr_[i]) != (inv_[i] != 0);
      i = go_left ? left_[i] : right_[i];
    }
    sum += value_[i];
  }
  return sum;
}

double AdaBoostClassifier::probability(const float* x) const { return 1.0 / (1.0 + std::exp(-2.0 * margin(x))); }

nlohmann::json AdaBoostClassifier::save_state() const {
  return {{"dims", dims_},         {"roots", blob_i32(roots_)}, {"var", blob_i32(var_)}, {"left", blob_i32(left_)},
          {"right", blob_i32(right_)}, {"inversed", blob_i32(inv_)}, {"threshold", blob_f32(thr_)},
          {"value", blob_f64(value_)}};
}

void AdaBoostClassifier::load_state(const nlohmann::json& st) {
  const std::string where = "adaboost state";
  const int d = require(st, "dims", where).get<int>();
  roots_ = unblob_i32(require(st, "roots", where), where + " roots");
  var_ = unblob_i32(require(st, "var", where), where + " var");
  const long long m = static_cast<long long>(var_.size());
  left_ = unblob_i32(require(st, "left", where), where + " left", m);
  right_ = unblob_i32(require(st, "right", where), where + " right", m);
  inv_ = unblob_i32(require(st, "inversed", where), where + " inversed", m);
  thr_ = unblob_f32(require(st, "threshold", where), where + " threshold", m);
  value_ = unblob_f64(require(st, "value", where), where + " value", m);
  // Validate the links so a corrupt state cannot walk out of the arrays or loop.
  for (long long i = 0; i < m; ++i)
    if (var_[i] >= d || (var_[i] >= 0 && (left_[i] <= i || left_[i] >= m || right_[i] <= i || right_[i] >= m)))
      throw FormatError(where, "bad tree node " + std::to_string(i));
  for (auto r : roots_)
    if (r < 0 || r >= m) throw FormatError(where, "bad tree root " + std::to_string(r));
  if (d <= 0) throw FormatError(where, "bad dims");
  dims_ = d;
}

}  // namespace graspml::learn
