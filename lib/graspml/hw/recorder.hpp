#pragma once
/// The thin recorder: runs a HandDriver's grasps and appends each finished
/// grasp durably to grasps.h5 through data::GraspFileAppender, so that a
/// recorder killed with SIGKILL loses at most the grasp in progress, and
/// SIGINT / SIGTERM end the session cleanly after the current grasp.
///
/// Drivers that can be cloned (simulated hands) run on worker threads; the
/// results are appended by the calling thread in grasp-index order, so the
/// same seed gives a byte-identical file whatever the thread count.
#include <array>
#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include "graspml/data/dataset.hpp"
#include "graspml/hw/hand_driver.hpp"

namespace graspml::hw {

struct RecorderOptions {
  std::string output;           ///< grasps.h5 path (not "-": an appender needs a real file)
  bool append = false;          ///< add to an existing file of the same hand; else it must not exist
  data::Provenance provenance;  ///< written when the file is created
  int threads = 0;              ///< worker threads for cloneable drivers (0 = all cores)
  bool stop_on_error = true;    ///< a Failed grasp ends the session (else it is skipped and counted)
  bool progress = true;         ///< progress with ETA on stderr when it is a terminal
  std::size_t max_grasps = 0;   ///< 0 = the driver's grasp_count() (or until the stream ends)
};

struct RecordSummary {
  std::size_t recorded = 0, discarded = 0, failed = 0, samples = 0;
  bool interrupted = false;  ///< SIGINT / SIGTERM ended the session early
  bool file_written = false; ///< false when no grasp was recorded (no file is created then)
  std::size_t file_sequences = 0;  ///< sequences in the file afterwards (earlier sessions included)
  /// object name -> {stable, unstable, unlabelled} counts of this session.
  std::map<std::string, std::array<std::size_t, 3>> per_object;
  std::vector<std::string> errors;  ///< one line per failed grasp
  double seconds = 0;

  std::array<std::size_t, 3> label_counts() const;
  /// Human-readable summary (counts per label and per object).
  std::string to_text() const;
  nlohmann::json to_json() const;
};

/// Record a session. Throws UsageError when the output exists without
/// `append`, IoError/DataError from the store. The output file is created
/// only when the first grasp has been recorded, so a session that fails at
/// once leaves no file.
RecordSummary record(HandDriver& driver, const RecorderOptions& opt);

/// True once SIGINT or SIGTERM arrived during record(); drivers that block
/// (the bridge) poll it to end their stream.
bool stop_requested();
/// Ask record() to stop after the grasp in progress (tests, embedding programs).
void request_stop();

}  // namespace graspml::hw
