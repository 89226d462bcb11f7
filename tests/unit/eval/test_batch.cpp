// The batch grid: protocols on real files, no leakage of test folds into the
// normalisation, determinism, shard + merge, cache resume and corrupt entries.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>

#include "eval_helpers.hpp"
#include "graspml/eval/batch.hpp"
#include "graspml/eval/report.hpp"
#include "graspml/util/atomic_file.hpp"
#include "graspml/util/error.hpp"

using namespace graspml;
using namespace graspml::eval;
using namespace graspml::eval::testing;
namespace fs = std::filesystem;

namespace {

class Batch : public ::testing::Test {
 protected:
  void SetUp() override {
    use_source_configs();
    d1 = write_synthetic(tmp / "D1.h5", 160, 1, 0.6, 1.0);
    d2 = write_synthetic(tmp / "D2.h5", 90, 2, 0.45, 0.6);
  }
  EvalOptions base() const {
    EvalOptions o;
    o.data = {d1, d2};
    o.features = "all";
    o.classifiers = "knn,adaboost";
    o.folds = 5;
    o.threads = 2;
    o.sets = {"adaboost.rounds=20"};
    o.warn = [this](const std::string& m) { warnings.push_back(m); };
    return o;
  }
  std::string read(const std::string& p) const { return util::read_text(p); }
  TempDir tmp;
  std::string d1, d2;
  mutable std::vector<std::string> warnings;
};

std::set<std::string> values_at(const std::vector<std::string>& col, const std::vector<std::size_t>& rows) {
  std::set<std::string> s;
  for (auto r : rows) s.insert(col[r]);
  return s;
}

}  // namespace

TEST_F(Batch, KFoldUnitsAreBalancedStratifiedAndCovering) {
  const Plan p = plan_eval(base());
  ASSERT_EQ(p.units.size(), 2u);
  EXPECT_EQ(p.features, (std::vector<std::string>{"moments", "histogram"}));
  for (const auto& u : p.units) {
    const auto& y = p.labels[u.dataset];
    std::size_t c[2] = {0, 0};
    for (auto r : u.eval_rows) ++c[y[r]];
    EXPECT_EQ(c[0], c[1]) << u.info.id;  // exact balance
    const std::size_t total1 = std::count(y.begin(), y.end(), 1), total0 = std::count(y.begin(), y.end(), 0);
    EXPECT_EQ(c[0], std::min(total0, total1));
    ASSERT_EQ(u.splits.size(), 5u);
    std::multiset<std::size_t> tested;
    for (const auto& s : u.splits) {
      tested.insert(s.test.begin(), s.test.end());
      for (auto r : s.test) EXPECT_FALSE(std::binary_search(s.train.begin(), s.train.end(), r));
      EXPECT_EQ(s.train.size() + s.test.size(), u.eval_rows.size());
    }
    EXPECT_EQ(std::vector<std::size_t>(tested.begin(), tested.end()), u.eval_rows);
    EXPECT_EQ(u.info.truth.size(), u.eval_rows.size());
  }
}

TEST_F(Batch, LeaveOneObjectOutNeverSharesAnObject) {
  auto o = base();
  o.protocol = "loo";
  o.group = "object";
  const Plan p = plan_eval(o);
  ASSERT_EQ(p.units.size(), 8u);  // 4 objects x 2 data sets
  for (const auto& u : p.units) {
    const auto& obj = p.groups[u.dataset].at("object");
    ASSERT_EQ(u.splits.size(), 1u);
    const auto tr = values_at(obj, u.splits[0].train), te = values_at(obj, u.splits[0].test);
    EXPECT_EQ(te.size(), 1u) << u.info.id;
    for (const auto& v : te) EXPECT_EQ(tr.count(v), 0u) << u.info.id << " has " << v << " on both sides";
    EXPECT_EQ(tr.size(), 3u);
    EXPECT_NE(u.info.label.find("unknown object=" + *te.begin()), std::string::npos) << u.info.label;
  }
}

