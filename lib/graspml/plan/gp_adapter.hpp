#pragma once
/// The GP object models of thesis 5.3.2 (lib/graspml/gp, .gpm files) seen
/// through the planner's ObjectModel interface. Available when the build has
/// the gp module (GRASPML_PLAN_HAS_GP).
///
/// The GP inputs are the hand pose relative to the object, (x, z, θ) in the
/// object frame: for grasp G = (x, y, θ) and object O = (x0, y0, θ0),
///   u = cos θ0 (x − x0) + sin θ0 (y − y0),  v = −sin θ0 (x − x0) + cos θ0 (y − y0),
///   φ = θ − θ0 (converted to radians unless the model was fitted in degrees).
/// The planner's θ is in degrees throughout.
///
/// Measurements: the GP predictive mean and variance per channel; the GP
/// variance already contains the fitted noise, so measurement_sigma() is 0 and
/// the likelihood variance is the GP's alone.
/// Stability: the thesis counts a grasp quality above 0.1 as fully stable; the
/// stability GP predicts that quality q, and P(S|G,O) = clamp(q / threshold, 0, 1)
/// with the model's stability_threshold() (mean only, as the thesis's 3 M
/// stability evaluations per experiment require).
#if GRASPML_PLAN_HAS_GP
#include <memory>

#include "graspml/gp/object_model.hpp"
#include "graspml/plan/object_model.hpp"

namespace graspml::plan {

class GpObjectModel final : public ObjectModel {
 public:
  /// UsageError if the model has no stability GP.
  GpObjectModel(gp::ObjectModel model, std::string name);
  /// Load a .gpm file (errors as gp::ObjectModel::load).
  static std::shared_ptr<GpObjectModel> load(const std::string& path);

  std::string name() const override { return name_; }
  int measurement_dim() const override;
  std::vector<std::string> measurement_names() const override;
  Eigen::VectorXd measurement_sigma() const override;
  void predict_measurements(const Pose& g, const PoseMatrix& poses, Eigen::MatrixXd& mean,
                            Eigen::MatrixXd& var) const override;
  void predict_stability(const Pose& g, const PoseMatrix& poses, Eigen::VectorXd& out) const override;

  /// The GP inputs for grasp g at each object pose (the transform above).
  Eigen::MatrixXd relative_inputs(const Pose& g, const PoseMatrix& poses) const;
  const gp::ObjectModel& gp_model() const { return model_; }

 private:
  gp::ObjectModel model_;
  std::string name_;
};

}  // namespace graspml::plan
#endif
