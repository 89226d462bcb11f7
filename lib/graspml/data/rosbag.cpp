#include "graspml/data/rosbag.hpp"

#include <bzlib.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>

#include "graspml/data/csv.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/strings.hpp"

#ifdef GRASPML_HAVE_LZ4
#include <lz4frame.h>
#endif

namespace graspml::data::rosbag {
using nlohmann::json;

namespace {

// Record ops of format 2.0.
constexpr std::uint8_t kOpMessage = 0x02, kOpBagHeader = 0x03, kOpIndex = 0x04, kOpChunk = 0x05,
                       kOpChunkInfo = 0x06, kOpConnection = 0x07;

std::uint32_t le32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | static_cast<std::uint32_t>(p[1]) << 8 |
         static_cast<std::uint32_t>(p[2]) << 16 | static_cast<std::uint32_t>(p[3]) << 24;
}
std::uint64_t le64(const std::uint8_t* p) { return le32(p) | static_cast<std::uint64_t>(le32(p + 4)) << 32; }

std::string hex_op(std::uint8_t op) {
  static const char* d = "0123456789abcdef";
  return std::string("0x") + d[op >> 4] + d[op & 15];
}

const std::string& field(const HeaderFields& h, const char* name, const std::string& where) {
  auto it = h.find(name);
  if (it == h.end()) throw DataError(where, std::string("record header has no '") + name + "' field");
  return it->second;
}
std::uint32_t field_u32(const HeaderFields& h, const char* name, const std::string& where) {
  const std::string& v = field(h, name, where);
  if (v.size() != 4)
    throw DataError(where, std::string("header field '") + name + "' is " + std::to_string(v.size()) +
                               " bytes, expected 4");
  return le32(reinterpret_cast<const std::uint8_t*>(v.data()));
}
std::uint64_t field_u64(const HeaderFields& h, const char* name, const std::string& where) {
  const std::string& v = field(h, name, where);
  if (v.size() != 8)
    throw DataError(where, std::string("header field '") + name + "' is " + std::to_string(v.size()) +
                               " bytes, expected 8");
  return le64(reinterpret_cast<const std::uint8_t*>(v.data()));
}
RosTime field_time(const HeaderFields& h, const char* name, const std::string& where) {
  std::uint64_t v = field_u64(h, name, where);
  RosTime t{static_cast<std::uint32_t>(v), static_cast<std::uint32_t>(v >> 32)};
  if (t.nsec >= 1000000000u)
    throw DataError(where, std::string("header field '") + name + "' has " + std::to_string(t.nsec) +
                               " nanoseconds (must be < 1e9)");
  return t;
}
std::uint8_t field_op(const HeaderFields& h, const std::string& where) {
  const std::string& v = field(h, "op", where);
  if (v.size() != 1)
    throw DataError(where, "header field 'op' is " + std::to_string(v.size()) + " bytes, expected 1");
  return static_cast<std::uint8_t>(v[0]);
}

// A chunk's records, inflated. The output grows as data come out (never the
// declared size up front) and may not exceed it by a byte.
std::vector<std::uint8_t> inflate_chunk(const std::string& compression, std::uint32_t size,
                                        std::span<const std::uint8_t> data, const std::string& where) {
  if (size > kMaxChunkBytes)
    throw DataError(where, "chunk declares " + std::to_string(size) + " uncompressed bytes, more than the limit of " +
                               std::to_string(kMaxChunkBytes));
  std::vector<std::uint8_t> out;
  if (compression == "none") {
    if (data.size() != size)
      throw DataError(where, "uncompressed chunk holds " + std::to_string(data.size()) + " bytes but its header says " +
                                 std::to_string(size));
    out.assign(data.begin(), data.end());
    return out;
  }
  const std::size_t cap = static_cast<std::size_t>(size) + 1;  // one spare byte detects overlong output
  // First guess 16x the compressed size (tactile chunks inflate 3-20x), then
  // doubling: a corrupt size field costs no more memory than the data make.
  auto grow = [&](std::size_t produced) {
    out.resize(std::min(cap, std::max<std::size_t>({produced * 2, 64 * 1024, produced == 0 ? data.size() * 16 : 0})));
  };
  std::size_t produced = 0;
  if (compression == "bz2") {
    bz_stream s{};
    if (BZ2_bzDecompressInit(&s, 0, 0) != BZ_OK) throw IoError(where + ": cannot start bz2 decompression");
    struct End {
      bz_stream* s;
      ~End() { BZ2_bzDecompressEnd(s); }
    } end{&s};
    s.next_in = const_cast<char*>(reinterpret_cast<const char*>(data.data()));
    s.avail_in = static_cast<unsigned>(data.size());
    grow(0);
    for (;;) {
      s.next_out = reinterpret_cast<char*>(out.data() + produced);
      s.avail_out = static_cast<unsigned>(out.size() - produced);
      const int r = BZ2_bzDecompress(&s);
      produced = out.size() - s.avail_out;
      if (r == BZ_STREAM_END) break;
      if (r != BZ_OK) throw DataError(where, "bz2 chunk data are corrupt (libbz2 error " + std::to_string(r) + ")");
      if (produced > size) break;
      if (s.avail_out == 0) grow(produced);
      else if (s.avail_in == 0) throw DataError(where, "bz2 chunk data end before the compressed stream does (truncated chunk)");
    }
    if (s.avail_in != 0 && produced <= size)
      throw DataError(where, std::to_string(s.avail_in) + " bytes after the end of the bz2 stream in the chunk");
  } else if (compression == "lz4") {
#ifdef GRASPML_HAVE_LZ4
    LZ4F_dctx* ctx = nullptr;
    if (LZ4F_isError(LZ4F_createDecompressionContext(&ctx, LZ4F_VERSION)))
      throw IoError(where + ": cannot start lz4 decompression");
    struct End {
      LZ4F_dctx* c;
      ~End() { LZ4F_freeDecompressionContext(c); }
    } end{ctx};
    std::size_t in_pos = 0;
    grow(0);
    for (;;) {
      std::size_t dst = out.size() - produced, src = data.size() - in_pos;
      const std::size_t r = LZ4F_decompress(ctx, out.data() + produced, &dst, data.data() + in_pos, &src, nullptr);
      if (LZ4F_isError(r))
        throw DataError(where, std::string("lz4 chunk data are corrupt (") + LZ4F_getErrorName(r) + ")");
      produced += dst;
      in_pos += src;
      if (r == 0) break;  // frame complete
      if (produced > size) break;
      if (produced == out.size()) {
        if (out.size() == cap) break;
        grow(produced);
      } else if (in_pos == data.size()) {
        throw DataError(where, "lz4 chunk data end before the lz4 frame does (truncated chunk)");
      } else if (dst == 0 && src == 0) {
        throw DataError(where, "lz4 chunk data make no progress (corrupt frame)");
      }
    }
    if (in_pos != data.size() && produced <= size)
      throw DataError(where, std::to_string(data.size() - in_pos) + " bytes after the end of the lz4 frame in the chunk");
#else
    throw DataError(where, "chunk is lz4-compressed but this grasp-ml was built without liblz4");
#endif
  } else {
    throw DataError(where, "unknown chunk compression '" + compression + "' (expected none, bz2 or lz4)");
  }
  if (produced != size)
    throw DataError(where, "chunk inflates to " + std::string(produced > size ? "more than " : "") +
                               std::to_string(produced) + " bytes but its header says " + std::to_string(size));
  out.resize(produced);
  return out;
}

}  // namespace

