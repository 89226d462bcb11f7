// Object models: fit on a synthetic grid, file round trip, bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>

#include "graspml/gp/gp.hpp"
#include "graspml/gp/grid_io.hpp"
#include "graspml/gp/object_model.hpp"
#include "graspml/util/error.hpp"

using namespace graspml;
using namespace graspml::gp;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

std::string tmp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("graspml_gp_" + std::to_string(::getpid()) + "_" + name)).string();
}

ObjectModelOptions quick_options() {
  ObjectModelOptions o;
  o.restarts = 0;
  o.max_evaluations = 60;
  o.inducing_count = 30;
  return o;
}

const GridData& small_grid() {
  static const GridData g = make_synthetic_grid(3, 0.01, 7, 7, 9);
  return g;
}

const ObjectModel& small_model() {
  static const ObjectModel m = ObjectModel::fit(small_grid(), quick_options());
  return m;
}

template <class F>
std::string error_of(F f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST(GpSyntheticGrid, HasTheThesisShapeAndDiscontinuities) {
  const GridData g = make_synthetic_grid();
  ASSERT_EQ(g.poses.rows(), 11 * 11 * 25);
  EXPECT_EQ(g.measurements.cols(), 3);
  EXPECT_NEAR(g.poses.col(0).minCoeff(), -0.05, 1e-12);
  EXPECT_NEAR(g.poses.col(2).maxCoeff(), std::numbers::pi, 1e-12);
  // some grasps miss (joint fully closed at 1.6) and some touch
  const auto& j = g.measurements.col(0);
  EXPECT_GT((j.array() > 1.55).count(), 100);
  EXPECT_GT((j.array() < 1.2).count(), 100);
  EXPECT_GT((g.stability.array() > 0.1).count(), 50);
  EXPECT_GT((g.stability.array() < 0.0).count(), 50);
}

TEST(GpObjectModel, FitsAndPredictsTheGrid) {
  const ObjectModel& m = small_model();
  EXPECT_EQ(m.measurement_count(), 3u);
  EXPECT_TRUE(m.has_stability());
  MatrixXd mean, var;
  m.predict(small_grid().poses, &mean, &var, 2);
  ASSERT_EQ(mean.rows(), small_grid().poses.rows());
  for (Eigen::Index c = 0; c < 3; ++c) {
    const auto y = small_grid().measurements.col(c);
    const double rmse = std::sqrt((mean.col(c) - y).array().square().mean());
    const double sd = std::sqrt((y.array() - y.mean()).square().mean());
    // the constant predictor has rmse = sd; the discontinuities keep FITC with
    // 30 inducing inputs well above the noise (0.01)
    EXPECT_LT(rmse, 0.7 * sd) << "channel " << c;
  }
  EXPECT_TRUE((var.array() > 0).all());
  for (std::size_t c = 0; c < 3; ++c) EXPECT_GE(var.col(static_cast<Eigen::Index>(c)).minCoeff(), m.noise_variance(c) * 0.999);
  const VectorXd s = m.predict_stability(small_grid().poses, 1);
  EXPECT_EQ(s.size(), small_grid().poses.rows());
}

TEST(GpObjectModel, ThetaIsPeriodic) {
  const ObjectModel& m = small_model();
  MatrixXd p(3, 3);
  p << 0.01, -0.02, 0.3, 0.01, -0.02, 0.3 + 2 * std::numbers::pi, 0.01, -0.02, 0.3 - 4 * std::numbers::pi;
  MatrixXd mean, var;
  m.predict(p, &mean, &var, 1);
  EXPECT_NEAR(mean(0, 0), mean(1, 0), 1e-9);
  EXPECT_NEAR(mean(0, 2), mean(2, 2), 1e-9);
  EXPECT_NEAR(var(0, 1), var(1, 1), 1e-9);
}

TEST(GpObjectModel, SaveLoadPredictsEqually) {
  const ObjectModel& m = small_model();
  const std::string path = tmp_path("roundtrip.gpm");
  m.save(path);
  const ObjectModel l = ObjectModel::load(path);
  const MatrixXd poses = make_synthetic_grid(9, 0.0, 5, 4, 7).poses;
  MatrixXd m1, v1, m2, v2;
  m.predict(poses, &m1, &v1, 1);
  l.predict(poses, &m2, &v2, 1);
  EXPECT_LT((m1 - m2).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((v1 - v2).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((m.predict_stability(poses) - l.predict_stability(poses)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(l.measurement_names(), m.measurement_names());
  const auto d = describe_object_model(path);
  EXPECT_EQ(d["format"], kObjectModelFormatName);
  EXPECT_EQ(d["outputs"].size(), 4u);
  EXPECT_EQ(d["outputs"][0]["support_points"], 30);
  EXPECT_EQ(d["outputs"][3]["role"], "stability");
  std::filesystem::remove(path);
}

// The outputs are fitted in parallel (ObjectModel::fit); the model must not
// depend on the thread count: same hyperparameters, same report, same bits.
TEST(GpObjectModel, FitIsTheSameOnEveryThreadCount) {
  ObjectModelOptions o = quick_options();
  o.threads = 1;
  const ObjectModel one = ObjectModel::fit(small_grid(), o);
  o.threads = 3;
  const ObjectModel three = ObjectModel::fit(small_grid(), o);
  const MatrixXd poses = make_synthetic_grid(9, 0.0, 5, 4, 7).poses;
  MatrixXd m1, v1, m3, v3;
  one.predict(poses, &m1, &v1, 1);
  three.predict(poses, &m3, &v3, 1);
  EXPECT_EQ(m1, m3);
  EXPECT_EQ(v1, v3);
  EXPECT_EQ(one.predict_stability(poses, 1), three.predict_stability(poses, 1));
  auto without_seconds = [](nlohmann::json r) {
    for (auto& out : r["outputs"]) out.erase("seconds");
    return r;
  };
  ASSERT_EQ(one.fit_report()["outputs"].size(), 4u);
  EXPECT_EQ(without_seconds(one.fit_report()), without_seconds(three.fit_report()));
  // The outputs differ from each other (each has its own data and seed), so
  // a mix-up between outputs would show.
  EXPECT_NE(one.fit_report()["outputs"][0]["log_marginal_likelihood"],
            one.fit_report()["outputs"][1]["log_marginal_likelihood"]);
}

TEST(GpObjectModel, ExactModelRoundTripsByReconditioning) {
  ObjectModelOptions o = quick_options();
  o.inference = "exact";
  o.covariance = "nn_iso+se_ard";
  GridData g = make_synthetic_grid(4, 0.01, 5, 5, 7);
  g.stability.resize(0);
  const ObjectModel m = ObjectModel::fit(g, o);
  const std::string path = tmp_path("exact.gpm");
  m.save(path);
  const ObjectModel l = ObjectModel::load(path);
  MatrixXd m1, v1, m2, v2;
  m.predict(g.poses, &m1, &v1, 1);
  l.predict(g.poses, &m2, &v2, 1);
  EXPECT_LT((m1 - m2).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((v1 - v2).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_FALSE(l.has_stability());
  EXPECT_THROW(l.predict_stability(g.poses), UsageError);
  std::filesystem::remove(path);
}

TEST(GpObjectModel, RejectsOtherFormatsAndNewerVersions) {
  nlohmann::json j = small_model().to_json();
  j["version"] = kObjectModelVersion + 1;
  EXPECT_NE(error_of([&] { ObjectModel::from_json(j, "m.gpm"); }).find("version 2 is not supported"), std::string::npos);
  j["format"] = "grasp-ml/model";
  EXPECT_THROW(ObjectModel::from_json(j, "m.gpm"), FormatError);
  nlohmann::json k = small_model().to_json();
  k["outputs"][1]["gp"]["alpha"] = {1.0, 2.0};
  EXPECT_NE(error_of([&] { ObjectModel::from_json(k, "m.gpm"); }).find("m.gpm:/outputs/1/gp"), std::string::npos);
}

TEST(GpObjectModel, FrozenVersion1FileKeepsLoading) {
  // tests/fixtures/gp/object_model_v1.gpm and its predictions were written by
  // tests/fixtures/gp/make_fixture.sh (grasp-ml gp fit / gp predict) when format 1 was defined.
  const std::string dir = std::string(GRASPML_FIXTURES) + "/gp/";
  const ObjectModel m = ObjectModel::load(dir + "object_model_v1.gpm");
  const NumericTable expect = read_csv_columns(dir + "object_model_v1_predictions.csv",
                                               {"x", "z", "theta", "joint0_mean", "joint0_var", "stability_mean"});
  MatrixXd mean, var;
  m.predict(expect.values.leftCols(3), &mean, &var, 1);
  const VectorXd s = m.predict_stability(expect.values.leftCols(3));
  EXPECT_LT((mean.col(0) - expect.values.col(3)).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((var.col(0) - expect.values.col(4)).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((s - expect.values.col(5)).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(GpObjectModelErrors, NameTheOutputAndTheStep) {
  GridData g = make_synthetic_grid(5, 0.01, 4, 4, 5);
  {
    GridData c = g;
    c.measurements.col(1).setConstant(0.7);
    const std::string e = error_of([&] { ObjectModel::fit(c, quick_options()); });
    EXPECT_NE(e.find("output 'joint1', input check"), std::string::npos) << e;
    EXPECT_NE(e.find("constant"), std::string::npos) << e;
  }
  {
    GridData c = g;
    c.stability(7) = std::nan("");
    const std::string e = error_of([&] { ObjectModel::fit(c, quick_options()); });
    EXPECT_NE(e.find("output 'stability', input check: row 7"), std::string::npos) << e;
  }
  {
    GridData c = g;
    c.poses(3, 2) = std::numeric_limits<double>::infinity();
    const std::string e = error_of([&] { ObjectModel::fit(c, quick_options()); });
    EXPECT_NE(e.find("row 3 has a non-finite theta"), std::string::npos) << e;
  }
  {
    GridData c = g;
    c.poses.row(9) = c.poses.row(2);
    const std::string e = error_of([&] { ObjectModel::fit(c, quick_options()); });
    EXPECT_NE(e.find("rows 2 and 9 have the same pose"), std::string::npos) << e;
    ObjectModelOptions o = quick_options();
    o.allow_duplicates = true;
    EXPECT_NO_THROW(ObjectModel::fit(c, o));
  }
  {
    ObjectModelOptions o = quick_options();
    o.inducing_count = 200;  // 80 poses, 64 distinct after θ = ±π merge
    const std::string e = error_of([&] { ObjectModel::fit(g, o); });
    EXPECT_NE(e.find("inducing-input selection"), std::string::npos) << e;
    EXPECT_NE(e.find("200 inducing inputs requested"), std::string::npos) << e;
  }
  {
    ObjectModelOptions o = quick_options();
    o.max_evaluations = 2;
    o.require_convergence = true;
    const std::string e = error_of([&] { ObjectModel::fit(g, o); });
    EXPECT_NE(e.find("output 'joint0', hyperparameter optimisation: the optimiser did not converge"), std::string::npos) << e;
    o.require_convergence = false;
    const ObjectModel m = ObjectModel::fit(g, o);
    EXPECT_EQ(m.fit_report()["warnings"].size(), 4u);
  }
  EXPECT_THROW(ObjectModel::fit(g, [] { auto o = quick_options(); o.covariance = "matern"; return o; }()), UsageError);
}

TEST(GpGridIo, CsvRoundTripAndPrefixOutputs) {
  const GridData g = make_synthetic_grid(6, 0.01, 3, 3, 4);
  const std::string path = tmp_path("grid.csv");
  write_grid_csv(g, path);
  GridReadOptions o;
  o.outputs = {"joints", "stability"};
  const GridData r = read_grid(path, o);
  EXPECT_EQ(r.measurement_names, g.measurement_names);
  EXPECT_EQ((r.poses - g.poses).norm(), 0.0);
  EXPECT_EQ((r.measurements - g.measurements).norm(), 0.0);
  EXPECT_EQ((r.stability - g.stability).norm(), 0.0);
  o.outputs = {"joint2"};
  EXPECT_EQ(read_grid(path, o).measurements.cols(), 1);
  o.outputs = {"nothing"};
  EXPECT_NE(error_of([&] { read_grid(path, o); }).find("output 'nothing'"), std::string::npos);
  {
    std::ofstream f(path);
    f << "x,z,theta,joint0\n0,0,0,1\n0,1,0,nan\n";
  }
  o.outputs = {"joint0"};
  EXPECT_NE(error_of([&] { read_grid(path, o); }).find(":3: column 'joint0': 'nan' is not a finite number"), std::string::npos)
      << error_of([&] { read_grid(path, o); });
  std::filesystem::remove(path);
}
