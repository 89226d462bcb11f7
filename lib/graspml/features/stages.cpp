#include "graspml/features/stages.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <string>

#include "graspml/util/error.hpp"

namespace graspml::features {
using nlohmann::json;

namespace {

void require_finite(const FeatureMatrix& X, const char* stage) {
  for (Eigen::Index r = 0; r < X.rows(); ++r)
    for (Eigen::Index c = 0; c < X.cols(); ++c)
      if (!std::isfinite(X(r, c)))
        throw DataError(std::string(stage), "row " + std::to_string(r) + " column " + std::to_string(c) +
                                                " is not finite (NaN or Inf)");
}

void require_cols(const FeatureMatrix& X, Eigen::Index d, const char* stage) {
  if (X.cols() != d)
    throw DataError(std::string(stage), "input has " + std::to_string(X.cols()) + " columns, the stage was fitted on " +
                                            std::to_string(d));
}

json vec_json(const Eigen::VectorXd& v) {
  json a = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v(i));
  return a;
}

Eigen::VectorXd vec_from(const json& j, const char* key, const char* stage) {
  if (!j.contains(key) || !j[key].is_array())
    throw FormatError(std::string(stage), std::string("missing array '") + key + "'");
  Eigen::VectorXd v(static_cast<Eigen::Index>(j[key].size()));
  for (std::size_t i = 0; i < j[key].size(); ++i) {
    if (!j[key][i].is_number()) throw FormatError(std::string(stage), std::string("'") + key + "' holds a non-number");
    v(static_cast<Eigen::Index>(i)) = j[key][i].get<double>();
  }
  return v;
}

void check_header(const json& j, const char* type, const char* stage) {
  if (!j.is_object() || j.value("type", "") != type)
    throw FormatError(std::string(stage), std::string("not a '") + type + "' stage");
  const int v = j.value("version", 0);
  if (v < 1 || v > 1)
    throw FormatError(std::string(stage), "version " + std::to_string(v) + " is not supported (this tool reads 1)");
}

}  // namespace

// ---------------------------------------------------------------- PcaSize

PcaSize PcaSize::from_json(const json& j) {
  if (j.is_number_integer()) return count(j.get<int>());
  if (j.is_object()) {
    if (j.contains("components") && j["components"].is_number_integer()) return count(j["components"].get<int>());
    if (j.contains("variance") && j["variance"].is_number()) return fraction(j["variance"].get<double>());
  }
  throw UsageError("PCA size must be {\"components\": N} or {\"variance\": f}, got " + j.dump());
}

json PcaSize::to_json() const {
  if (components > 0) return {{"components", components}};
  return {{"variance", variance_fraction}};
}

// ---------------------------------------------------------------- Pca

void Pca::fit(const FeatureMatrix& X, PcaSize size) {
  const Eigen::Index n = X.rows(), d = X.cols();
  if (size.components > 0) {
    if (size.components > d)
      throw UsageError("PCA: " + std::to_string(size.components) + " components requested but the data have only " +
                       std::to_string(d) + " dimensions");
  } else if (!(size.variance_fraction > 0 && size.variance_fraction <= 1)) {
    throw UsageError("PCA: give a component count > 0 or a variance fraction in (0, 1]");
  }
  if (n < 2) throw DataError("PCA", "needs at least 2 training rows, got " + std::to_string(n));
  require_finite(X, "PCA");

  const Eigen::MatrixXd Xd = X.cast<double>();
  mean_ = Xd.colwise().mean().transpose();
  const Eigen::MatrixXd Xc = Xd.rowwise() - mean_.transpose();
  // eq. 4.4: sample covariance; eq. 4.5: its eigen-decomposition.
  const Eigen::MatrixXd C = (Xc.adjoint() * Xc) / static_cast<double>(n - 1);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(C);
  if (eig.info() != Eigen::Success) throw DataError("PCA", "eigen-decomposition did not converge");
  // Eigen returns ascending eigenvalues; tiny negative ones are rounding noise.
  Eigen::VectorXd ev = eig.eigenvalues().reverse().cwiseMax(0.0);
  Eigen::MatrixXd V = eig.eigenvectors().rowwise().reverse();
  total_variance_ = ev.sum();

  Eigen::Index k = size.components;
  if (k <= 0) {
    k = d;
    if (total_variance_ > 0) {
      double cum = 0;
      for (Eigen::Index i = 0; i < d; ++i) {
        cum += ev(i);
        // Small tolerance so that a fraction of exactly 1.0 (or 0.9 hit exactly) is reached.
        if (cum >= size.variance_fraction * total_variance_ * (1 - 1e-12)) {
          k = i + 1;
          break;
        }
      }
    } else {
      k = 1;
    }
  }
  components_ = V.leftCols(k).transpose();
  variance_ = ev.head(k);
  for (Eigen::Index i = 0; i < k; ++i) {
    Eigen::Index arg;
    components_.row(i).cwiseAbs().maxCoeff(&arg);
    if (components_(i, arg) < 0) components_.row(i) *= -1.0;
  }
}

