// The planner's robot bridge (lib/graspml/hw/plan_world): the reply parser's
// checks name the line and the field, and JsonlWorld speaks the protocol of
// docs/bridge-protocol.md ("Planning") to a scripted robot on a socket pair:
// hello, execute/result in order, errors, timeouts and a cut connection.
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <unistd.h>

#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "graspml/hw/plan_world.hpp"
#include "graspml/util/error.hpp"

using namespace graspml;
using nlohmann::json;

namespace {

const std::vector<std::string> kCh = {"d1", "d2"};

std::string message_of(const std::string& line) {
  try {
    hw::parse_plan_reply(line, "tcp://robot:7", kCh);
  } catch (const DataError& e) {
    return e.what();
  }
  return "";
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

/// A scripted robot on the other end of a socket pair: reads the planner's
/// lines and answers each with the next scripted reply (or hangs up).
struct ScriptedRobot {
  int planner_fd = -1, robot_fd = -1;
  std::vector<std::string> received;
  std::thread thread;

  explicit ScriptedRobot(std::vector<std::string> replies, std::size_t hang_up_after = 1000) {
    int sv[2];
    if (socketpair(AF_UNIX, SOCK_STREAM, 0, sv) != 0) throw std::runtime_error("socketpair");
    planner_fd = sv[0];
    robot_fd = sv[1];
    thread = std::thread([this, replies, hang_up_after] {
      std::string buf;
      std::size_t answered = 0;
      char c;
      while (::read(robot_fd, &c, 1) == 1) {
        if (c != '\n') {
          buf += c;
          continue;
        }
        received.push_back(buf);
        buf.clear();
        if (answered == hang_up_after) break;
        if (answered < replies.size()) {
          const std::string r = replies[answered++] + "\n";
          if (::write(robot_fd, r.data(), r.size()) < 0) break;
        }
      }
      ::close(robot_fd);
    });
  }
  ~ScriptedRobot() {
    if (thread.joinable()) thread.join();
  }
};

hw::JsonlWorldOptions opts() {
  hw::JsonlWorldOptions o;
  o.endpoint = "tcp://127.0.0.1:0";
  o.object = "rect6x2";
  o.channels = kCh;
  o.connect_timeout_s = 5;
  o.reply_timeout_s = 5;
  return o;
}

}  // namespace

TEST(PlanReply, ParsesResultsWithNamedOrOrderedMeasurements) {
  auto r = hw::parse_plan_reply(R"({"type":"result","version":1,"id":3,"measurement":{"d2":0.25,"d1":-1.5},"stable":true,"quality":0.7})",
                                "x:1", kCh);
  EXPECT_EQ(r.kind, hw::PlanReply::Kind::result);
  EXPECT_EQ(r.id, 3u);
  ASSERT_EQ(r.outcome.measurement.size(), 2);
  EXPECT_DOUBLE_EQ(r.outcome.measurement[0], -1.5);  // model order, not line order
  EXPECT_DOUBLE_EQ(r.outcome.measurement[1], 0.25);
  EXPECT_TRUE(r.outcome.stable);
  EXPECT_DOUBLE_EQ(r.outcome.quality, 0.7);
  r = hw::parse_plan_reply(R"({"type":"result","version":1,"id":4,"measurement":[1,2],"stable":false})", "x:2", kCh);
  EXPECT_DOUBLE_EQ(r.outcome.measurement[1], 2.0);
  EXPECT_FALSE(r.outcome.stable);
  EXPECT_DOUBLE_EQ(r.outcome.quality, 0.0);  // no quality: the outcome itself
  r = hw::parse_plan_reply(R"({"type":"hello","version":1,"robot":"lab arm"})", "x:3", kCh);
  EXPECT_EQ(r.kind, hw::PlanReply::Kind::hello);
  EXPECT_EQ(r.robot, "lab arm");
  r = hw::parse_plan_reply(R"({"type":"error","version":1,"id":2,"message":"out of reach"})", "x:4", kCh);
  EXPECT_EQ(r.kind, hw::PlanReply::Kind::error);
  EXPECT_EQ(r.message, "out of reach");
}

TEST(PlanReply, MalformedLinesNameTheLineAndTheField) {
  const std::string ok_tail = R"("measurement":[1,2],"stable":true})";
  struct Case {
    std::string line, expect;
  } cases[] = {
      {"{not json", "not JSON"},
      {"[1,2]", "expected a JSON object"},
      {R"({"type":"result","id":1,)" + ok_tail, "missing field 'version'"},
      {R"({"type":"result","version":2,"id":1,)" + ok_tail, "version 2 is not supported"},
      {R"({"version":1,"id":1,)" + ok_tail, "missing field 'type'"},
      {R"({"type":"done","version":1,"id":1,)" + ok_tail, "unknown type 'done'"},
      {R"({"type":"result","version":1,)" + ok_tail, "missing field 'id'"},
      {R"({"type":"result","version":1,"id":-1,)" + ok_tail, "'id' must be a non-negative integer"},
      {R"({"type":"result","version":1,"id":1,"stable":true})", "missing field 'measurement'"},
      {R"({"type":"result","version":1,"id":1,"measurement":[1],"stable":true})", "has 1 values, expected 2"},
      {R"({"type":"result","version":1,"id":1,"measurement":{"d1":1},"stable":true})", "channel 'd2' is missing"},
      {R"({"type":"result","version":1,"id":1,"measurement":{"d1":1,"d2":2,"d3":3},"stable":true})", "unknown measurement channel 'd3'"},
      {R"({"type":"result","version":1,"id":1,"measurement":[1,"a"],"stable":true})", "measurement 'd2' must be a number"},
      {R"({"type":"result","version":1,"id":1,"measurement":[1,1e999],"stable":true})", "not JSON"},
      {R"({"type":"result","version":1,"id":1,"measurement":"1,2","stable":true})", "must be an object"},
      {R"({"type":"result","version":1,"id":1,"measurement":[1,2]})", "missing field 'stable'"},
      {R"({"type":"result","version":1,"id":1,"measurement":[1,2],"stable":"yes"})", "'stable' must be true or false"},
      {R"({"type":"result","version":1,"id":1,"measurement":[1,2],"stable":true,"quality":"high"})", "'quality'"},
      {R"({"type":"error","version":1,"id":1})", "needs a string field 'message'"},
      {R"({"type":"hello","version":1,"robot":5})", "'robot' must be a string"},
  };
  for (const auto& c : cases) {
    const std::string m = message_of(c.line);
    EXPECT_TRUE(contains(m, c.expect)) << c.line << " -> " << m;
    EXPECT_TRUE(contains(m, "tcp://robot:7")) << m;
  }
}

TEST(PlanRequests, AreOneLineOfVersionedJson) {
  const json h = json::parse(hw::plan_hello_line("cyl", kCh));
  EXPECT_EQ(h["type"], "hello");
  EXPECT_EQ(h["version"], 1);
  EXPECT_EQ(h["channels"], json(kCh));
  const std::string e = hw::plan_execute_line(5, {0.5, -0.25, 12});
  EXPECT_EQ(e.find('\n'), std::string::npos);
  const json j = json::parse(e);
  EXPECT_EQ(j["type"], "execute");
  EXPECT_EQ(j["id"], 5);
  EXPECT_DOUBLE_EQ(j["grasp"]["x"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(j["grasp"]["y"].get<double>(), -0.25);
  EXPECT_DOUBLE_EQ(j["grasp"]["theta_deg"].get<double>(), 12);
}

TEST(JsonlWorld, SpeaksHelloThenOneReplyPerGraspAndSaysBye) {
  ScriptedRobot robot({R"({"type":"hello","version":1,"robot":"scripted"})",
                       R"({"type":"result","version":1,"id":1,"measurement":[0.1,0.2],"stable":false})",
                       R"({"type":"result","version":1,"id":2,"measurement":{"d1":0.3,"d2":0.4},"stable":true,"quality":0.9})"});
  {
    hw::JsonlWorld w(opts(), robot.planner_fd, robot.planner_fd);
    const auto a = w.execute({1, 2, 3});
    EXPECT_EQ(w.robot(), "scripted");
    EXPECT_FALSE(a.stable);
    EXPECT_DOUBLE_EQ(a.measurement[1], 0.2);
    const auto b = w.execute({4, 5, 6});
    EXPECT_TRUE(b.stable);
    EXPECT_DOUBLE_EQ(b.quality, 0.9);
    EXPECT_DOUBLE_EQ(b.measurement[0], 0.3);
    EXPECT_NE(w.describe().find("scripted"), std::string::npos);
  }
  ::shutdown(robot.planner_fd, SHUT_RDWR);
  robot.thread.join();
  ::close(robot.planner_fd);
  ASSERT_EQ(robot.received.size(), 4u);
  EXPECT_EQ(json::parse(robot.received[0])["type"], "hello");
  EXPECT_EQ(json::parse(robot.received[1])["id"], 1);
  EXPECT_DOUBLE_EQ(json::parse(robot.received[2])["grasp"]["theta_deg"].get<double>(), 6);
  EXPECT_EQ(json::parse(robot.received[3])["type"], "bye");
}

TEST(JsonlWorld, RobotErrorWrongIdAndCutConnection) {
  {
    ScriptedRobot robot({R"({"type":"hello","version":1})", R"({"type":"error","version":1,"id":1,"message":"out of reach"})"});
    hw::JsonlWorld w(opts(), robot.planner_fd, robot.planner_fd);
    try {
      w.execute({0, 0, 0});
      FAIL();
    } catch (const IoError& e) {
      EXPECT_TRUE(contains(e.what(), "could not execute grasp 1: out of reach")) << e.what();
    }
    ::shutdown(robot.planner_fd, SHUT_RDWR);
  }
  {
    ScriptedRobot robot({R"({"type":"hello","version":1})", R"({"type":"result","version":1,"id":7,"measurement":[1,2],"stable":true})"});
    hw::JsonlWorld w(opts(), robot.planner_fd, robot.planner_fd);
    try {
      w.execute({0, 0, 0});
      FAIL();
    } catch (const DataError& e) {
      EXPECT_TRUE(contains(e.what(), "reply for id 7, expected id 1")) << e.what();
      EXPECT_TRUE(contains(e.what(), ":2")) << e.what();  // the robot's second line
    }
    ::shutdown(robot.planner_fd, SHUT_RDWR);
  }
  {
    // The robot answers hello and grasp 1, then hangs up while grasp 2 runs.
    ScriptedRobot robot({R"({"type":"hello","version":1})", R"({"type":"result","version":1,"id":1,"measurement":[1,2],"stable":false})"},
                        2);
    hw::JsonlWorld w(opts(), robot.planner_fd, robot.planner_fd);
    w.execute({0, 0, 0});
    try {
      w.execute({1, 0, 0});
      FAIL();
    } catch (const IoError& e) {
      EXPECT_TRUE(contains(e.what(), "closed the connection")) << e.what();
      EXPECT_TRUE(contains(e.what(), "grasp 2")) << e.what();
    }
  }
}

TEST(JsonlWorld, SilentRobotTimesOut) {
  int sv[2];
  ASSERT_EQ(socketpair(AF_UNIX, SOCK_STREAM, 0, sv), 0);
  auto o = opts();
  o.connect_timeout_s = 0.2;
  hw::JsonlWorld w(o, sv[0], sv[0]);
  try {
    w.execute({0, 0, 0});
    FAIL();
  } catch (const IoError& e) {
    EXPECT_TRUE(contains(e.what(), "no reply from the robot within")) << e.what();
    EXPECT_TRUE(contains(e.what(), "hello")) << e.what();
  }
  ::close(sv[0]);
  ::close(sv[1]);
}

TEST(JsonlWorld, BadEndpointsAreUsageErrors) {
  auto o = opts();
  o.endpoint = "udp://1.2.3.4:5";
  EXPECT_THROW(hw::JsonlWorld{o}, UsageError);
  o.endpoint = "tcp://example.org:5";
  EXPECT_THROW(hw::JsonlWorld{o}, UsageError);
  o.endpoint = "tcp://127.0.0.1:0";
  o.reply_timeout_s = 0;
  EXPECT_THROW(hw::JsonlWorld{o}, UsageError);
}
