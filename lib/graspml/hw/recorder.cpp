#include "graspml/hw/recorder.hpp"

#include <signal.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <mutex>
#include <sstream>
#include <thread>

#include "graspml/data/grasp_store.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/parallel.hpp"
#include "graspml/util/progress.hpp"

namespace graspml::hw {
namespace {

volatile sig_atomic_t g_stop = 0;

extern "C" void on_stop_signal(int) { g_stop = 1; }

/// Installs SIGINT/SIGTERM handlers for the lifetime of a session and restores
/// the previous ones. No SA_RESTART: a driver blocked in read() gets EINTR and
/// can notice the stop request.
class StopSignals {
 public:
  StopSignals() {
    g_stop = 0;
    struct sigaction sa {};
    sa.sa_handler = on_stop_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = 0;
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
  }
  ~StopSignals() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }

 private:
  struct sigaction old_int_ {}, old_term_ {};
};

std::size_t label_slot(data::Label l) {
  return l == data::Label::Stable ? 0 : l == data::Label::Unstable ? 1 : 2;
}

}  // namespace

bool stop_requested() { return g_stop != 0; }
void request_stop() { g_stop = 1; }

std::array<std::size_t, 3> RecordSummary::label_counts() const {
  std::array<std::size_t, 3> c{0, 0, 0};
  for (const auto& [o, k] : per_object)
    for (int i = 0; i < 3; ++i) c[i] += k[i];
  return c;
}

std::string RecordSummary::to_text() const {
  std::ostringstream os;
  auto c = label_counts();
  os << "recorded " << recorded << " grasps (" << c[0] << " stable, " << c[1] << " unstable, " << c[2]
     << " unlabelled), " << samples << " samples";
  if (discarded) os << ", " << discarded << " discarded";
  if (failed) os << ", " << failed << " failed";
  os << " in " << std::fixed;
  os.precision(1);
  os << seconds << " s";
  if (seconds > 0 && recorded > 0) {
    os.precision(2);
    os << " (" << recorded / seconds << " grasps/s)";
  }
  if (interrupted) os << "; interrupted";
  os << "\n";
  for (const auto& [o, k] : per_object) {
    std::size_t n = k[0] + k[1] + k[2];
    os << "  " << o << ": " << n << " (" << k[0] << " stable, " << k[1] << " unstable";
    if (k[2]) os << ", " << k[2] << " unlabelled";
    os << ")\n";
  }
  for (const auto& e : errors) os << "  error: " << e << "\n";
  return os.str();
}

nlohmann::json RecordSummary::to_json() const {
  auto c = label_counts();
  nlohmann::json j = {{"recorded", recorded}, {"discarded", discarded}, {"failed", failed},
                      {"samples", samples},   {"interrupted", interrupted}, {"seconds", seconds},
                      {"file_sequences", file_sequences},
                      {"labels", {{"stable", c[0]}, {"unstable", c[1]}, {"unlabelled", c[2]}}},
                      {"errors", errors}};
  j["objects"] = nlohmann::json::object();
  for (const auto& [o, k] : per_object) j["objects"][o] = {{"stable", k[0]}, {"unstable", k[1]}, {"unlabelled", k[2]}};
  return j;
}

