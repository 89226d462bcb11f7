#include "graspml/plan/gp_adapter.hpp"

#if GRASPML_PLAN_HAS_GP
#include <algorithm>
#include <cmath>
#include <filesystem>

#include "graspml/util/error.hpp"

namespace graspml::plan {
namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;
}

GpObjectModel::GpObjectModel(gp::ObjectModel model, std::string name) : model_(std::move(model)), name_(std::move(name)) {
  if (!model_.has_stability())
    throw UsageError("object model '" + name_ + "' has no stability GP; plan needs S|G,O (gp fit --outputs ...,stability)");
}

std::shared_ptr<GpObjectModel> GpObjectModel::load(const std::string& path) {
  return std::make_shared<GpObjectModel>(gp::ObjectModel::load(path), std::filesystem::path(path).stem().string());
}

int GpObjectModel::measurement_dim() const { return static_cast<int>(model_.measurement_count()); }
std::vector<std::string> GpObjectModel::measurement_names() const { return model_.measurement_names(); }
Eigen::VectorXd GpObjectModel::measurement_sigma() const { return Eigen::VectorXd::Zero(measurement_dim()); }

Eigen::MatrixXd GpObjectModel::relative_inputs(const Pose& g, const PoseMatrix& poses) const {
  const double angle = model_.theta_in_degrees() ? 1.0 : kDeg;
  Eigen::MatrixXd rel(poses.rows(), 3);
  for (Eigen::Index i = 0; i < poses.rows(); ++i) {
    const double c = std::cos(poses(i, 2) * kDeg), s = std::sin(poses(i, 2) * kDeg);
    const double dx = g[0] - poses(i, 0), dy = g[1] - poses(i, 1);
    rel(i, 0) = c * dx + s * dy;
    rel(i, 1) = -s * dx + c * dy;
    rel(i, 2) = (g[2] - poses(i, 2)) * angle;
  }
  return rel;
}

void GpObjectModel::predict_measurements(const Pose& g, const PoseMatrix& poses, Eigen::MatrixXd& mean,
                                         Eigen::MatrixXd& var) const {
  // One thread: the planner already runs many of these calls in parallel.
  model_.predict(relative_inputs(g, poses), &mean, &var, 1);
}

void GpObjectModel::predict_stability(const Pose& g, const PoseMatrix& poses, Eigen::VectorXd& out) const {
  const double thr = model_.stability_threshold();
  out = model_.predict_stability(relative_inputs(g, poses), 1);
  for (Eigen::Index i = 0; i < out.size(); ++i) out[i] = std::clamp(thr > 0 ? out[i] / thr : (out[i] > 0 ? 1.0 : 0.0), 0.0, 1.0);
}

}  // namespace graspml::plan
#endif
