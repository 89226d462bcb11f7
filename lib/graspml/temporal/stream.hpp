#pragma once
/// `grasp-ml stream`: continuous grasp stability in real time (thesis 4.3).
///
/// Input: JSON Lines, one object per line (docs/stream.md is the contract):
///   {"event": "grasp_begin", "sequence": "g1"}                 (also "begin")
///   {"sequence": "g1", "time": 0.01, "tactile": {sensor: [...]}, "joints": [...]}
///   {"event": "grasp_end", "sequence": "g1", "label": "stable"} (also "end"; label optional)
/// Sample lines are those of `grasp-ml ingest` (docs/data-format.md): flat or
/// nested taxel arrays, electrode layouts, joints as an array or {name: value}.
/// The bridge protocol of `grasp-ml record --hand jsonl:` (docs/bridge-protocol.md:
/// {"type":"begin","id":..}, {"type":"sample","t":..}, {"type":"end","label":..},
/// {"type":"discard"}) is accepted as well, so a bridge stream can be fed unchanged.
/// A sample without an open grasp begins one; a sample naming another
/// sequence ends the open grasp and begins a new one (contiguous rows, as ingest).
///
/// Output: one JSON line per sample,
///   {"sequence":"g1","t":3,"time":0.03,"probability":0.71,"label":1,"filtered":0.16,
///    "decision":"undecided"|"stable","decided_at":t|null,"latency_us":38.5}
/// plus {"event":"grasp_begin",...}, {"event":"grasp_end",...,"decision":"stable"|"unstable"}
/// and {"event":"dropped","count":n} lines. Filter state resets at each grasp begin.
/// A bundle whose extraction has compensation.baseline tares each grasp on-line
/// from its first (pre-contact) samples, exactly as `extract` does offline; a
/// bundle with the transductive per-session standardisation is refused (it
/// needs the whole session; use predict).
/// A bad line gives "grasp-ml stream: <where>:<line>: <what>" on stderr and the
/// stream goes on (the grasp's state is unchanged by the bad line).
///
/// Buffering: output lines pass through a queue of at most `buffer_lines`
/// lines written by one writer thread. When the consumer is slower and the
/// queue is full: policy "drop" discards the oldest queued per-sample line
/// (never an event line nor the sample at which the decision becomes stable)
/// and reports the count in a "dropped" line; "block" makes the reader wait
/// (back-pressure to the producer). Memory stays bounded either way.
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "graspml/features/spec.hpp"
#include "graspml/learn/model_bundle.hpp"
#include "graspml/temporal/filters.hpp"

namespace graspml::temporal {

/// Time spent per stage of the last processed sample, in microseconds.
struct StageTiming {
  double parse = 0, features = 0, classify = 0, filter = 0, total = 0;
};

/// The per-line state machine; no I/O. `emit(line, droppable)` receives each
/// output line without its newline.
class StreamProcessor {
 public:
  using Emit = std::function<void(std::string&& line, bool droppable)>;
  /// `where` names the input in error messages ("stdin", "tcp 127.0.0.1:5000").
  StreamProcessor(const learn::ModelBundle& model, const FilterParams& filter, FilterInput input, Emit emit,
                  std::string where = "stdin");

  /// Process one input line (without newline). Throws DataError("<where>:<line_no>", ...)
  /// for a bad line, after which the processor is in the same state as before.
  void process_line(std::string_view line, std::size_t line_no);
  /// Begin a grasp (ends an open one first).
  void begin(const std::string& id);
  /// One sample of the open grasp given directly (replay): frames of each
  /// sensor (rows*cols taxels) and J joint values. Begins a grasp if none is open.
  void sample(double time, const std::vector<const float*>& frames, const float* joints);
  /// End the open grasp (no-op without one). `label`: the true outcome if known (-1 unknown).
  void end(const std::string& reason, int label = -1);
  /// End of input: ends an open grasp with reason "end of input".
  void finish() { end("end of input"); }

  bool open() const { return open_; }
  std::size_t samples() const { return samples_total_; }
  std::size_t grasps() const { return grasps_; }
  const StageTiming& last_timing() const { return timing_; }
  const FilterParams& filter() const { return filter_.params(); }

 private:
  void begin_impl(const std::string& id, const char* reason);
  void classify_and_emit(std::chrono::steady_clock::time_point start, double parse_us);

  const learn::ModelBundle& model_;
  data::HandSpec hand_;
  features::Extractor extractor_;
  // Per-sequence baseline compensation on-line (drift, issue #14): the
  // pre-contact mean of the first samples of the current grasp.
  std::optional<features::BaselineTracker> baseline_;
  OnlineFilter filter_;
  FilterInput input_;
  Emit emit_;
  std::string where_;
  data::GraspSequence cur_;     // exactly one sample: the one being processed
  std::vector<float> feat_;
  std::vector<float> scratch_;  // parsed taxels before commit (a bad line leaves cur_ untouched)
  std::vector<float> scratch_joints_;
  bool open_ = false;
  std::string id_, id_json_;
  std::size_t t_ = 0, samples_total_ = 0, grasps_ = 0, implicit_ = 0;
  double last_time_ = 0;
  bool stable_ = false;
  std::int64_t decided_at_ = -1;
  double decided_time_ = 0;
  StageTiming timing_;
};

enum class OnFull { Drop, Block };

/// The bounded output queue with its writer thread (policy: header comment).
class BoundedWriter {
 public:
  /// fd: where lines go (1 = stdout, or a socket); it is not closed here.
  BoundedWriter(int fd, std::size_t capacity, OnFull policy, bool socket);
  ~BoundedWriter();
  /// Queue one line (a newline is appended). Returns false once the consumer
  /// has gone away (broken pipe / closed socket).
  bool push(std::string&& line, bool droppable);
  /// Write everything queued, then stop the thread. Idempotent.
  void close();
  std::size_t dropped() const;
  bool broken() const;
  /// Largest queue length seen (<= capacity + undroppable lines under "drop").
  std::size_t high_water() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct StreamOptions {
  std::string model;       ///< .gmb (e.g. from `grasp-ml eval --continuous --save-model`)
  std::string input = "-"; ///< "-" stdin
  std::string listen;      ///< "127.0.0.1:PORT" (PORT 0 = any free port): serve one TCP connection
  std::string reply = "";  ///< with listen: "socket" (default) or "stdout"
  std::string replay;      ///< grasps.h5: run the recorded sequences through the processor
  double rate = 0;         ///< replay pacing in samples per second (0 = as fast as possible)
  std::string filter;      ///< "" = stream.filter of configs/temporal.json
  std::vector<std::string> sets;
  bool stats = false;      ///< summary with latency percentiles on stderr at the end
  /// Called with the bound port once listening (tests, and the "listening on" line).
  std::function<void(int port)> on_listening;
};

struct StreamSummary {
  std::size_t lines = 0, samples = 0, grasps = 0, errors = 0, dropped = 0;
  double p50_us = 0, p99_us = 0, max_us = 0;
  bool consumer_gone = false;
  std::string to_text() const;
};

/// Run the stream until end of input (or the consumer goes away). Bad lines
/// are reported on stderr and counted; UsageError / FormatError / IoError for
/// bad options, an unreadable model or a socket that cannot be opened.
StreamSummary run_stream(const StreamOptions& opt);

}  // namespace graspml::temporal
