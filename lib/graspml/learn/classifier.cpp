#include "graspml/learn/classifier.hpp"

#include <algorithm>
#include <cmath>

#include "graspml/learn/adaboost.hpp"
#include "graspml/learn/blob.hpp"
#include "graspml/learn/gmm.hpp"
#include "graspml/learn/knn.hpp"
#include "graspml/learn/svm.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/parallel.hpp"

namespace graspml::learn {

void Classifier::fit(const Matrix& X, const std::vector<int>& y, const FitOptions& opt) {
  const std::string where = "training data";
  if (X.rows() == 0 || X.cols() == 0)
    throw DataError(where, "no training samples (" + std::to_string(X.rows()) + " x " + std::to_string(X.cols()) + ")");
  if (y.size() != static_cast<std::size_t>(X.rows()))
    throw DataError(where, std::to_string(X.rows()) + " samples but " + std::to_string(y.size()) + " labels");
  for (Eigen::Index r = 0; r < X.rows(); ++r)
    for (Eigen::Index c = 0; c < X.cols(); ++c)
      if (!std::isfinite(X(r, c)))
        throw DataError(where, "non-finite feature value (NaN or Inf) at sample " + std::to_string(r) + ", feature " +
                                   std::to_string(c));
  std::size_t n1 = 0;
  for (std::size_t i = 0; i < y.size(); ++i) {
    if (y[i] != 0 && y[i] != 1)
      throw DataError(where, "label " + std::to_string(y[i]) + " at sample " + std::to_string(i) +
                                 " (expected 0 unstable or 1 stable; unlabelled samples cannot train)");
    n1 += y[i];
  }
  if (n1 == 0 || n1 == y.size())
    throw DataError(where, "only one class present (" + std::to_string(y.size()) + " " +
                               (n1 ? "stable" : "unstable") + " samples); training needs stable and unstable samples");
  for (double w : opt.class_weight)
    if (!(w > 0) || !std::isfinite(w)) throw UsageError("class weights must be positive");
  dims_ = 0;
  fit_impl(X, y, opt);
  dims_ = static_cast<int>(X.cols());
}

std::vector<double> Classifier::probability(const Matrix& X, int threads) const {
  if (X.cols() != dims_)
    throw DataError("", "model expects " + std::to_string(dims_) + " features, data have " + std::to_string(X.cols()));
  std::vector<double> out(static_cast<std::size_t>(X.rows()));
  util::parallel_for(out.size(), [&](std::size_t i) { out[i] = probability(X.row(i).data()); }, threads);
  return out;
}

std::vector<int> Classifier::predict(const Matrix& X, int threads) const {
  if (X.cols() != dims_)
    throw DataError("", "model expects " + std::to_string(dims_) + " features, data have " + std::to_string(X.cols()));
  std::vector<int> out(static_cast<std::size_t>(X.rows()));
  util::parallel_for(out.size(), [&](std::size_t i) { out[i] = predict(X.row(i).data()); }, threads);
  return out;
}

namespace {
// Parameters here are complete (config defaults already merged in, or a saved bundle's).
std::unique_ptr<Classifier> construct(const std::string& type, const nlohmann::json& p) {
  if (type == "svm") return std::make_unique<SvmClassifier>(p);
  if (type == "adaboost") return std::make_unique<AdaBoostClassifier>(p);
  if (type == "knn") return std::make_unique<KnnClassifier>(p);
  return std::make_unique<GmmClassifier>(p);
}
}  // namespace

const std::vector<std::string>& classifier_names() {
  static const std::vector<std::string> names = {"svm", "adaboost", "knn", "gmm"};
  return names;
}

nlohmann::json load_classifier_config() { return util::load_json_file(util::config_path("classifiers.json")); }

std::unique_ptr<Classifier> make_classifier(const std::string& type, const nlohmann::json& params) {
  const auto& names = classifier_names();
  if (std::find(names.begin(), names.end(), type) == names.end()) {
    const std::string hint = util::did_you_mean(type, names);
    throw UsageError("unknown classifier '" + type + "'" + (hint.empty() ? "" : " (did you mean '" + hint + "'?)") +
                     "; known: svm, adaboost, knn, gmm");
  }
  nlohmann::json p = load_classifier_config().value(type, nlohmann::json::object());
  if (!params.is_null()) {
    if (!params.is_object()) throw UsageError(type + " parameters must be a JSON object");
    for (auto it = params.begin(); it != params.end(); ++it) {
      if (!p.contains(it.key())) {
        std::vector<std::string> keys;
        for (auto k = p.begin(); k != p.end(); ++k) keys.push_back(k.key());
        const std::string hint = util::did_you_mean(it.key(), keys);
        throw UsageError("unknown " + type + " parameter '" + it.key() + "'" +
                         (hint.empty() ? "" : " (did you mean '" + hint + "'?)"));
      }
      p[it.key()] = it.value();
    }
  }
  return construct(type, p);
}

std::unique_ptr<Classifier> load_classifier(const nlohmann::json& j, const std::string& where) {
  if (!j.is_object() || !j.contains("type") || !j["type"].is_string())
    throw FormatError(where, "classifier has no \"type\"");
  const std::string type = j["type"];
  const auto& names = classifier_names();
  if (std::find(names.begin(), names.end(), type) == names.end())
    throw FormatError(where, "unknown classifier type '" + type + "'");
  std::unique_ptr<Classifier> c;
  try {
    c = construct(type, require(j, "params", where));
  } catch (const Error& e) {
    throw FormatError(where, std::string("classifier parameters: ") + e.what());
  }
  c->load_state(require(j, "state", where));
  return c;
}

nlohmann::json save_classifier(const Classifier& c) {
  if (!c.fitted()) throw Error("cannot save an unfitted " + c.type() + " classifier");
  return {{"type", c.type()}, {"params", c.params()}, {"state", c.save_state()}};
}

}  // namespace graspml::learn
