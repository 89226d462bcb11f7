#pragma once
/// Data-parallel loops over an index range on a fixed number of threads.
/// Work is split into contiguous blocks so results do not depend on timing.
#include <cstddef>
#include <functional>

namespace graspml::util {

/// Number of worker threads to use: `requested` if > 0, else all cores.
unsigned thread_count(int requested = 0);

/// Call body(i) for i in [0, n) on `threads` threads (0 = all cores). The first
/// exception thrown by any body is rethrown in the caller after all threads end.
void parallel_for(std::size_t n, const std::function<void(std::size_t)>& body, int threads = 0);

}  // namespace graspml::util
