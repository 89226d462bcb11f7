#pragma once
/// The planner's view of an object model (thesis 5.2): the two models the
/// framework needs, T|G,O (measurements) and S|G,O (stability), queried for one
/// grasp G and a batch of object poses O at once, because the planner's inner
/// loops marginalise over 1000 pose particles (eqs. 5.2-5.3).
///
/// Poses and grasps are 3-vectors (x, y, θ) in the thesis's planar setting
/// (5.3: translation on the table plane and rotation about its normal; the
/// data-driven models of 5.3.2 name the plane axes x, z). θ is in degrees.
#include <Eigen/Core>
#include <string>
#include <vector>

namespace graspml::plan {

/// n × 3 object poses, one per row: (x, y, θ°).
using PoseMatrix = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
/// A grasp (end-effector pose) or a single object pose: (x, y, θ°).
using Pose = Eigen::Vector3d;

class ObjectModel {
 public:
  virtual ~ObjectModel() = default;

  /// Name shown in reports (e.g. "rect6x2").
  virtual std::string name() const = 0;
  /// Number m of measurement channels of T (e.g. 2 finger distances d1, d2).
  virtual int measurement_dim() const = 0;
  /// Names of the m channels, for CSV headers and printing.
  virtual std::vector<std::string> measurement_names() const = 0;
  /// Standard deviation of the additive Gaussian measurement noise per channel
  /// (Fig. 5.4(a): P(T|T*) is Gaussian around the true measurement).
  virtual Eigen::VectorXd measurement_sigma() const = 0;

  /// Predicted measurements for grasp `g` at each pose row of `poses`:
  /// `mean` and `var` become n × m; `var` is the model's own predictive
  /// variance (0 for a noiseless simulation, the GP variance for 5.3.2), to be
  /// added to measurement_sigma()² in the likelihood. Thread-safe (const).
  virtual void predict_measurements(const Pose& g, const PoseMatrix& poses, Eigen::MatrixXd& mean,
                                    Eigen::MatrixXd& var) const = 0;
  /// P(S|G=g, O=poses_i) in [0, 1] for each row; `out` becomes n. Thread-safe.
  virtual void predict_stability(const Pose& g, const PoseMatrix& poses, Eigen::VectorXd& out) const = 0;
};

/// log P(T* | T_i) for each row i: the Gaussian measurement likelihood of
/// Fig. 5.4(a), with variance sigma² + var_i per channel, summed over the m
/// channels. `mean`, `var` are n × m as returned by predict_measurements.
Eigen::VectorXd measurement_log_likelihood(const Eigen::VectorXd& observed, const Eigen::MatrixXd& mean,
                                           const Eigen::MatrixXd& var, const Eigen::VectorXd& sigma);

}  // namespace graspml::plan
