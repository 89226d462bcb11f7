// Physical sanity and determinism of the simulated parallel-jaw hand
// (issue 3 "Done when"), plus parameter validation.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "graspml/sim/collision_prefilter.hpp"
#include "graspml/sim/sim_driver.hpp"
#include "graspml/util/error.hpp"

using namespace graspml;

namespace {

struct ConfigDir {
  ConfigDir() { setenv("GRASPML_CONFIG_DIR", GRASPML_SOURCE_DIR "/configs", 1); }
} config_dir_once;

/// Options for `hand` grasping `object` by `strategy`, with --set overrides.
sim::SimOptions trial_options(const std::string& hand, const std::string& object, const std::string& strategy,
                              std::uint64_t seed, std::vector<std::string> sets = {}) {
  sim::SimOptions o;
  o.hand = hand;
  o.object = object;
  o.strategy = strategy;
  o.seed = seed;
  o.sets = std::move(sets);
  return o;
}

sim::SimOptions box_options() {
  sim::SimOptions o = trial_options("pjg", "box", "side", 3);
  o.n = 4;
  return o;
}

/// A side grasp with no pose noise: approach along +x, closing along y, the
/// pad's columns vertical; the grasp centre `back` metres behind the box's
/// centre along the approach axis.
sim::TrialParams centred(const sim::SimDriver& d, double force, double mass, double friction, double back = 0) {
  sim::TrialParams p;
  p.force = force;
  p.mass = mass;
  p.friction = friction;
  p.grasp_pos = {-back, 0, d.object().grasp_height};
  p.grasp_rot = {0, 0, 1, 1, 0, 0, 0, 1, 0};  // columns x_G = (0,1,0), y_G = (0,0,1), z_G = (1,0,0)
  return p;
}

double pad_sum(const sim::TrialOutcome& o, std::size_t s) {
  double t = 0;
  for (double v : o.force_image[s]) t += v;
  return t;
}

}  // namespace

sim::SimOptions no_rotation(sim::SimOptions o) {
  o.sets.push_back("protocol.rotate_axes=[]");  // labels from lift and hold only: faster
  return o;
}

TEST(SimPjg, ForceBelowSlipThresholdIsUnstable) {
  sim::SimDriver d(no_rotation(box_options()));
  // m g / (2 mu) = 0.6 * 9.81 / (2 * 0.4) = 7.4 N; grip with 2 N.
  auto o = d.run(0, centred(d, 2.0, 0.6, 0.4));
  ASSERT_EQ(o.result.status, hw::GraspStatus::Recorded) << o.result.error;
  EXPECT_EQ(o.result.sequence.label, data::Label::Unstable);
  EXPECT_FALSE(o.lifted);
  EXPECT_LT(o.result.sequence.extra["quality"].get<double>(), 0.5);
}

TEST(SimPjg, FirmCentredGraspOnLightBoxIsStableAndPressesWithTheForce) {
  sim::SimDriver d(box_options());
  const double F = 10.0;
  auto o = d.run(1, centred(d, F, 0.1, 0.9));
  ASSERT_EQ(o.result.status, hw::GraspStatus::Recorded) << o.result.error;
  EXPECT_EQ(o.result.sequence.label, data::Label::Stable) << o.result.sequence.extra.dump();
  EXPECT_TRUE(o.lifted);
  EXPECT_GT(o.quality, 0.5);
  // Each pad pressed flat against a box face: the taxel forces add up to the
  // grip force (the coupled fingers each push with F).
  for (std::size_t s = 0; s < 2; ++s) EXPECT_NEAR(pad_sum(o, s), F, 0.1 * F) << "pad " << s;
  // The recorded stream: starts before contact (all zero), ends closed.
  const auto& seq = o.result.sequence;
  const auto& hand = d.hand();
  ASSERT_GT(seq.length(), 5u);
  EXPECT_EQ(seq.frame(hand, 0, 0).sum(), 0.f);
  EXPECT_GT(seq.frame(hand, 0, seq.length() - 1).sum(), 0.f);
  EXPECT_NEAR(seq.joint_vector(1, seq.length() - 1)[0], 0.05, 0.004);  // the box is 5 cm wide
  // 100 Hz; the last sample is taken when closing ends, at most one period later.
  for (std::size_t t = 1; t + 1 < seq.length(); ++t) EXPECT_NEAR(seq.time[t] - seq.time[t - 1], 0.01, 1e-9);
  EXPECT_GT(seq.time.back() - seq.time[seq.length() - 2], 0.0);
  EXPECT_LE(seq.time.back() - seq.time[seq.length() - 2], 0.01 + 1e-9);
}