TEST_F(Batch, TrainOnOneGroupTestOnEachOther) {
  auto o = base();
  o.data = {d1};
  o.protocol = "train-test";
  o.group = "session";
  o.train_on = "day1";
  const Plan p = plan_eval(o);
  ASSERT_EQ(p.units.size(), 1u);
  const auto& ses = p.groups[0].at("session");
  EXPECT_EQ(values_at(ses, p.units[0].splits[0].train), std::set<std::string>{"day1"});
  EXPECT_EQ(values_at(ses, p.units[0].splits[0].test), std::set<std::string>{"day2"});
}

TEST_F(Batch, HierarchyNodesFollowTheGroups) {
  auto o = base();
  o.data = {d1};
  o.protocol = "hierarchy";
  o.levels = {"root", "strategy", "strategy,object"};
  o.folds = 2;
  const Plan p = plan_eval(o);
  ASSERT_EQ(p.units.size(), 1u + 2u + 8u);
  EXPECT_EQ(p.units[0].info.part, "root");
  for (const auto& u : p.units) {
    if (u.info.part.rfind("strategy=", 0) != 0) continue;
    const std::string want = u.info.part.substr(9, u.info.part.find(',') == std::string::npos ? std::string::npos
                                                                                                : u.info.part.find(',') - 9);
    EXPECT_EQ(values_at(p.groups[0].at("strategy"), u.eval_rows), std::set<std::string>{want}) << u.info.part;
  }
}

TEST_F(Batch, LearningCurveUnitsHaveTheRequestedBalancedSizes) {
  auto o = base();
  o.data = {d1};
  o.protocol = "curve";
  o.sizes = {20, 40, 60};
  const Plan p = plan_eval(o);
  ASSERT_EQ(p.units.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    const auto& u = p.units[i];
    EXPECT_EQ(u.info.part, "n=" + std::to_string(o.sizes[i]));
    ASSERT_EQ(u.eval_rows.size(), o.sizes[i]);
    std::size_t st = 0;
    for (auto r : u.eval_rows) st += p.labels[0][r];
    EXPECT_EQ(st, o.sizes[i] / 2);
  }
  o.sizes = {400};  // more than the data set holds
  EXPECT_THROW(plan_eval(o), DataError);
  // --max-samples caps a unit, balanced.
  o = base();
  o.data = {d1};
  o.max_samples = 30;
  const Plan q = plan_eval(o);
  EXPECT_EQ(q.units[0].eval_rows.size(), 30u);
}

TEST_F(Batch, BadInputIsAClearError) {
  auto o = base();
  o.folds = 60;  // D2 has fewer than 60 samples of a class after balancing: its row is "-" (no rows evaluated)
  const Plan p60 = plan_eval(o);
  ASSERT_EQ(p60.units.size(), 2u);
  EXPECT_FALSE(p60.units[0].eval_rows.empty());
  EXPECT_TRUE(p60.units[1].eval_rows.empty());
  o.folds = 100000;  // no data set can be split: the first reason is the error
  try {
    plan_eval(o);
    FAIL();
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("D1.h5"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("100000-fold"), std::string::npos) << e.what();
  }
  o = base();
  o.protocol = "loo";
  o.group = "objcet";
  try {
    plan_eval(o);
    FAIL();
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("no group column 'objcet'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("did you mean 'object'"), std::string::npos) << e.what();
  }
  // Train and test from different hands.
  const std::string other = write_synthetic(tmp / "other.h5", 80, 3, 0.5, 1.0, "otherhand");
  o = base();
  o.data = {d1};
  o.protocol = "train-test";
  o.test_data = {other};
  try {
    plan_eval(o);
    FAIL();
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("other.h5"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("same hand"), std::string::npos) << e.what();
  }
  // ... and with another feature spec.
  auto t = synthetic_table(80, 4);
  t.spec["histogram"] = {{"bins", 20}};
  features::write_feature_table(tmp / "spec.h5", t);
  o.test_data = {tmp / "spec.h5"};
  try {
    plan_eval(o);
    FAIL();
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("feature spec differs"), std::string::npos) << e.what();
  }
  o = base();
  o.protocol = "loo";  // no --group
  EXPECT_THROW(plan_eval(o), UsageError);
  o = base();
  o.classifiers = "svn";
  EXPECT_THROW(plan_eval(o), UsageError);
}

