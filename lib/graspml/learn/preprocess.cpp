#include "graspml/learn/preprocess.hpp"

#include "graspml/learn/blob.hpp"
#include "graspml/util/error.hpp"

namespace graspml::learn {

namespace {
std::string representation_of(const std::string& name) {
  const auto p = name.find('/');
  return p == std::string::npos ? name : name.substr(0, p);
}

std::string method_for(const nlohmann::json& spec, const std::string& rep) {
  const nlohmann::json norm = spec.is_object() && spec.contains("normalise") ? spec["normalise"] : nlohmann::json::object();
  std::string m = "standardize";
  if (norm.is_object() && norm.contains(rep) && norm[rep].is_string())
    m = norm[rep].get<std::string>();
  else if (norm.is_object() && norm.contains("default") && norm["default"].is_string())
    m = norm["default"].get<std::string>();
  if (m == "standardise") m = "standardize";
  if (m != "standardize" && m != "minmax" && m != "none")
    throw UsageError("normalise." + rep + " = '" + m + "': expected standardize, minmax or none");
  return m;
}

Matrix columns(const Matrix& X, const std::vector<int>& cols) {
  Matrix out(X.rows(), static_cast<Eigen::Index>(cols.size()));
  for (std::size_t j = 0; j < cols.size(); ++j) out.col(j) = X.col(cols[j]);
  return out;
}

// Affine parameters of a fitted stage: x' = (x - offset) / divisor.
void affine_of(const std::optional<features::Standardizer>& s, const std::optional<features::MinMaxScaler>& m,
               const std::vector<std::string>& method, std::vector<double>& offset, std::vector<double>& divisor) {
  offset.assign(method.size(), 0.0);
  divisor.assign(method.size(), 1.0);
  Eigen::Index is = 0, im = 0;
  nlohmann::json mj;
  if (m) mj = m->to_json();
  for (std::size_t i = 0; i < method.size(); ++i) {
    if (method[i] == "standardize") {
      offset[i] = s->mean()(is);
      divisor[i] = s->scale()(is);
      ++is;
    } else if (method[i] == "minmax") {
      offset[i] = mj["min"][im].get<double>();
      divisor[i] = mj["range"][im].get<double>();
      ++im;
    }
  }
}

void fit_stages(const Matrix& X, const std::vector<std::string>& method, std::optional<features::Standardizer>& s,
                std::optional<features::MinMaxScaler>& m) {
  std::vector<int> cs, cm;
  for (std::size_t i = 0; i < method.size(); ++i) {
    if (method[i] == "standardize") cs.push_back(static_cast<int>(i));
    if (method[i] == "minmax") cm.push_back(static_cast<int>(i));
  }
  s.reset();
  m.reset();
  if (!cs.empty()) {
    s.emplace();
    s->fit(columns(X, cs));
  }
  if (!cm.empty()) {
    m.emplace();
    m->fit(columns(X, cm));
  }
}
}  // namespace

void Preprocessor::fit(const Matrix& X, const std::vector<std::string>& names, const nlohmann::json& spec) {
  if (names.size() != static_cast<std::size_t>(X.cols()))
    throw DataError("", std::to_string(X.cols()) + " columns but " + std::to_string(names.size()) + " feature names");
  *this = Preprocessor{};
  in_names_ = names;
  for (std::size_t c = 0; c < names.size(); ++c) {
    const std::string rep = representation_of(names[c]);
    if (rep == "pca") {
      pca_cols_.push_back(static_cast<int>(c));
    } else {
      pass_.push_back(static_cast<int>(c));
      method_.push_back(method_for(spec, rep));
    }
  }
  fit_stages(columns(X, pass_), method_, std_, minmax_);
  if (!pca_cols_.empty()) {
    const nlohmann::json ps = spec.is_object() && spec.contains("pca") ? spec["pca"] : nlohmann::json{{"components", 60}};
    features::PcaSize size = ps.value("variance", 0.0) > 0 ? features::PcaSize::fraction(ps["variance"].get<double>())
                                                             : features::PcaSize::count(ps.value("components", 60));
    pca_.emplace();
    pca_->fit(columns(X, pca_cols_), size);
    pca_method_ = method_for(spec, "pca");
    const Matrix Z = pca_->transform(columns(X, pca_cols_));
    fit_stages(Z, std::vector<std::string>(Z.cols(), pca_method_), pca_std_, pca_minmax_);
  }
  input_dim_ = static_cast<int>(X.cols());
  derive();
}

void Preprocessor::derive() {
  affine_of(std_, minmax_, method_, offset_, divisor_);
  if (pca_) affine_of(pca_std_, pca_minmax_, std::vector<std::string>(pca_->output_dim(), pca_method_), pca_offset_, pca_divisor_);
}

void Preprocessor::transform_row(const float* in, float* out) const {
  for (std::size_t i = 0; i < pass_.size(); ++i)
    out[i] = method_[i] == "none" ? in[pass_[i]]
                                  : static_cast<float>((static_cast<double>(in[pass_[i]]) - offset_[i]) / divisor_[i]);
  if (pca_) {
    features::FeatureMatrix r(1, static_cast<Eigen::Index>(pca_cols_.size()));
    for (std::size_t j = 0; j < pca_cols_.size(); ++j) r(0, j) = in[pca_cols_[j]];
    const auto z = pca_->transform(r);
    float* o = out + pass_.size();
    for (Eigen::Index j = 0; j < z.cols(); ++j)
      o[j] = pca_method_ == "none" ? z(0, j)
                                   : static_cast<float>((static_cast<double>(z(0, j)) - pca_offset_[j]) / pca_divisor_[j]);
  }
}

Matrix Preprocessor::transform(const Matrix& X) const {
  if (X.cols() != input_dim_)
    throw DataError("", "expected " + std::to_string(input_dim_) + " feature columns, found " + std::to_string(X.cols()));
  Matrix out(X.rows(), output_dim());
  for (std::size_t i = 0; i < pass_.size(); ++i)
    for (Eigen::Index r = 0; r < X.rows(); ++r)
      out(r, i) = method_[i] == "none" ? X(r, pass_[i])
                                       : static_cast<float>((static_cast<double>(X(r, pass_[i])) - offset_[i]) / divisor_[i]);
  if (pca_) {
    const auto Z = pca_->transform(columns(X, pca_cols_));
    const auto base = static_cast<Eigen::Index>(pass_.size());
    for (Eigen::Index j = 0; j < Z.cols(); ++j)
      for (Eigen::Index r = 0; r < X.rows(); ++r)
        out(r, base + j) = pca_method_ == "none"
                               ? Z(r, j)
                               : static_cast<float>((static_cast<double>(Z(r, j)) - pca_offset_[j]) / pca_divisor_[j]);
  }
  return out;
}

std::vector<std::string> Preprocessor::output_names() const {
  std::vector<std::string> out;
  for (int c : pass_) out.push_back(in_names_[c]);
  if (pca_)
    for (int j = 0; j < pca_->output_dim(); ++j) out.push_back("pca/pc" + std::to_string(j));
  return out;
}

nlohmann::json Preprocessor::to_json() const {
  auto opt = [](const auto& o) { return o ? o->to_json() : nlohmann::json(nullptr); };
  return {{"version", 1},          {"input_names", in_names_}, {"pass", pass_},
          {"methods", method_},    {"standardizer", opt(std_)}, {"minmax", opt(minmax_)},
          {"pca_columns", pca_cols_}, {"pca", opt(pca_)},      {"pca_method", pca_method_},
          {"pca_standardizer", opt(pca_std_)}, {"pca_minmax", opt(pca_minmax_)}};
}

Preprocessor Preprocessor::from_json(const nlohmann::json& j, const std::string& where) {
  Preprocessor p;
  try {
    if (require(j, "version", where).get<int>() > 1)
      throw FormatError(where, "preprocessing version " + j["version"].dump() + " is newer than this tool's 1");
    p.in_names_ = require(j, "input_names", where).get<std::vector<std::string>>();
    p.pass_ = require(j, "pass", where).get<std::vector<int>>();
    p.method_ = require(j, "methods", where).get<std::vector<std::string>>();
    p.pca_cols_ = require(j, "pca_columns", where).get<std::vector<int>>();
    p.pca_method_ = require(j, "pca_method", where).get<std::string>();
    // contains() first: operator[] on a missing key of a const json is undefined
    // behaviour (found by fuzz_learn_model_bundle).
    if (j.contains("standardizer") && !j["standardizer"].is_null()) p.std_ = features::Standardizer::from_json(j["standardizer"]);
    if (j.contains("minmax") && !j["minmax"].is_null()) p.minmax_ = features::MinMaxScaler::from_json(j["minmax"]);
    if (j.contains("pca") && !j["pca"].is_null()) p.pca_ = features::Pca::from_json(j["pca"]);
    if (j.contains("pca_standardizer") && !j["pca_standardizer"].is_null())
      p.pca_std_ = features::Standardizer::from_json(j["pca_standardizer"]);
    if (j.contains("pca_minmax") && !j["pca_minmax"].is_null())
      p.pca_minmax_ = features::MinMaxScaler::from_json(j["pca_minmax"]);
  } catch (const nlohmann::json::exception& e) {
    throw FormatError(where, std::string("malformed preprocessing: ") + e.what());
  }
  p.input_dim_ = static_cast<int>(p.in_names_.size());
  const int n = p.input_dim_;
  std::size_t ns = 0, nm = 0;
  for (const auto& m : p.method_) {
    if (m == "standardize") ++ns;
    else if (m == "minmax") ++nm;
    else if (m != "none") throw FormatError(where, "unknown normaliser '" + m + "'");
  }
  bool ok = p.method_.size() == p.pass_.size() && (ns == 0 || (p.std_ && p.std_->dim() == static_cast<int>(ns))) &&
            (nm == 0 || (p.minmax_ && p.minmax_->dim() == static_cast<int>(nm))) &&
            (p.pca_cols_.empty() == !p.pca_.has_value());
  for (int c : p.pass_) ok = ok && c >= 0 && c < n;
  for (int c : p.pca_cols_) ok = ok && c >= 0 && c < n;
  if (p.pca_) {
    ok = ok && p.pca_->input_dim() == static_cast<int>(p.pca_cols_.size());
    if (p.pca_method_ == "standardize") ok = ok && p.pca_std_ && p.pca_std_->dim() == p.pca_->output_dim();
    if (p.pca_method_ == "minmax") ok = ok && p.pca_minmax_ && p.pca_minmax_->dim() == p.pca_->output_dim();
  }
  if (!ok || n == 0) throw FormatError(where, "preprocessing stages disagree in size");
  p.derive();
  return p;
}

}  // namespace graspml::learn
