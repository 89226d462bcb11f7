#pragma once
/// Byte-level framing shared by the Weiss Robotics DSACON32m tactile sensor
/// controller (serial) and the Weiss WSG gripper command interface (TCP):
///
///   0xAA 0xAA 0xAA | id (1 byte) | payload size (uint16 LE) | payload | CRC16 (LE)
///
/// Both devices use the same CRC: the CCITT table (polynomial 0x1021, table
/// entries as for an MSB-first CRC) combined with the right-shifting update
///   crc = table[(crc ^ byte) & 0xFF] ^ (crc >> 8),   start value 0xFFFF,
/// no final XOR (SDH library crc.h/crc.cpp `cCRC_DSACON32m`; WSG driver
/// `checksum_update_crc16`). They differ in what the CRC covers
/// (docs/hardware.md, "Protocol sources"):
///   - DSACON32m: id, size and payload, and a packet without payload carries
///     no CRC at all (SDH library dsa.cpp WriteCommandWithPayload/ReadResponse);
///   - WSG: the whole packet including the preamble, always present.
/// Everything here is a pure function over byte buffers (fuzzed by
/// tests/fuzz/fuzz_hw_dsa_frames.cpp and fuzz_hw_wsg_frames.cpp); the
/// transports live in dsa_controller.hpp and wsg_gripper.hpp.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace graspml::hw {

inline constexpr std::uint8_t kWeissPreamble = 0xAA;
inline constexpr std::uint16_t kWeissCrcInit = 0xFFFF;

/// The Weiss CRC16 of `bytes`, continuing from `crc` (start with kWeissCrcInit).
std::uint16_t weiss_crc16(std::span<const std::uint8_t> bytes, std::uint16_t crc = kWeissCrcInit);

enum class Framing { Dsa, Wsg };

struct Packet {
  std::uint8_t id = 0;
  std::vector<std::uint8_t> payload;
  bool operator==(const Packet&) const = default;
};

/// The bytes of one packet (preamble, id, size, payload, CRC as `framing` asks).
/// Throws UsageError when the payload exceeds 65535 bytes.
std::vector<std::uint8_t> encode_packet(Framing framing, std::uint8_t id, std::span<const std::uint8_t> payload);

/// Incremental parser of a byte stream into packets: feed() what arrived,
/// next() returns complete packets with a valid CRC. Garbage before a preamble
/// is skipped; a packet whose CRC does not match (or whose size exceeds
/// `max_payload`) is counted and skipped by resynchronising one byte after its
/// preamble, so that a packet that follows a truncated one is still found.
/// 0xAA is no packet id of either device: in a run of 0xAA the last three
/// are the preamble.
class PacketParser {
 public:
  explicit PacketParser(Framing framing, std::size_t max_payload = 65535);
  void feed(std::span<const std::uint8_t> bytes);
  std::optional<Packet> next();
  void clear() { buf_.clear(); }
  std::size_t buffered() const { return buf_.size(); }

  std::size_t crc_errors = 0;     ///< candidate packets with a wrong CRC
  std::size_t oversized = 0;      ///< headers announcing more than max_payload bytes
  std::size_t skipped_bytes = 0;  ///< bytes thrown away while looking for a preamble

 private:
  Framing framing_;
  std::size_t max_payload_;
  std::vector<std::uint8_t> buf_;
};

/// Little-endian readers/writers with bounds checks (DataError naming `what`).
class ByteReader {
 public:
  ByteReader(std::span<const std::uint8_t> b, std::string what) : b_(b), what_(std::move(what)) {}
  std::uint8_t u8();
  std::uint16_t u16();
  std::uint32_t u32();
  float f32();
  void skip(std::size_t n);
  std::size_t remaining() const { return b_.size() - pos_; }
  std::size_t pos() const { return pos_; }

 private:
  void need(std::size_t n);
  std::span<const std::uint8_t> b_;
  std::string what_;
  std::size_t pos_ = 0;
};

void put_u8(std::vector<std::uint8_t>& out, std::uint8_t v);
void put_u16(std::vector<std::uint8_t>& out, std::uint16_t v);
void put_u32(std::vector<std::uint8_t>& out, std::uint32_t v);
void put_f32(std::vector<std::uint8_t>& out, float v);

/// Status / error codes shared by the DSACON32m and the WSG (SDH library
/// dsa.h eDSAErrorCode, WSG command set reference "status codes").
enum WeissStatus : std::uint16_t {
  kE_SUCCESS = 0, kE_NOT_AVAILABLE, kE_NO_SENSOR, kE_NOT_INITIALIZED, kE_ALREADY_RUNNING,
  kE_FEATURE_NOT_SUPPORTED, kE_INCONSISTENT_DATA, kE_TIMEOUT, kE_READ_ERROR, kE_WRITE_ERROR,
  kE_INSUFFICIENT_RESOURCES, kE_CHECKSUM_ERROR, kE_NO_PARAM_EXPECTED, kE_NOT_ENOUGH_PARAMS,
  kE_CMD_UNKNOWN, kE_CMD_FORMAT_ERROR, kE_ACCESS_DENIED, kE_ALREADY_OPEN, kE_CMD_FAILED,
  kE_CMD_ABORTED, kE_INVALID_HANDLE, kE_NOT_FOUND, kE_NOT_OPEN, kE_IO_ERROR, kE_INVALID_PARAMETER,
  kE_INDEX_OUT_OF_BOUNDS, kE_CMD_PENDING, kE_OVERRUN, kE_RANGE_ERROR, kE_AXIS_BLOCKED, kE_FILE_EXISTS,
};
/// "E_SUCCESS", "E_ACCESS_DENIED", ... or "status N".
std::string weiss_status_name(std::uint16_t status);

}  // namespace graspml::hw