TEST(SimPjg, TaxelsOffTheObjectReadZero) {
  sim::SimDriver d(no_rotation(box_options()));
  // Grasp centre 30 mm behind the box centre: the fingertip half of each pad
  // lies on the box (x > -25 mm), the rows nearer the palm overhang it.
  auto o = d.run(2, centred(d, 8.0, 0.2, 0.8, 0.03));
  ASSERT_EQ(o.result.status, hw::GraspStatus::Recorded) << o.result.error;
  const auto& seq = o.result.sequence;
  const auto& hand = d.hand();
  const double pitch = 0.0034;
  for (std::size_t s = 0; s < 2; ++s) {
    auto last = seq.frame(hand, s, seq.length() - 1);
    double on = 0;
    for (int r = 0; r < 14; ++r) {
      const double x = -0.03 + (6.5 - r) * pitch;  // taxel centre along the approach axis (world x)
      for (int c = 0; c < 6; ++c) {
        if (x < -0.025 - pitch) {
          EXPECT_EQ(last(r, c), 0.f) << "sensor " << s << " row " << r << " col " << c;
          EXPECT_EQ(o.force_image[s][r * 6 + c], 0.0);
        }
        if (x > -0.025 + pitch) on += last(r, c);
      }
    }
    EXPECT_GT(on, 0.0) << "sensor " << s;
  }
}

TEST(SimPjg, SameIndexSameGraspInAClone) {
  auto opt = box_options();
  opt.sets = {"protocol.rotate_axes=[]"};
  sim::SimDriver d(opt);
  auto c = d.clone();
  auto a = d.record_grasp(3);
  d.record_grasp(1);  // a grasp in between must not leak state into the next one
  auto b = d.record_grasp(3);
  auto e = c->record_grasp(3);
  ASSERT_EQ(a.status, hw::GraspStatus::Recorded) << a.error;
  EXPECT_TRUE(a.sequence == b.sequence);
  EXPECT_TRUE(a.sequence == e.sequence);
  EXPECT_NE(a.sequence.tactile[0], d.record_grasp(2).sequence.tactile[0]);
}

TEST(SimPjg, ContactBufferOverflowFailsTheGrasp) {
  auto opt = box_options();
  opt.sets = {"sim.nconmax=4", "protocol.rotate_axes=[]"};
  sim::SimDriver d(opt);
  auto o = d.run(0, centred(d, 8.0, 0.2, 0.8));
  EXPECT_EQ(o.result.status, hw::GraspStatus::Failed);
  EXPECT_NE(o.result.error.find("overflow"), std::string::npos) << o.result.error;
  EXPECT_NE(o.result.error.find("grasp 0"), std::string::npos) << o.result.error;
}

TEST(SimPjg, ImpossibleParametersAreUsageErrors) {
  auto bad = [](auto edit) {
    auto o = box_options();
    edit(o);
    EXPECT_THROW(sim::SimDriver{o}, UsageError);
  };
  bad([](sim::SimOptions& o) { o.mass = -0.2; });
  bad([](sim::SimOptions& o) { o.friction = 0; });
  bad([](sim::SimOptions& o) { o.scale = 0; });
  bad([](sim::SimOptions& o) { o.object = "cylnder"; });
  bad([](sim::SimOptions& o) { o.strategy = "sid"; });
  bad([](sim::SimOptions& o) { o.hand = "pj"; });
  bad([](sim::SimOptions& o) { o.n = 0; });
  bad([](sim::SimOptions& o) {
    o.strategy = "grid";
    o.grid = {11, 0, 25};
  });
  bad([](sim::SimOptions& o) { o.sets = {"randomize.mass=[-1, 2]"}; });
  bad([](sim::SimOptions& o) { o.sets = {"sim.nconmaxx=3"}; });
  try {
    auto o = box_options();
    o.object = "cylnder";
    sim::SimDriver d(o);
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("did you mean 'cylinder'"), std::string::npos) << e.what();
  }
}

