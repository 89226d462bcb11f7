#include "graspml/hw/weiss_protocol.hpp"

#include <array>
#include <bit>
#include <cstring>

#include "graspml/util/error.hpp"

namespace graspml::hw {
namespace {

// The CCITT table, computed instead of typed in: entry i is the MSB-first
// CRC (polynomial 0x1021) of the byte i shifted into the high byte. The SDH
// library and the WSG drivers list the same 256 values (0x0000, 0x1021,
// 0x2042, ...); tests/unit/hw/test_weiss_protocol.cpp checks a few of them.
constexpr std::array<std::uint16_t, 256> make_table() {
  std::array<std::uint16_t, 256> t{};
  for (unsigned i = 0; i < 256; ++i) {
    std::uint16_t c = static_cast<std::uint16_t>(i << 8);
    for (int k = 0; k < 8; ++k) c = static_cast<std::uint16_t>((c & 0x8000) ? (c << 1) ^ 0x1021 : (c << 1));
    t[i] = c;
  }
  return t;
}
constexpr auto kTable = make_table();

}  // namespace

std::uint16_t weiss_crc16(std::span<const std::uint8_t> bytes, std::uint16_t crc) {
  for (std::uint8_t b : bytes) crc = static_cast<std::uint16_t>(kTable[(crc ^ b) & 0xFF] ^ (crc >> 8));
  return crc;
}

std::vector<std::uint8_t> encode_packet(Framing framing, std::uint8_t id, std::span<const std::uint8_t> payload) {
  if (payload.size() > 0xFFFF) throw UsageError("Weiss packet payload of " + std::to_string(payload.size()) + " bytes exceeds 65535");
  std::vector<std::uint8_t> out(6 + payload.size() + 2);
  out[0] = out[1] = out[2] = kWeissPreamble;
  out[3] = id;
  out[4] = static_cast<std::uint8_t>(payload.size() & 0xFF);
  out[5] = static_cast<std::uint8_t>(payload.size() >> 8);
  for (std::size_t i = 0; i < payload.size(); ++i) out[6 + i] = payload[i];
  out.resize(6 + payload.size());
  if (framing == Framing::Wsg) {
    put_u16(out, weiss_crc16(out));
  } else if (!payload.empty()) {
    put_u16(out, weiss_crc16(std::span<const std::uint8_t>(out).subspan(3)));
  }
  return out;
}

PacketParser::PacketParser(Framing framing, std::size_t max_payload) : framing_(framing), max_payload_(max_payload) {}

void PacketParser::feed(std::span<const std::uint8_t> bytes) { buf_.insert(buf_.end(), bytes.begin(), bytes.end()); }

std::optional<Packet> PacketParser::next() {
  std::size_t start = 0;
  auto drop_front = [&](std::size_t n) { buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(n)); };
  for (;;) {
    // Find three preamble bytes in a row.
    while (start + 3 <= buf_.size() &&
           !(buf_[start] == kWeissPreamble && buf_[start + 1] == kWeissPreamble && buf_[start + 2] == kWeissPreamble))
      ++start;
    if (start + 3 > buf_.size()) {
      // Keep a possible partial preamble at the end.
      std::size_t keep = 0;
      while (keep < 2 && keep < buf_.size() && buf_[buf_.size() - 1 - keep] == kWeissPreamble) ++keep;
      std::size_t drop = buf_.size() - keep;
      skipped_bytes += drop;
      drop_front(drop);
      return std::nullopt;
    }
    if (start) {
      skipped_bytes += start;
      drop_front(start);
      start = 0;
    }
    if (buf_.size() < 4) return std::nullopt;
    // 0xAA is no packet id of either device, so in a run of four or more 0xAA
    // the preamble is the last three: a stray 0xAA before a packet (noise,
    // the tail of a lost packet) must not shift its header by one byte.
    if (buf_[3] == kWeissPreamble) {
      ++skipped_bytes;
      drop_front(1);
      continue;
    }
    if (buf_.size() < 6) return std::nullopt;
    const std::size_t size = buf_[4] | (static_cast<std::size_t>(buf_[5]) << 8);
    if (size > max_payload_) {
      ++oversized;
      ++skipped_bytes;
      drop_front(1);
      continue;
    }
    const bool has_crc = framing_ == Framing::Wsg || size > 0;
    const std::size_t total = 6 + size + (has_crc ? 2 : 0);
    if (buf_.size() < total) return std::nullopt;
    if (has_crc) {
      std::span<const std::uint8_t> all(buf_.data(), 6 + size);
      std::uint16_t want = framing_ == Framing::Wsg ? weiss_crc16(all) : weiss_crc16(all.subspan(3));
      std::uint16_t got = static_cast<std::uint16_t>(buf_[6 + size] | (buf_[7 + size] << 8));
      if (want != got) {
        ++crc_errors;
        ++skipped_bytes;
        drop_front(1);
        continue;
      }
    }
    Packet p;
    p.id = buf_[3];
    p.payload.assign(buf_.begin() + 6, buf_.begin() + 6 + static_cast<std::ptrdiff_t>(size));
    drop_front(total);
    return p;
  }
}

