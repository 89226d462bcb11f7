#include "graspml/hw/wsg_gripper.hpp"

#include <unistd.h>

#include <chrono>
#include <iostream>

#include "graspml/hw/device_io.hpp"
#include "graspml/util/error.hpp"

namespace graspml::hw {
namespace {
using Clock = std::chrono::steady_clock;
double seconds_left(Clock::time_point d) { return std::chrono::duration<double>(d - Clock::now()).count(); }
}  // namespace

// ---- WsgRecovery ------------------------------------------------------------

void WsgRecovery::on_lost(const std::string& why) {
  if (state_ == State::Ready) {
    ++fast_stops_;
    events_.push_back("WSG: " + why + "; fast stop issued");
  }
  state_ = State::FastStopSent;
}

void WsgRecovery::on_fast_stop_reply(std::uint16_t status) {
  if (state_ == State::Ready) ++fast_stops_;
  state_ = State::FastStopped;
  events_.push_back("WSG: gripper in fast stop (" + weiss_status_name(status) + ")");
}

void WsgRecovery::on_reconnect() { events_.push_back("WSG: reconnected"); }

bool WsgRecovery::on_motion_reply(std::uint16_t status) {
  if (status != kE_ACCESS_DENIED) return false;
  if (state_ == State::Ready) {
    ++fast_stops_;
    events_.push_back("WSG: motion refused with E_ACCESS_DENIED: the gripper is in fast stop");
  }
  state_ = State::FastStopped;
  return true;
}

void WsgRecovery::on_ack_reply(std::uint16_t status) {
  if (status == kE_SUCCESS) {
    ++acks_;
    events_.push_back("WSG: fast stop acknowledged");
  } else if (status == kE_ACCESS_DENIED) {
    throw IoError("WSG refused to acknowledge the fast stop (" + weiss_status_name(status) +
                  "); clear the fault on the gripper (web interface or power cycle)");
  } else {
    events_.push_back("WSG: acknowledge answered " + weiss_status_name(status) + " (no fast stop was pending)");
  }
  state_ = State::Ready;
}

std::vector<std::string> WsgRecovery::take_events() {
  std::vector<std::string> e;
  e.swap(events_);
  return e;
}

// ---- WsgGripper -------------------------------------------------------------

WsgGripper::WsgGripper(WsgOptions opt) : opt_(std::move(opt)), parser_(Framing::Wsg, 4096) {
  if (!opt_.warn) opt_.warn = [](const std::string& m) { std::cerr << "record: warning: " << m << "\n"; };
  connect();
}

WsgGripper::~WsgGripper() {
  if (fd_ >= 0) ::close(fd_);
}

void WsgGripper::connect() {
  fd_ = tcp_connect(opt_.host, opt_.port, opt_.connect_timeout_s, "WSG gripper");
  parser_.clear();
  inbox_.clear();
}

void WsgGripper::reconnect() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  connect();
  recovery_.on_reconnect();
  report();
  acknowledge();
}

void WsgGripper::report() {
  for (auto& e : recovery_.take_events()) opt_.warn(e);
}

void WsgGripper::send(std::uint8_t id, const std::vector<std::uint8_t>& payload) {
  if (fd_ < 0 || !write_all(fd_, encode_packet(Framing::Wsg, id, payload), opt_.timeout_s))
    throw DeviceLost("WSG gripper at " + address() + ": connection lost while sending " + wsg::command_name(id));
}

wsg::Reply WsgGripper::await(std::uint8_t id, double timeout_s, bool stop_on_crc_error) {
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(timeout_s));
  std::uint8_t buf[2048];
  std::size_t reported = parser_.crc_errors;
  for (;;) {
    if (auto& q = inbox_[id]; !q.empty()) {
      wsg::Reply r = std::move(q.front());
      q.erase(q.begin());
      return r;
    }
    while (auto p = parser_.next()) {
      try {
        auto r = wsg::decode_reply(*p);
        inbox_[r.id].push_back(std::move(r));
      } catch (const DataError& e) {
        opt_.warn(std::string(e.what()) + "; reply skipped");
      }
    }
    if (parser_.crc_errors > reported) {
      opt_.warn("WSG gripper at " + address() + ": reply with a bad CRC skipped (" + std::to_string(parser_.crc_errors) +
                " so far)");
      reported = parser_.crc_errors;
      if (stop_on_crc_error && inbox_[id].empty()) throw CorruptedReply{};
    }
    if (!inbox_[id].empty()) continue;
    double left = seconds_left(deadline);
    if (left <= 0)
      throw DeviceLost("WSG gripper at " + address() + " did not answer " + wsg::command_name(id) + " within " +
                       std::to_string(timeout_s).substr(0, 4) + " s");
    std::size_t got = 0;
    auto st = read_some(fd_, buf, left, got);
    if (st == ReadStatus::Closed) throw DeviceLost("WSG gripper at " + address() + ": connection closed by the gripper");
    if (st == ReadStatus::Data) parser_.feed(std::span<const std::uint8_t>(buf, got));
  }
}