HeaderFields parse_header_fields(std::span<const std::uint8_t> h, const std::string& where) {
  HeaderFields f;
  std::size_t p = 0;
  while (p < h.size()) {
    if (h.size() - p < 4)
      throw DataError(where, "header field at header offset " + std::to_string(p) + " is cut off (" +
                                 std::to_string(h.size() - p) + " bytes left, a length needs 4)");
    const std::uint32_t len = le32(h.data() + p);
    p += 4;
    if (len > h.size() - p)
      throw DataError(where, "header field at header offset " + std::to_string(p - 4) + " declares " +
                                 std::to_string(len) + " bytes but the header has " + std::to_string(h.size() - p) +
                                 " left (bad header field length)");
    const char* s = reinterpret_cast<const char*>(h.data() + p);
    const void* eq = std::memchr(s, '=', len);
    if (!eq) throw DataError(where, "header field at header offset " + std::to_string(p - 4) + " has no '='");
    const std::size_t nlen = static_cast<std::size_t>(static_cast<const char*>(eq) - s);
    std::string name(s, nlen);
    if (!f.emplace(name, std::string(s + nlen + 1, len - nlen - 1)).second)
      throw DataError(where, "header field '" + name + "' appears twice");
    p += len;
  }
  return f;
}

// ------------------------------------------------------------------ BagReader

BagReader::BagReader(std::istream& in, std::string name) : in_(&in), name_(std::move(name)) {
  in_->seekg(0, std::ios::end);
  const auto end = in_->tellg();
  if (!*in_ || end < 0) {
    // A pipe: keep it in memory so record lengths can be checked against what is there.
    in_->clear();
    memory_.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    if (in.bad()) throw IoError(name_ + ": read error");
    memory_stream_ = std::make_unique<std::istringstream>(memory_);
    in_ = memory_stream_.get();
    size_ = memory_.size();
  } else {
    size_ = static_cast<std::uint64_t>(end);
    in_->seekg(0);
  }
  char magic[kBagMagic.size()] = {};
  if (size_ >= kBagMagic.size()) read_exact(magic, sizeof magic);
  const std::string_view got(magic, size_ >= kBagMagic.size() ? sizeof magic : 0);
  if (got != kBagMagic) {
    if (got.starts_with("#ROSBAG V"))
      throw DataError(name_ + ": byte 0", "ROS bag format " + std::string(got.substr(9, got.find('\n') - 9)) +
                                              " is not supported, only 2.0 (rosbag fix / reindex converts older bags)");
    throw DataError(name_ + ": byte 0", "not a ROS bag: expected '#ROSBAG V2.0' at the start");
  }
}

void BagReader::read_exact(void* out, std::size_t n) {
  in_->read(static_cast<char*>(out), static_cast<std::streamsize>(n));
  if (in_->gcount() != static_cast<std::streamsize>(n)) {
    if (in_->bad()) throw IoError(name_ + ": read error");
    throw DataError(name_ + ": byte " + std::to_string(pos_), "file ends early (truncated)");
  }
  pos_ += n;
}

void BagReader::for_each_message(const std::function<void(const MessageRecord&)>& visit) {
  std::uint64_t index_pos = 0;
  std::uint32_t chunk_count = 0;
  std::vector<std::uint8_t> header, data;
  for (std::size_t record = 0; pos_ < size_; ++record) {
    const std::uint64_t at = pos_;
    const std::string where = name_ + ": record at byte " + std::to_string(at);
    auto length = [&](const char* what) {
      if (size_ - pos_ < 4)
        throw DataError(where, std::string("truncated record: ") + std::to_string(size_ - pos_) +
                                   " bytes left where the " + what + " length (4 bytes) should be");
      std::uint8_t b[4];
      read_exact(b, 4);
      const std::uint32_t n = le32(b);
      if (n > size_ - pos_)
        throw DataError(where, std::string("truncated record: ") + what + " length " + std::to_string(n) +
                                   " but only " + std::to_string(size_ - pos_) +
                                   " bytes left in the file (rosbag reindex recovers a bag whose recording was cut)");
      return n;
    };
    header.resize(length("header"));
    read_exact(header.data(), header.size());
    const HeaderFields h = parse_header_fields(header, where);
    const std::uint8_t op = field_op(h, where);
    const std::uint32_t data_len = length("data");
    if (record == 0 && op != kOpBagHeader)
      throw DataError(where, "first record has op " + hex_op(op) + ", expected the bag header (op 0x03)");
    if (record != 0 && op == kOpBagHeader) throw DataError(where, "a second bag header record");
    switch (op) {
      case kOpBagHeader:
        index_pos = field_u64(h, "index_pos", where);
        field_u32(h, "conn_count", where);
        chunk_count = field_u32(h, "chunk_count", where);
        if (index_pos > size_)
          throw DataError(where, "index_pos " + std::to_string(index_pos) + " lies past the end of the file (" +
                                     std::to_string(size_) + " bytes): the bag is truncated");
        break;
      case kOpIndex:
        if (field_u32(h, "ver", where) != 1) throw DataError(where, "index data record of a version other than 1");
        field_u32(h, "conn", where);
        if (static_cast<std::uint64_t>(field_u32(h, "count", where)) * 12 != data_len)
          throw DataError(where, "index data record: 'count' does not match its data length " + std::to_string(data_len));
        break;
      case kOpChunkInfo:
        if (field_u32(h, "ver", where) != 1) throw DataError(where, "chunk info record of a version other than 1");
        field_u64(h, "chunk_pos", where);
        field_time(h, "start_time", where);
        field_time(h, "end_time", where);
        if (static_cast<std::uint64_t>(field_u32(h, "count", where)) * 8 != data_len)
          throw DataError(where, "chunk info record: 'count' does not match its data length " + std::to_string(data_len));
        break;
      case kOpChunk:
      case kOpConnection:
      case kOpMessage:
        break;
      default:
        throw DataError(where, "unknown record op " + hex_op(op));
    }
    if (op == kOpChunk || op == kOpConnection || op == kOpMessage) {
      data.resize(data_len);
      read_exact(data.data(), data.size());
      if (op == kOpChunk) read_chunk(h, data, at, where, visit);
      else handle_record(op, h, data, where, false, visit);
    } else {
      in_->seekg(static_cast<std::streamoff>(data_len), std::ios::cur);
      if (!*in_) throw IoError(name_ + ": cannot seek");
      pos_ += data_len;
    }
  }
  if (index_pos != 0 && chunks_ != chunk_count)
    throw DataError(name_, "bag header declares " + std::to_string(chunk_count) + " chunks, the file holds " +
                               std::to_string(chunks_));
}

void BagReader::read_chunk(const HeaderFields& h, std::span<const std::uint8_t> data, std::uint64_t chunk_pos,
                           const std::string& where, const std::function<void(const MessageRecord&)>& visit) {
  ++chunks_;
  const std::vector<std::uint8_t> buf = inflate_chunk(field(h, "compression", where), field_u32(h, "size", where), data, where);
  std::size_t p = 0;
  while (p < buf.size()) {
    const std::string rw = name_ + ": chunk at byte " + std::to_string(chunk_pos) + ", record at offset " +
                           std::to_string(p) + " of its uncompressed data";
    auto length = [&](const char* what) {
      if (buf.size() - p < 4)
        throw DataError(rw, std::string("truncated record: ") + std::to_string(buf.size() - p) + " bytes left where the " +
                                what + " length (4 bytes) should be");
      const std::uint32_t n = le32(buf.data() + p);
      p += 4;
      if (n > buf.size() - p)
        throw DataError(rw, std::string("truncated record: ") + what + " length " + std::to_string(n) + " but only " +
                                std::to_string(buf.size() - p) + " bytes left in the chunk");
      return n;
    };
    const std::uint32_t hl = length("header");
    const HeaderFields rh = parse_header_fields(std::span(buf).subspan(p, hl), rw);
    p += hl;
    const std::uint8_t op = field_op(rh, rw);
    const std::uint32_t dl = length("data");
    if (op != kOpMessage && op != kOpConnection)
      throw DataError(rw, "record op " + hex_op(op) + " inside a chunk (only messages 0x02 and connections 0x07 belong there)");
    handle_record(op, rh, std::span(buf).subspan(p, dl), rw, true, visit);
    p += dl;
  }
}

