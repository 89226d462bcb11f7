#pragma once
/// The DSACON32m tactile sensor controller's packets (Weiss Robotics
/// "DSACON32 Command Set Reference Manual", as implemented by the SDH library
/// dsa.h/dsa.cpp; docs/hardware.md cites the versions read). Pure functions
/// over byte buffers: encode for the emulator and the tests, decode for the
/// driver. Framing and CRC: weiss_protocol.hpp (Framing::Dsa).
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "graspml/hw/weiss_protocol.hpp"

namespace graspml::hw::dsa {

/// Packet ids (SDH library eDSAPacketID).
enum PacketId : std::uint8_t {
  kFullFrame = 0x00,
  kQueryControllerConfig = 0x01,
  kQuerySensorConfig = 0x02,
  kConfigureAcquisition = 0x03,
  kQueryMatrixConfig = 0x0B,
};

/// Flags of the configure-data-acquisition command (0x03) and of a full frame.
inline constexpr std::uint8_t kAcqFlagRun = 1u << 7;  ///< start data acquisition
inline constexpr std::uint8_t kFlagRle = 1u << 0;     ///< frames are run-length encoded
/// Texels are 12-bit values.
inline constexpr std::uint16_t kTexelMax = 0x0FFF;

/// Controller configuration (reply to 0x01). The structure is 19 bytes, but the
/// controller sends 18 (SDH library: "somehow the controller sends only 18
/// bytes"); the missing byte is the high byte of can_id.
struct ControllerInfo {
  std::uint16_t error_code = 0;
  std::uint32_t serial_no = 0;
  std::uint8_t hw_version = 0;
  std::uint16_t sw_version = 0;
  std::uint8_t status_flags = 0, feature_flags = 0, senscon_type = 0, active_interface = 0;
  std::uint32_t can_baudrate = 0;
  std::uint16_t can_id = 0;
};
inline constexpr std::size_t kControllerInfoWireSize = 18;

/// Sensor configuration (reply to 0x02), 12 bytes.
struct SensorInfo {
  std::uint16_t error_code = 0;
  std::uint16_t nb_matrices = 0;
  std::uint16_t generated_by = 0;
  std::uint8_t hw_revision = 0;
  std::uint32_t serial_no = 0;
  std::uint8_t feature_flags = 0;
};
inline constexpr std::size_t kSensorInfoSize = 12;

/// One matrix (reply to 0x0B with the matrix number), 52 bytes. Texel (x, y)
/// of matrix m is element texel_offset[m] + y*cells_x + x of a frame, so
/// cells_y are the rows and cells_x the columns of a hand-spec sensor.
struct MatrixInfo {
  std::uint16_t error_code = 0;
  float texel_width = 0, texel_height = 0;  ///< mm
  std::uint16_t cells_x = 0, cells_y = 0;
  std::uint8_t uid[6] = {0, 0, 0, 0, 0, 0};
  std::uint8_t hw_revision = 0;
  float center[3] = {0, 0, 0}, theta[3] = {0, 0, 0};
  float fullscale = 0;  ///< full-scale value of the matrix (calibration, docs/hardware.md)
  std::uint8_t feature_flags = 0;
  std::size_t cells() const { return static_cast<std::size_t>(cells_x) * cells_y; }
};
inline constexpr std::size_t kMatrixInfoSize = 52;

/// A decoded full frame (packet 0x00): controller timestamp (ms), flags and
/// all texels of all matrices in controller order.
struct Frame {
  std::uint32_t timestamp = 0;
  std::uint8_t flags = 0;
  std::vector<std::uint16_t> texels;
};

std::vector<std::uint8_t> encode_controller_info(const ControllerInfo& c);
std::vector<std::uint8_t> encode_sensor_info(const SensorInfo& s);
std::vector<std::uint8_t> encode_matrix_info(const MatrixInfo& m);
/// Decoders throw DataError("DSACON32m <what>", ...) for a short payload or a
/// non-zero error code.
ControllerInfo decode_controller_info(std::span<const std::uint8_t> payload);
SensorInfo decode_sensor_info(std::span<const std::uint8_t> payload);
MatrixInfo decode_matrix_info(std::span<const std::uint8_t> payload);

/// Payload of 0x03: flags (kAcqFlagRun | kFlagRle), frame rate (uint16 LE, Hz;
/// 0 with kAcqFlagRun = one frame).
std::vector<std::uint8_t> encode_acquisition(bool run, bool rle, std::uint16_t framerate);
struct Acquisition {
  bool run = false, rle = false;
  std::uint16_t framerate = 0;
};
Acquisition decode_acquisition(std::span<const std::uint8_t> payload);
/// A reply that is only a status code (uint16 LE).
std::vector<std::uint8_t> encode_status(std::uint16_t status);
std::uint16_t decode_status(std::span<const std::uint8_t> payload, const std::string& what);

/// Full-frame payload: timestamp (uint32 LE), flags, then texels as uint16 LE
/// or, with kFlagRle, as RLE units: uint16 LE with the value in the low 12
/// bits and the repeat count (1..15) in the high 4 bits.
std::vector<std::uint8_t> encode_frame(const Frame& f, bool rle);
/// Throws DataError when the texel count differs from `cells` (the sum of
/// the matrices' cells), a texel exceeds 12 bits, or the payload is short.
Frame decode_frame(std::span<const std::uint8_t> payload, std::size_t cells);

}  // namespace graspml::hw::dsa