wsg::Reply WsgGripper::command(std::uint8_t id, const std::vector<std::uint8_t>& payload) {
  send(id, payload);
  return await(id, opt_.timeout_s);
}

std::uint16_t WsgGripper::motion(std::uint8_t id, const std::vector<std::uint8_t>& payload, bool wait) {
  if (recovery_.needs_ack()) acknowledge();
  for (int attempt = 0;; ++attempt) {
    wsg::Reply r = command(id, payload);
    if (recovery_.on_motion_reply(r.status)) {
      report();
      if (attempt > 0)
        throw IoError("WSG gripper at " + address() + " refuses " + wsg::command_name(id) +
                      " (E_ACCESS_DENIED) even after the fast stop was acknowledged");
      acknowledge();
      continue;
    }
    if (r.status != kE_CMD_PENDING || !wait) return r.status;
    return await(id, opt_.motion_timeout_s).status;
  }
}

std::uint16_t WsgGripper::homing() { return motion(wsg::kHoming, wsg::homing_payload(0), true); }
std::uint16_t WsgGripper::preposition(float width, float speed) {
  return motion(wsg::kPrePosition, wsg::preposition_payload(false, true, width, speed), true);
}
std::uint16_t WsgGripper::release(float width, float speed) {
  return motion(wsg::kRelease, wsg::grasp_payload(width, speed), true);
}

void WsgGripper::start_grasp(float width, float speed) {
  inbox_[wsg::kGrasp].clear();
  std::uint16_t st = motion(wsg::kGrasp, wsg::grasp_payload(width, speed), false);
  if (st != kE_CMD_PENDING && st != kE_SUCCESS)
    throw DataError("WSG gripper at " + address(), "grasp refused: " + weiss_status_name(st));
  // A grasp that ended at once (E_SUCCESS) is reported by motion_result too.
  if (st == kE_SUCCESS) inbox_[wsg::kGrasp].push_back(wsg::Reply{wsg::kGrasp, st, {}});
}

std::optional<std::uint16_t> WsgGripper::motion_result(std::uint8_t id) {
  if (inbox_[id].empty() && fd_ >= 0) {
    // Take what has arrived without waiting.
    std::uint8_t buf[2048];
    std::size_t got = 0;
    if (read_some(fd_, buf, 0, got) == ReadStatus::Data) parser_.feed(std::span<const std::uint8_t>(buf, got));
    while (auto p = parser_.next()) {
      try {
        auto r = wsg::decode_reply(*p);
        inbox_[r.id].push_back(std::move(r));
      } catch (const DataError&) {
      }
    }
  }
  auto& q = inbox_[id];
  if (q.empty()) return std::nullopt;
  std::uint16_t st = q.front().status;
  q.erase(q.begin());
  return st;
}

std::uint16_t WsgGripper::set_force_limit(float force) { return command(wsg::kSetForceLimit, wsg::force_limit_payload(force)).status; }
std::uint16_t WsgGripper::stop() { return command(wsg::kStop, {}).status; }

void WsgGripper::fast_stop(const std::string& why) {
  recovery_.on_lost(why);
  try {
    auto r = command(wsg::kFastStop, {});
    recovery_.on_fast_stop_reply(r.status);
  } catch (const DeviceLost&) {
    // The line is broken: the gripper enters fast stop on its own when its
    // connection is lost; acknowledged after the reconnect.
  }
  report();
}

void WsgGripper::acknowledge() {
  if (!recovery_.needs_ack()) return;
  auto r = command(wsg::kAckFastStop, wsg::ack_fast_stop_payload());
  recovery_.on_ack_reply(r.status);
  report();
}

float WsgGripper::value(std::uint8_t id) {
  // A query changes nothing on the gripper, so when its answer arrives
  // corrupted it is simply asked again instead of waiting for a timeout.
  wsg::Reply r;
  for (int attempt = 0;; ++attempt) {
    inbox_[id].clear();  // a late answer to an earlier query is stale
    send(id, wsg::value_query_payload());
    try {
      r = await(id, opt_.timeout_s, attempt < 2);
      break;
    } catch (const CorruptedReply&) {
      ++query_retries_;
    }
  }
  if (r.status != kE_SUCCESS)
    throw DataError("WSG gripper at " + address(), wsg::command_name(id) + " answered " + weiss_status_name(r.status));
  return wsg::reply_float(r);
}

float WsgGripper::opening_width() { return value(wsg::kGetWidth); }
float WsgGripper::speed() { return value(wsg::kGetSpeed); }
float WsgGripper::force() { return value(wsg::kGetForce); }

}  // namespace graspml::hw
