#pragma once
/// A bound on what a reader allocates for data a file only declares. A file
/// can declare arrays far larger than it stores (a chunked HDF5 dataset of
/// huge extent with no chunks written is a few kilobytes); readers ask here
/// before allocating, so such a file is a clear DataError and not an
/// out-of-memory kill.
#include <cstdint>
#include <string>

namespace graspml::util {

/// Bytes a single reader allocation may take: $GRASPML_MAX_LOAD_BYTES if set
/// (a positive integer), else half the physical memory.
std::uint64_t max_load_bytes();

/// Throws DataError(where, ...) if count elements of elem_bytes each (count
/// computed by the caller without overflow, see checked_product) exceed
/// max_load_bytes(). `what` names the array ("/X: 2000000 x 1275 features").
void check_load_size(std::uint64_t count, std::uint64_t elem_bytes, const std::string& where, const std::string& what);

/// a * b, or UINT64_MAX if that overflows.
inline std::uint64_t checked_product(std::uint64_t a, std::uint64_t b) {
  if (a != 0 && b > UINT64_MAX / a) return UINT64_MAX;
  return a * b;
}

}  // namespace graspml::util
