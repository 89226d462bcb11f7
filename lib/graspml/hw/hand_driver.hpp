#pragma once
/// The one interface a hand has to implement to be recorded (thesis 4.5.1):
/// it describes itself with a HandSpec, runs the steps of a grasp protocol
/// (approach, preshape, guarded close, hold, lift, rotate, label) and returns
/// the recorded sample stream of each grasp together with its outcome.
/// Simulated hands (lib/graspml/sim), the JSON-Lines bridge (jsonl_driver.hpp)
/// and future vendor drivers all sit behind it, so that the Recorder and
/// everything downstream never know which kind of hand produced the data.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "graspml/data/grasp_sequence.hpp"
#include "graspml/data/hand_spec.hpp"

namespace graspml::hw {

/// What happened to one grasp attempt.
enum class GraspStatus {
  Recorded,     ///< `sequence` holds a complete, labelled (or unlabelled) grasp to store
  Discarded,    ///< the operator or the protocol threw this grasp away; nothing to store
  Failed,       ///< this grasp could not be recorded (e.g. contact buffer overflow); see `error`
  EndOfStream,  ///< the driver has no more grasps (stream closed, operator quit)
};

struct GraspResult {
  GraspStatus status = GraspStatus::EndOfStream;
  data::GraspSequence sequence;  ///< valid when status == Recorded
  std::string error;             ///< why, when status == Failed (names the grasp and the cause)
};

class HandDriver {
 public:
  virtual ~HandDriver() = default;
  /// The hand's sensors and joints; every recorded sequence matches it.
  virtual const data::HandSpec& hand() const = 0;
  /// A short name for provenance and messages, e.g. "sim:pjg" or "jsonl:-".
  virtual std::string name() const = 0;
  /// The number of grasps of the session when it is known in advance (a
  /// simulated run or a grid), nullopt for a live stream that ends by itself.
  virtual std::optional<std::size_t> grasp_count() const = 0;
  /// Run grasp `index` (0, 1, 2, ... in order for a stream; any order for a
  /// driver that can be cloned) and return its outcome. Throws only for errors
  /// that end the whole session (UsageError, IoError); a problem that concerns
  /// one grasp is reported as GraspStatus::Failed.
  virtual GraspResult record_grasp(std::size_t index) = 0;
  /// An independent copy for a worker thread, or nullptr when the driver is a
  /// single stream (a real hand). Grasp i of every clone must give the same
  /// result as grasp i of the original (determinism for any thread count).
  virtual std::unique_ptr<HandDriver> clone() const { return nullptr; }
};

}  // namespace graspml::hw
