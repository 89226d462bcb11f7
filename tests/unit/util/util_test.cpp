#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <fstream>

#include "graspml/util/atomic_file.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/memory.hpp"
#include "graspml/util/parallel.hpp"
#include "graspml/util/rng.hpp"

using namespace graspml;

TEST(Rng, SameSeedSameNumbersOnEveryMachine) {
  // Reference values of xoshiro256** seeded through splitmix64 with seed 42,
  // from an independent Python implementation of the published algorithms
  // (Vigna's reference C code transcribed): they pin the stream, so a change
  // of generator, seeding or platform is noticed.
  util::Rng ref(42);
  EXPECT_EQ(ref(), 0x15780b2e0c2ec716ull);
  EXPECT_EQ(ref(), 0x6104d9866d113a7eull);
  EXPECT_EQ(ref(), 0xae17533239e499a1ull);
  util::Rng a(42), b(42);
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(a(), b());
  util::Rng c(42);
  std::uint64_t first = c();
  util::Rng d(43);
  EXPECT_NE(first, d());
  // uniform in [0, 1), below(n) in range and roughly uniform, normal moments
  util::Rng r(7);
  double sum = 0, sum2 = 0;
  int counts[5] = {};
  for (int i = 0; i < 200000; ++i) {
    double u = r.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    ++counts[r.below(5)];
    double z = r.normal();
    sum += z;
    sum2 += z * z;
  }
  for (int k = 0; k < 5; ++k) EXPECT_NEAR(counts[k] / 200000.0, 0.2, 0.01);
  EXPECT_NEAR(sum / 200000, 0.0, 0.01);
  EXPECT_NEAR(sum2 / 200000, 1.0, 0.02);
  // Independent streams differ but are reproducible.
  EXPECT_EQ(util::Rng::stream(5, 1)(), util::Rng::stream(5, 1)());
  EXPECT_NE(util::Rng::stream(5, 1)(), util::Rng::stream(5, 2)());
}

TEST(Rng, ShuffleIsAPermutation) {
  std::vector<int> v(100);
  for (int i = 0; i < 100; ++i) v[i] = i;
  util::Rng r(3);
  r.shuffle(v);
  std::vector<int> s = v;
  std::sort(s.begin(), s.end());
  for (int i = 0; i < 100; ++i) EXPECT_EQ(s[i], i);
  EXPECT_NE(v[0] * 1000 + v[1], 1);
}

