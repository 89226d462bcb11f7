#pragma once
/// The Weiss WSG gripper command protocol (Weiss Robotics "WSG Command Set
/// Reference Manual"; as used by the wsg_50 ROS driver common/src/functions.cpp
/// and cmd.c — docs/hardware.md cites the versions read). Framing and CRC:
/// weiss_protocol.hpp (Framing::Wsg, CRC over the whole packet). Every reply
/// payload starts with a uint16 status code; a motion command is answered
/// first with E_CMD_PENDING and again, with its outcome, when the motion ends.
/// Floats are IEEE 754 single precision, little endian; widths in mm, speeds
/// in mm/s, forces in N.
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "graspml/hw/weiss_protocol.hpp"

namespace graspml::hw::wsg {

enum Command : std::uint8_t {
  kHoming = 0x20,
  kPrePosition = 0x21,
  kStop = 0x22,
  kFastStop = 0x23,
  kAckFastStop = 0x24,
  kGrasp = 0x25,
  kRelease = 0x26,
  kSetForceLimit = 0x32,
  kGetWidth = 0x43,
  kGetSpeed = 0x44,
  kGetForce = 0x45,
};
/// "homing", "grasp", ... or "command 0xNN".
std::string command_name(std::uint8_t id);
/// True for the commands that move the fingers (refused in fast stop).
bool is_motion(std::uint8_t id);

struct Reply {
  std::uint8_t id = 0;
  std::uint16_t status = 0;
  std::vector<std::uint8_t> params;  ///< payload after the status code
};

/// Payloads of the commands.
std::vector<std::uint8_t> homing_payload(std::uint8_t direction = 0);  ///< 0 default, 1 positive, 2 negative
std::vector<std::uint8_t> preposition_payload(bool relative, bool stop_on_block, float width, float speed);
std::vector<std::uint8_t> grasp_payload(float width, float speed);    ///< also release: (open width, speed)
std::vector<std::uint8_t> ack_fast_stop_payload();                    ///< the three bytes "ack"
std::vector<std::uint8_t> force_limit_payload(float force);
/// Get width/speed/force: flags (bit 0 automatic updates, bit 1 only on change), period ms.
std::vector<std::uint8_t> value_query_payload(bool auto_update = false, std::uint16_t period_ms = 0);

/// A reply packet: status (uint16 LE) + parameters.
std::vector<std::uint8_t> encode_reply(std::uint8_t id, std::uint16_t status, std::span<const std::uint8_t> params = {});
/// Throws DataError("WSG reply to <command>", ...) when the payload has no status.
Reply decode_reply(const Packet& p);
/// The float parameter of a width/speed/force reply; throws DataError when missing.
float reply_float(const Reply& r);

/// Decoded command as the emulator sees it.
struct Request {
  std::uint8_t id = 0;
  float width = 0, speed = 0, force = 0;
  std::uint8_t flags = 0;
  bool ack_ok = false;  ///< kAckFastStop carried "ack"
};
/// Throws DataError (the gripper answers E_CMD_FORMAT_ERROR / E_NOT_ENOUGH_PARAMS).
Request decode_request(const Packet& p);

}  // namespace graspml::hw::wsg