void BagReader::handle_record(std::uint8_t op, const HeaderFields& h, std::span<const std::uint8_t> data,
                              const std::string& where, bool in_chunk,
                              const std::function<void(const MessageRecord&)>& visit) {
  if (op == kOpConnection) {
    Connection c;
    c.id = field_u32(h, "conn", where);
    c.topic = field(h, "topic", where);
    const HeaderFields ch = parse_header_fields(data, where + " (connection header)");
    c.type = field(ch, "type", where + " (connection header)");
    c.md5sum = field(ch, "md5sum", where + " (connection header)");
    if (auto it = ch.find("message_definition"); it != ch.end()) c.message_definition = it->second;
    if (auto it = ch.find("callerid"); it != ch.end()) c.callerid = it->second;
    auto [it, fresh] = connections_.emplace(c.id, c);
    if (!fresh && (it->second.topic != c.topic || it->second.type != c.type || it->second.md5sum != c.md5sum))
      throw DataError(where, "connection " + std::to_string(c.id) + " redeclared as topic '" + c.topic + "' type '" +
                                 c.type + "' (was '" + it->second.topic + "' '" + it->second.type + "')");
    return;
  }
  // kOpMessage
  const std::uint32_t conn = field_u32(h, "conn", where);
  const RosTime t = field_time(h, "time", where);
  auto it = connections_.find(conn);
  if (it == connections_.end())
    throw DataError(where, "message on connection " + std::to_string(conn) + ", which no connection record declared before it");
  ++messages_;
  visit(MessageRecord{&it->second, t, data, where + " (topic '" + it->second.topic + "')"});
}

// ------------------------------------------------------------------ deserialisers

namespace {

/// Reads one serialized message; every read checks the bytes are there.
class Cursor {
 public:
  Cursor(std::span<const std::uint8_t> d, const std::string& where, const char* type)
      : d_(d), where_(where), type_(type) {}

  void need(std::size_t n, const char* fieldname) const {
    if (d_.size() - p_ < n)
      throw DataError(where_, std::string(type_) + " message is " + std::to_string(d_.size()) +
                                  " bytes, shorter than its fields: '" + fieldname + "' needs " + std::to_string(n) +
                                  " bytes at byte " + std::to_string(p_));
  }
  std::uint8_t u8(const char* f) {
    need(1, f);
    return d_[p_++];
  }
  std::uint16_t u16(const char* f) {
    need(2, f);
    std::uint16_t v = static_cast<std::uint16_t>(d_[p_] | d_[p_ + 1] << 8);
    p_ += 2;
    return v;
  }
  std::uint32_t u32(const char* f) {
    need(4, f);
    std::uint32_t v = le32(d_.data() + p_);
    p_ += 4;
    return v;
  }
  std::uint64_t u64(const char* f) {
    need(8, f);
    std::uint64_t v = le64(d_.data() + p_);
    p_ += 8;
    return v;
  }
  float f32(const char* f) {
    std::uint32_t b = u32(f);
    float v;
    std::memcpy(&v, &b, 4);
    return v;
  }
  double f64(const char* f) {
    std::uint64_t b = u64(f);
    double v;
    std::memcpy(&v, &b, 8);
    return v;
  }
  std::string str(const char* f) {
    const std::uint32_t n = u32(f);
    need(n, f);
    std::string s(reinterpret_cast<const char*>(d_.data() + p_), n);
    p_ += n;
    return s;
  }
  /// An array length whose elements take at least `min_elem` bytes each, so
  /// a corrupt count cannot ask for more elements than bytes are left.
  std::uint32_t count(const char* f, std::size_t min_elem) {
    const std::uint32_t n = u32(f);
    if (min_elem > 0) need(static_cast<std::size_t>(n) * min_elem, f);
    return n;
  }
  RosTime time(const char* f) {
    RosTime t;
    t.sec = u32(f);
    t.nsec = u32(f);
    return t;
  }
  Header header() {
    Header h;
    h.seq = u32("header.seq");
    h.stamp = time("header.stamp");
    h.frame_id = str("header.frame_id");
    return h;
  }
  template <class T, class Read>
  std::vector<T> array(const char* f, std::size_t elem, Read read) {
    const std::uint32_t n = count(f, elem);
    std::vector<T> v;
    v.reserve(n);
    for (std::uint32_t k = 0; k < n; ++k) v.push_back(read(f));
    return v;
  }
  void done() const {
    if (p_ != d_.size())
      throw DataError(where_, std::string(type_) + " message has " + std::to_string(d_.size() - p_) +
                                  " bytes after its last field (another message layout?)");
  }

 private:
  std::span<const std::uint8_t> d_;
  std::size_t p_ = 0;
  const std::string& where_;
  const char* type_;
};

}  // namespace

JointState decode_joint_state(std::span<const std::uint8_t> data, const std::string& where) {
  Cursor c(data, where, "sensor_msgs/JointState");
  JointState m;
  m.header = c.header();
  m.name = c.array<std::string>("name", 4, [&](const char* f) { return c.str(f); });
  auto f64s = [&](const char* f) { return c.array<double>(f, 8, [&](const char* g) { return c.f64(g); }); };
  m.position = f64s("position");
  m.velocity = f64s("velocity");
  m.effort = f64s("effort");
  c.done();
  return m;
}

TactileState decode_tactile_state(std::span<const std::uint8_t> data, const std::string& where) {
  Cursor c(data, where, "tactile_msgs/TactileState");
  TactileState m;
  m.header = c.header();
  const std::uint32_t n = c.count("sensors", 8);
  m.sensors.reserve(n);
  for (std::uint32_t k = 0; k < n; ++k) {
    ChannelFloat32 ch;
    ch.name = c.str("sensors[].name");
    ch.values = c.array<float>("sensors[].values", 4, [&](const char* f) { return c.f32(f); });
    m.sensors.push_back(std::move(ch));
  }
  c.done();
  return m;
}

TactileSensor decode_tactile_sensor(std::span<const std::uint8_t> data, const std::string& where) {
  Cursor c(data, where, "schunk_sdh/TactileSensor");
  TactileSensor m;
  m.header = c.header();
  const std::uint32_t n = c.count("tactile_matrix", 12);
  m.tactile_matrix.reserve(n);
  for (std::uint32_t k = 0; k < n; ++k) {
    TactileMatrix t;
    t.matrix_id = c.u32("tactile_matrix[].matrix_id");
    t.cells_x = static_cast<std::int16_t>(c.u16("tactile_matrix[].cells_x"));
    t.cells_y = static_cast<std::int16_t>(c.u16("tactile_matrix[].cells_y"));
    t.tactile_array = c.array<std::int16_t>("tactile_matrix[].tactile_array", 2,
                                            [&](const char* f) { return static_cast<std::int16_t>(c.u16(f)); });
    m.tactile_matrix.push_back(std::move(t));
  }
  c.done();
  return m;
}

std::string decode_string_msg(std::span<const std::uint8_t> data, const std::string& where) {
  Cursor c(data, where, "std_msgs/String");
  std::string s = c.str("data");
  c.done();
  return s;
}