TEST(SimPjg, GridCoversThePoseGrid) {
  auto o = box_options();
  o.strategy = "grid";
  o.grid = {3, 2, 5};
  sim::SimDriver d(o);
  ASSERT_EQ(d.grasp_count(), 30u);
  auto first = d.sample(0), last = d.sample(29), mid = d.sample(7);  // ix 0, iz 1, it 2
  EXPECT_DOUBLE_EQ(first.info["grid"]["x"].get<double>(), -0.05);
  EXPECT_DOUBLE_EQ(first.info["grid"]["theta_deg"].get<double>(), -180);
  EXPECT_DOUBLE_EQ(last.info["grid"]["x"].get<double>(), 0.05);
  EXPECT_DOUBLE_EQ(last.info["grid"]["z"].get<double>(), 0.05);
  // θ is periodic: five steps of 72° from -180°, never 180° (= -180°) again.
  EXPECT_DOUBLE_EQ(last.info["grid"]["theta_deg"].get<double>(), 108);
  EXPECT_DOUBLE_EQ(mid.info["grid"]["z"].get<double>(), 0.05);
  EXPECT_DOUBLE_EQ(mid.info["grid"]["theta_deg"].get<double>(), -36);
  EXPECT_DOUBLE_EQ(mid.grasp_pos[0], -0.05);
  EXPECT_DOUBLE_EQ(mid.grasp_pos[1], 0.05);
  // Grid grasps use fixed physical parameters, so the GP sees only the pose.
  EXPECT_EQ(first.force, last.force);
  EXPECT_EQ(first.mass, last.mass);
}

TEST(Sim3f, RecordsSevenJointsAndThreeDistalPads) {
  sim::SimOptions o = trial_options("3f", "cylinder", "side", 2, {"protocol.rotate_axes=[]"});
  sim::SimDriver d(o);
  ASSERT_EQ(d.hand().name, "sim_3f");
  ASSERT_EQ(d.hand().sensors.size(), 3u);
  ASSERT_EQ(d.hand().joints.size(), 7u);
  sim::TrialParams p;
  p.force = 10;
  p.mass = 0.1;
  p.friction = 0.9;
  p.grasp_pos = {0, 0, d.object().grasp_height};
  p.grasp_rot = {0, 0, 1, 1, 0, 0, 0, 1, 0};
  auto r = d.run(0, p);
  ASSERT_EQ(r.result.status, hw::GraspStatus::Recorded) << r.result.error;
  const auto& seq = r.result.sequence;
  EXPECT_EQ(seq.tactile[0].size(), seq.length() * 78);
  auto last = seq.joint_vector(7, seq.length() - 1);
  EXPECT_NEAR(last[0], 0.0, 0.02);  // side preshape: j0 = 0
  for (int j = 1; j < 7; ++j) EXPECT_GT(last[j], 0.0f) << "joint " << j << " closed";
  EXPECT_TRUE(r.lifted);
  // With proximal sensors the hand spec is sim_3f_full, in sdh.json's order.
  o.sets.push_back("hand.proximal_sensors=true");
  sim::SimDriver full(o);
  ASSERT_EQ(full.hand().name, "sim_3f_full");
  std::vector<std::string> names;
  for (auto& s : full.hand().sensors) names.push_back(s.name);
  EXPECT_EQ(names, (std::vector<std::string>{"f1_proximal", "f1_distal", "thumb_proximal", "thumb_distal",
                                             "f3_proximal", "f3_distal"}));
}

