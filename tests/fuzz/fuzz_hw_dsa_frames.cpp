// Fuzz the DSACON32m decoder (lib/graspml/hw/dsa_protocol.hpp, the Dsa framing
// of weiss_protocol.hpp and PadMap): the input is the byte stream a serial
// line delivers, fed in chunks. Every packet found must decode or throw
// graspml::Error; a decoded frame must survive encode -> decode unchanged
// (raw and RLE) and map onto the pads.
#include <cstdint>
#include <cstdlib>

#include "fuzz_common.hpp"
#include "graspml/hw/dsa_protocol.hpp"
#include "graspml/hw/tactile_pads.hpp"
#include "graspml/hw/weiss_protocol.hpp"

using namespace graspml;
using namespace graspml::hw;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const data::HandSpec hand = [] {
    data::HandSpec h;
    h.name = "fuzz";
    h.sensors = {{"left", 3, 2, 4095, "raw12", ""}, {"right", 3, 2, 4095, "raw12", ""}};
    h.joints = {{"opening", "mm", 0, 110}};
    return h;
  }();
  static const std::vector<dsa::MatrixInfo> mats = [] {
    std::vector<dsa::MatrixInfo> m(2);
    for (auto& x : m) {
      x.cells_x = 2;
      x.cells_y = 3;
      x.fullscale = 250;
    }
    return m;
  }();
  static const PadMap pads(hand, mats, {"right", "left"}, PadCalibration{}, "fuzz");
  if (size == 0) return 0;
  // First byte: chunk size for feeding (exercises split reads) and max payload.
  const std::size_t chunk = 1 + data[0] % 64;
  PacketParser parser(Framing::Dsa, data[0] & 0x80 ? 64 : 4096);
  std::vector<std::vector<float>> out;
  for (std::size_t pos = 1; pos < size; pos += chunk) {
    parser.feed(std::span<const uint8_t>(data + pos, std::min(chunk, size - pos)));
    while (auto p = parser.next()) {
      GRASPML_FUZZ_GUARD({
        switch (p->id) {
          case dsa::kFullFrame: {
            dsa::Frame f = dsa::decode_frame(p->payload, pads.cells());
            for (bool rle : {false, true}) {
              dsa::Frame g = dsa::decode_frame(dsa::encode_frame(f, rle), pads.cells());
              if (g.texels != f.texels || g.timestamp != f.timestamp) std::abort();
            }
            pads.apply(f, out);
            break;
          }
          case dsa::kQueryControllerConfig:
            dsa::decode_controller_info(p->payload);
            break;
          case dsa::kQuerySensorConfig:
            dsa::decode_sensor_info(p->payload);
            break;
          case dsa::kQueryMatrixConfig: {
            auto m = dsa::decode_matrix_info(p->payload);
            if (dsa::encode_matrix_info(m).size() != dsa::kMatrixInfoSize) std::abort();
            break;
          }
          case dsa::kConfigureAcquisition:
            if (p->payload.size() == 2) dsa::decode_status(p->payload, "fuzz");
            else dsa::decode_acquisition(p->payload);
            break;
          default:
            break;
        }
        // A parsed packet re-encodes to bytes that parse back to it.
        PacketParser again(Framing::Dsa);
        again.feed(encode_packet(Framing::Dsa, p->id, p->payload));
        auto q = again.next();
        if (p->id != kWeissPreamble && (!q || !(*q == *p))) std::abort();
      });
    }
  }
  return 0;
}