std::int64_t decode_integer_msg(std::string_view type, std::span<const std::uint8_t> data, const std::string& where) {
  const std::string t(type);
  Cursor c(data, where, t.c_str());
  std::int64_t v;
  if (t == "std_msgs/Bool") {
    const std::uint8_t b = c.u8("data");
    if (b > 1) throw DataError(where, "std_msgs/Bool holds " + std::to_string(b) + ", expected 0 or 1");
    v = b;
  } else if (t == "std_msgs/Int8") v = static_cast<std::int8_t>(c.u8("data"));
  else if (t == "std_msgs/UInt8") v = c.u8("data");
  else if (t == "std_msgs/Int16") v = static_cast<std::int16_t>(c.u16("data"));
  else if (t == "std_msgs/UInt16") v = c.u16("data");
  else if (t == "std_msgs/Int32") v = static_cast<std::int32_t>(c.u32("data"));
  else if (t == "std_msgs/UInt32") v = c.u32("data");
  else if (t == "std_msgs/Int64" || t == "std_msgs/UInt64") v = static_cast<std::int64_t>(c.u64("data"));
  else throw DataError(where, "message type '" + t + "' is not a std_msgs Bool or integer");
  c.done();
  return v;
}

// ------------------------------------------------------------------ mapping

namespace {

void check_keys(const json& j, const std::set<std::string>& known, const std::string& where, const std::string& what) {
  if (!j.is_object()) throw DataError(where, what + " must be a JSON object");
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!known.count(it.key())) {
      std::string hint = util::did_you_mean(it.key(), std::vector<std::string>(known.begin(), known.end()));
      throw DataError(where, "unknown key '" + it.key() + "' in " + what + (hint.empty() ? "" : " (did you mean '" + hint + "'?)"));
    }
}
std::string str_at(const json& j, const char* key, const std::string& where, const std::string& what,
                   const std::string& fallback) {
  if (!j.contains(key)) return fallback;
  if (!j.at(key).is_string()) throw DataError(where, what + "." + key + " must be a string");
  return j.at(key).get<std::string>();
}
double num_at(const json& j, const char* key, const std::string& where, const std::string& what, double fallback) {
  if (!j.contains(key)) return fallback;
  if (!j.at(key).is_number() || !std::isfinite(j.at(key).get<double>()))
    throw DataError(where, what + "." + key + " must be a finite number");
  return j.at(key).get<double>();
}
template <class E>
E choice(const json& j, const char* key, const std::string& where, const std::string& what,
         const std::vector<std::pair<std::string, E>>& options, E fallback) {
  if (!j.contains(key)) return fallback;
  const std::string v = str_at(j, key, where, what, "");
  std::string list;
  for (const auto& [name, e] : options) {
    if (name == v) return e;
    list += (list.empty() ? "" : ", ") + name;
  }
  throw DataError(where, what + "." + key + " is '" + v + "', expected one of " + list);
}

std::optional<TactileLayout> layout_of_type(const std::string& type) {
  if (type == "tactile_msgs/TactileState") return TactileLayout::TactileState;
  if (type == "schunk_sdh/TactileSensor") return TactileLayout::TactileSensor;
  return std::nullopt;
}

}  // namespace

RosbagMapping RosbagMapping::from_json(const json& j, const std::string& where) {
  check_keys(j,
             {"tactile", "clock", "joints", "time", "time_origin", "align", "grasps", "labels", "id", "object",
              "object_class", "strategy", "check_md5", "comment"},
             where, "rosbag");
  RosbagMapping m;
  if (!j.contains("tactile") || !j["tactile"].is_array() || j["tactile"].empty())
    throw DataError(where, "rosbag.tactile must list the tactile topics: [{\"topic\": ..., \"sensors\": {...}}]");
  std::set<std::string> topics;
  for (std::size_t k = 0; k < j["tactile"].size(); ++k) {
    const json& t = j["tactile"][k];
    const std::string what = "rosbag.tactile[" + std::to_string(k) + "]";
    check_keys(t, {"topic", "layout", "sensors", "comment"}, where, what);
    TactileTopic tt;
    tt.topic = str_at(t, "topic", where, what, "");
    if (tt.topic.empty()) throw DataError(where, what + ".topic is missing");
    if (!topics.insert(tt.topic).second) throw DataError(where, what + ": topic '" + tt.topic + "' is listed twice");
    if (t.contains("layout")) {
      const std::string l = str_at(t, "layout", where, what, "");
      tt.layout = layout_of_type(l);
      if (!tt.layout)
        throw DataError(where, what + ".layout is '" + l + "', expected tactile_msgs/TactileState or schunk_sdh/TactileSensor");
    }
    if (t.contains("sensors")) {
      if (!t["sensors"].is_object()) throw DataError(where, what + ".sensors must map hand sensors to ROS sensor names or matrix ids");
      for (auto it = t["sensors"].begin(); it != t["sensors"].end(); ++it) {
        if (it.value().is_string()) tt.sensors[it.key()] = it.value().get<std::string>();
        else if (it.value().is_number_integer() && it.value().get<std::int64_t>() >= 0 &&
                 it.value().get<std::int64_t>() <= 0xffffffffLL)
          tt.sensors[it.key()] = std::to_string(it.value().get<std::int64_t>());
        else throw DataError(where, what + ".sensors." + it.key() + " must be a sensor name or a matrix id (>= 0)");
      }
    }
    m.tactile.push_back(std::move(tt));
  }
  m.clock = str_at(j, "clock", where, "rosbag", m.tactile.front().topic);
  if (!topics.count(m.clock)) throw DataError(where, "rosbag.clock '" + m.clock + "' is not one of the tactile topics");
  if (j.contains("joints")) {
    const json& jj = j["joints"];
    check_keys(jj, {"topic", "field", "names", "scale", "comment"}, where, "rosbag.joints");
    m.joint_topic = str_at(jj, "topic", where, "rosbag.joints", "");
    if (m.joint_topic.empty()) throw DataError(where, "rosbag.joints.topic is missing");
    m.joint_field = str_at(jj, "field", where, "rosbag.joints", m.joint_field);
    if (m.joint_field != "position" && m.joint_field != "velocity" && m.joint_field != "effort")
      throw DataError(where, "rosbag.joints.field is '" + m.joint_field + "', expected position, velocity or effort");
    if (jj.contains("names")) {
      if (!jj["names"].is_object()) throw DataError(where, "rosbag.joints.names must map hand joints to ROS joint names");
      for (auto it = jj["names"].begin(); it != jj["names"].end(); ++it) {
        if (!it.value().is_string()) throw DataError(where, "rosbag.joints.names." + it.key() + " must be a string");
        m.joint_names[it.key()] = it.value().get<std::string>();
      }
    }
    if (jj.contains("scale")) {
      if (!jj["scale"].is_object()) throw DataError(where, "rosbag.joints.scale must map hand joints to factors");
      for (auto it = jj["scale"].begin(); it != jj["scale"].end(); ++it) {
        if (!it.value().is_number() || !std::isfinite(it.value().get<double>()))
          throw DataError(where, "rosbag.joints.scale." + it.key() + " must be a finite number");
        m.joint_scale[it.key()] = it.value().get<double>();
      }
    }
  }
  m.time = choice<TimeSource>(j, "time", where, "rosbag", {{"header", TimeSource::Header}, {"bag", TimeSource::Bag}},
                              m.time);
  m.relative_time = choice<bool>(j, "time_origin", where, "rosbag", {{"grasp", true}, {"absolute", false}}, true);
  if (j.contains("align")) {
    const json& a = j["align"];
    check_keys(a, {"method", "max_skew", "on_missing", "comment"}, where, "rosbag.align");
    m.align = choice<Alignment>(a, "method", where, "rosbag.align",
                                {{"previous", Alignment::Previous}, {"nearest", Alignment::Nearest}}, m.align);
    m.max_skew = num_at(a, "max_skew", where, "rosbag.align", m.max_skew);
    if (m.max_skew < 0 || m.max_skew > 1e6) throw DataError(where, "rosbag.align.max_skew must be 0 to 1e6 seconds");
    m.drop_unaligned = choice<bool>(a, "on_missing", where, "rosbag.align", {{"error", false}, {"drop", true}}, false);
  }
  if (j.contains("grasps")) {
    const json& g = j["grasps"];
    check_keys(g, {"topic", "begin", "end", "unterminated", "gap", "min_frames", "comment"}, where, "rosbag.grasps");
    m.event_topic = str_at(g, "topic", where, "rosbag.grasps", "");
    m.begin_value = str_at(g, "begin", where, "rosbag.grasps", m.begin_value);
    m.end_value = str_at(g, "end", where, "rosbag.grasps", m.end_value);
    if (m.begin_value == m.end_value) throw DataError(where, "rosbag.grasps.begin and .end must differ");
    m.drop_unterminated = choice<bool>(g, "unterminated", where, "rosbag.grasps", {{"error", false}, {"drop", true}}, false);
    m.gap = num_at(g, "gap", where, "rosbag.grasps", 0);
    if (m.gap < 0 || m.gap > 1e6) throw DataError(where, "rosbag.grasps.gap must be > 0 and at most 1e6 seconds");
    if (m.event_topic.empty() == (m.gap == 0))
      throw DataError(where, "rosbag.grasps needs exactly one of 'topic' (begin/end events) and 'gap' (seconds)");
    const double mf = num_at(g, "min_frames", where, "rosbag.grasps", 1);
    if (mf < 1 || mf != std::floor(mf) || mf > 1e9) throw DataError(where, "rosbag.grasps.min_frames must be an integer >= 1");
    m.min_frames = static_cast<std::size_t>(mf);
  }
  if (j.contains("labels")) {
    const json& l = j["labels"];
    check_keys(l, {"topic", "file", "comment"}, where, "rosbag.labels");
    m.label_topic = str_at(l, "topic", where, "rosbag.labels", "");
    m.label_file = str_at(l, "file", where, "rosbag.labels", "");
    if (m.label_topic.empty() == m.label_file.empty())
      throw DataError(where, "rosbag.labels needs exactly one of 'topic' and 'file'");
  }
  m.id_pattern = str_at(j, "id", where, "rosbag", m.id_pattern);
  if (m.id_pattern.find("{index}") == std::string::npos)
    throw DataError(where, "rosbag.id must contain {index} so that grasp ids differ");
  m.object = str_at(j, "object", where, "rosbag", "");
  m.object_class = str_at(j, "object_class", where, "rosbag", "");
  m.strategy = str_at(j, "strategy", where, "rosbag", "");
  if (j.contains("check_md5")) {
    if (!j["check_md5"].is_boolean()) throw DataError(where, "rosbag.check_md5 must be true or false");
    m.check_md5 = j["check_md5"].get<bool>();
  }
  return m;
}

