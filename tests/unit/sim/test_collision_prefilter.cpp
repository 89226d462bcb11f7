// The sphere–cylinder prefilter in front of MuJoCo's convex collider
// (lib/graspml/sim/collision_prefilter.hpp) must never drop a pair that
// MuJoCo's own function gives a contact for.
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <cmath>
#include <memory>

#include "graspml/sim/collision_prefilter.hpp"
#include "graspml/sim/mjcf_compile.hpp"
#include "graspml/util/rng.hpp"

using namespace graspml;

namespace {

const double kIdentity[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};

}  // namespace

TEST(SimPrefilter, HandComputedDistances) {
  const double p[3] = {0, 0, 0};
  // Cylinder radius 0.03, half height 0.05; sphere radius 0.002; the slack is 0.1 mm.
  auto sep = [&](double x, double y, double z, double margin = 0) {
    const double c[3] = {x, y, z};
    return sim::sphere_cylinder_separated(c, 0.002, p, kIdentity, 0.03, 0.05, margin);
  };
  EXPECT_FALSE(sep(0, 0, 0));          // inside
  EXPECT_FALSE(sep(0.0315, 0, 0));     // penetrating the side by 0.5 mm
  EXPECT_FALSE(sep(0.0320, 0, 0));     // touching the side
  EXPECT_FALSE(sep(0.03205, 0, 0));    // 0.05 mm off: within the slack
  EXPECT_TRUE(sep(0.0322, 0, 0));      // 0.2 mm off the side
  EXPECT_FALSE(sep(0.0322, 0, 0, 0.001));  // ... but inside a 1 mm margin
  EXPECT_TRUE(sep(0, 0.0, 0.0523));    // 0.3 mm above the top face
  EXPECT_FALSE(sep(0.0, 0.029, 0.0519));  // over the top face, touching it
  // Off the rim: radial 0.002, axial 0.002 beyond it: 2.83 mm > 2.1 mm.
  EXPECT_TRUE(sep(0.021213 + 0.0014142, 0.021213 + 0.0014142, 0.052));
  // A cylinder turned 90 deg about x has its axis along -y: a point 45 mm
  // along y, 20 mm up is beside the axis, within the radius, and 45 mm along
  // it: inside when the half height is 50 mm, 3 mm off the end face at 40 mm.
  // Unturned, the same point is 15 mm off the curved side.
  const double Rx[9] = {1, 0, 0, 0, 0, -1, 0, 1, 0};
  const double c[3] = {0.0, 0.045, 0.02};
  EXPECT_FALSE(sim::sphere_cylinder_separated(c, 0.002, p, Rx, 0.03, 0.05, 0));
  EXPECT_TRUE(sim::sphere_cylinder_separated(c, 0.002, p, Rx, 0.03, 0.04, 0));
  EXPECT_TRUE(sim::sphere_cylinder_separated(c, 0.002, p, kIdentity, 0.03, 0.05, 0));
}

// Random poses of a taxel-sized sphere around a cylinder, each tested with
// MuJoCo's own sphere–cylinder function: where the prefilter says
// "separated", MuJoCo must find no contact. Many of the poses lie within the
// pair's bounding spheres (which is where the mid phase passes them on) and
// many touch, so neither side of the check is vacuous.
TEST(SimPrefilter, NeverDropsAContactMujocoFinds) {
  sim::set_collision_prefilter(false);  // the table's entry is then MuJoCo's own
  const mjfCollision mujoco = mjCOLLISIONFUNC[mjGEOM_SPHERE][mjGEOM_CYLINDER];
  std::unique_ptr<mjModel, void (*)(mjModel*)> m(
      sim::compile_mjcf("<mujoco><worldbody>"
                        "<body><freejoint/><geom type=\"sphere\" size=\"0.0017\"/></body>"
                        "<body><freejoint/><geom type=\"cylinder\" size=\"0.03 0.05\"/></body>"
                        "</worldbody></mujoco>"),
      mj_deleteModel);
  std::unique_ptr<mjData, void (*)(mjData*)> d(mj_makeData(m.get()), mj_deleteData);
  ASSERT_EQ(m->geom_type[0], mjGEOM_SPHERE);
  ASSERT_EQ(m->geom_type[1], mjGEOM_CYLINDER);
  util::Rng rng = util::Rng::stream(11, 0);
  int separated = 0, separated_in_bounds = 0, touching = 0, missed = 0;
  for (int i = 0; i < 20000; ++i) {
    double* q = d->qpos;
    // Sphere near the cylinder's surface (within ~5 mm of its bounding box).
    q[0] = rng.uniform(-0.036, 0.036), q[1] = rng.uniform(-0.036, 0.036), q[2] = rng.uniform(-0.056, 0.056);
    q[3] = 1, q[4] = q[5] = q[6] = 0;
    double quat[4] = {rng.normal(), rng.normal(), rng.normal(), rng.normal()};
    mju_normalize4(quat);
    q[7] = rng.uniform(-0.002, 0.002), q[8] = rng.uniform(-0.002, 0.002), q[9] = rng.uniform(-0.002, 0.002);
    for (int k = 0; k < 4; ++k) q[10 + k] = quat[k];
    mj_kinematics(m.get(), d.get());
    const double margin = i % 4 == 0 ? 0.001 : 0.0;
    mjContact con[mjMAXCONPAIR];
    const int n = mujoco(m.get(), d.get(), con, 0, 1, margin);
    const bool sep = sim::sphere_cylinder_separated(d->geom_xpos, m->geom_size[0], d->geom_xpos + 3, d->geom_xmat + 9,
                                                    m->geom_size[3], m->geom_size[4], margin);
    touching += n > 0;
    if (sep) {
      ++separated;
      separated_in_bounds += mju_dist3(d->geom_xpos, d->geom_xpos + 3) < m->geom_rbound[0] + m->geom_rbound[1] + margin;
      missed += n > 0;
    }
  }
  sim::set_collision_prefilter(true);
  EXPECT_EQ(missed, 0) << "the prefilter dropped pairs that MuJoCo gives a contact for";
  EXPECT_GT(separated_in_bounds, 1000) << "too few separated poses within the bounding spheres";
  EXPECT_GT(touching, 1000) << "too few touching poses";
  EXPECT_GT(separated, 1000);
}

// With the prefilter installed, the table holds it, and MuJoCo's collision
// driver therefore goes through it.
TEST(SimPrefilter, InstalledAndRemovable) {
  sim::set_collision_prefilter(false);
  const mjfCollision mujoco = mjCOLLISIONFUNC[mjGEOM_SPHERE][mjGEOM_CYLINDER];
  sim::set_collision_prefilter(true);
  EXPECT_NE(mjCOLLISIONFUNC[mjGEOM_SPHERE][mjGEOM_CYLINDER], mujoco);
  EXPECT_TRUE(sim::collision_prefilter_enabled());
  sim::set_collision_prefilter(true);  // idempotent: MuJoCo's entry is not lost
  sim::set_collision_prefilter(false);
  EXPECT_EQ(mjCOLLISIONFUNC[mjGEOM_SPHERE][mjGEOM_CYLINDER], mujoco);
  sim::set_collision_prefilter(true);
}