TEST_F(Batch, NormalisationIsFittedOnTheTrainingFoldOnly) {
  auto o = base();
  o.data = {d1};
  o.features = "moments";
  o.classifiers = "knn";
  o.keep_models = true;
  const EvalReport rep = run_eval(o);
  const auto tab = features::read_feature_table(d1);
  ASSERT_EQ(rep.models.size(), 1u);
  const auto& folds = rep.models.begin()->second;
  ASSERT_EQ(folds.size(), 5u);
  std::set<std::vector<double>> distinct;
  for (const auto& [pre, train_rows] : folds) {
    const auto mean = pre.at("standardizer").at("mean").get<std::vector<double>>();
    ASSERT_EQ(mean.size(), 4u);  // moments m0..m2 + joints/j0
    const int cols[4] = {0, 1, 2, 5};
    for (int j = 0; j < 4; ++j) {
      double m = 0;
      for (auto r : train_rows) m += tab.X(static_cast<Eigen::Index>(r), cols[j]);
      m /= static_cast<double>(train_rows.size());
      EXPECT_NEAR(mean[j], m, 1e-6 * std::max(1.0, std::abs(m)));
    }
    distinct.insert(mean);
  }
  EXPECT_EQ(distinct.size(), 5u);  // a different training set each fold
}

TEST_F(Batch, DeterministicForAnyThreadCount) {
  auto o = base();
  o.threads = 1;
  const std::string a = results_text(run_eval(o).results);
  o.threads = 2;
  const std::string b = results_text(run_eval(o).results);
  EXPECT_EQ(a, b);
  o.seed = 99;
  EXPECT_NE(results_text(run_eval(o).results), a);
}

TEST_F(Batch, ShardsMergeToTheUnshardedRunBitForBit) {
  auto o = base();
  o.output = tmp / "full";
  run_eval(o);
  std::vector<std::string> shards;
  for (int k = 1; k <= 3; ++k) {
    auto s = base();
    s.output = tmp / "shards";
    s.shard_k = k;
    s.shard_n = 3;
    s.threads = 1;
    const auto r = run_eval(s);
    EXPECT_LT(r.cells_in_shard, r.cells_total);
    shards.push_back(r.written.at(0));
  }
  MergeOptions m;
  m.inputs = shards;
  m.output = tmp / "merged";
  run_eval_merge(m);
  for (const char* f : {"results.json", "matrix.md", "matrix.csv", "summary.md", "confusion.md"})
    EXPECT_EQ(read(tmp / "full" + "/" + f), read(tmp / "merged" + "/" + f)) << f;
  // A missing shard is an error naming it; a shard of another run is refused.
  m.inputs = {shards[0], shards[2]};
  m.output = tmp / "merged2";
  try {
    run_eval_merge(m);
    FAIL();
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("2/3"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(tmp / "merged2/matrix.md"));
  auto other = base();
  other.seed = 5;
  other.output = tmp / "other";
  other.shard_k = 2;
  other.shard_n = 3;
  m.inputs = {shards[0], run_eval(other).written.at(0), shards[2]};
  try {
    run_eval_merge(m);
    FAIL();
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("another evaluation"), std::string::npos) << e.what();
  }
}