TEST(Config, OverridesTypedWithSuggestions) {
  nlohmann::json c = {{"svm", {{"C", 0.4}, {"gamma", 0.03}, {"probability", true}}}, {"name", "x"}};
  util::apply_overrides(c, {"svm.C=1", "svm.probability=false", "name=y"});
  EXPECT_EQ(c["svm"]["C"], 1);
  EXPECT_EQ(c["svm"]["probability"], false);
  EXPECT_EQ(c["name"], "y");
  try {
    util::apply_overrides(c, {"svm.gama=1"});
    FAIL();
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("did you mean 'svm.gamma'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(util::apply_overrides(c, {"svm.C=abc"}), UsageError);
  EXPECT_THROW(util::apply_overrides(c, {"novalue"}), UsageError);
  EXPECT_THROW(util::parse_json_text("{\n\"a\": 1,\n}", "f.json"), DataError);
  try {
    util::parse_json_text("{\n\"a\": 1,\n}", "f.json");
  } catch (const DataError& e) {
    EXPECT_EQ(e.where(), "f.json:3");
  }
}

TEST(AtomicOutput, CommitRenamesDiscardRemoves) {
  namespace fs = std::filesystem;
  fs::path dir = fs::temp_directory_path() / ("graspml-atomic-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::string target = (dir / "out.txt").string();
  {
    util::AtomicOutput o(target);
    std::ofstream(o.temp_path()) << "half";
  }  // not committed
  EXPECT_FALSE(fs::exists(target));
  EXPECT_TRUE(fs::is_empty(dir));
  util::write_text_atomic(target, "whole");
  EXPECT_EQ(util::read_text(target), "whole");
  EXPECT_THROW(util::AtomicOutput((dir / "missing/x").string()), IoError);
  EXPECT_THROW(util::read_text((dir / "nope").string()), IoError);
  fs::remove_all(dir);
}

TEST(Parallel, CoversEveryIndexOnceAndRethrows) {
  std::vector<std::atomic<int>> hits(1000);
  util::parallel_for(1000, [&](std::size_t i) { hits[i]++; }, 2);
  for (auto& h : hits) EXPECT_EQ(h.load(), 1);
  EXPECT_THROW(util::parallel_for(10, [](std::size_t i) { if (i == 7) throw DataError("x", "boom"); }, 2), DataError);
}

TEST(DidYouMean, ClosestOrNothing) {
  EXPECT_EQ(util::did_you_mean("moments", {"moment", "histogram"}), "moment");
  EXPECT_EQ(util::did_you_mean("zzzzzz", {"moments", "histogram"}), "");
}

TEST(LoadLimit, CheckedProductAndEnvironmentOverride) {
  EXPECT_EQ(util::checked_product(3, 5), 15u);
  EXPECT_EQ(util::checked_product(0, UINT64_MAX), 0u);
  EXPECT_EQ(util::checked_product(std::uint64_t{1} << 32, std::uint64_t{1} << 32), UINT64_MAX);  // 2^64 overflows
  ::setenv("GRASPML_MAX_LOAD_BYTES", "1000", 1);
  EXPECT_EQ(util::max_load_bytes(), 1000u);
  EXPECT_NO_THROW(util::check_load_size(250, 4, "f.h5:/X", "250 values"));  // exactly at the limit
  try {
    util::check_load_size(251, 4, "f.h5:/X", "251 values");
    FAIL() << "expected a DataError";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("f.h5:/X"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("251 values would need 1004 bytes"), std::string::npos);
  }
  EXPECT_THROW(util::check_load_size(UINT64_MAX, 2, "f", "x"), DataError);  // overflowing byte count
  ::setenv("GRASPML_MAX_LOAD_BYTES", "not-a-number", 1);  // ignored: half the physical memory
  EXPECT_GT(util::max_load_bytes(), 1000u);
  ::unsetenv("GRASPML_MAX_LOAD_BYTES");
}

// ---------------------------------------------------------------- isolation

#include <csignal>

#include "graspml/util/isolate.hpp"

namespace {
using graspml::util::IsolatedOutcome;
using graspml::util::run_isolated;
using namespace std::chrono_literals;
}  // namespace

TEST(Isolation, ReportsFinishThrowCrashExitAndTimeout) {
  int parent_value = 1;
  auto ok = run_isolated([&] { parent_value = 2; }, 5s);
  EXPECT_EQ(ok.kind, IsolatedOutcome::Kind::Finished);
  EXPECT_EQ(parent_value, 1) << "the work runs in the child: the parent's memory is untouched";

  auto threw = run_isolated([] { throw std::runtime_error("bad heap id"); }, 5s);
  EXPECT_EQ(threw.kind, IsolatedOutcome::Kind::Threw);
  EXPECT_EQ(threw.message, "bad heap id");

  auto segv = run_isolated([] { std::raise(SIGSEGV); }, 5s);
  EXPECT_EQ(segv.kind, IsolatedOutcome::Kind::Crashed);
  EXPECT_EQ(segv.signal, SIGSEGV);
  EXPECT_NE(graspml::util::signal_description(segv.signal).find("SIGSEGV"), std::string::npos);

  auto exited = run_isolated([] { std::_Exit(3); }, 5s);
  EXPECT_EQ(exited.kind, IsolatedOutcome::Kind::Crashed);
  EXPECT_NE(exited.message.find("status 3"), std::string::npos);

  const auto t0 = std::chrono::steady_clock::now();
  auto hang = run_isolated(
      [] {
        for (volatile int i = 0;; i = i + 1) {
        }
      },
      300ms);
  EXPECT_EQ(hang.kind, IsolatedOutcome::Kind::TimedOut);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 5s) << "the endless child is killed at the timeout";
}
