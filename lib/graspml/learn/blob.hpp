#pragma once
/// Numeric arrays inside JSON model state, exactly: {"dtype": "f4"|"f8"|"i4",
/// "shape": [...], "base64": "..."} holding the little-endian bytes. Text
/// decimal would need 9/17 digits per value and is slower to parse; the blob
/// round-trips every bit (the save → load → predict-identical contract).
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace graspml::learn {

std::string base64_encode(const void* data, std::size_t bytes);
/// FormatError(where, ...) on characters outside the alphabet or a bad length.
std::vector<std::uint8_t> base64_decode(const std::string& text, const std::string& where);

nlohmann::json blob_f32(const std::vector<float>& v, std::vector<std::int64_t> shape = {});
nlohmann::json blob_f64(const std::vector<double>& v, std::vector<std::int64_t> shape = {});
nlohmann::json blob_i32(const std::vector<std::int32_t>& v, std::vector<std::int64_t> shape = {});
/// Decode; FormatError(where, ...) if dtype differs or the byte count disagrees
/// with the shape. `expected` >= 0 also checks the element count.
std::vector<float> unblob_f32(const nlohmann::json& j, const std::string& where, long long expected = -1);
std::vector<double> unblob_f64(const nlohmann::json& j, const std::string& where, long long expected = -1);
std::vector<std::int32_t> unblob_i32(const nlohmann::json& j, const std::string& where, long long expected = -1);

/// 64-bit FNV-1a, incrementally: the content hash recorded in provenance.
struct Fnv1a64 {
  std::uint64_t h = 0xcbf29ce484222325ull;
  void add(const void* data, std::size_t bytes) {
    const auto* p = static_cast<const std::uint8_t*>(data);
    for (std::size_t i = 0; i < bytes; ++i) {
      h ^= p[i];
      h *= 0x100000001b3ull;
    }
  }
  std::string hex() const;
};

/// Required member of a JSON object; FormatError(where, "missing <key>") otherwise.
const nlohmann::json& require(const nlohmann::json& j, const std::string& key, const std::string& where);

}  // namespace graspml::learn