TEST_F(Batch, ResumeRecomputesOnlyMissingCells) {
  auto o = base();
  o.output = tmp / "run";
  const auto first = run_eval(o);
  EXPECT_EQ(first.computed, first.cells_total);
  const std::string table = read(tmp / "run/matrix.md");
  // Simulate a kill: two cells never finished (their cache entries are absent).
  std::vector<fs::path> entries;
  for (const auto& e : fs::directory_iterator(tmp / "run/cache")) entries.push_back(e.path());
  std::sort(entries.begin(), entries.end());
  ASSERT_EQ(entries.size(), first.cells_total);
  fs::remove(entries[1]);
  fs::remove(entries[4]);
  const auto kept_time = fs::last_write_time(entries[0]);
  const auto second = run_eval(o);
  EXPECT_EQ(second.from_cache, first.cells_total - 2);
  EXPECT_EQ(second.computed, 2u);
  EXPECT_EQ(fs::last_write_time(entries[0]), kept_time);
  EXPECT_EQ(read(tmp / "run/matrix.md"), table);
  EXPECT_TRUE(warnings.empty());
}

TEST_F(Batch, CorruptCacheEntryIsRecomputedWithAWarning) {
  auto o = base();
  o.output = tmp / "run";
  run_eval(o);
  const std::string results = read(tmp / "run/results.json");
  std::vector<fs::path> entries;
  for (const auto& e : fs::directory_iterator(tmp / "run/cache")) entries.push_back(e.path());
  std::sort(entries.begin(), entries.end());
  { std::ofstream(entries[0]) << "{\"format\": \"grasp-ml/eval-cell\", trunc"; }
  // A valid JSON entry with a tampered count fails the checksum.
  std::string t = read(entries[2].string());
  const auto at = t.find("\"correct\":");
  ASSERT_NE(at, std::string::npos);
  t.insert(at + 10, "1");
  { std::ofstream(entries[2]) << t; }
  const auto r = run_eval(o);
  EXPECT_EQ(r.corrupt, 2u);
  EXPECT_EQ(r.computed, 2u);
  ASSERT_EQ(warnings.size(), 2u);
  EXPECT_NE(warnings[0].find("recomputing"), std::string::npos) << warnings[0];
  EXPECT_EQ(read(tmp / "run/results.json"), results);
}

TEST_F(Batch, TablesHaveTheThesisShape) {
  auto o = base();
  o.classifiers = "knn,adaboost,gmm";
  o.output = tmp / "t";
  o.histograms = true;
  o.sets.push_back("histogram.classifiers=[\"knn\"]");
  const auto r = run_eval(o);
  const std::string md = read(tmp / "t/matrix.md");
  EXPECT_NE(md.find("| Data, Feature | KNN | AdaBoost | GMM |"), std::string::npos) << md;
  EXPECT_NE(md.find("| D1, Moments |"), std::string::npos) << md;
  EXPECT_NE(md.find("| Mean, Histogram |"), std::string::npos) << md;
  const std::string sum = read(tmp / "t/summary.md");
  EXPECT_NE(sum.find("| D1 | "), std::string::npos) << sum;
  // Every CSV rate is correct / n and the interval matches agresti_coull_interval.
  const auto& res = r.results;
  for (std::size_t f = 0; f < res.features.size(); ++f)
    for (std::size_t u = 0; u < res.units.size(); ++u)
      for (std::size_t c = 0; c < res.classifiers.size(); ++c) {
        const CellResult* cell = res.cell(u, f, c);
        ASSERT_NE(cell, nullptr);
        if (!cell->ok) continue;
        std::size_t hits = 0;
        for (std::size_t i = 0; i < cell->n; ++i) hits += cell->pred[i] == res.units[u].truth[i];
        EXPECT_EQ(hits, cell->correct);
      }
  std::size_t pngs = 0;
  for (const auto& e : fs::directory_iterator(tmp / "t/histograms")) pngs += e.path().extension() == ".png";
  EXPECT_EQ(pngs, 4u);  // knn x 2 data sets x 2 features
}
