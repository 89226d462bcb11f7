// The Mean row of the result matrix (Tables 4.4/4.5): marked by the data-set
// rows' rule (non-overlapping Agresti–Coull intervals) on the pooled counts
// Σ correct / Σ tested, on constructed results whose intervals are known.
#include <gtest/gtest.h>

#include "graspml/eval/report.hpp"

using namespace graspml::eval;

namespace {
// One feature, units of 1,000 samples, classifiers "svm", "knn", "gmm"; rates[c][u]
// correct out of n (n = 0: the cell is skipped).
Results make(const std::vector<std::vector<std::pair<std::size_t, std::size_t>>>& counts) {
  Results r;
  r.provenance = {{"config", {{"significance", "intervals"}, {"confidence", 0.95}}}};
  r.features = {"moments"};
  r.classifiers = {"svm", "knn", "gmm"};
  const std::size_t units = counts[0].size();
  for (std::size_t u = 0; u < units; ++u) {
    UnitInfo ui;
    ui.id = ui.label = ui.dataset = "D" + std::to_string(u + 1);
    r.units.push_back(ui);
  }
  for (std::size_t c = 0; c < counts.size(); ++c)
    for (std::size_t u = 0; u < units; ++u) {
      CellResult cell;
      cell.correct = counts[c][u].first;
      cell.n = counts[c][u].second;
      cell.ok = cell.n > 0;
      if (!cell.ok) cell.reason = "skipped";
      r.cells[r.cell_index(u, 0, c)] = cell;
    }
  return r;
}

std::string mean_line(const std::string& md) {
  const auto at = md.find("| Mean, Moments |");
  EXPECT_NE(at, std::string::npos) << md;
  return md.substr(at, md.find('\n', at) - at);
}
}  // namespace

TEST(MeanRow, OverlappingPooledIntervalsMarkNothing) {
  // Means 70.0 / 69.0 / 68.5 %: ranking alone would mark SVM bold and GMM
  // italic. Pooled: 140/200, 138/200, 137/200; intervals ≈ [63.3, 75.9],
  // [62.3, 75.0], [61.8, 74.5] all overlap, so nothing is marked.
  const auto r = make({{{90, 100}, {50, 100}}, {{70, 100}, {68, 100}}, {{69, 100}, {68, 100}}});
  const auto m = mean_rows(r);
  ASSERT_EQ(m.size(), 1u);
  EXPECT_NEAR(m[0].mean[0], 0.70, 1e-12);
  EXPECT_EQ(m[0].pooled[0].correct, 140u);
  EXPECT_EQ(m[0].pooled[0].n, 200u);
  EXPECT_EQ(m[0].marks, (std::vector<Mark>{Mark::None, Mark::None, Mark::None}));
  EXPECT_EQ(mean_line(render_matrix_markdown(r)), "| Mean, Moments | 70.0% | 69.0% | 68.5% |");
}

TEST(MeanRow, PooledCountsDecideBestAndWorst) {
  // Pooled 1700/2000 = 85 % [83.4, 86.5], 1300/2000 = 65 % [62.9, 67.1] and
  // 1360/2000 = 68 % [65.9, 70.0]: SVM best; KNN and GMM overlap each other
  // and not SVM, so both are worst.
  const auto r = make({{{900, 1000}, {800, 1000}}, {{700, 1000}, {600, 1000}}, {{680, 1000}, {680, 1000}}});
  const auto m = mean_rows(r);
  EXPECT_EQ(m[0].marks, (std::vector<Mark>{Mark::Best, Mark::Worst, Mark::Worst}));
  EXPECT_EQ(mean_line(render_matrix_markdown(r)), "| Mean, Moments | **85.0%** | *65.0%* | *68.0%* |");
}

TEST(MeanRow, EntryOverlappingTheTopIsBest) {
  // 80 % [77.4, 82.4] and 76 % [73.3, 78.5] overlap; 76 % and 72 % [69.1, 74.7]
  // overlap; 80 % and 72 % do not: SVM best, KNN best too (not significantly
  // different from the top, the rule of the data-set rows), GMM worst.
  const auto r = make({{{400, 500}, {400, 500}}, {{380, 500}, {380, 500}}, {{360, 500}, {360, 500}}});
  EXPECT_EQ(mean_rows(r)[0].marks, (std::vector<Mark>{Mark::Best, Mark::Best, Mark::Worst}));
}

TEST(MeanRow, PoolsOnlyTheUnitsWithAResult) {
  // GMM is skipped on D2: its pool is D1 alone (450/500 = 90 % [87.0, 92.3]),
  // SVM's is 900/1000 (90 %) and KNN's 1000/1500 = 66.7 %: SVM and GMM best, KNN worst.
  const auto r = make({{{450, 500}, {450, 500}}, {{300, 500}, {700, 1000}}, {{450, 500}, {0, 0}}});
  const auto m = mean_rows(r);
  EXPECT_EQ(m[0].pooled[2].n, 500u);
  EXPECT_EQ(m[0].pooled[1].correct, 1000u);
  EXPECT_EQ(m[0].marks, (std::vector<Mark>{Mark::Best, Mark::Worst, Mark::Best}));
}
