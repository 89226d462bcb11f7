#include "graspml/hw/plan_world.hpp"

#if GRASPML_HW_HAS_PLAN
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <iostream>
#include <nlohmann/json.hpp>

#include "graspml/hw/device_io.hpp"
#include "graspml/util/error.hpp"

namespace graspml::hw {
using nlohmann::json;

namespace {

// Lines longer than this are not replies (a robot streaming garbage would
// otherwise grow the buffer without bound).
constexpr std::size_t kMaxLine = 1 << 20;

double finite_number(const json& v, const std::string& where, const std::string& what) {
  if (!v.is_number()) throw DataError(where, what + " must be a number, got " + std::string(v.type_name()));
  const double d = v.get<double>();
  if (!std::isfinite(d)) throw DataError(where, what + " is not finite");
  return d;
}

std::uint64_t reply_id(const json& j, const std::string& where) {
  if (!j.contains("id")) throw DataError(where, "missing field 'id' (the id of the execute request answered)");
  const json& v = j["id"];
  if (!v.is_number_unsigned()) throw DataError(where, "'id' must be a non-negative integer");
  return v.get<std::uint64_t>();
}

}  // namespace

PlanReply parse_plan_reply(const std::string& line, const std::string& where, const std::vector<std::string>& channels) {
  json j;
  try {
    j = json::parse(line);
  } catch (const json::exception& e) {
    throw DataError(where, std::string("not JSON: ") + e.what());
  }
  if (!j.is_object()) throw DataError(where, "expected a JSON object, got " + std::string(j.type_name()));
  if (!j.contains("version")) throw DataError(where, "missing field 'version' (this planner speaks version 1)");
  if (!j["version"].is_number_integer() || j["version"].get<long long>() != kPlanProtocolVersion)
    throw DataError(where, "protocol version " + j["version"].dump() + " is not supported (this planner speaks version " +
                               std::to_string(kPlanProtocolVersion) + ")");
  if (!j.contains("type") || !j["type"].is_string())
    throw DataError(where, "missing field 'type' (expected \"hello\", \"result\" or \"error\")");
  const std::string type = j["type"].get<std::string>();
  PlanReply r;
  if (type == "hello") {
    r.kind = PlanReply::Kind::hello;
    if (j.contains("robot")) {
      if (!j["robot"].is_string()) throw DataError(where, "'robot' must be a string");
      r.robot = j["robot"].get<std::string>();
    }
    return r;
  }
  if (type == "error") {
    r.kind = PlanReply::Kind::error;
    r.id = reply_id(j, where);
    if (!j.contains("message") || !j["message"].is_string())
      throw DataError(where, "an error reply needs a string field 'message'");
    r.message = j["message"].get<std::string>();
    return r;
  }
  if (type != "result") throw DataError(where, "unknown type '" + type + "' (expected \"hello\", \"result\" or \"error\")");
  r.kind = PlanReply::Kind::result;
  r.id = reply_id(j, where);
  if (!j.contains("measurement")) throw DataError(where, "missing field 'measurement'");
  const json& m = j["measurement"];
  const std::size_t n = channels.size();
  r.outcome.measurement.resize(static_cast<Eigen::Index>(n));
  if (m.is_array()) {
    if (m.size() != n)
      throw DataError(where, "'measurement' has " + std::to_string(m.size()) + " values, expected " + std::to_string(n));
    for (std::size_t k = 0; k < n; ++k)
      r.outcome.measurement[static_cast<Eigen::Index>(k)] = finite_number(m[k], where, "measurement '" + channels[k] + "'");
  } else if (m.is_object()) {
    for (auto it = m.begin(); it != m.end(); ++it)
      if (std::find(channels.begin(), channels.end(), it.key()) == channels.end()) {
        std::string all;
        for (const auto& c : channels) all += (all.empty() ? "" : ", ") + c;
        throw DataError(where, "unknown measurement channel '" + it.key() + "' (the object model has " + all + ")");
      }
    for (std::size_t k = 0; k < n; ++k) {
      if (!m.contains(channels[k])) throw DataError(where, "measurement channel '" + channels[k] + "' is missing");
      r.outcome.measurement[static_cast<Eigen::Index>(k)] =
          finite_number(m[channels[k]], where, "measurement '" + channels[k] + "'");
    }
  } else {
    throw DataError(where, "'measurement' must be an object {channel: value} or an array of numbers");
  }
  if (!j.contains("stable")) throw DataError(where, "missing field 'stable' (true if the grasp held in the lift test)");
  if (!j["stable"].is_boolean()) throw DataError(where, "'stable' must be true or false");
  r.outcome.stable = j["stable"].get<bool>();
  if (j.contains("quality") && !j["quality"].is_null()) {
    r.outcome.quality = finite_number(j["quality"], where, "'quality'");
  } else {
    r.outcome.quality = r.outcome.stable ? 1.0 : 0.0;
  }
  return r;
}

std::string plan_hello_line(const std::string& object, const std::vector<std::string>& channels) {
  return json{{"type", "hello"}, {"version", kPlanProtocolVersion}, {"object", object}, {"channels", channels}}.dump();
}

std::string plan_execute_line(std::uint64_t id, const plan::Pose& g) {
  return json{{"type", "execute"},
              {"version", kPlanProtocolVersion},
              {"id", id},
              {"grasp", {{"x", g[0]}, {"y", g[1]}, {"theta_deg", g[2]}}}}
      .dump();
}

std::string plan_bye_line() { return json{{"type", "bye"}, {"version", kPlanProtocolVersion}}.dump(); }

JsonlWorld::JsonlWorld(JsonlWorldOptions opt) : opt_(std::move(opt)) {
  if (!(opt_.connect_timeout_s > 0) || !(opt_.reply_timeout_s > 0))
    throw UsageError("world jsonl: connect_timeout_s and reply_timeout_s must be positive");
  if (opt_.endpoint == "-") {
    in_ = 0;
    out_ = 1;
    return;
  }
  if (opt_.endpoint.rfind("tcp://", 0) != 0)
    throw UsageError("world 'jsonl:" + opt_.endpoint + "': expected jsonl:- or jsonl:tcp://HOST:PORT");
  // As record's bridge: port 0 picks a free port (announced on stderr).
  std::string bound;
  listen_fd_ = tcp_listen(opt_.endpoint.substr(6), "world 'jsonl:" + opt_.endpoint + "'", bound, port_);
  std::cerr << "plan: listening on " << bound << " for the robot (one JSON-Lines connection)" << std::endl;
}

JsonlWorld::JsonlWorld(JsonlWorldOptions opt, int in_fd, int out_fd) : opt_(std::move(opt)), in_(in_fd), out_(out_fd) {
  if (!(opt_.connect_timeout_s > 0) || !(opt_.reply_timeout_s > 0))
    throw UsageError("world jsonl: connect_timeout_s and reply_timeout_s must be positive");
}

JsonlWorld::~JsonlWorld() {
  if (hello_done_ && out_ >= 0) {
    const std::string l = plan_bye_line() + "\n";
    write_all(out_, {reinterpret_cast<const std::uint8_t*>(l.data()), l.size()}, 1.0);
  }
  if (own_ && in_ >= 0) ::close(in_);
  if (listen_fd_ >= 0) ::close(listen_fd_);
}

std::string JsonlWorld::describe() const {
  return "jsonl:" + opt_.endpoint + (robot_.empty() ? "" : " robot '" + robot_ + "'") + " (object model " + opt_.object + ")";
}

std::string JsonlWorld::where() const {
  return (opt_.endpoint == "-" ? std::string("stdin") : opt_.endpoint) + ":" + std::to_string(line_no_);
}

void JsonlWorld::send(const std::string& line, const std::string& what) {
  const std::string l = line + "\n";
  if (!write_all(out_, {reinterpret_cast<const std::uint8_t*>(l.data()), l.size()}, opt_.reply_timeout_s))
    throw IoError("world jsonl:" + opt_.endpoint + ": the connection to the robot was cut while sending " + what +
                  (errno ? std::string(" (") + std::strerror(errno) + ")" : ""));
}

std::string JsonlWorld::read_line(double timeout_s, const std::string& waiting_for, const char* timeout_key) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                                std::chrono::duration<double>(timeout_s));
  for (;;) {
    const auto nl = buf_.find('\n');
    if (nl != std::string::npos) {
      std::string line = buf_.substr(0, nl);
      buf_.erase(0, nl + 1);
      ++line_no_;
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (line.find_first_not_of(" \t") == std::string::npos) continue;
      return line;
    }
    if (buf_.size() > kMaxLine)
      throw DataError(where(), "a line of more than " + std::to_string(kMaxLine) + " bytes without a newline");
    const double left = std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count();
    if (left <= 0)
      throw IoError("world jsonl:" + opt_.endpoint + ": no reply from the robot within " + std::to_string(timeout_s) +
                    " s while waiting for " + waiting_for + " (world.jsonl." + timeout_key + ")");
    std::uint8_t tmp[65536];
    std::size_t got = 0;
    switch (read_some(in_, tmp, left, got)) {
      case ReadStatus::Data:
        buf_.append(reinterpret_cast<const char*>(tmp), got);
        break;
      case ReadStatus::Timeout:
        break;
      case ReadStatus::Closed:
        throw IoError("world jsonl:" + opt_.endpoint + ": the robot closed the connection while the planner was waiting for " +
                      waiting_for + " (after line " + std::to_string(line_no_) + ")");
    }
  }
}