// ------------------------------------------------------------------ bag -> grasps

namespace {

using util::join;
using util::substitute;

std::string fmt_time(std::int64_t ns) {
  std::ostringstream o;
  o.precision(9);
  o << std::fixed << static_cast<double>(ns) * 1e-9;
  return o.str() + " s";
}

struct Frame {
  std::int64_t t;
  std::vector<std::vector<float>> cells;  // per sensor of the topic: rows*cols
  std::string where;
};

struct TopicData {
  const TactileTopic* spec;
  std::vector<std::size_t> hand_sensors;   // hand sensor index per topic sensor
  std::vector<std::string> ros_names;      // ROS name / matrix id per topic sensor
  std::vector<Frame> frames;
  std::vector<std::int64_t> times;
};

struct JointSeries {
  std::vector<std::int64_t> t;
  std::vector<float> v;
};

struct Event {
  std::int64_t t;
  bool begin;
  std::string where;
};
struct LabelEvent {
  std::int64_t t;
  Label label;
  std::string where;
};

struct Grasp {
  std::int64_t begin, end;
  std::size_t first = 0, last = 0;  // frames [first, last)
};

std::optional<std::size_t> align_at(const std::vector<std::int64_t>& ts, std::int64_t t, Alignment a, std::int64_t skew) {
  auto it = std::upper_bound(ts.begin(), ts.end(), t);
  std::optional<std::size_t> best;
  if (it != ts.begin()) best = static_cast<std::size_t>(it - ts.begin() - 1);
  if (a == Alignment::Nearest && it != ts.end() && (!best || *it - t < t - ts[*best]))
    best = static_cast<std::size_t>(it - ts.begin());
  if (best && std::llabs(ts[*best] - t) > skew) best.reset();
  return best;
}

template <class T>
void sort_by_time(std::vector<T>& v) {
  std::stable_sort(v.begin(), v.end(), [](const T& a, const T& b) { return a.t < b.t; });
}

Label label_from_message(const Connection& c, std::span<const std::uint8_t> data, const std::string& where) {
  if (c.type == "std_msgs/String") {
    const std::string s = decode_string_msg(data, where);
    auto l = parse_label(s);
    if (!l) throw DataError(where, "unknown label '" + s + "' (expected stable, unstable or unlabelled; 1, 0 or -1)");
    return *l;
  }
  const std::int64_t v = decode_integer_msg(c.type, data, where);
  if (c.type == "std_msgs/Bool") return v ? Label::Stable : Label::Unstable;
  auto l = parse_label(std::to_string(v));
  if (!l) throw DataError(where, "label value " + std::to_string(v) + " is not 1 (stable), 0 (unstable) or -1 (unlabelled)");
  return *l;
}

bool is_integer_type(const std::string& t) {
  static const std::set<std::string> k = {"std_msgs/Bool",   "std_msgs/Int8",   "std_msgs/UInt8",
                                          "std_msgs/Int16",  "std_msgs/UInt16", "std_msgs/Int32",
                                          "std_msgs/UInt32", "std_msgs/Int64",  "std_msgs/UInt64"};
  return k.count(t) > 0;
}

/// The cells of each of the topic's hand sensors from a TactileState message.
void cells_from(const TactileState& msg, const TopicData& td, const HandSpec& hand, const std::string& where, Frame& f) {
  for (std::size_t k = 0; k < td.hand_sensors.size(); ++k) {
    const auto& spec = hand.sensors[td.hand_sensors[k]];
    const ChannelFloat32* ch = nullptr;
    for (const auto& s : msg.sensors)
      if (s.name == td.ros_names[k]) ch = &s;
    if (!ch) {
      std::vector<std::string> have;
      for (const auto& s : msg.sensors) have.push_back("'" + s.name + "'");
      throw DataError(where, "no sensor named '" + td.ros_names[k] + "' (for hand sensor '" + spec.name +
                                   "'); the message has: " + (have.empty() ? "none" : join(have)));
    }
    if (ch->values.size() != static_cast<std::size_t>(spec.reading_count()))
      throw DataError(where, "sensor '" + ch->name + "' has " + std::to_string(ch->values.size()) +
                                   " values, hand sensor '" + spec.name + "' needs " + std::to_string(spec.reading_count()) +
                                   " (" + std::to_string(spec.rows) + "x" + std::to_string(spec.cols) + ")");
    auto& cells = f.cells[k];
    cells.assign(static_cast<std::size_t>(spec.taxel_count()), 0.0f);
    for (std::size_t i = 0; i < ch->values.size(); ++i) {
      if (!std::isfinite(ch->values[i]))
        throw DataError(where, "sensor '" + ch->name + "' value " + std::to_string(i) + " is not finite");
      const std::size_t cell = spec.layout.empty() ? i : static_cast<std::size_t>(spec.layout[i].first * spec.cols + spec.layout[i].second);
      cells[cell] = ch->values[i];
    }
  }
}

/// The same from a schunk_sdh/TactileSensor message (matrices found by matrix_id).
void cells_from(const TactileSensor& msg, const TopicData& td, const HandSpec& hand, const std::string& where, Frame& f) {
  for (std::size_t k = 0; k < td.hand_sensors.size(); ++k) {
    const auto& spec = hand.sensors[td.hand_sensors[k]];
    const std::string id = td.spec->sensors.empty() ? std::to_string(k) : td.ros_names[k];
    const TactileMatrix* mat = nullptr;
    for (const auto& x : msg.tactile_matrix)
      if (std::to_string(x.matrix_id) == id) mat = &x;
    if (!mat)
      throw DataError(where, "no tactile_matrix with matrix_id " + id + " (for hand sensor '" + spec.name + "'); the message has " +
                                   std::to_string(msg.tactile_matrix.size()) + " matrices");
    if (static_cast<std::size_t>(std::max(0, int{mat->cells_x})) * static_cast<std::size_t>(std::max(0, int{mat->cells_y})) !=
            mat->tactile_array.size() || mat->cells_x < 0 || mat->cells_y < 0)
      throw DataError(where, "matrix " + id + " is " + std::to_string(mat->cells_y) + "x" + std::to_string(mat->cells_x) +
                                   " cells but holds " + std::to_string(mat->tactile_array.size()) + " values");
    const bool fits = spec.layout.empty() ? (mat->cells_y == spec.rows && mat->cells_x == spec.cols)
                                          : mat->tactile_array.size() == static_cast<std::size_t>(spec.reading_count());
    if (!fits)
      throw DataError(where, "matrix " + id + " is " + std::to_string(mat->cells_y) + " rows x " + std::to_string(mat->cells_x) +
                                   " columns, hand sensor '" + spec.name + "' is " + std::to_string(spec.rows) + "x" +
                                   std::to_string(spec.cols));
    auto& cells = f.cells[k];
    cells.assign(static_cast<std::size_t>(spec.taxel_count()), 0.0f);
    for (std::size_t i = 0; i < mat->tactile_array.size(); ++i) {
      const std::size_t cell = spec.layout.empty() ? i : static_cast<std::size_t>(spec.layout[i].first * spec.cols + spec.layout[i].second);
      cells[cell] = static_cast<float>(mat->tactile_array[i]);
    }
  }
}

/// Grasp boundaries on the clock topic's frame times `ct` (sorted): begin/end
/// events, the gap rule, or the whole bag (docs/rosbag.md).
std::vector<Grasp> segment_grasps(const RosbagMapping& m, const std::vector<std::int64_t>& ct,
                                  const std::vector<Event>& events, const std::string& name) {
  std::vector<Grasp> grasps;
  if (!m.event_topic.empty()) {
    std::optional<std::int64_t> open;
    for (const auto& e : events) {
      if (e.begin) {
        if (open) throw DataError(e.where, "grasp begin at " + fmt_time(e.t) + " while the grasp begun at " + fmt_time(*open) + " is open");
        open = e.t;
      } else {
        if (!open) throw DataError(e.where, "grasp end at " + fmt_time(e.t) + " without a begin");
        grasps.push_back({*open, e.t});
        open.reset();
      }
    }
    if (open && !m.drop_unterminated)
      throw DataError(name, "the grasp begun at " + fmt_time(*open) +
                                " never ends (set rosbag.grasps.unterminated to \"drop\" to leave it out)");
    for (std::size_t g = 0; g < grasps.size(); ++g) {
      grasps[g].first = static_cast<std::size_t>(std::lower_bound(ct.begin(), ct.end(), grasps[g].begin) - ct.begin());
      grasps[g].last = static_cast<std::size_t>(std::upper_bound(ct.begin(), ct.end(), grasps[g].end) - ct.begin());
      if (grasps[g].first == grasps[g].last)
        throw DataError(name, "grasp " + std::to_string(g) + " (" + fmt_time(grasps[g].begin) + " to " + fmt_time(grasps[g].end) +
                                  ") has no frame on '" + m.clock + "' (do header stamps and bag times share a clock? try \"time\": \"bag\")");
    }
  } else if (m.gap > 0) {
    const std::int64_t gap = static_cast<std::int64_t>(std::llround(m.gap * 1e9));
    std::size_t first = 0;
    for (std::size_t i = 1; i <= ct.size(); ++i)
      if (i == ct.size() || ct[i] - ct[i - 1] > gap) {
        grasps.push_back({ct[first], ct[i - 1], first, i});
        first = i;
      }
  } else {
    grasps.push_back({ct.front(), ct.back(), 0, ct.size()});
  }
  return grasps;
}

/// Labels and per-grasp metadata from the side CSV grasp_index,label[,object,object_class,strategy].
void read_label_file(const RosbagMapping& m, const std::string& name, std::size_t n_grasps, std::vector<Label>& glabel,
                     std::vector<std::map<std::string, std::string>>& gmeta) {
  const std::filesystem::path bag(name);
  std::string dir = bag.parent_path().string();
  const std::string path = substitute(m.label_file, {{"bag_dir", dir.empty() ? "." : dir}, {"bag_stem", bag.stem().string()}});
  std::ifstream lf(path, std::ios::binary);
  if (!lf) throw IoError(path + ": cannot open label file: " + std::strerror(errno));
  CsvReader csv(lf, path);
  std::vector<std::string> header, f;
  if (!csv.next(header)) throw DataError(path + ":1", "empty label file, expected a header grasp_index,label[,object,object_class,strategy]");
  int gi = -1, li = -1;
  std::map<std::string, int> meta;
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (header[i] == "grasp_index") gi = static_cast<int>(i);
    else if (header[i] == "label") li = static_cast<int>(i);
    else if (header[i] == "object" || header[i] == "object_class" || header[i] == "strategy") meta[header[i]] = static_cast<int>(i);
    else throw DataError(path + ":1", "unknown column '" + header[i] + "' (expected grasp_index, label, object, object_class, strategy)");
  }
  if (gi < 0 || li < 0) throw DataError(path + ":1", "header needs columns grasp_index and label");
  std::set<std::size_t> seen;
  while (csv.next(f)) {
    const std::string where = csv.where();
    if (f.size() != header.size())
      throw DataError(where, std::to_string(f.size()) + " fields, the header has " + std::to_string(header.size()));
    double idx;
    if (!parse_finite(f[static_cast<std::size_t>(gi)], &idx) || idx < 0 || idx != std::floor(idx) || idx >= 1e15)
      throw DataError(where, "grasp_index '" + f[static_cast<std::size_t>(gi)] + "' is not an integer >= 0");
    const auto g = static_cast<std::size_t>(idx);
    if (g >= n_grasps)
      throw DataError(where, "grasp_index " + std::to_string(g) + " but the bag has " + std::to_string(n_grasps) + " grasps");
    if (!seen.insert(g).second) throw DataError(where, "grasp_index " + std::to_string(g) + " appears twice");
    auto l = parse_label(f[static_cast<std::size_t>(li)]);
    if (!l) throw DataError(where, "unknown label '" + f[static_cast<std::size_t>(li)] + "' (expected stable, unstable or unlabelled; 1, 0 or -1)");
    glabel[g] = *l;
    for (const auto& [k, col] : meta) gmeta[g][k] = f[static_cast<std::size_t>(col)];
  }
}

}  // namespace

