#pragma once
/// Progress with ETA on stderr, shown only when stderr is a terminal, so logs
/// of batch jobs stay clean.
#include <chrono>
#include <cstddef>
#include <mutex>
#include <string>

namespace graspml::util {

class Progress {
 public:
  /// `total` 0 means unknown. `force` shows it even when stderr is no terminal.
  Progress(std::string label, std::size_t total, bool force = false);
  ~Progress();
  /// Thread-safe.
  void advance(std::size_t n = 1);
  void finish();

 private:
  void draw(bool final);
  std::string label_;
  std::size_t total_, done_ = 0;
  bool enabled_, finished_ = false;
  std::chrono::steady_clock::time_point start_, last_draw_;
  std::mutex mu_;
};

/// True when file descriptor 2 is a terminal.
bool stderr_is_terminal();

}  // namespace graspml::util