TEST(SimPjg, SensorModelGainDriftAndSaturation) {
  // Same physics, three sensor settings: the images scale with the gain and
  // clip at full scale; noise off so the counts are exact roundings.
  auto run_with = [](std::vector<std::string> sets, std::size_t index = 0) {
    auto o = box_options();
    sets.push_back("protocol.rotate_axes=[]");
    sets.push_back("sensor.noise_relative=0");
    sets.push_back("sensor.noise_counts=0");
    o.sets = sets;
    sim::SimDriver d(o);
    auto r = d.run(index, centred(d, 8.0, 0.2, 0.8));
    EXPECT_EQ(r.result.status, hw::GraspStatus::Recorded) << r.result.error;
    return r;
  };
  auto base = run_with({});
  auto half = run_with({"sensor.session_gain=0.5"});
  auto sat = run_with({"sensor.full_scale_force=0.01"});
  const auto& b = base.result.sequence.tactile[0];
  const auto& h = half.result.sequence.tactile[0];
  const auto& s = sat.result.sequence.tactile[0];
  ASSERT_EQ(b.size(), h.size());
  const double gain = 4095 / 2.9;
  int loaded = 0;
  for (std::size_t k = 0; k < b.size(); ++k) {
    EXPECT_NEAR(h[k], std::round(0.5 * (b[k])), 1.0) << k;  // b[k] is itself rounded
    EXPECT_LE(s[k], 4095.f);
    if (b[k] > 0) ++loaded;
    if (b[k] >= 20) EXPECT_EQ(s[k], 4095.f) << k;  // >= 14 mN: saturates at 0.01 N full scale
    if (b[k] == 0) EXPECT_EQ(s[k], 0.f) << k;
    EXPECT_GE(s[k], b[k]) << k;
  }
  EXPECT_GT(loaded, 10);
  // The last frame is the end-of-closing force image in counts.
  const std::size_t n = 84, T = base.result.sequence.length();
  for (std::size_t k = 0; k < n; ++k)
    EXPECT_NEAR(b[(T - 1) * n + k], std::round(gain * base.force_image[0][k]), 0.51) << k;
  // Drift: grasp i reads with sensitivity (1 - D * i / 1000).
  auto drifted = run_with({"sensor.drift_per_1000=100"}, 3);
  EXPECT_DOUBLE_EQ(drifted.result.sequence.extra["sensor_gain"].get<double>(), 0.7);
}

TEST(Sim3f, TopGraspIsRaisedUntilTheFingertipsClearTheTable) {
  // The top preshape (configs/sim/3f.json): proximal from -0.6 towards 1.0,
  // distal held at -0.2, G 0.12 m in front of the palm. A fingertip is
  // 0.0865 cos a + 0.0685 cos(a - 0.2) - 0.12 below G; its deepest point on
  // the closing path is at a = 0.0885 rad: 0.03423 m. The sphere (7 cm) with
  // the grasp centre 3 cm below its top would put the tips at 0.04 - 0.0342 =
  // 0.006 m, below the 1 cm clearance, so G is raised to 0.0442 m; the box
  // (10 cm) is not raised.
  for (auto [object, z, raised] : {std::tuple{"sphere", 0.01 + 0.03423, 0.00423}, std::tuple{"box", 0.07, 0.0}}) {
    sim::SimOptions o =
        trial_options("3f", object, "top", 1, {"strategies.top.offset_sigma=[0,0,0]", "strategies.top.tilt_sigma_deg=0"});
    sim::SimDriver d(o);
    for (std::size_t i = 0; i < 3; ++i) {
      auto p = d.sample(i);
      EXPECT_NEAR(p.grasp_pos[2], z, 5e-4) << object << " grasp " << i;
      EXPECT_NEAR(p.info["raised"].get<double>(), raised, 5e-4) << object;
    }
  }
}

