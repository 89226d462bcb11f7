#include "graspml/util/memory.hpp"

#include <unistd.h>

#include <cstdlib>
#include <sstream>

#include "graspml/util/error.hpp"

namespace graspml::util {

std::uint64_t max_load_bytes() {
  if (const char* env = std::getenv("GRASPML_MAX_LOAD_BYTES")) {
    char* end = nullptr;
    const unsigned long long v = std::strtoull(env, &end, 10);
    if (end != env && *end == '\0' && v > 0) return v;
  }
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
  if (pages <= 0 || page <= 0) return std::uint64_t{8} << 30;
  return static_cast<std::uint64_t>(pages) * static_cast<std::uint64_t>(page) / 2;
}

void check_load_size(std::uint64_t count, std::uint64_t elem_bytes, const std::string& where, const std::string& what) {
  const std::uint64_t bytes = checked_product(count, elem_bytes), limit = max_load_bytes();
  if (bytes <= limit) return;
  std::ostringstream msg;
  msg << what << " would need " << (bytes == UINT64_MAX ? std::string("more than 16 EB") : std::to_string(bytes) + " bytes")
      << " in memory, more than the limit of " << limit
      << " bytes (GRASPML_MAX_LOAD_BYTES; default half the physical memory): the file declares more data than it can hold, or"
         " read it in parts";
  throw DataError(where, msg.str());
}

}  // namespace graspml::util