FeatureMatrix Pca::transform(const FeatureMatrix& X) const {
  if (!fitted()) throw UsageError("PCA: transform before fit");
  require_cols(X, mean_.size(), "PCA");
  require_finite(X, "PCA");
  const Eigen::MatrixXd Z = (X.cast<double>().rowwise() - mean_.transpose()) * components_.transpose();
  return Z.cast<float>();
}

FeatureMatrix Pca::inverse_transform(const FeatureMatrix& Z) const {
  if (!fitted()) throw UsageError("PCA: inverse_transform before fit");
  require_cols(Z, components_.rows(), "PCA");
  const Eigen::MatrixXd X = (Z.cast<double>() * components_).rowwise() + mean_.transpose();
  return X.cast<float>();
}

std::vector<double> Pca::explained_variance_ratio() const {
  std::vector<double> r;
  for (Eigen::Index i = 0; i < variance_.size(); ++i)
    r.push_back(total_variance_ > 0 ? variance_(i) / total_variance_ : 0.0);
  return r;
}

json Pca::to_json() const {
  json comps = json::array();
  for (Eigen::Index i = 0; i < components_.rows(); ++i) comps.push_back(vec_json(components_.row(i).transpose()));
  return {{"type", "pca"},       {"version", 1},           {"mean", vec_json(mean_)},
          {"components", comps}, {"variance", vec_json(variance_)}, {"total_variance", total_variance_}};
}

Pca Pca::from_json(const json& j) {
  check_header(j, "pca", "PCA");
  Pca p;
  p.mean_ = vec_from(j, "mean", "PCA");
  p.variance_ = vec_from(j, "variance", "PCA");
  p.total_variance_ = j.value("total_variance", 0.0);
  if (!j.contains("components") || !j["components"].is_array()) throw FormatError("PCA", "missing 'components'");
  const auto& c = j["components"];
  const Eigen::Index k = static_cast<Eigen::Index>(c.size()), d = p.mean_.size();
  if (k == 0 || k != p.variance_.size()) throw FormatError("PCA", "component and variance counts disagree");
  p.components_.resize(k, d);
  for (Eigen::Index i = 0; i < k; ++i) {
    if (!c[i].is_array() || static_cast<Eigen::Index>(c[i].size()) != d)
      throw FormatError("PCA", "component " + std::to_string(i) + " does not have " + std::to_string(d) + " values");
    for (Eigen::Index m = 0; m < d; ++m) p.components_(i, m) = c[i][m].get<double>();
  }
  return p;
}

// ---------------------------------------------------------------- Standardizer

