#pragma once
/// MJCF for the simulated hands. Each hand is built in its grasp frame G
/// (origin at the grasp centre, z = approach direction, x = closing
/// direction) and described by a HandLayout that the protocol driver uses:
/// which actuators close, their force limits, which touch sensors form which
/// taxel matrix, and how MuJoCo joints map to the hand spec's joints.
///
/// Taxels follow layout B of shared/notes/mujoco-notes.md: one collision
/// sphere per taxel (diameter = pitch) inside its own box site with a touch
/// sensor, on a backing geom that does not collide. A site grid on one pad
/// geom gives no pressure image (box-box contact yields only corner points).
#include <array>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

namespace graspml::sim {

/// A finger actuator driven by the guarded close: its position target ramps
/// from `open` towards `closed` at `speed` (units/s), and its force limit is
/// the grasp force (N) times `force_per_newton` (1 for slides; the lever arm
/// in m for hinges, so the limit is a torque).
struct ClosingDof {
  std::string actuator;
  std::string joint;
  double open = 0, closed = 0, speed = 0, force_per_newton = 1;
};

/// A preshape target: actuator held at `target` from the start of the grasp.
struct PresetDof {
  std::string actuator;
  double target = 0;
};

/// A hand-spec joint as offset + sum(coef * qpos[joint]).
struct JointReadout {
  double offset = 0;
  std::vector<std::pair<std::string, double>> terms;
};

struct TaxelMatrix {
  std::string name;  ///< hand-spec sensor name; touch sensors are "t_<name>_<r>_<c>"
  int rows = 0, cols = 0;
};

struct HandLayout {
  std::string body_xml;      ///< children of the <body name="hand"> (palm, fingers, taxels)
  std::string actuator_xml;  ///< finger actuators
  std::string sensor_xml;    ///< touch sensors, in TaxelMatrix order, row-major
  std::string equality_xml;  ///< finger couplings
  std::string contact_xml;   ///< <exclude> pairs (links that cannot touch on the real hand)
  std::vector<TaxelMatrix> sensors;
  std::vector<ClosingDof> closing;
  std::vector<PresetDof> preset;  ///< per strategy: set by build_* from the strategy name
  std::vector<JointReadout> joints;
  double reach = 0;  ///< distance from the grasp centre to the fingertips along +z (m)
  /// Fingertip points in G over the closing path (sim:3f; empty for pjg).
  std::vector<std::array<double, 3>> tips;
};

/// sim:pjg. `hand` = the "hand" object of configs/sim/pjg.json.
HandLayout build_pjg(const nlohmann::json& hand, const std::string& strategy, int condim);
/// sim:3f. `hand` = the "hand" object of configs/sim/3f.json.
HandLayout build_3f(const nlohmann::json& hand, const std::string& strategy, int condim);

}  // namespace graspml::sim
