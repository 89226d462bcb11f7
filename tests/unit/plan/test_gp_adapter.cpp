// The GP object models of lib/graspml/gp seen through plan::ObjectModel.
#include <gtest/gtest.h>

#if GRASPML_PLAN_HAS_GP
#include <cmath>

#include "graspml/gp/object_model.hpp"
#include "graspml/plan/gp_adapter.hpp"
#include "graspml/plan/particles.hpp"
#include "graspml/plan/planner.hpp"

using namespace graspml;
using namespace graspml::plan;

namespace {
const GpObjectModel& small_model() {
  static const GpObjectModel m = [] {
    gp::ObjectModelOptions opt;
    opt.inference = "exact";
    opt.restarts = 1;
    opt.max_evaluations = 30;
    opt.threads = 1;
    return GpObjectModel(gp::ObjectModel::fit(gp::make_synthetic_grid(1, 0.01, 5, 5, 9), opt), "synthetic");
  }();
  return m;
}
}  // namespace

TEST(GpAdapter, RelativeInputsByHand) {
  const auto& m = small_model();
  PoseMatrix o(2, 3);
  o << 0, 0, 90,  //
      0.01, 0.02, 0;
  const Eigen::MatrixXd r = m.relative_inputs(Pose(0.03, 0, 90), o);
  // Object turned 90°: the world offset (0.03, 0) is (0, -0.03) in its frame.
  EXPECT_NEAR(r(0, 0), 0.0, 1e-15);
  EXPECT_NEAR(r(0, 1), -0.03, 1e-15);
  EXPECT_NEAR(r(0, 2), 0.0, 1e-15);
  // Unrotated object: a plain difference; θ converted to radians.
  EXPECT_NEAR(r(1, 0), 0.02, 1e-15);
  EXPECT_NEAR(r(1, 1), -0.02, 1e-15);
  EXPECT_NEAR(r(1, 2), std::acos(-1.0) / 2, 1e-12);
}

TEST(GpAdapter, PredictionsAreTheGpsAtRelativePoses) {
  const auto& m = small_model();
  util::Rng rng(3);
  const PoseMatrix o = sample_gaussian(40, Pose(0, 0, 0), Pose(0.02, 0.02, 30), rng);
  const Pose g(0.005, -0.01, 10);
  Eigen::MatrixXd mean, var, gm, gv;
  m.predict_measurements(g, o, mean, var);
  m.gp_model().predict(m.relative_inputs(g, o), &gm, &gv, 1);
  EXPECT_EQ(mean.rows(), 40);
  EXPECT_EQ(mean.cols(), m.measurement_dim());
  EXPECT_LT((mean - gm).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((var - gv).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_GT(var.minCoeff(), 0.0);  // the GP variance includes the noise
  Eigen::VectorXd s;
  m.predict_stability(g, o, s);
  const Eigen::VectorXd q = m.gp_model().predict_stability(m.relative_inputs(g, o), 1);
  for (Eigen::Index i = 0; i < s.size(); ++i) {
    EXPECT_GE(s[i], 0.0);
    EXPECT_LE(s[i], 1.0);
    EXPECT_NEAR(s[i], std::clamp(q[i] / m.gp_model().stability_threshold(), 0.0, 1.0), 1e-12);
  }
}

TEST(GpAdapter, PlannerRunsOnAGpModel) {
  auto model = std::make_shared<GpObjectModel>(small_model());
  PlannerConfig c;
  c.particles = 200;
  c.pso.particles = 10;
  c.pso.iterations = 5;
  c.metropolis.iterations = 10;
  c.prior.sigma = Pose(0.02, 0.02, 20);
  c.search_margin = Pose(0.005, 0.005, 5);
  c.max_grasps = 2;
  c.threshold = 2.0;
  ModelWorld world(model, Pose(0.01, -0.01, 10), 0.5, 4);
  const auto e = Planner(*model, c, 2).run(world, 1);
  ASSERT_EQ(e.grasps.size(), 2u);
  for (const auto& g : e.grasps) {
    EXPECT_TRUE(g.mean.allFinite());
    EXPECT_GE(g.posterior_stability, 0.0);
    EXPECT_LE(g.posterior_stability, 1.0);
  }
}
#endif