RecordSummary record(HandDriver& driver, const RecorderOptions& opt) {
  namespace fs = std::filesystem;
  if (opt.output.empty() || opt.output == "-")
    throw UsageError("record needs an output file (-o grasps.h5); stdout cannot be appended to durably");
  std::error_code ec;
  if (fs::exists(opt.output, ec) && !opt.append)
    throw UsageError("output '" + opt.output + "' exists; pass --append to add to it or choose another name");

  StopSignals signals;
  const auto start = std::chrono::steady_clock::now();
  RecordSummary sum;
  std::unique_ptr<data::GraspFileAppender> out;

  std::size_t total = opt.max_grasps;
  if (auto n = driver.grasp_count()) total = total == 0 ? *n : std::min(total, *n);
  const bool bounded = total > 0;
  util::Progress progress("record", bounded ? total : 0, false);

  // Handles one result in index order; returns false when the session ends.
  auto consume = [&](std::size_t index, GraspResult& r) -> bool {
    switch (r.status) {
      case GraspStatus::EndOfStream:
        return false;
      case GraspStatus::Discarded:
        ++sum.discarded;
        break;
      case GraspStatus::Failed:
        ++sum.failed;
        sum.errors.push_back(r.error.empty() ? "grasp " + std::to_string(index) + " failed" : r.error);
        if (opt.stop_on_error) return false;
        break;
      case GraspStatus::Recorded: {
        if (!out) out = std::make_unique<data::GraspFileAppender>(opt.output, driver.hand(), opt.provenance);
        out->append(r.sequence);
        ++sum.recorded;
        sum.samples += r.sequence.length();
        sum.per_object[r.sequence.object][label_slot(r.sequence.label)]++;
        break;
      }
    }
    if (opt.progress) progress.advance();
    return true;
  };

  const unsigned threads = util::thread_count(opt.threads);
  std::unique_ptr<HandDriver> probe = (bounded && threads > 1) ? driver.clone() : nullptr;
  if (!probe) {
    for (std::size_t i = 0; !bounded || i < total; ++i) {
      if (stop_requested()) {
        sum.interrupted = true;
        break;
      }
      GraspResult r = driver.record_grasp(i);
      if (!consume(i, r)) break;
    }
  } else {
    // Workers simulate grasps in any order; this thread appends them in index
    // order. A window bounds how far workers run ahead (memory).
    std::vector<std::unique_ptr<HandDriver>> clones;
    clones.push_back(std::move(probe));
    const unsigned nw = static_cast<unsigned>(std::min<std::size_t>(threads, total));
    for (unsigned k = 1; k < nw; ++k) clones.push_back(driver.clone());
    const std::size_t window = 4 * nw;
    std::mutex mu;
    std::condition_variable cv_result, cv_space;
    std::map<std::size_t, GraspResult> done;
    std::size_t next_task = 0, next_commit = 0;
    bool quit = false;
    std::exception_ptr error;
    auto worker = [&](HandDriver* d) {
      for (;;) {
        std::size_t i;
        {
          std::unique_lock<std::mutex> lock(mu);
          cv_space.wait(lock, [&] { return quit || next_task >= total || next_task < next_commit + window; });
          if (quit || next_task >= total) return;
          i = next_task++;
        }
        GraspResult r;
        try {
          r = d->record_grasp(i);
        } catch (...) {
          std::lock_guard<std::mutex> lock(mu);
          if (!error) error = std::current_exception();
          quit = true;
          cv_result.notify_all();
          cv_space.notify_all();
          return;
        }
        std::lock_guard<std::mutex> lock(mu);
        done.emplace(i, std::move(r));
        cv_result.notify_all();
      }
    };
    std::vector<std::thread> pool;
    for (auto& c : clones) pool.emplace_back(worker, c.get());
    auto stop_workers = [&] {
      {
        std::lock_guard<std::mutex> lock(mu);
        quit = true;
      }
      cv_space.notify_all();
      for (auto& t : pool) t.join();
      pool.clear();
    };
    try {
      while (next_commit < total) {
        GraspResult r;
        {
          std::unique_lock<std::mutex> lock(mu);
          // Poll so that a stop signal is noticed while workers simulate.
          while (!error && !done.count(next_commit) && !stop_requested())
            cv_result.wait_for(lock, std::chrono::milliseconds(100));
          if (error) break;
          if (stop_requested()) {
            sum.interrupted = true;
            break;
          }
          r = std::move(done[next_commit]);
          done.erase(next_commit);
        }
        bool go_on = consume(next_commit, r);
        {
          std::lock_guard<std::mutex> lock(mu);
          ++next_commit;
        }
        cv_space.notify_all();
        if (!go_on) break;
      }
    } catch (...) {
      stop_workers();
      throw;
    }
    stop_workers();
    if (error) std::rethrow_exception(error);
  }
  if (stop_requested()) sum.interrupted = true;
  if (opt.progress) progress.finish();
  if (out) {
    sum.file_sequences = out->sequence_count();
    out->close();
    sum.file_written = true;
  }
  sum.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return sum;
}

}  // namespace graspml::hw
