// Agresti–Coull, normal quantile and McNemar against independent references
// (statsmodels / scipy: tests/fixtures/eval/make_stats_fixture.py), and the
// best / worst marking on constructed rows.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "graspml/eval/stats.hpp"
#include "graspml/util/error.hpp"

using namespace graspml;
using namespace graspml::eval;

namespace {
nlohmann::json reference() {
  std::ifstream in(GRASPML_FIXTURES "/eval/stats_reference.json");
  return nlohmann::json::parse(in);
}
RowEntry entry(std::size_t correct, std::size_t n) { return RowEntry{true, correct, n, nullptr}; }
}  // namespace

TEST(AgrestiCoull, MatchesStatsmodels) {
  const auto ref = reference();
  ASSERT_GE(ref["agresti_coull"].size(), 40u);
  for (const auto& c : ref["agresti_coull"]) {
    const Interval iv = agresti_coull_interval(c["x"], c["n"], c["confidence"]);
    EXPECT_NEAR(iv.lo, c["lo"].get<double>(), 1e-12) << c.dump();
    EXPECT_NEAR(iv.hi, c["hi"].get<double>(), 1e-12) << c.dump();
  }
}

TEST(AgrestiCoull, HandComputedExample) {
  // x = 75, n = 100, z = 1.959963984540054: n~ = 103.8414588, p~ = 76.9207294 / 103.8414588
  // = 0.7407515, half width = z sqrt(p~(1-p~)/n~) = 0.0842863 -> [0.6564653, 0.8250379].
  const Interval iv = agresti_coull_interval(75, 100);
  EXPECT_NEAR(iv.lo, 0.6564653, 1e-7);
  EXPECT_NEAR(iv.hi, 0.8250379, 1e-7);
  EXPECT_EQ(agresti_coull_interval(0, 0).lo, 0.0);
  EXPECT_EQ(agresti_coull_interval(0, 0).hi, 1.0);
  EXPECT_THROW(agresti_coull_interval(5, 4), UsageError);
  EXPECT_THROW(agresti_coull_interval(1, 4, 1.0), UsageError);
}

TEST(NormalQuantile, MatchesScipy) {
  const auto ref = reference();  // a range-for over reference()[...] would dangle
  // 1e-9 relative: near p = 1 the tail works with 1 - p, whose double
  // representation already carries ~1e-16 / 1e-7 relative error (clang and
  // gcc differ there by 1e-11).
  for (const auto& q : ref["normal_quantile"])
    EXPECT_NEAR(normal_quantile(q["p"]), q["z"].get<double>(), 1e-9 * std::max(1.0, std::abs(q["z"].get<double>())))
        << q.dump();
  EXPECT_THROW(normal_quantile(0.0), UsageError);
  EXPECT_THROW(normal_quantile(1.0), UsageError);
}

TEST(McNemar, MatchesScipyBinomtest) {
  const auto ref = reference();  // a range-for over reference()[...] would dangle
  for (const auto& m : ref["mcnemar_exact"])
    EXPECT_NEAR(mcnemar_exact_p(m["b"], m["c"]), m["p"].get<double>(), 1e-10) << m.dump();
}

TEST(MarkRow, BestAndWorstByNonOverlappingIntervals) {
  // A [0.880, 0.917] and B [0.858, 0.899] overlap; C [0.671, 0.727] is below both.
  const auto m = mark_row({entry(900, 1000), entry(880, 1000), entry(700, 1000)}, Significance::Intervals);
  EXPECT_EQ(m, (std::vector<Mark>{Mark::Best, Mark::Best, Mark::Worst}));
}

TEST(MarkRow, NothingMarkedWithoutSignificantDifference) {
  const auto m = mark_row({entry(50, 100), entry(52, 100), entry(55, 100)}, Significance::Intervals);
  EXPECT_EQ(m, (std::vector<Mark>(3, Mark::None)));
  // One present entry (others "-") is never marked.
  RowEntry absent;
  EXPECT_EQ(mark_row({entry(90, 100), absent}, Significance::Intervals), (std::vector<Mark>(2, Mark::None)));
}

TEST(MarkRow, WorstIncludesEntriesIndistinguishableFromTheBottom) {
  // top 95/100 [0.886, 0.981]; 80/100 [0.711, 0.866] differs from the top but
  // overlaps the bottom 70/100 [0.604, 0.781]: both worst. Absent stays unmarked.
  RowEntry absent;
  const auto m = mark_row({entry(95, 100), absent, entry(80, 100), entry(70, 100)}, Significance::Intervals);
  EXPECT_EQ(m, (std::vector<Mark>{Mark::Best, Mark::None, Mark::Worst, Mark::Worst}));
}

TEST(MarkRow, TiesAtTheTopAreAllBest) {
  const auto m = mark_row({entry(450, 500), entry(300, 500), entry(450, 500)}, Significance::Intervals);
  EXPECT_EQ(m, (std::vector<Mark>{Mark::Best, Mark::Worst, Mark::Best}));
}

TEST(MarkRow, McNemarDetectsPairedDifferenceIntervalsMiss) {
  // 200 samples: A right on 180, B right on a subset of 165 of those (b = 15, c = 0).
  std::vector<std::uint8_t> ha(200, 0), hb(200, 0);
  for (int i = 0; i < 180; ++i) ha[i] = 1;
  for (int i = 0; i < 165; ++i) hb[i] = 1;
  RowEntry a{true, 180, 200, &ha}, b{true, 165, 200, &hb};
  EXPECT_EQ(mark_row({a, b}, Significance::Intervals), (std::vector<Mark>(2, Mark::None)));
  EXPECT_EQ(mark_row({a, b}, Significance::McNemar), (std::vector<Mark>{Mark::Best, Mark::Worst}));
  // Same rates but disagreements balanced (b = c): McNemar finds no difference.
  std::vector<std::uint8_t> hc(ha);
  std::vector<std::uint8_t> hd(ha);
  for (int i = 0; i < 10; ++i) hd[i] = 0;
  for (int i = 180; i < 190; ++i) hd[i] = 1;
  RowEntry c{true, 180, 200, &hc}, d{true, 180, 200, &hd};
  EXPECT_EQ(mark_row({c, d}, Significance::McNemar), (std::vector<Mark>(2, Mark::None)));
}

TEST(Significance, Parse) {
  EXPECT_EQ(parse_significance("intervals"), Significance::Intervals);
  EXPECT_EQ(parse_significance("mcnemar"), Significance::McNemar);
  EXPECT_THROW(parse_significance("ttest"), UsageError);
}