void JsonlWorld::connect() {
  if (in_ < 0) {
    pollfd p{listen_fd_, POLLIN, 0};
    const int rc = ::poll(&p, 1, static_cast<int>(std::ceil(opt_.connect_timeout_s * 1000)));
    if (rc <= 0)
      throw IoError("world jsonl:" + opt_.endpoint + ": no robot connected within " +
                    std::to_string(opt_.connect_timeout_s) + " s (world.jsonl.connect_timeout_s)");
    const int c = ::accept(listen_fd_, nullptr, nullptr);
    if (c < 0) throw IoError("world jsonl:" + opt_.endpoint + ": accept(): " + std::strerror(errno));
    in_ = out_ = c;
    own_ = true;
  }
  send(plan_hello_line(opt_.object, opt_.channels), "hello");
  const std::string line = read_line(opt_.connect_timeout_s, "the robot's hello", "connect_timeout_s");
  const PlanReply r = parse_plan_reply(line, where(), opt_.channels);
  if (r.kind != PlanReply::Kind::hello)
    throw DataError(where(), "expected the robot's hello first (type \"hello\"), got a reply of another type");
  robot_ = r.robot;
  hello_done_ = true;
}

plan::GraspOutcome JsonlWorld::execute(const plan::Pose& g) {
  if (!hello_done_) connect();
  const std::uint64_t id = next_id_++;
  const std::string what = "the result of grasp " + std::to_string(id);
  send(plan_execute_line(id, g), "grasp " + std::to_string(id));
  const std::string line = read_line(opt_.reply_timeout_s, what, "reply_timeout_s");
  const PlanReply r = parse_plan_reply(line, where(), opt_.channels);
  if (r.kind == PlanReply::Kind::hello) throw DataError(where(), "expected " + what + ", got a second hello");
  if (r.id != id)
    throw DataError(where(), "reply for id " + std::to_string(r.id) + ", expected id " + std::to_string(id) +
                                 " (one reply per execute, in order)");
  if (r.kind == PlanReply::Kind::error)
    throw IoError("world jsonl:" + opt_.endpoint + ": the robot could not execute grasp " + std::to_string(id) + ": " +
                  r.message);
  return r.outcome;
}

void register_plan_world() {
  plan::register_world("jsonl", [](const plan::WorldRequest& req) -> std::unique_ptr<plan::World> {
    JsonlWorldOptions o;
    o.endpoint = req.spec.empty() ? "-" : req.spec;
    o.object = req.model->name();
    o.channels = req.model->measurement_names();
    const json s = req.options.value("jsonl", json::object());
    if (!s.is_object()) throw UsageError("world.jsonl must be an object");
    for (const char* k : {"connect_timeout_s", "reply_timeout_s"})
      if (s.contains(k) && !s[k].is_number()) throw UsageError(std::string("world.jsonl.") + k + " must be a number of seconds");
    o.connect_timeout_s = s.value("connect_timeout_s", o.connect_timeout_s);
    o.reply_timeout_s = s.value("reply_timeout_s", o.reply_timeout_s);
    return std::make_unique<JsonlWorld>(std::move(o));
  });
}

}  // namespace graspml::hw
#endif
