#include "graspml/plan/analytic2d.hpp"

#include <cmath>

#include "graspml/util/error.hpp"

namespace graspml::plan {
namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;

double positive(const nlohmann::json& j, const char* key, double fallback, const std::string& where) {
  if (!j.contains(key)) return fallback;
  if (!j[key].is_number() || !(j[key].get<double>() > 0.0))
    throw UsageError(where + ": '" + key + "' must be a positive number");
  return j[key].get<double>();
}

// Object-frame offset (u along the long side, v across it) of the gripper
// centre, and the wrapped relative angle φ in degrees.
struct Relative {
  double u, v, phi;
};
inline Relative relative(const Pose& g, const double* o) {
  const double c = std::cos(o[2] * kDeg), s = std::sin(o[2] * kDeg);
  const double dx = g[0] - o[0], dy = g[1] - o[1];
  return {c * dx + s * dy, -s * dx + c * dy, wrap_half_turn_deg(g[2] - o[2])};
}
}  // namespace

double wrap_half_turn_deg(double deg) {
  double r = std::fmod(deg + 90.0, 180.0);
  if (r < 0) r += 180.0;
  return r - 90.0;
}

Analytic2dParams Analytic2dParams::from_json(const std::string& name, const nlohmann::json& j,
                                             const std::string& where) {
  Analytic2dParams p;
  p.name = name;
  if (!j.is_object()) throw UsageError(where + ": object '" + name + "' must be a JSON object");
  p.length = positive(j, "length", p.length, where);
  p.width = positive(j, "width", p.width, where);
  p.finger_width = positive(j, "finger_width", p.finger_width, where);
  p.measurement_sigma = positive(j, "measurement_sigma", p.measurement_sigma, where);
  if (j.contains("stability_sigma")) {
    const auto& s = j["stability_sigma"];
    if (!s.is_array() || s.size() != 3)
      throw UsageError(where + ": 'stability_sigma' of '" + name + "' must be an array of 3 positive numbers");
    for (int k = 0; k < 3; ++k) {
      if (!s[k].is_number() || !(s[k].get<double>() > 0))
        throw UsageError(where + ": 'stability_sigma' of '" + name + "' must be an array of 3 positive numbers");
      p.stability_sigma[k] = s[k].get<double>();
    }
  }
  return p;
}

Analytic2dModel::Analytic2dModel(Analytic2dParams p) : p_(std::move(p)) {}

Eigen::VectorXd Analytic2dModel::measurement_sigma() const {
  return Eigen::VectorXd::Constant(2, p_.measurement_sigma);
}

Eigen::Vector2d Analytic2dModel::measure(const Pose& g, const Pose& o) const {
  const Relative r = relative(g, o.data());
  // Finger 1 sits on the +closing-axis side; when the gripper is turned by more
  // than a quarter turn relative to the object it faces the other long side.
  const double sgn = std::cos((g[2] - o[2]) * kDeg) >= 0.0 ? 1.0 : -1.0;
  const double c = std::max(std::cos(r.phi * kDeg), kMinCos);
  const double tilt = 0.5 * p_.finger_width * std::abs(std::sin(r.phi * kDeg));
  return {(0.5 * p_.width - sgn * r.v + tilt) / c, (0.5 * p_.width + sgn * r.v + tilt) / c};
}

double Analytic2dModel::stability(const Pose& g, const Pose& o) const {
  const Relative r = relative(g, o.data());
  const auto& s = p_.stability_sigma;
  const double q = r.u * r.u / (s[0] * s[0]) + r.v * r.v / (s[1] * s[1]) + r.phi * r.phi / (s[2] * s[2]);
  return std::exp(-0.5 * q);
}

void Analytic2dModel::predict_measurements(const Pose& g, const PoseMatrix& poses, Eigen::MatrixXd& mean,
                                           Eigen::MatrixXd& var) const {
  const Eigen::Index n = poses.rows();
  mean.resize(n, 2);
  var.setZero(n, 2);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Pose o = poses.row(i).transpose();
    mean.row(i) = measure(g, o).transpose();
  }
}

void Analytic2dModel::predict_stability(const Pose& g, const PoseMatrix& poses, Eigen::VectorXd& out) const {
  const Eigen::Index n = poses.rows();
  out.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) out[i] = stability(g, poses.row(i).transpose());
}

Eigen::VectorXd measurement_log_likelihood(const Eigen::VectorXd& observed, const Eigen::MatrixXd& mean,
                                           const Eigen::MatrixXd& var, const Eigen::VectorXd& sigma) {
  const Eigen::Index n = mean.rows(), m = mean.cols();
  Eigen::VectorXd ll = Eigen::VectorXd::Zero(n);
  constexpr double kLog2Pi = 1.8378770664093454836;
  for (Eigen::Index k = 0; k < m; ++k) {
    const double s2 = sigma[k] * sigma[k];
    for (Eigen::Index i = 0; i < n; ++i) {
      const double v = s2 + var(i, k);
      const double e = observed[k] - mean(i, k);
      ll[i] += -0.5 * (e * e / v + std::log(v) + kLog2Pi);
    }
  }
  return ll;
}

}  // namespace graspml::plan
