#pragma once
/// The analytic 2-D model of thesis 5.3.1 (Fig. 5.3): a parallel-jaw gripper
/// with fingers of width l grasping a rectangle of side lengths L × W (6 × 2 in
/// the thesis) lying on a plane. Grasp G = gripper centre and angle (x, y, θ),
/// object O = object centre and angle (x0, y0, θ0); θ = θ0 means the gripper
/// closes perpendicular to the long side. Both fingers close independently
/// until they touch the object; the measurements T are the distances d1, d2
/// from the gripper centre to the two contacts.
///
/// Geometry, in the object frame (long axis = u, short axis = v), with the
/// relative angle φ = θ − θ0 wrapped to [−90°, 90°) (gripper and rectangle are
/// both symmetric under a half turn) and the gripper centre at (u, v):
///     d1 = (W/2 − v + (l/2)|sin φ|) / cos φ
///     d2 = (W/2 + v + (l/2)|sin φ|) / cos φ
/// (when |θ − θ0| > 90° the fingers face the opposite sides and d1, d2 swap);
/// the first contact of a tilted finger pad is its corner nearest the side,
/// hence the (l/2)|sin φ| term; |sin φ| makes φ and −φ indistinguishable,
/// which is the orientation ambiguity of Fig. 5.5(b). As in the thesis, the
/// contacts with the short sides and corners are not considered (the long sides
/// are treated as lines), and cos φ is floored at kMinCos so that near-90°
/// grasps stay finite.
///
/// Stability is factorised per axis (thesis: P(S|G,O) = P(S|x,x0) P(S|y,y0)
/// P(S|θ,θ0), Fig. 5.4(b)-(d)), each factor a Gaussian bump of peak 1 in the
/// object-frame offset: exp(−u²/2s_u²) exp(−v²/2s_v²) exp(−φ²/2s_θ²). The
/// thesis draws these likelihoods by hand without giving numbers; the widths
/// are configuration (configs/plan.json "objects").
#include <nlohmann/json.hpp>

#include "graspml/plan/object_model.hpp"

namespace graspml::plan {

struct Analytic2dParams {
  std::string name = "rect6x2";
  double length = 6.0;              ///< L, long side
  double width = 2.0;               ///< W, short side
  double finger_width = 1.0;        ///< l
  double measurement_sigma = 0.05;  ///< σ of d1, d2 (Fig. 5.4(a))
  Eigen::Vector3d stability_sigma{0.3, 0.1, 2.0};  ///< s_u, s_v, s_θ (Fig. 5.4(b)-(d))

  /// From a configs/plan.json "objects" entry; UsageError naming `where` and the
  /// key for a missing or non-positive value.
  static Analytic2dParams from_json(const std::string& name, const nlohmann::json& j, const std::string& where);
};

class Analytic2dModel final : public ObjectModel {
 public:
  static constexpr double kMinCos = 0.2;
  explicit Analytic2dModel(Analytic2dParams p);

  std::string name() const override { return p_.name; }
  int measurement_dim() const override { return 2; }
  std::vector<std::string> measurement_names() const override { return {"d1", "d2"}; }
  Eigen::VectorXd measurement_sigma() const override;
  void predict_measurements(const Pose& g, const PoseMatrix& poses, Eigen::MatrixXd& mean,
                            Eigen::MatrixXd& var) const override;
  void predict_stability(const Pose& g, const PoseMatrix& poses, Eigen::VectorXd& out) const override;

  /// d1, d2 for one grasp and one pose (the formula above).
  Eigen::Vector2d measure(const Pose& g, const Pose& o) const;
  /// P(S|G,O) for one grasp and one pose.
  double stability(const Pose& g, const Pose& o) const;
  const Analytic2dParams& params() const { return p_; }

 private:
  Analytic2dParams p_;
};

/// Wrap an angle in degrees to [−90, 90): grasps and objects of 5.3.1 are
/// symmetric under a half turn.
double wrap_half_turn_deg(double deg);

}  // namespace graspml::plan