void ByteReader::need(std::size_t n) {
  if (b_.size() - pos_ < n)
    throw DataError(what_, "truncated: needs " + std::to_string(pos_ + n) + " bytes, has " + std::to_string(b_.size()));
}
std::uint8_t ByteReader::u8() {
  need(1);
  return b_[pos_++];
}
std::uint16_t ByteReader::u16() {
  need(2);
  std::uint16_t v = static_cast<std::uint16_t>(b_[pos_] | (b_[pos_ + 1] << 8));
  pos_ += 2;
  return v;
}
std::uint32_t ByteReader::u32() {
  need(4);
  std::uint32_t v = static_cast<std::uint32_t>(b_[pos_]) | (static_cast<std::uint32_t>(b_[pos_ + 1]) << 8) |
                    (static_cast<std::uint32_t>(b_[pos_ + 2]) << 16) | (static_cast<std::uint32_t>(b_[pos_ + 3]) << 24);
  pos_ += 4;
  return v;
}
float ByteReader::f32() { return std::bit_cast<float>(u32()); }
void ByteReader::skip(std::size_t n) {
  need(n);
  pos_ += n;
}

void put_u8(std::vector<std::uint8_t>& out, std::uint8_t v) { out.push_back(v); }
void put_u16(std::vector<std::uint8_t>& out, std::uint16_t v) {
  out.push_back(static_cast<std::uint8_t>(v & 0xFF));
  out.push_back(static_cast<std::uint8_t>(v >> 8));
}
void put_u32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) out.push_back(static_cast<std::uint8_t>((v >> (8 * k)) & 0xFF));
}
void put_f32(std::vector<std::uint8_t>& out, float v) { put_u32(out, std::bit_cast<std::uint32_t>(v)); }

std::string weiss_status_name(std::uint16_t s) {
  static const char* names[] = {
      "E_SUCCESS", "E_NOT_AVAILABLE", "E_NO_SENSOR", "E_NOT_INITIALIZED", "E_ALREADY_RUNNING",
      "E_FEATURE_NOT_SUPPORTED", "E_INCONSISTENT_DATA", "E_TIMEOUT", "E_READ_ERROR", "E_WRITE_ERROR",
      "E_INSUFFICIENT_RESOURCES", "E_CHECKSUM_ERROR", "E_NO_PARAM_EXPECTED", "E_NOT_ENOUGH_PARAMS",
      "E_CMD_UNKNOWN", "E_CMD_FORMAT_ERROR", "E_ACCESS_DENIED", "E_ALREADY_OPEN", "E_CMD_FAILED",
      "E_CMD_ABORTED", "E_INVALID_HANDLE", "E_NOT_FOUND", "E_NOT_OPEN", "E_IO_ERROR", "E_INVALID_PARAMETER",
      "E_INDEX_OUT_OF_BOUNDS", "E_CMD_PENDING", "E_OVERRUN", "E_RANGE_ERROR", "E_AXIS_BLOCKED", "E_FILE_EXISTS"};
  if (s < sizeof(names) / sizeof(names[0])) return names[s];
  return "status " + std::to_string(s);
}

}  // namespace graspml::hw
