// Recorder: ordered appends from worker threads, errors per grasp, no file
// when nothing was recorded, refusal to overwrite.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <thread>

#include "graspml/data/grasp_store.hpp"
#include "graspml/hw/recorder.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/rng.hpp"

using namespace graspml;
namespace fs = std::filesystem;

namespace {

data::HandSpec tiny_hand() {
  data::HandSpec h;
  h.name = "tiny";
  h.sensors.push_back({"pad", 2, 3, 100, "N", "pad"});
  h.joints.push_back({"opening", "m", 0, 0.1});
  return h;
}

/// Grasp i: length 2 + i % 3, values from Rng::stream(seed, i); optionally
/// fails or discards given indices; sleeps a varying time so that workers
/// finish out of order.
class FakeDriver : public hw::HandDriver {
 public:
  FakeDriver(std::size_t n, std::size_t fail_at = SIZE_MAX, std::size_t discard_at = SIZE_MAX)
      : n_(n), fail_at_(fail_at), discard_at_(discard_at), hand_(tiny_hand()) {}
  const data::HandSpec& hand() const override { return hand_; }
  std::string name() const override { return "fake"; }
  std::optional<std::size_t> grasp_count() const override { return n_; }
  std::unique_ptr<hw::HandDriver> clone() const override { return std::make_unique<FakeDriver>(*this); }
  hw::GraspResult record_grasp(std::size_t i) override {
    hw::GraspResult r;
    std::this_thread::sleep_for(std::chrono::milliseconds((i * 7) % 5));
    if (i == fail_at_) {
      r.status = hw::GraspStatus::Failed;
      r.error = "grasp " + std::to_string(i) + ": boom";
      return r;
    }
    if (i == discard_at_) {
      r.status = hw::GraspStatus::Discarded;
      return r;
    }
    util::Rng rng = util::Rng::stream(42, i);
    auto seq = data::GraspSequence::for_hand(hand_);
    seq.id = "g" + std::to_string(i);
    seq.object = i % 2 ? "box" : "cylinder";
    seq.label = rng.uniform() < 0.5 ? data::Label::Stable : data::Label::Unstable;
    for (std::size_t t = 0; t < 2 + i % 3; ++t) {
      std::vector<float> f(6);
      for (auto& v : f) v = static_cast<float>(rng.uniform(0, 100));
      std::vector<float> j{static_cast<float>(rng.uniform(0, 0.1))};
      seq.push_sample(0.01 * t, {std::span<const float>(f)}, j);
    }
    r.status = hw::GraspStatus::Recorded;
    r.sequence = std::move(seq);
    return r;
  }

 private:
  std::size_t n_, fail_at_, discard_at_;
  data::HandSpec hand_;
};

class RecorderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("graspml-rec-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const std::string& n) { return (dir_ / n).string(); }
  hw::RecorderOptions opts(const std::string& out, int threads) {
    hw::RecorderOptions o;
    o.output = out;
    o.threads = threads;
    o.progress = false;
    o.provenance.source = "test";
    o.provenance.created = "2026-01-01T00:00:00Z";
    return o;
  }
  fs::path dir_;
};

}  // namespace

TEST_F(RecorderTest, SameContentInGraspOrderForAnyThreadCount) {
  FakeDriver d(23);
  auto s1 = hw::record(d, opts(path("a.h5"), 1));
  auto s3 = hw::record(d, opts(path("b.h5"), 3));
  EXPECT_EQ(s1.recorded, 23u);
  EXPECT_EQ(s3.recorded, 23u);
  auto a = data::read_dataset(path("a.h5"));
  auto b = data::read_dataset(path("b.h5"));
  ASSERT_EQ(a.sequences.size(), 23u);
  ASSERT_EQ(b.sequences.size(), 23u);
  for (std::size_t i = 0; i < 23; ++i) {
    EXPECT_EQ(a.sequences[i].id, "g" + std::to_string(i));
    EXPECT_TRUE(a.sequences[i] == b.sequences[i]) << "sequence " << i;
    EXPECT_TRUE(a.sequences[i] == FakeDriver(23).record_grasp(i).sequence) << "sequence " << i;
  }
  EXPECT_EQ(s1.per_object.at("box")[0] + s1.per_object.at("box")[1], 11u);
  EXPECT_EQ(s1.label_counts(), s3.label_counts());
}

TEST_F(RecorderTest, FailedGraspStopsAndKeepsEarlierGrasps) {
  for (int threads : {1, 2}) {
    FakeDriver d(10, 4);
    std::string out = path("f" + std::to_string(threads) + ".h5");
    auto s = hw::record(d, opts(out, threads));
    EXPECT_EQ(s.recorded, 4u);
    EXPECT_EQ(s.failed, 1u);
    ASSERT_EQ(s.errors.size(), 1u);
    EXPECT_NE(s.errors[0].find("grasp 4"), std::string::npos);
    EXPECT_EQ(data::GraspFileReader(out).sequence_count(), 4u);
  }
}

TEST_F(RecorderTest, SkipErrorsAndDiscards) {
  FakeDriver d(8, 2, 5);
  auto o = opts(path("s.h5"), 2);
  o.stop_on_error = false;
  auto s = hw::record(d, o);
  EXPECT_EQ(s.recorded, 6u);
  EXPECT_EQ(s.failed, 1u);
  EXPECT_EQ(s.discarded, 1u);
  data::GraspFileReader r(path("s.h5"));
  ASSERT_EQ(r.sequence_count(), 6u);
  EXPECT_EQ(r.sequences()[2].id, "g3");
  EXPECT_EQ(r.sequences()[4].id, "g6");
}

TEST_F(RecorderTest, NoFileWhenTheFirstGraspFails) {
  FakeDriver d(5, 0);
  auto s = hw::record(d, opts(path("none.h5"), 1));
  EXPECT_EQ(s.recorded, 0u);
  EXPECT_FALSE(s.file_written);
  EXPECT_FALSE(fs::exists(path("none.h5")));
  for (auto& e : fs::directory_iterator(dir_)) ADD_FAILURE() << "left over: " << e.path();
}

TEST_F(RecorderTest, RefusesExistingOutputUnlessAppend) {
  FakeDriver d(3);
  hw::record(d, opts(path("x.h5"), 1));
  EXPECT_THROW(hw::record(d, opts(path("x.h5"), 1)), UsageError);
  EXPECT_THROW(hw::record(d, opts("-", 1)), UsageError);
  // Appending the same ids is refused by the store; other ids are added.
  class Shifted : public FakeDriver {
   public:
    using FakeDriver::FakeDriver;
    hw::GraspResult record_grasp(std::size_t i) override {
      auto r = FakeDriver::record_grasp(i);
      r.sequence.id += "-b";
      return r;
    }
  } d2(2);
  auto o = opts(path("x.h5"), 1);
  o.append = true;
  auto s = hw::record(d2, o);
  EXPECT_EQ(s.file_sequences, 5u);
}

TEST_F(RecorderTest, StopRequestEndsTheSessionCleanly) {
  class Stopper : public FakeDriver {
   public:
    using FakeDriver::FakeDriver;
    hw::GraspResult record_grasp(std::size_t i) override {
      if (i == 2) hw::request_stop();
      return FakeDriver::record_grasp(i);
    }
  } d(10);
  auto s = hw::record(d, opts(path("stop.h5"), 1));
  EXPECT_TRUE(s.interrupted);
  EXPECT_EQ(s.recorded, 3u);
  EXPECT_EQ(data::GraspFileReader(path("stop.h5")).sequence_count(), 3u);
}