// mj_step skips MuJoCo's sensor pass and the driver computes the touch
// sensors only for the samples it records (sim_driver.cpp, bind()). The
// readings must be the bits that a touch pass on every physics step gives.
void expect_lazy_touch_equals_every_step(sim::SimOptions o, std::size_t grasps) {
  o.sets.push_back("protocol.rotate_axes=[]");
  sim::SimDriver lazy(o);
  o.sets.push_back("sim.touch_every_step=true");
  sim::SimDriver every(o);
  double loaded = 0;
  for (std::size_t i = 0; i < grasps; ++i) {
    auto p = lazy.sample(i);
    auto a = lazy.run(i, p), b = every.run(i, p);
    ASSERT_EQ(a.result.status, hw::GraspStatus::Recorded) << a.result.error;
    ASSERT_EQ(b.result.status, hw::GraspStatus::Recorded) << b.result.error;
    EXPECT_TRUE(a.result.sequence == b.result.sequence) << "grasp " << i;
    EXPECT_EQ(a.force_image, b.force_image) << "grasp " << i;
    EXPECT_EQ(a.shift, b.shift);
    for (const auto& pad : a.force_image)
      for (double f : pad) loaded += f;
  }
  EXPECT_GT(loaded, 0.0) << "no taxel was loaded: the comparison would be vacuous";
}

TEST(SimPjg, LazyTouchEqualsTouchOnEveryStep) { expect_lazy_touch_equals_every_step(box_options(), 3); }

TEST(Sim3f, LazyTouchEqualsTouchOnEveryStep) {
  sim::SimOptions o = trial_options("3f", "bottle", "spherical", 4, {"hand.proximal_sensors=true"});
  expect_lazy_touch_equals_every_step(o, 2);
}

// Two collision speed-ups that must not change a bit (docs/record.md,
// benchmark): the parallel jaw's finger pair excluded from collision
// (hand.exclude_finger_pair) and the sphere–cylinder prefilter in front of
// MuJoCo's convex collider (collision_prefilter.hpp). The same trials without
// them must give the same sequences, force images and motion.
struct PrefilterOff {
  PrefilterOff() { sim::set_collision_prefilter(false); }
  ~PrefilterOff() { sim::set_collision_prefilter(true); }
};

void expect_same_bits_without_speedups(sim::SimOptions o, std::size_t grasps, const std::string& plain_set) {
  sim::SimDriver fast(o);
  if (!plain_set.empty()) o.sets.push_back(plain_set);
  sim::SimDriver plain(o);
  ASSERT_TRUE(sim::collision_prefilter_enabled());
  std::vector<sim::TrialParams> params;
  std::vector<sim::TrialOutcome> a, b;
  for (std::size_t i = 0; i < grasps; ++i) {
    params.push_back(fast.sample(i));
    a.push_back(fast.run(i, params.back()));
  }
  {
    PrefilterOff off;
    for (std::size_t i = 0; i < grasps; ++i) b.push_back(plain.run(i, params[i]));
  }
  double loaded = 0;
  for (std::size_t i = 0; i < grasps; ++i) {
    ASSERT_EQ(a[i].result.status, hw::GraspStatus::Recorded) << a[i].result.error;
    ASSERT_EQ(b[i].result.status, hw::GraspStatus::Recorded) << b[i].result.error;
    EXPECT_TRUE(a[i].result.sequence == b[i].result.sequence) << "grasp " << i;
    EXPECT_EQ(a[i].force_image, b[i].force_image) << "grasp " << i;
    EXPECT_EQ(a[i].shift, b[i].shift) << "grasp " << i;
    EXPECT_EQ(a[i].rotation_deg, b[i].rotation_deg) << "grasp " << i;
    for (const auto& pad : a[i].force_image)
      for (double f : pad) loaded += f;
  }
  EXPECT_GT(loaded, 0.0) << "no taxel was loaded: the comparison would be vacuous";
}

TEST(SimPjg, FasterCollisionKeepsTheSameBits) {
  // Sphere taxels against a cylinder (the prefiltered pair), with the
  // rotations at half their time.
  sim::SimOptions o = trial_options("pjg", "cylinder", "side", 9, {"protocol.rotate_time=0.15"});
  expect_same_bits_without_speedups(o, 3, "hand.exclude_finger_pair=false");
}

TEST(Sim3f, FasterCollisionKeepsTheSameBits) {
  sim::SimOptions o = trial_options("3f", "bottle", "side", 4, {"protocol.rotate_axes=[]"});
  expect_same_bits_without_speedups(o, 2, "");
}
