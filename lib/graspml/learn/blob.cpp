#include "graspml/learn/blob.hpp"

#include <array>
#include <bit>
#include <cstdio>
#include <cstring>

#include "graspml/util/error.hpp"

namespace graspml::learn {

namespace {
constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

template <class T>
nlohmann::json make_blob(const char* dtype, const std::vector<T>& v, std::vector<std::int64_t> shape) {
  static_assert(std::endian::native == std::endian::little, "blobs are little-endian");
  if (shape.empty()) shape = {static_cast<std::int64_t>(v.size())};
  return {{"dtype", dtype}, {"shape", shape}, {"base64", base64_encode(v.data(), v.size() * sizeof(T))}};
}

template <class T>
std::vector<T> read_blob(const char* dtype, const nlohmann::json& j, const std::string& where, long long expected) {
  if (!j.is_object() || !j.contains("dtype") || !j.contains("shape") || !j.contains("base64"))
    throw FormatError(where, "expected an array blob {dtype, shape, base64}");
  if (j["dtype"] != dtype)
    throw FormatError(where, std::string("expected dtype ") + dtype + ", found " + j["dtype"].dump());
  long long n = 1;
  for (const auto& s : j["shape"]) {
    if (!s.is_number_integer() || s.get<long long>() < 0) throw FormatError(where, "bad shape " + j["shape"].dump());
    n *= s.get<long long>();
  }
  const auto bytes = base64_decode(j["base64"].get<std::string>(), where);
  if (bytes.size() != static_cast<std::size_t>(n) * sizeof(T))
    throw FormatError(where, "blob holds " + std::to_string(bytes.size()) + " bytes, shape " + j["shape"].dump() +
                                 " needs " + std::to_string(n * sizeof(T)));
  if (expected >= 0 && n != expected)
    throw FormatError(where, "expected " + std::to_string(expected) + " values, found " + std::to_string(n));
  std::vector<T> out(static_cast<std::size_t>(n));
  if (n > 0) std::memcpy(out.data(), bytes.data(), bytes.size());
  return out;
}
}  // namespace

std::string base64_encode(const void* data, std::size_t bytes) {
  const auto* p = static_cast<const std::uint8_t*>(data);
  std::string out;
  out.reserve((bytes + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes; i += 3) {
    const std::uint32_t v = (p[i] << 16) | (p[i + 1] << 8) | p[i + 2];
    out += kAlphabet[v >> 18];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  if (i + 1 == bytes) {
    const std::uint32_t v = p[i] << 16;
    out += kAlphabet[v >> 18];
    out += kAlphabet[(v >> 12) & 63];
    out += "==";
  } else if (i + 2 == bytes) {
    const std::uint32_t v = (p[i] << 16) | (p[i + 1] << 8);
    out += kAlphabet[v >> 18];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += '=';
  }
  return out;
}

std::vector<std::uint8_t> base64_decode(const std::string& text, const std::string& where) {
  static const auto table = [] {
    std::array<int, 256> t{};
    t.fill(-1);
    for (int i = 0; i < 64; ++i) t[static_cast<unsigned char>(kAlphabet[i])] = i;
    return t;
  }();
  if (text.size() % 4 != 0) throw FormatError(where, "base64 length is not a multiple of 4 (truncated?)");
  std::vector<std::uint8_t> out;
  out.reserve(text.size() / 4 * 3);
  for (std::size_t i = 0; i < text.size(); i += 4) {
    int v[4];
    int pad = 0;
    for (int k = 0; k < 4; ++k) {
      const char c = text[i + k];
      if (c == '=' && i + 4 == text.size() && k >= 2) {
        v[k] = 0;
        ++pad;
      } else {
        v[k] = table[static_cast<unsigned char>(c)];
        if (v[k] < 0 || pad > 0) throw FormatError(where, "invalid base64 character");
      }
    }
    const std::uint32_t w = (v[0] << 18) | (v[1] << 12) | (v[2] << 6) | v[3];
    out.push_back(static_cast<std::uint8_t>(w >> 16));
    if (pad < 2) out.push_back(static_cast<std::uint8_t>((w >> 8) & 255));
    if (pad < 1) out.push_back(static_cast<std::uint8_t>(w & 255));
  }
  return out;
}

nlohmann::json blob_f32(const std::vector<float>& v, std::vector<std::int64_t> shape) { return make_blob("f4", v, shape); }
nlohmann::json blob_f64(const std::vector<double>& v, std::vector<std::int64_t> shape) { return make_blob("f8", v, shape); }
nlohmann::json blob_i32(const std::vector<std::int32_t>& v, std::vector<std::int64_t> shape) { return make_blob("i4", v, shape); }
std::vector<float> unblob_f32(const nlohmann::json& j, const std::string& where, long long expected) {
  return read_blob<float>("f4", j, where, expected);
}
std::vector<double> unblob_f64(const nlohmann::json& j, const std::string& where, long long expected) {
  return read_blob<double>("f8", j, where, expected);
}
std::vector<std::int32_t> unblob_i32(const nlohmann::json& j, const std::string& where, long long expected) {
  return read_blob<std::int32_t>("i4", j, where, expected);
}

std::string Fnv1a64::hex() const {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

const nlohmann::json& require(const nlohmann::json& j, const std::string& key, const std::string& where) {
  if (!j.is_object() || !j.contains(key)) throw FormatError(where, "missing \"" + key + "\"");
  return j[key];
}

}  // namespace graspml::learn
