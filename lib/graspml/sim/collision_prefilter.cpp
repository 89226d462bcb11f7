#include "graspml/sim/collision_prefilter.hpp"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <mutex>

namespace graspml::sim {

namespace {

// Slack on top of the margin. MPR stops at a tolerance of ~1e-6 m; a pair
// 0.1 mm apart is far outside anything it could report as touching.
constexpr double kSlack = 1e-4;

std::mutex table_mutex;
mjfCollision mujoco_sphere_cylinder = nullptr;  // MuJoCo's own entry, kept to call and to restore

int prefiltered_sphere_cylinder(const mjModel* m, const mjData* d, mjContact* con, int g1, int g2, mjtNum margin) {
  // mj_collideGeoms orders a pair by geom type (sphere before cylinder); be
  // safe if a caller does not.
  int s = g1, c = g2;
  if (m->geom_type[s] != mjGEOM_SPHERE) std::swap(s, c);
  if (m->geom_type[s] == mjGEOM_SPHERE && m->geom_type[c] == mjGEOM_CYLINDER &&
      sphere_cylinder_separated(d->geom_xpos + 3 * s, m->geom_size[3 * s], d->geom_xpos + 3 * c, d->geom_xmat + 9 * c,
                                m->geom_size[3 * c], m->geom_size[3 * c + 1], margin))
    return 0;
  return mujoco_sphere_cylinder(m, d, con, g1, g2, margin);
}

}  // namespace

bool sphere_cylinder_separated(const double c[3], double r, const double p[3], const double R[9], double radius,
                               double half_height, double margin) {
  const double v[3] = {c[0] - p[0], c[1] - p[1], c[2] - p[2]};
  // The sphere centre in the cylinder's frame (R's columns are its axes).
  const double x = R[0] * v[0] + R[3] * v[1] + R[6] * v[2];
  const double y = R[1] * v[0] + R[4] * v[1] + R[7] * v[2];
  const double z = R[2] * v[0] + R[5] * v[1] + R[8] * v[2];
  // Distance from the centre to the solid cylinder (0 inside).
  const double radial = std::max(std::hypot(x, y) - radius, 0.0);
  const double axial = std::max(std::abs(z) - half_height, 0.0);
  return std::hypot(radial, axial) > r + margin + kSlack;
}

void set_collision_prefilter(bool enabled) {
  std::lock_guard<std::mutex> lock(table_mutex);
  if (!mujoco_sphere_cylinder) mujoco_sphere_cylinder = mjCOLLISIONFUNC[mjGEOM_SPHERE][mjGEOM_CYLINDER];
  mjCOLLISIONFUNC[mjGEOM_SPHERE][mjGEOM_CYLINDER] = enabled ? prefiltered_sphere_cylinder : mujoco_sphere_cylinder;
}

bool collision_prefilter_enabled() {
  std::lock_guard<std::mutex> lock(table_mutex);
  return mjCOLLISIONFUNC[mjGEOM_SPHERE][mjGEOM_CYLINDER] == prefiltered_sphere_cylinder;
}

}  // namespace graspml::sim