void ingest_rosbag(std::istream& in, const std::string& name, const HandSpec& hand, const RosbagMapping& m,
                   const std::string& default_session, const std::function<void(GraspSequence&&)>& sink) {
  const std::string mw = "mapping (rosbag)";
  // --- names against the hand, before reading a byte
  std::vector<TopicData> topics(m.tactile.size());
  std::vector<int> sensor_topic(hand.sensors.size(), -1);
  for (std::size_t k = 0; k < m.tactile.size(); ++k) {
    TopicData& td = topics[k];
    td.spec = &m.tactile[k];
    if (td.spec->sensors.empty()) {
      if (m.tactile.size() != 1)
        throw DataError(mw, "tactile topic '" + td.spec->topic + "' has no 'sensors' map (needed with several tactile topics)");
      // One topic with every sensor: by name (TactileState) or by hand order = matrix_id (TactileSensor).
      for (std::size_t s = 0; s < hand.sensors.size(); ++s) {
        td.hand_sensors.push_back(s);
        td.ros_names.push_back(hand.sensors[s].name);  // replaced by the index for TactileSensor below
      }
    } else {
      for (const auto& [hs, ros] : td.spec->sensors) {
        auto si = hand.sensor_index(hs);
        if (!si) throw DataError(mw, "unknown sensor '" + hs + "' (hand '" + hand.name + "' has: " + join(hand.sensor_names()) + ")");
        td.hand_sensors.push_back(*si);
        td.ros_names.push_back(ros);
      }
    }
    for (std::size_t s : td.hand_sensors) {
      if (sensor_topic[s] >= 0)
        throw DataError(mw, "sensor '" + hand.sensors[s].name + "' comes from two topics ('" +
                                m.tactile[static_cast<std::size_t>(sensor_topic[s])].topic + "' and '" + td.spec->topic + "')");
      sensor_topic[s] = static_cast<int>(k);
    }
  }
  for (std::size_t s = 0; s < hand.sensors.size(); ++s)
    if (sensor_topic[s] < 0) throw DataError(mw, "no tactile topic gives sensor '" + hand.sensors[s].name + "'");
  for (const auto& [hj, _] : m.joint_names)
    if (!hand.joint_index(hj)) throw DataError(mw, "unknown joint '" + hj + "' (hand '" + hand.name + "' has: " + join(hand.joint_names()) + ")");
  for (const auto& [hj, _] : m.joint_scale)
    if (!hand.joint_index(hj)) throw DataError(mw, "unknown joint '" + hj + "' in joints.scale");
  if (!hand.joints.empty() && m.joint_topic.empty())
    throw DataError(mw, "hand '" + hand.name + "' has joints but the mapping names no rosbag.joints.topic");
  std::vector<std::string> ros_joint(hand.joints.size());
  std::map<std::string, std::size_t> joint_of_ros;
  for (std::size_t j = 0; j < hand.joints.size(); ++j) {
    auto it = m.joint_names.find(hand.joints[j].name);
    ros_joint[j] = it == m.joint_names.end() ? hand.joints[j].name : it->second;
    if (!joint_of_ros.emplace(ros_joint[j], j).second)
      throw DataError(mw, "ROS joint '" + ros_joint[j] + "' is mapped to two hand joints");
  }
  std::map<std::string, std::size_t> tactile_of_topic;
  for (std::size_t k = 0; k < topics.size(); ++k) tactile_of_topic[topics[k].spec->topic] = k;
  for (const std::string* t : {&m.joint_topic, &m.event_topic, &m.label_topic})
    if (!t->empty() && tactile_of_topic.count(*t)) throw DataError(mw, "topic '" + *t + "' is both a tactile topic and another role");
  if (!m.joint_topic.empty() && (m.joint_topic == m.event_topic || m.joint_topic == m.label_topic))
    throw DataError(mw, "topic '" + m.joint_topic + "' is both the joint topic and another role");

  // --- one pass over the bag
  std::vector<JointSeries> joints(hand.joints.size());
  std::vector<Event> events;
  std::vector<LabelEvent> labels;
  std::map<std::uint32_t, int> checked;  // connection id -> 1 once its type was accepted
  const std::int64_t skew = static_cast<std::int64_t>(std::llround(m.max_skew * 1e9));
  BagReader reader(in, name);

  auto check_type = [&](const Connection& c, const std::string& where, const std::vector<std::string>& types,
                        std::string_view md5, bool check) {
    if (checked.count(c.id)) return;
    if (std::find(types.begin(), types.end(), c.type) == types.end())
      throw DataError(where, "topic '" + c.topic + "' has type '" + c.type + "', expected " + join(types));
    if (check && m.check_md5 && !md5.empty() && c.md5sum != md5 && c.md5sum != "*")
      throw DataError(where, "topic '" + c.topic + "' type '" + c.type + "' has md5sum " + c.md5sum + ", not " +
                                 std::string(md5) + " of the layout grasp-ml reads (set \"check_md5\": false to read it anyway)");
    checked[c.id] = 1;
  };
  auto stamp_of = [&](const Header& h, const MessageRecord& r) -> std::int64_t {
    if (m.time == TimeSource::Bag) return r.time.ns();
    if (h.stamp.nsec >= 1000000000u) throw DataError(r.where, "header.stamp has " + std::to_string(h.stamp.nsec) + " nanoseconds");
    if (h.stamp.ns() == 0)
      throw DataError(r.where, "header.stamp is 0 (not set by the publisher); use \"time\": \"bag\" for the recording time");
    return h.stamp.ns();
  };

  reader.for_each_message([&](const MessageRecord& r) {
    const Connection& c = *r.connection;
    if (auto it = tactile_of_topic.find(c.topic); it != tactile_of_topic.end()) {
      TopicData& td = topics[it->second];
      const TactileLayout layout = td.spec->layout ? *td.spec->layout : layout_of_type(c.type).value_or(TactileLayout::TactileState);
      if (td.spec->layout) {
        checked[c.id] = 1;
      } else {
        check_type(c, r.where, {"tactile_msgs/TactileState", "schunk_sdh/TactileSensor"},
                   layout == TactileLayout::TactileState ? kTactileStateMd5 : kTactileSensorMd5, true);
      }
      Frame f;
      f.where = r.where;
      f.cells.resize(td.hand_sensors.size());
      if (layout == TactileLayout::TactileState) {
        const TactileState msg = decode_tactile_state(r.data, r.where);
        f.t = stamp_of(msg.header, r);
        cells_from(msg, td, hand, r.where, f);
      } else {
        const TactileSensor msg = decode_tactile_sensor(r.data, r.where);
        f.t = stamp_of(msg.header, r);
        cells_from(msg, td, hand, r.where, f);
      }
      td.frames.push_back(std::move(f));
      return;
    }
    if (c.topic == m.joint_topic) {
      check_type(c, r.where, {"sensor_msgs/JointState"}, kJointStateMd5, true);
      const JointState msg = decode_joint_state(r.data, r.where);
      const std::vector<double>& vals = m.joint_field == "position" ? msg.position
                                        : m.joint_field == "velocity" ? msg.velocity : msg.effort;
      const std::int64_t t = stamp_of(msg.header, r);
      // Names not mapped are skipped: several publishers may share the topic.
      for (std::size_t i = 0; i < msg.name.size(); ++i) {
        auto it = joint_of_ros.find(msg.name[i]);
        if (it == joint_of_ros.end()) continue;
        if (vals.size() != msg.name.size())
          throw DataError(r.where, "JointState has " + std::to_string(msg.name.size()) + " names but " +
                                       std::to_string(vals.size()) + " " + m.joint_field + " values");
        const double v = vals[i] * (m.joint_scale.count(hand.joints[it->second].name) ? m.joint_scale.at(hand.joints[it->second].name) : 1.0);
        if (!std::isfinite(v) || std::fabs(v) > 3.0e38)
          throw DataError(r.where, "joint '" + msg.name[i] + "' " + m.joint_field + " is not a finite float");
        joints[it->second].t.push_back(t);
        joints[it->second].v.push_back(static_cast<float>(v));
      }
      return;
    }
    const bool is_event = c.topic == m.event_topic, is_label = c.topic == m.label_topic;
    if (!is_event && !is_label) return;
    if (!checked.count(c.id)) {
      if (c.type != "std_msgs/String" && !is_integer_type(c.type))
        throw DataError(r.where, "topic '" + c.topic + "' has type '" + c.type + "', expected std_msgs/String, std_msgs/Bool or a std_msgs integer");
      checked[c.id] = 1;
    }
    if (is_event) {
      if (c.type == "std_msgs/String") {
        const std::string s = decode_string_msg(r.data, r.where);
        if (s == m.begin_value || s == m.end_value) {
          events.push_back({r.time.ns(), s == m.begin_value, r.where});
          return;
        }
        if (!is_label) return;  // other status text on the event topic
      } else if (c.type == "std_msgs/Bool") {
        events.push_back({r.time.ns(), decode_integer_msg(c.type, r.data, r.where) != 0, r.where});
        return;
      } else {
        throw DataError(r.where, "grasp event topic '" + c.topic + "' must be std_msgs/String or std_msgs/Bool, not " + c.type);
      }
    }
    labels.push_back({r.time.ns(), label_from_message(c, r.data, r.where), r.where});
  });

  // --- every mapped topic must be in the bag
  std::set<std::string> present;
  for (const auto& [id, c] : reader.connections()) present.insert(c.topic);
  auto require = [&](const std::string& topic, const std::string& role) {
    if (topic.empty() || present.count(topic)) return;
    throw DataError(name, "bag has no topic '" + topic + "' (" + role + " in the mapping); its topics: " +
                              join(std::vector<std::string>(present.begin(), present.end())));
  };
  for (const auto& t : m.tactile) require(t.topic, "tactile");
  require(m.joint_topic, "joints");
  require(m.event_topic, "grasp events");
  require(m.label_topic, "labels");

  for (auto& td : topics) {
    sort_by_time(td.frames);
    td.times.reserve(td.frames.size());
    for (const auto& f : td.frames) td.times.push_back(f.t);
  }
  for (std::size_t j = 0; j < joints.size(); ++j) {
    std::vector<std::size_t> ord(joints[j].t.size());
    for (std::size_t i = 0; i < ord.size(); ++i) ord[i] = i;
    std::stable_sort(ord.begin(), ord.end(), [&](std::size_t a, std::size_t b) { return joints[j].t[a] < joints[j].t[b]; });
    JointSeries s;
    for (std::size_t i : ord) {
      s.t.push_back(joints[j].t[i]);
      s.v.push_back(joints[j].v[i]);
    }
    joints[j] = std::move(s);
    if (joints[j].t.empty())
      throw DataError(name, "topic '" + m.joint_topic + "' has no sample of joint '" + ros_joint[j] + "' (hand joint '" +
                                hand.joints[j].name + "')");
  }
  sort_by_time(events);
  sort_by_time(labels);
  const std::size_t clock_k = tactile_of_topic.at(m.clock);
  const TopicData& clock = topics[clock_k];
  if (clock.frames.empty()) throw DataError(name, "clock topic '" + m.clock + "' has no messages");

  // --- grasp boundaries on the clock topic's frames
  const std::vector<Grasp> grasps = segment_grasps(m, clock.times, events, name);
  if (grasps.empty()) throw DataError(name, "no grasp in the bag (no begin/end pair on '" + m.event_topic + "')");

  // --- labels and per-grasp metadata
  std::vector<Label> glabel(grasps.size(), Label::Unlabelled);
  std::vector<std::map<std::string, std::string>> gmeta(grasps.size());
  for (const auto& l : labels) {
    // The operator labels a grasp after its lift test (thesis 4.5.1), i.e.
    // after its end: the label belongs to the last grasp begun by then.
    std::size_t g = grasps.size();
    for (std::size_t k = 0; k < grasps.size(); ++k)
      if (grasps[k].begin <= l.t) g = k;
    if (g == grasps.size()) throw DataError(l.where, "label at " + fmt_time(l.t) + " comes before the first grasp");
    glabel[g] = l.label;
  }
  if (!m.label_file.empty()) read_label_file(m, name, grasps.size(), glabel, gmeta);

  // --- assemble, aligning the other topics and the joints to each clock frame
  std::vector<GraspSequence> out;
  for (std::size_t g = 0; g < grasps.size(); ++g) {
    const Grasp& gr = grasps[g];
    if (gr.last - gr.first < m.min_frames) continue;
    GraspSequence seq = GraspSequence::for_hand(hand);
    seq.id = substitute(m.id_pattern, {{"session", default_session}, {"index", std::to_string(g)}});
    seq.session = default_session;
    seq.label = glabel[g];
    auto meta = [&](const char* k, const std::string& fallback) {
      auto it = gmeta[g].find(k);
      return it == gmeta[g].end() ? fallback : it->second;
    };
    seq.object = meta("object", m.object);
    seq.object_class = meta("object_class", m.object_class.empty() ? seq.object : m.object_class);
    seq.strategy = meta("strategy", m.strategy);
    std::size_t dropped = 0;
    std::optional<std::int64_t> t0;
    std::vector<float> jv(hand.joints.size());
    for (std::size_t i = gr.first; i < gr.last; ++i) {
      const Frame& f = clock.frames[i];
      std::vector<const std::vector<float>*> cells(hand.sensors.size());
      bool ok = true;
      for (std::size_t k = 0; k < topics.size() && ok; ++k) {
        const Frame* src = &f;
        if (k != clock_k) {
          auto a = align_at(topics[k].times, f.t, m.align, skew);
          if (!a) {
            if (!m.drop_unaligned)
              throw DataError(f.where, "no message on tactile topic '" + topics[k].spec->topic + "' within " +
                                           std::to_string(m.max_skew) + " s of this frame at " + fmt_time(f.t) +
                                           " (rosbag.align.max_skew; on_missing \"drop\" leaves such frames out)");
            ok = false;
            break;
          }
          src = &topics[k].frames[*a];
        }
        for (std::size_t q = 0; q < topics[k].hand_sensors.size(); ++q) cells[topics[k].hand_sensors[q]] = &src->cells[q];
      }
      for (std::size_t j = 0; j < joints.size() && ok; ++j) {
        auto a = align_at(joints[j].t, f.t, m.align, skew);
        if (!a) {
          if (!m.drop_unaligned)
            throw DataError(f.where, "no sample of joint '" + ros_joint[j] + "' on '" + m.joint_topic + "' within " +
                                         std::to_string(m.max_skew) + " s " + (m.align == Alignment::Previous ? "before " : "of ") +
                                         "this tactile frame at " + fmt_time(f.t) +
                                         " (rosbag.align.max_skew; on_missing \"drop\" leaves such frames out)");
          ok = false;
          break;
        }
        jv[j] = joints[j].v[*a];
      }
      if (!ok) {
        ++dropped;
        continue;
      }
      if (!t0) t0 = f.t;
      seq.time.push_back(m.relative_time ? static_cast<double>(f.t - *t0) * 1e-9 : static_cast<double>(f.t) * 1e-9);
      for (std::size_t s = 0; s < hand.sensors.size(); ++s)
        seq.tactile[s].insert(seq.tactile[s].end(), cells[s]->begin(), cells[s]->end());
      seq.joints.insert(seq.joints.end(), jv.begin(), jv.end());
    }
    if (seq.time.empty())
      throw DataError(name, "grasp " + std::to_string(g) + ": every frame was left out for want of aligned samples");
    if (seq.length() < m.min_frames) continue;
    seq.extra["ros_bag"] = {{"grasp_index", g}, {"start_time", static_cast<double>(*t0) * 1e-9}};
    if (dropped > 0) seq.extra["ros_bag"]["dropped_frames"] = dropped;
    seq.validate(hand, name + " (grasp " + std::to_string(g) + ")");
    out.push_back(std::move(seq));
  }
  for (auto& s : out) sink(std::move(s));
}

}  // namespace graspml::data::rosbag
