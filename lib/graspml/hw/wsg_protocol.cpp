#include "graspml/hw/wsg_protocol.hpp"

#include <cstdio>

#include "graspml/util/error.hpp"

namespace graspml::hw::wsg {

std::string command_name(std::uint8_t id) {
  switch (id) {
    case kHoming: return "homing";
    case kPrePosition: return "pre-position";
    case kStop: return "stop";
    case kFastStop: return "fast stop";
    case kAckFastStop: return "acknowledge fast stop";
    case kGrasp: return "grasp";
    case kRelease: return "release";
    case kSetForceLimit: return "set force limit";
    case kGetWidth: return "get opening width";
    case kGetSpeed: return "get speed";
    case kGetForce: return "get force";
  }
  char b[24];
  std::snprintf(b, sizeof b, "command 0x%02X", id);
  return b;
}

bool is_motion(std::uint8_t id) {
  return id == kHoming || id == kPrePosition || id == kGrasp || id == kRelease;
}

std::vector<std::uint8_t> homing_payload(std::uint8_t direction) { return {direction}; }

std::vector<std::uint8_t> preposition_payload(bool relative, bool stop_on_block, float width, float speed) {
  std::vector<std::uint8_t> o;
  put_u8(o, static_cast<std::uint8_t>((relative ? 1 : 0) | (stop_on_block ? 2 : 0)));
  put_f32(o, width);
  put_f32(o, speed);
  return o;
}

std::vector<std::uint8_t> grasp_payload(float width, float speed) {
  std::vector<std::uint8_t> o;
  put_f32(o, width);
  put_f32(o, speed);
  return o;
}

std::vector<std::uint8_t> ack_fast_stop_payload() { return {'a', 'c', 'k'}; }

std::vector<std::uint8_t> force_limit_payload(float force) {
  std::vector<std::uint8_t> o;
  put_f32(o, force);
  return o;
}

std::vector<std::uint8_t> value_query_payload(bool auto_update, std::uint16_t period_ms) {
  std::vector<std::uint8_t> o;
  put_u8(o, auto_update ? 1 : 0);
  put_u16(o, period_ms);
  return o;
}

std::vector<std::uint8_t> encode_reply(std::uint8_t id, std::uint16_t status, std::span<const std::uint8_t> params) {
  std::vector<std::uint8_t> payload;
  put_u16(payload, status);
  payload.insert(payload.end(), params.begin(), params.end());
  return encode_packet(Framing::Wsg, id, payload);
}

Reply decode_reply(const Packet& p) {
  ByteReader r(p.payload, "WSG reply to " + command_name(p.id));
  Reply out;
  out.id = p.id;
  out.status = r.u16();
  out.params.assign(p.payload.begin() + 2, p.payload.end());
  return out;
}

float reply_float(const Reply& r) {
  ByteReader br(r.params, "WSG reply to " + command_name(r.id));
  return br.f32();
}

Request decode_request(const Packet& p) {
  Request q;
  q.id = p.id;
  ByteReader r(p.payload, "WSG " + command_name(p.id));
  switch (p.id) {
    case kHoming:
      if (r.remaining()) q.flags = r.u8();
      break;
    case kPrePosition:
      q.flags = r.u8();
      q.width = r.f32();
      q.speed = r.f32();
      break;
    case kGrasp:
    case kRelease:
      q.width = r.f32();
      q.speed = r.f32();
      break;
    case kSetForceLimit:
      q.force = r.f32();
      break;
    case kAckFastStop:
      q.ack_ok = p.payload.size() == 3 && p.payload[0] == 'a' && p.payload[1] == 'c' && p.payload[2] == 'k';
      break;
    case kGetWidth:
    case kGetSpeed:
    case kGetForce:
      q.flags = r.u8();
      r.u16();
      break;
    default:
      break;
  }
  return q;
}

}  // namespace graspml::hw::wsg
