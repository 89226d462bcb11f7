#pragma once
/// Transport of the DSACON32m tactile sensor controller on a serial port
/// (USB-serial, 115200 8N1). Opening follows the SDH library's cDSA::Open():
/// stop any acquisition a previous program left running, flush, then query
/// the controller (0x01), sensor (0x02) and every matrix (0x0B). Frames come
/// in push mode (0x03 with a frame rate) and are decoded by dsa_protocol.hpp;
/// a frame with a bad CRC or a wrong length is counted, reported through
/// `warn` and skipped.
#include <functional>
#include <stdexcept>
#include <optional>
#include <string>
#include <vector>

#include "graspml/hw/dsa_protocol.hpp"

namespace graspml::hw {

struct DsaOptions {
  std::string device;       ///< e.g. /dev/ttyACM0 or the emulator's /dev/pts/N
  int baud = 115200;
  double timeout_s = 1.0;   ///< a reply or frame that takes longer = device not answering
  std::function<void(const std::string&)> warn;
};

/// Thrown when the controller stops answering (timeout, port closed).
class DeviceLost : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class DsaController {
 public:
  /// Opens and queries the controller; throws IoError (cannot open) or
  /// DeviceLost / DataError (no valid answer) naming the device.
  explicit DsaController(DsaOptions opt);
  ~DsaController();
  DsaController(const DsaController&) = delete;
  DsaController& operator=(const DsaController&) = delete;

  const dsa::ControllerInfo& controller() const { return controller_; }
  const dsa::SensorInfo& sensor() const { return sensor_; }
  const std::vector<dsa::MatrixInfo>& matrices() const { return matrices_; }
  std::size_t cells() const { return cells_; }

  /// Start push mode at `framerate` Hz (RLE if asked); stop() ends it.
  void start(std::uint16_t framerate, bool rle);
  void stop();
  /// The next full frame, waiting up to the timeout; throws DeviceLost when
  /// nothing valid arrives in time (corrupted frames do not count as answers).
  dsa::Frame next_frame();
  /// Close and open again (after DeviceLost), re-querying the configuration.
  void reopen();

  std::size_t crc_errors() const { return parser_.crc_errors; }
  std::size_t bad_frames() const { return bad_frames_; }
  const std::string& device() const { return opt_.device; }

 private:
  void open_and_query();
  void send(std::uint8_t id, const std::vector<std::uint8_t>& payload);
  /// Next packet with `id`; full frames met on the way are dropped (push mode).
  Packet await(std::uint8_t id, double timeout_s);
  std::optional<Packet> read_packet(double timeout_s);
  void note_errors();

  DsaOptions opt_;
  int fd_ = -1;
  PacketParser parser_;
  dsa::ControllerInfo controller_;
  dsa::SensorInfo sensor_;
  std::vector<dsa::MatrixInfo> matrices_;
  std::size_t cells_ = 0, bad_frames_ = 0, reported_crc_ = 0, reported_skipped_ = 0;
};

}  // namespace graspml::hw