void Standardizer::fit(const FeatureMatrix& X) {
  if (X.rows() < 1) throw DataError("standardizer", "needs at least 1 training row");
  require_finite(X, "standardizer");
  const Eigen::MatrixXd Xd = X.cast<double>();
  mean_ = Xd.colwise().mean().transpose();
  scale_.resize(X.cols());
  for (Eigen::Index c = 0; c < X.cols(); ++c) {
    const double var = (Xd.col(c).array() - mean_(c)).square().mean();
    const double sd = std::sqrt(var);
    // A constant column (sd 0, or rounding-level spread) is left unscaled.
    scale_(c) = (sd > 1e-12 * std::max(1.0, std::abs(mean_(c)))) ? sd : 1.0;
  }
}

FeatureMatrix Standardizer::transform(const FeatureMatrix& X) const {
  if (!fitted()) throw UsageError("standardizer: transform before fit");
  require_cols(X, mean_.size(), "standardizer");
  require_finite(X, "standardizer");
  FeatureMatrix out(X.rows(), X.cols());
  for (Eigen::Index r = 0; r < X.rows(); ++r)
    for (Eigen::Index c = 0; c < X.cols(); ++c)
      out(r, c) = static_cast<float>((static_cast<double>(X(r, c)) - mean_(c)) / scale_(c));
  return out;
}

json Standardizer::to_json() const {
  return {{"type", "standardizer"}, {"version", 1}, {"mean", vec_json(mean_)}, {"scale", vec_json(scale_)}};
}

Standardizer Standardizer::from_json(const json& j) {
  check_header(j, "standardizer", "standardizer");
  Standardizer s;
  s.mean_ = vec_from(j, "mean", "standardizer");
  s.scale_ = vec_from(j, "scale", "standardizer");
  if (s.mean_.size() != s.scale_.size() || s.mean_.size() == 0)
    throw FormatError("standardizer", "'mean' and 'scale' must be non-empty and of equal length");
  for (Eigen::Index i = 0; i < s.scale_.size(); ++i)
    if (!(s.scale_(i) > 0)) throw FormatError("standardizer", "scale " + std::to_string(i) + " is not positive");
  return s;
}

// ---------------------------------------------------------------- MinMaxScaler

void MinMaxScaler::fit(const FeatureMatrix& X) {
  if (X.rows() < 1) throw DataError("min-max scaler", "needs at least 1 training row");
  require_finite(X, "min-max scaler");
  const Eigen::MatrixXd Xd = X.cast<double>();
  min_ = Xd.colwise().minCoeff().transpose();
  const Eigen::VectorXd mx = Xd.colwise().maxCoeff().transpose();
  range_ = mx - min_;
  for (Eigen::Index c = 0; c < range_.size(); ++c)
    if (!(range_(c) > 0)) range_(c) = 1.0;
}

FeatureMatrix MinMaxScaler::transform(const FeatureMatrix& X) const {
  if (!fitted()) throw UsageError("min-max scaler: transform before fit");
  require_cols(X, min_.size(), "min-max scaler");
  require_finite(X, "min-max scaler");
  FeatureMatrix out(X.rows(), X.cols());
  for (Eigen::Index r = 0; r < X.rows(); ++r)
    for (Eigen::Index c = 0; c < X.cols(); ++c)
      out(r, c) = static_cast<float>((static_cast<double>(X(r, c)) - min_(c)) / range_(c));
  return out;
}

json MinMaxScaler::to_json() const {
  return {{"type", "minmax"}, {"version", 1}, {"min", vec_json(min_)}, {"range", vec_json(range_)}};
}

MinMaxScaler MinMaxScaler::from_json(const json& j) {
  check_header(j, "minmax", "min-max scaler");
  MinMaxScaler s;
  s.min_ = vec_from(j, "min", "min-max scaler");
  s.range_ = vec_from(j, "range", "min-max scaler");
  if (s.min_.size() != s.range_.size() || s.min_.size() == 0)
    throw FormatError("min-max scaler", "'min' and 'range' must be non-empty and of equal length");
  return s;
}

}  // namespace graspml::features
