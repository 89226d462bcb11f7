// The weiss: driver in-process against the shipped emulator
// (tools/hw_emulator.cpp), with the operator's answers scripted through the
// injectable std::istream. Skipped when the emulator is not built next to
// this test (build/tools/graspml-hw-emulator). Runs under the sanitizers in
// the ASan build together with an instrumented emulator.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "graspml/data/grasp_store.hpp"
#include "graspml/hw/recorder.hpp"
#include "graspml/hw/weiss_driver.hpp"
#include "graspml/util/error.hpp"

using namespace graspml;
using namespace graspml::hw;
namespace fs = std::filesystem;

namespace {

std::string emulator_path() {
  std::error_code ec;
  fs::path self = fs::read_symlink("/proc/self/exe", ec);
  return (self.parent_path() / ".." / ".." / "tools" / "graspml-hw-emulator").lexically_normal().string();
}

/// Runs the emulator as a child process; kills exactly that child at the end.
class Emulator {
 public:
  explicit Emulator(std::vector<std::string> args) {
    int out[2];
    if (pipe(out) != 0) return;
    pid_ = fork();
    if (pid_ == 0) {
      dup2(out[1], 1);
      close(out[0]);
      close(out[1]);
      std::vector<std::string> all = {emulator_path(), "--exit-after", "60"};
      all.insert(all.end(), args.begin(), args.end());
      std::vector<char*> argv;
      for (auto& a : all) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(argv[0], argv.data());
      _exit(127);
    }
    close(out[1]);
    std::string line;
    char c;
    while (read(out[0], &c, 1) == 1 && c != '\n') line += c;
    close(out[0]);
    auto j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_object()) {
      dsa_ = j["dsa"];
      port_ = j["wsg_port"];
    }
  }
  ~Emulator() {
    if (pid_ > 0) {
      kill(pid_, SIGTERM);
      int st = 0;
      waitpid(pid_, &st, 0);
    }
  }
  bool ok() const { return port_ > 0; }
  std::string spec(const std::string& extra = "") const {
    return "wsg=127.0.0.1:" + std::to_string(port_) + ",dsa=" + dsa_ +
           ",home=false,hold=0.1,fps=50,wsg.grasp_speed_mm_s=300,wsg.release_speed_mm_s=400,faults.reconnect_delay_s=0.1" +
           (extra.empty() ? "" : "," + extra);
  }

 private:
  pid_t pid_ = -1;
  std::string dsa_;
  int port_ = 0;
};

class WeissEmulatorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(emulator_path())) GTEST_SKIP() << "emulator not built: " << emulator_path();
    setenv("GRASPML_CONFIG_DIR", (std::string(GRASPML_SOURCE_DIR) + "/configs").c_str(), 0);
    dir_ = fs::temp_directory_path() / ("graspml-weiss-" + std::to_string(getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  fs::path dir_;
};

}  // namespace

TEST_F(WeissEmulatorTest, ScriptedOperatorRecordsLabelledGrasps) {
  Emulator emu({"--object-width", "35,50", "--quirk", "rle"});
  ASSERT_TRUE(emu.ok());
  std::istringstream answers("\ns\nbottle\nu\n\nd\nq\n");
  std::ostringstream prompts;
  std::vector<std::string> warnings;
  WeissOptions o;
  o.spec = emu.spec();
  o.operator_in = &answers;
  o.operator_out = &prompts;
  o.warn = [&](const std::string& m) { warnings.push_back(m); };
  RecordSummary sum;
  const std::string out = (dir_ / "g.h5").string();
  {
    WeissDriver d(o);
    EXPECT_EQ(d.hand().name, "wrt102");
    RecorderOptions ro;
    ro.output = out;
    ro.progress = false;
    sum = record(d, ro);
  }
  EXPECT_EQ(sum.recorded, 2u);
  EXPECT_EQ(sum.discarded, 1u);
  EXPECT_NE(prompts.str().find("label it [s]table, [u]nstable or [d]iscard"), std::string::npos);
  data::GraspFileReader r(out);
  ASSERT_EQ(r.sequence_count(), 2u);
  auto a = r.read_sequence(0), b = r.read_sequence(1);
  EXPECT_EQ(a.label, data::Label::Stable);
  EXPECT_EQ(b.label, data::Label::Unstable);
  EXPECT_EQ(b.object, "bottle");
  EXPECT_FLOAT_EQ(a.joints.back(), 35.f);
  EXPECT_FLOAT_EQ(b.joints.back(), 50.f);
  EXPECT_GT(a.frame(r.hand(), 0, a.length() - 1).maxCoeff(), 1000.f);
  EXPECT_DOUBLE_EQ(a.extra["contact_width_mm"].get<double>(), 35.0);
  ASSERT_FALSE(warnings.empty());
  EXPECT_NE(warnings.back().find("2 recorded, 1 discarded"), std::string::npos) << warnings.back();
}

TEST_F(WeissEmulatorTest, DisconnectEndsTheGraspAndExitKeepsEarlierOnes) {
  Emulator emu({"--wsg-disconnect-in-grasp", "2"});
  ASSERT_TRUE(emu.ok());
  std::istringstream answers("\ns\n\n\n");
  std::ostringstream prompts;
  std::vector<std::string> warnings;
  WeissOptions o;
  o.spec = emu.spec("on_lost=exit");
  o.operator_in = &answers;
  o.operator_out = &prompts;
  o.warn = [&](const std::string& m) { warnings.push_back(m); };
  const std::string out = (dir_ / "g.h5").string();
  WeissDriver d(o);
  RecorderOptions ro;
  ro.output = out;
  ro.progress = false;
  auto sum = record(d, ro);
  EXPECT_EQ(sum.recorded, 1u);
  EXPECT_EQ(sum.failed, 1u);
  ASSERT_EQ(sum.errors.size(), 1u);
  EXPECT_NE(sum.errors[0].find("grasp 2 discarded: WSG gripper"), std::string::npos) << sum.errors[0];
  EXPECT_NE(sum.errors[0].find("1 earlier grasp(s) are kept"), std::string::npos);
  EXPECT_EQ(data::GraspFileReader(out).sequence_count(), 1u);
}

TEST_F(WeissEmulatorTest, WrongPortFailsInTheConstructor) {
  Emulator emu({});
  ASSERT_TRUE(emu.ok());
  std::istringstream answers("");
  WeissOptions o;
  o.spec = "wsg=127.0.0.1:1,dsa=/dev/null";
  o.operator_in = &answers;
  EXPECT_THROW({ WeissDriver d(o); }, IoError);
}
