// Fuzz the WSG command protocol (lib/graspml/hw/wsg_protocol.hpp, the Wsg
// framing of weiss_protocol.hpp and the fast-stop state machine): the input is
// the TCP byte stream, fed in chunks. Each packet is decoded both as a reply
// (driver side) and as a request (emulator side); the statuses drive
// WsgRecovery, which must never end in a state that refuses to recover.
#include <cstdint>
#include <cstdlib>

#include "fuzz_common.hpp"
#include "graspml/hw/weiss_protocol.hpp"
#include "graspml/hw/wsg_gripper.hpp"
#include "graspml/hw/wsg_protocol.hpp"

using namespace graspml;
using namespace graspml::hw;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::size_t chunk = 1 + data[0] % 64;
  PacketParser parser(Framing::Wsg, data[0] & 0x80 ? 32 : 4096);
  WsgRecovery rec;
  for (std::size_t pos = 1; pos < size; pos += chunk) {
    parser.feed(std::span<const uint8_t>(data + pos, std::min(chunk, size - pos)));
    while (auto p = parser.next()) {
      GRASPML_FUZZ_GUARD({
        wsg::decode_request(*p);
      });
      GRASPML_FUZZ_GUARD({
        wsg::Reply r = wsg::decode_reply(*p);
        if (r.id == wsg::kGetWidth || r.id == wsg::kGetSpeed || r.id == wsg::kGetForce) wsg::reply_float(r);
        // Re-encoding the reply gives the packet's bytes back.
        if (wsg::encode_reply(r.id, r.status, r.params) != encode_packet(Framing::Wsg, p->id, p->payload)) std::abort();
        switch (r.id % 4) {
          case 0: rec.on_motion_reply(r.status); break;
          case 1: rec.on_lost("fuzz"); break;
          case 2: rec.on_fast_stop_reply(r.status); break;
          default: rec.on_ack_reply(r.status); break;
        }
      });
      rec.take_events();
    }
  }
  // Whatever happened, a successful acknowledgement recovers.
  rec.on_ack_reply(kE_SUCCESS);
  if (rec.needs_ack()) std::abort();
  return 0;
}
