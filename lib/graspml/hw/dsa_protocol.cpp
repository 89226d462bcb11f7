#include "graspml/hw/dsa_protocol.hpp"

#include "graspml/util/error.hpp"

namespace graspml::hw::dsa {
namespace {

void check_error_code(std::uint16_t code, const std::string& what) {
  if (code != kE_SUCCESS) throw DataError(what, "controller reports " + weiss_status_name(code));
}

}  // namespace

std::vector<std::uint8_t> encode_controller_info(const ControllerInfo& c) {
  std::vector<std::uint8_t> o;
  put_u16(o, c.error_code);
  put_u32(o, c.serial_no);
  put_u8(o, c.hw_version);
  put_u16(o, c.sw_version);
  put_u8(o, c.status_flags);
  put_u8(o, c.feature_flags);
  put_u8(o, c.senscon_type);
  put_u8(o, c.active_interface);
  put_u32(o, c.can_baudrate);
  put_u8(o, static_cast<std::uint8_t>(c.can_id & 0xFF));  // 18 bytes on the wire, as the firmware sends
  return o;
}

ControllerInfo decode_controller_info(std::span<const std::uint8_t> p) {
  const std::string what = "DSACON32m controller configuration (0x01)";
  ByteReader r(p, what);
  ControllerInfo c;
  c.error_code = r.u16();
  check_error_code(c.error_code, what);
  c.serial_no = r.u32();
  c.hw_version = r.u8();
  c.sw_version = r.u16();
  c.status_flags = r.u8();
  c.feature_flags = r.u8();
  c.senscon_type = r.u8();
  c.active_interface = r.u8();
  c.can_baudrate = r.u32();
  c.can_id = r.u8();
  if (r.remaining()) c.can_id = static_cast<std::uint16_t>(c.can_id | (r.u8() << 8));
  return c;
}

std::vector<std::uint8_t> encode_sensor_info(const SensorInfo& s) {
  std::vector<std::uint8_t> o;
  put_u16(o, s.error_code);
  put_u16(o, s.nb_matrices);
  put_u16(o, s.generated_by);
  put_u8(o, s.hw_revision);
  put_u32(o, s.serial_no);
  put_u8(o, s.feature_flags);
  return o;
}

SensorInfo decode_sensor_info(std::span<const std::uint8_t> p) {
  const std::string what = "DSACON32m sensor configuration (0x02)";
  if (p.size() != kSensorInfoSize)
    throw DataError(what, "expected " + std::to_string(kSensorInfoSize) + " bytes, got " + std::to_string(p.size()));
  ByteReader r(p, what);
  SensorInfo s;
  s.error_code = r.u16();
  check_error_code(s.error_code, what);
  s.nb_matrices = r.u16();
  s.generated_by = r.u16();
  s.hw_revision = r.u8();
  s.serial_no = r.u32();
  s.feature_flags = r.u8();
  return s;
}

std::vector<std::uint8_t> encode_matrix_info(const MatrixInfo& m) {
  std::vector<std::uint8_t> o;
  put_u16(o, m.error_code);
  put_f32(o, m.texel_width);
  put_f32(o, m.texel_height);
  put_u16(o, m.cells_x);
  put_u16(o, m.cells_y);
  for (auto b : m.uid) put_u8(o, b);
  put_u8(o, 0);
  put_u8(o, 0);  // reserved[2]
  put_u8(o, m.hw_revision);
  for (float v : m.center) put_f32(o, v);
  for (float v : m.theta) put_f32(o, v);
  put_f32(o, m.fullscale);
  put_u8(o, m.feature_flags);
  return o;
}

MatrixInfo decode_matrix_info(std::span<const std::uint8_t> p) {
  const std::string what = "DSACON32m matrix configuration (0x0B)";
  if (p.size() != kMatrixInfoSize)
    throw DataError(what, "expected " + std::to_string(kMatrixInfoSize) + " bytes, got " + std::to_string(p.size()));
  ByteReader r(p, what);
  MatrixInfo m;
  m.error_code = r.u16();
  check_error_code(m.error_code, what);
  m.texel_width = r.f32();
  m.texel_height = r.f32();
  m.cells_x = r.u16();
  m.cells_y = r.u16();
  for (auto& b : m.uid) b = r.u8();
  r.skip(2);
  m.hw_revision = r.u8();
  for (float& v : m.center) v = r.f32();
  for (float& v : m.theta) v = r.f32();
  m.fullscale = r.f32();
  m.feature_flags = r.u8();
  return m;
}

std::vector<std::uint8_t> encode_acquisition(bool run, bool rle, std::uint16_t framerate) {
  std::vector<std::uint8_t> o;
  put_u8(o, static_cast<std::uint8_t>((run ? kAcqFlagRun : 0) | (rle ? kFlagRle : 0)));
  put_u16(o, framerate);
  return o;
}

Acquisition decode_acquisition(std::span<const std::uint8_t> p) {
  ByteReader r(p, "DSACON32m configure data acquisition (0x03)");
  Acquisition a;
  std::uint8_t f = r.u8();
  a.run = f & kAcqFlagRun;
  a.rle = f & kFlagRle;
  a.framerate = r.u16();
  return a;
}

std::vector<std::uint8_t> encode_status(std::uint16_t status) {
  std::vector<std::uint8_t> o;
  put_u16(o, status);
  return o;
}

std::uint16_t decode_status(std::span<const std::uint8_t> p, const std::string& what) {
  if (p.size() != 2) throw DataError(what, "expected a 2-byte status, got " + std::to_string(p.size()) + " bytes");
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}

std::vector<std::uint8_t> encode_frame(const Frame& f, bool rle) {
  std::vector<std::uint8_t> o;
  put_u32(o, f.timestamp);
  put_u8(o, static_cast<std::uint8_t>(rle ? (f.flags | kFlagRle) : (f.flags & ~kFlagRle)));
  if (!rle) {
    for (auto t : f.texels) put_u16(o, static_cast<std::uint16_t>(t & kTexelMax));
    return o;
  }
  for (std::size_t i = 0; i < f.texels.size();) {
    std::uint16_t v = f.texels[i] & kTexelMax;
    std::size_t n = 1;
    while (n < 15 && i + n < f.texels.size() && (f.texels[i + n] & kTexelMax) == v) ++n;
    put_u16(o, static_cast<std::uint16_t>((n << 12) | v));
    i += n;
  }
  return o;
}

Frame decode_frame(std::span<const std::uint8_t> p, std::size_t cells) {
  const std::string what = "DSACON32m full frame (0x00)";
  ByteReader r(p, what);
  Frame f;
  f.timestamp = r.u32();
  f.flags = r.u8();
  f.texels.reserve(cells);
  if (f.flags & kFlagRle) {
    if (r.remaining() % 2) throw DataError(what, "RLE data of odd length " + std::to_string(r.remaining()));
    while (r.remaining()) {
      std::uint16_t unit = r.u16();
      std::size_t n = unit >> 12;
      if (f.texels.size() + n > cells)
        throw DataError(what, "RLE frame holds more than the " + std::to_string(cells) + " texels of the matrices");
      f.texels.insert(f.texels.end(), n, static_cast<std::uint16_t>(unit & kTexelMax));
    }
    if (f.texels.size() != cells)
      throw DataError(what, "RLE frame holds " + std::to_string(f.texels.size()) + " texels, expected " +
                                std::to_string(cells));
  } else {
    if (r.remaining() != 2 * cells)
      throw DataError(what, "frame holds " + std::to_string(r.remaining()) + " texel bytes, expected " +
                                std::to_string(2 * cells));
    for (std::size_t i = 0; i < cells; ++i) {
      std::uint16_t t = r.u16();
      if (t > kTexelMax) throw DataError(what, "texel " + std::to_string(i) + " = " + std::to_string(t) + " exceeds 12 bits");
      f.texels.push_back(t);
    }
  }
  return f;
}

}  // namespace graspml::hw::dsa
