#pragma once
/// Objects for the simulated hands (configs/sim/objects.json): primitive
/// shapes and composite "natural" objects (bottle, sauce bottle) made of
/// several geoms, at a scale (the thesis's objects were grasped at several
/// sizes), with a default mass and friction.
#include <string>
#include <vector>

namespace graspml::sim {

struct ObjectGeom {
  std::string type;          ///< box, cylinder, sphere, capsule (MuJoCo geom types)
  std::vector<double> size;  ///< MuJoCo sizes in m, already scaled
  double pos[3] = {0, 0, 0}; ///< in the object frame (bottom on z = 0), already scaled
};

struct ObjectSpec {
  std::string name;          ///< e.g. "bottle"
  std::string object_class;  ///< shape class, e.g. "cylinder"
  double scale = 1.0;
  double mass = 0.3;         ///< kg (default when not randomised)
  double friction = 0.8;     ///< sliding friction coefficient
  std::vector<ObjectGeom> geoms;
  double height = 0;         ///< top of the object above the table (m)
  double half_width = 0;     ///< largest horizontal distance of the surface from the axis (m)
  double grasp_height = 0;   ///< height of the nominal side-grasp centre (m)

  /// MJCF geoms for the object's body, friction and condim filled in.
  std::string mjcf_geoms(int condim) const;

  /// Loads `name` from configs/sim/objects.json at `scale` (> 0). UsageError
  /// with a did-you-mean for unknown names or a bad scale.
  static ObjectSpec load(const std::string& name, double scale = 1.0);
  static std::vector<std::string> known();
};

}  // namespace graspml::sim
