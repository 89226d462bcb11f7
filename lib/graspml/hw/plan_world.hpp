#pragma once
/// plan's world on a real robot behind the JSON-Lines bridge
/// (`grasp-ml plan run --world jsonl:tcp://HOST:PORT` or `--world jsonl:-`):
/// the planner sends the grasp it chose, the robot executes it (move, close,
/// lift test, release) and replies with the measurement T* and the outcome.
/// docs/bridge-protocol.md, section "Planning", is the contract; version 1:
///
///   planner → robot  {"type":"hello","version":1,"object":"cyl","channels":["j0",...]}
///   robot → planner  {"type":"hello","version":1,"robot":"lab arm"}
///   planner → robot  {"type":"execute","version":1,"id":1,"grasp":{"x":0.01,"y":-0.02,"theta_deg":15}}
///   robot → planner  {"type":"result","version":1,"id":1,"measurement":{"j0":0.4,...},"stable":true,"quality":0.8}
///                 or {"type":"error","version":1,"id":1,"message":"out of reach"}
///   planner → robot  {"type":"bye","version":1}      (when the run ends)
///
/// Every reply is checked (version, type, id, every channel once, finite
/// numbers, a boolean outcome); a bad line is a DataError naming the
/// endpoint and line number. A robot that does not answer within the reply
/// timeout, or a connection that is cut, is an IoError saying which grasp was
/// in flight. The planner never sees any of this: it calls execute().
#if GRASPML_HW_HAS_PLAN
#include <cstdint>
#include <string>
#include <vector>

#include "graspml/plan/world.hpp"

namespace graspml::hw {

inline constexpr int kPlanProtocolVersion = 1;

/// One parsed robot line.
struct PlanReply {
  enum class Kind { hello, result, error };
  Kind kind = Kind::result;
  std::uint64_t id = 0;        ///< result, error
  plan::GraspOutcome outcome;  ///< result: measurement in `channels` order
  std::string robot;           ///< hello: the robot's name (optional)
  std::string message;         ///< error: why the robot could not execute the grasp
};

/// Parse one line from the robot. `channels` are the object model's
/// measurement names; `measurement` is either an object {name: value} with
/// exactly these names or an array of that many numbers in this order.
/// DataError(where, ...) for anything else (`where` = "endpoint:line").
PlanReply parse_plan_reply(const std::string& line, const std::string& where, const std::vector<std::string>& channels);

/// The request lines (without the newline).
std::string plan_hello_line(const std::string& object, const std::vector<std::string>& channels);
std::string plan_execute_line(std::uint64_t id, const plan::Pose& g);
std::string plan_bye_line();

struct JsonlWorldOptions {
  std::string endpoint = "-";  ///< "-" (requests on stdout, replies on stdin) or "tcp://HOST:PORT" (listen, one connection)
  std::string object;          ///< the object model's name, sent in hello
  std::vector<std::string> channels;
  double connect_timeout_s = 60;  ///< wait for the robot to connect and say hello
  double reply_timeout_s = 120;   ///< wait for one grasp's reply
};

class JsonlWorld final : public plan::World {
 public:
  /// Opens the endpoint (for TCP: binds and listens; the robot may connect
  /// any time until the first grasp). UsageError for a bad endpoint, IoError
  /// when the address cannot be listened on.
  explicit JsonlWorld(JsonlWorldOptions opt);
  /// Over already open descriptors (tests; `-` uses 0 and 1).
  JsonlWorld(JsonlWorldOptions opt, int in_fd, int out_fd);
  ~JsonlWorld() override;  ///< sends bye when connected

  std::string describe() const override;
  plan::GraspOutcome execute(const plan::Pose& g) override;
  /// The TCP port listened on (useful with port 0), 0 for descriptors.
  int port() const { return port_; }
  /// The robot's name from its hello ("" before the first grasp).
  const std::string& robot() const { return robot_; }

 private:
  void connect();
  void send(const std::string& line, const std::string& what);
  /// The next non-blank line; IoError on timeout or a closed stream.
  std::string read_line(double timeout_s, const std::string& waiting_for, const char* timeout_key);
  std::string where() const;

  JsonlWorldOptions opt_;
  int in_ = -1, out_ = -1, listen_fd_ = -1, port_ = 0;
  bool own_ = false, hello_done_ = false;
  std::string buf_, robot_;
  std::size_t line_no_ = 0;
  std::uint64_t next_id_ = 1;
};

/// Register "jsonl" with plan::register_world: options["jsonl"] may hold
/// connect_timeout_s and reply_timeout_s (configs/plan.json "world").
void register_plan_world();

}  // namespace graspml::hw
#endif
