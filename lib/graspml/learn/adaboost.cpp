#include "graspml/learn/adaboost.hpp"

#include <cmath>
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
}

void AdaBoostClassifier::fit_impl(const Matrix& X, const std::vector<int>& y, const FitOptions& opt) {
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
