// plan's world on the simulated hands (lib/graspml/sim/plan_world): the grasp
// the planner chooses is the grid grasp at the relative pose, T* is the end-of-
// closing joint vector in the model's channel order, the outcome is the lift
// test's label, and placing the object elsewhere changes nothing physical.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>

#include "graspml/sim/plan_world.hpp"
#include "graspml/sim/sim_driver.hpp"
#include "graspml/util/error.hpp"

using namespace graspml;

namespace {

struct ConfigDir {
  ConfigDir() { setenv("GRASPML_CONFIG_DIR", GRASPML_SOURCE_DIR "/configs", 1); }
} config_dir_once;

constexpr double kDeg = 3.14159265358979323846 / 180.0;

sim::SimOptions grid3f() {
  sim::SimOptions o;
  o.hand = "3f";
  o.object = "cylinder";
  o.strategy = "grid";
  o.grid = {3, 2, 5};
  o.seed = 7;
  o.sets = {"protocol.rotate_axes=[]"};  // labels from lift and hold only: faster
  return o;
}

sim::SimWorldOptions world_options(const plan::Pose& truth, std::vector<std::string> channels) {
  sim::SimWorldOptions w;
  w.sim = grid3f();
  w.true_pose = truth;
  w.channels = std::move(channels);
  return w;
}

}  // namespace

TEST(SimGridParams, EqualsTheRecordedGridAtEveryGridPoint) {
  sim::SimDriver d(grid3f());
  for (std::size_t i = 0; i < 30; ++i) {
    const sim::TrialParams s = d.sample(i);
    const auto& g = s.info["grid"];
    const sim::TrialParams p = d.grid_params(g["x"].get<double>(), g["z"].get<double>(), g["theta_deg"].get<double>());
    EXPECT_DOUBLE_EQ(p.force, s.force) << i;
    EXPECT_DOUBLE_EQ(p.mass, s.mass) << i;
    EXPECT_DOUBLE_EQ(p.friction, s.friction) << i;
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(p.grasp_pos[k], s.grasp_pos[k], 1e-15) << i;
    for (int k = 0; k < 9; ++k) EXPECT_NEAR(p.grasp_rot[k], s.grasp_rot[k], 1e-15) << i;
  }
}

TEST(SimGridParams, NeedsTheGridStrategy) {
  sim::SimOptions o = grid3f();
  o.strategy = "side";
  o.n = 1;
  sim::SimDriver d(o);
  EXPECT_THROW(d.grid_params(0, 0, 0), UsageError);
}

TEST(SimWorld, RelativePoseIsTheGpAdaptersTransform) {
  sim::SimWorld w(world_options({0.02, -0.01, 30}, {"j0_rotation"}));
  // Hand-computed: object at (0.02, -0.01) turned 30°, hand at (0.03, 0.0) turned 50°.
  const plan::Pose r = w.relative_pose({0.03, 0.0, 50});
  const double c = std::cos(30 * kDeg), s = std::sin(30 * kDeg);
  EXPECT_NEAR(r[0], c * 0.01 + s * 0.01, 1e-15);
  EXPECT_NEAR(r[1], -s * 0.01 + c * 0.01, 1e-15);
  EXPECT_NEAR(r[2], 20, 1e-12);
  // The object's own pose is the relative origin.
  EXPECT_NEAR(w.relative_pose({0.02, -0.01, 30}).norm(), 0, 1e-15);
}

TEST(SimWorld, UnknownChannelIsAUsageErrorNamingTheJoints) {
  try {
    sim::SimWorld w(world_options({0, 0, 0}, {"j0_rotation", "opening"}));
    FAIL() << "expected UsageError";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("'opening'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("j2_f1_distal"), std::string::npos) << e.what();
  }
}

TEST(SimWorld, ExecutesTheGridGraspAtTheRelativePoseWhereverTheObjectStands) {
  // Channels in a different order than the hand spec: the world must map names.
  const std::vector<std::string> ch = {"j2_f1_distal", "j0_rotation", "j1_f1_proximal"};
  const plan::Pose truth(0.04, -0.03, 25);
  sim::SimWorld moved(world_options(truth, ch));
  sim::SimWorld origin(world_options(plan::Pose::Zero(), ch));
  const plan::Pose rel(0.0, 0.0, 10);  // centred top grasp: holds the cylinder
  // The same relative pose, expressed in the frame of the moved object.
  const double c = std::cos(truth[2] * kDeg), s = std::sin(truth[2] * kDeg);
  const plan::Pose g(truth[0] + c * rel[0] - s * rel[1], truth[1] + s * rel[0] + c * rel[1], truth[2] + rel[2]);
  const plan::GraspOutcome a = moved.execute(g);
  const plan::GraspOutcome b = origin.execute(rel);
  ASSERT_EQ(a.measurement.size(), 3);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(a.measurement[k], b.measurement[k], 1e-5) << k;
  EXPECT_EQ(a.stable, b.stable);
  EXPECT_NEAR(a.quality, b.quality, 1e-4);

  // Against the driver itself: the last recorded joint sample, by name.
  sim::SimDriver d(grid3f());
  const sim::TrialOutcome t = d.run(0, d.grid_params(rel[0], rel[1], rel[2]));
  ASSERT_EQ(t.result.status, hw::GraspStatus::Recorded) << t.result.error;
  const auto& seq = t.result.sequence;
  const auto last = seq.joint_vector(d.hand().joints.size(), seq.length() - 1);
  EXPECT_FLOAT_EQ(static_cast<float>(b.measurement[0]), last[2]);
  EXPECT_FLOAT_EQ(static_cast<float>(b.measurement[1]), last[0]);
  EXPECT_FLOAT_EQ(static_cast<float>(b.measurement[2]), last[1]);
  EXPECT_EQ(b.stable, seq.label == data::Label::Stable);
  EXPECT_TRUE(b.stable) << "a centred top grasp on the cylinder should hold (quality " << b.quality << ")";
  // The grasp just executed is probed from its outcome, without simulating again.
  EXPECT_EQ(origin.probe_stable(rel), b.stable);
}

TEST(SimWorld, GraspBesideTheObjectFailsAndClosesFurther) {
  const std::vector<std::string> ch = {"j1_f1_proximal"};
  sim::SimWorld w(world_options({0.0, 0.0, 0}, ch));
  const plan::GraspOutcome on = w.execute({0.0, 0.0, 0});
  const plan::GraspOutcome off = w.execute({0.2, 0.2, 0});  // 28 cm away: closes on nothing
  EXPECT_TRUE(on.stable);
  EXPECT_FALSE(off.stable);
  EXPECT_EQ(off.quality, 0.0);
  EXPECT_NE(on.measurement[0], off.measurement[0]);
  // probe_stable of a new grasp simulates it on a copy and leaves execute's count alone.
  EXPECT_EQ(w.probe_stable({0.2, 0.2, 0}), false);
  EXPECT_EQ(w.executed(), 2u);
}
