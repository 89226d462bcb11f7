#include "graspml/util/progress.hpp"

#include <unistd.h>

#include <cstdio>

namespace graspml::util {

bool stderr_is_terminal() { return ::isatty(2) == 1; }

Progress::Progress(std::string label, std::size_t total, bool force)
    : label_(std::move(label)), total_(total), enabled_(force || stderr_is_terminal()),
      start_(std::chrono::steady_clock::now()), last_draw_(start_) {}

Progress::~Progress() { finish(); }

void Progress::advance(std::size_t n) {
  std::lock_guard<std::mutex> lock(mu_);
  done_ += n;
  auto now = std::chrono::steady_clock::now();
  if (enabled_ && now - last_draw_ > std::chrono::milliseconds(200)) {
    last_draw_ = now;
    draw(false);
  }
}

void Progress::finish() {
  std::lock_guard<std::mutex> lock(mu_);
  if (finished_) return;
  finished_ = true;
  if (enabled_) draw(true);
}

void Progress::draw(bool final) {
  double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  if (total_ > 0) {
    double frac = static_cast<double>(done_) / static_cast<double>(total_);
    double eta = done_ > 0 ? el * (1.0 - frac) / frac : 0.0;
    std::fprintf(stderr, "\r%s %zu/%zu (%.0f%%) elapsed %.0fs ETA %.0fs   ", label_.c_str(), done_, total_,
                 100.0 * frac, el, eta);
  } else {
    std::fprintf(stderr, "\r%s %zu elapsed %.0fs   ", label_.c_str(), done_, el);
  }
  if (final) std::fprintf(stderr, "\n");
  std::fflush(stderr);
}

}  // namespace graspml::util
