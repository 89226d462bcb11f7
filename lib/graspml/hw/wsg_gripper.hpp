#pragma once
/// Transport of the Weiss WSG gripper on TCP (its default port is 1000).
///
/// Fast stop (WSG command set reference): after a FAST STOP — sent by us
/// when the gripper stopped answering in the middle of a motion, or entered
/// by the gripper itself, e.g. when its connection was lost — the gripper
/// refuses every motion command with E_ACCESS_DENIED until the fast stop is
/// acknowledged (0x24 "ack"). WsgRecovery is that state machine without any
/// I/O (unit-tested on its own); WsgGripper drives it: it acknowledges a fast
/// stop before the next motion, retries the refused command once, and reports
/// each step through `warn`, so a session never stays stuck in fast stop.
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "graspml/hw/dsa_controller.hpp"  // DeviceLost
#include "graspml/hw/wsg_protocol.hpp"

namespace graspml::hw {

class WsgRecovery {
 public:
  enum class State {
    Ready,         ///< motion commands are accepted
    FastStopSent,  ///< we asked for a fast stop (the gripper did not answer in time)
    FastStopped,   ///< the gripper is (or may be) in fast stop: acknowledge before moving
  };
  State state() const { return state_; }
  /// A command timed out or the connection broke: the driver sends a fast stop
  /// (when it can still write) to halt the fingers.
  void on_lost(const std::string& why);
  /// The gripper answered our fast stop.
  void on_fast_stop_reply(std::uint16_t status);
  /// A new connection: the gripper may have entered fast stop on the loss.
  void on_reconnect();
  /// The gripper answered a motion command; true when the command was refused
  /// because of a fast stop (acknowledge, then retry once).
  bool on_motion_reply(std::uint16_t status);
  /// True when a motion must be preceded by an acknowledgement.
  bool needs_ack() const { return state_ != State::Ready; }
  /// The gripper answered the acknowledgement; throws IoError when it refused.
  void on_ack_reply(std::uint16_t status);
  /// Human-readable events since the last call (for the operator's log).
  std::vector<std::string> take_events();
  std::size_t fast_stops() const { return fast_stops_; }
  std::size_t acknowledged() const { return acks_; }

 private:
  State state_ = State::Ready;
  std::vector<std::string> events_;
  std::size_t fast_stops_ = 0, acks_ = 0;
};

struct WsgOptions {
  std::string host = "127.0.0.1";
  int port = 1000;
  double timeout_s = 1.0;          ///< a reply that takes longer = gripper not answering
  double connect_timeout_s = 2.0;
  double motion_timeout_s = 10.0;  ///< a motion that does not end in time
  std::function<void(const std::string&)> warn;
};

class WsgGripper {
 public:
  /// Connects; throws IoError naming the address when it cannot.
  explicit WsgGripper(WsgOptions opt);
  ~WsgGripper();
  WsgGripper(const WsgGripper&) = delete;
  WsgGripper& operator=(const WsgGripper&) = delete;

  /// Blocking motions (pending + final reply); return the final status.
  std::uint16_t homing();
  std::uint16_t preposition(float width, float speed);
  std::uint16_t release(float width, float speed);
  /// Start a grasp; the final outcome is polled with motion_result().
  void start_grasp(float width, float speed);
  /// The final status of the motion `id` once it has arrived.
  std::optional<std::uint16_t> motion_result(std::uint8_t id);
  std::uint16_t set_force_limit(float force);
  std::uint16_t stop();
  /// Halt now; marks the recovery state machine. Best effort when the line is broken.
  void fast_stop(const std::string& why);
  /// Acknowledge a fast stop (if one is pending); throws IoError if refused.
  void acknowledge();

  float opening_width();  ///< mm (0x43)
  float speed();          ///< mm/s (0x44)
  float force();          ///< N (0x45)

  /// Close and connect again, then acknowledge the fast stop the gripper may
  /// have entered. Throws IoError when the gripper cannot be reached.
  void reconnect();
  const WsgRecovery& recovery() const { return recovery_; }
  std::size_t crc_errors() const { return parser_.crc_errors; }
  /// Width/speed/force queries asked again after a corrupted answer.
  std::size_t query_retries() const { return query_retries_; }
  std::string address() const { return opt_.host + ":" + std::to_string(opt_.port); }

 private:
  void connect();
  void send(std::uint8_t id, const std::vector<std::uint8_t>& payload);
  struct CorruptedReply {};
  /// The next reply to `id` (other replies are kept for motion_result()).
  /// With `stop_on_crc_error`, a packet with a bad CRC while no reply to `id`
  /// has arrived throws CorruptedReply (the caller asks again).
  wsg::Reply await(std::uint8_t id, double timeout_s, bool stop_on_crc_error = false);
  wsg::Reply command(std::uint8_t id, const std::vector<std::uint8_t>& payload);
  std::uint16_t motion(std::uint8_t id, const std::vector<std::uint8_t>& payload, bool wait);
  float value(std::uint8_t id);
  void report();

  WsgOptions opt_;
  int fd_ = -1;
  PacketParser parser_;
  WsgRecovery recovery_;
  std::map<std::uint8_t, std::vector<wsg::Reply>> inbox_;
  std::size_t query_retries_ = 0;
};

}  // namespace graspml::hw
