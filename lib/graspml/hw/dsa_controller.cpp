#include "graspml/hw/dsa_controller.hpp"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <iostream>

#include "graspml/hw/device_io.hpp"
#include "graspml/util/error.hpp"

namespace graspml::hw {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_left(Clock::time_point deadline) {
  return std::chrono::duration<double>(deadline - Clock::now()).count();
}
// A full frame is at most 5 header bytes + 2 bytes per texel; 64 matrices of
// 16x16 is far beyond any Weiss sensor, so larger sizes are garbage.
constexpr std::size_t kMaxPayload = 5 + 2 * 64 * 256;

std::string hex_id(std::uint8_t id) {
  char b[8];
  std::snprintf(b, sizeof b, "0x%02X", id);
  return b;
}
std::string secs(double s) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2g", s);
  return b;
}

}  // namespace

DsaController::DsaController(DsaOptions opt) : opt_(std::move(opt)), parser_(Framing::Dsa, kMaxPayload) {
  if (!opt_.warn) opt_.warn = [](const std::string& m) { std::cerr << "record: warning: " << m << "\n"; };
  open_and_query();
}

DsaController::~DsaController() {
  if (fd_ >= 0) {
    // Leave the controller quiet for the next program (as cDSA::Close does).
    auto bytes = encode_packet(Framing::Dsa, dsa::kConfigureAcquisition, dsa::encode_acquisition(false, false, 0));
    write_all(fd_, bytes, 0.2);
    ::close(fd_);
  }
}

void DsaController::open_and_query() {
  const std::string name = "DSACON32m";
  fd_ = open_serial(opt_.device, opt_.baud, name);
  parser_.clear();
  // Stop whatever acquisition is running; its answer may be mixed with
  // frames still in flight, so a failed answer is retried (SDH library
  // SetFramerateRetries) before it counts as "not answering".
  bool stopped = false;
  std::string why;
  for (int attempt = 0; attempt < 3 && !stopped; ++attempt) {
    try {
      send(dsa::kConfigureAcquisition, dsa::encode_acquisition(false, false, 0));
      auto p = await(dsa::kConfigureAcquisition, opt_.timeout_s);
      stopped = dsa::decode_status(p.payload, "DSACON32m configure data acquisition (0x03)") == kE_SUCCESS;
    } catch (const DeviceLost& e) {
      why = e.what();
    } catch (const DataError& e) {
      why = e.what();
    }
  }
  if (!stopped) {
    ::close(fd_);
    fd_ = -1;
    throw IoError(name + " on '" + opt_.device + "' does not answer (" + why +
                  "); is this the controller's port, and is it powered?");
  }
  flush_input(fd_);
  parser_.clear();
  send(dsa::kQueryControllerConfig, {});
  controller_ = dsa::decode_controller_info(await(dsa::kQueryControllerConfig, opt_.timeout_s).payload);
  send(dsa::kQuerySensorConfig, {});
  sensor_ = dsa::decode_sensor_info(await(dsa::kQuerySensorConfig, opt_.timeout_s).payload);
  if (sensor_.nb_matrices == 0 || sensor_.nb_matrices > 64)
    throw DataError("DSACON32m sensor configuration (0x02)", "implausible matrix count " + std::to_string(sensor_.nb_matrices));
  matrices_.clear();
  cells_ = 0;
  for (std::uint16_t m = 0; m < sensor_.nb_matrices; ++m) {
    send(dsa::kQueryMatrixConfig, {static_cast<std::uint8_t>(m)});
    matrices_.push_back(dsa::decode_matrix_info(await(dsa::kQueryMatrixConfig, opt_.timeout_s).payload));
    cells_ += matrices_.back().cells();
  }
}

void DsaController::reopen() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  open_and_query();
}

void DsaController::send(std::uint8_t id, const std::vector<std::uint8_t>& payload) {
  auto bytes = encode_packet(Framing::Dsa, id, payload);
  if (!write_all(fd_, bytes, opt_.timeout_s)) throw DeviceLost("DSACON32m on '" + opt_.device + "': write failed");
}

void DsaController::note_errors() {
  if (parser_.crc_errors > reported_crc_) {
    opt_.warn("DSACON32m on '" + opt_.device + "': " + std::to_string(parser_.crc_errors - reported_crc_) +
              " packet(s) with a bad CRC skipped (" + std::to_string(parser_.crc_errors) + " so far)");
    reported_crc_ = parser_.crc_errors;
  }
}

std::optional<Packet> DsaController::read_packet(double timeout_s) {
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(timeout_s));
  std::uint8_t buf[4096];
  for (;;) {
    if (auto p = parser_.next()) {
      note_errors();
      return p;
    }
    note_errors();
    double left = seconds_left(deadline);
    if (left <= 0) return std::nullopt;
    std::size_t got = 0;
    auto st = read_some(fd_, buf, left, got);
    if (st == ReadStatus::Closed) throw DeviceLost("DSACON32m on '" + opt_.device + "': port closed");
    if (st == ReadStatus::Data) parser_.feed(std::span<const std::uint8_t>(buf, got));
  }
}

Packet DsaController::await(std::uint8_t id, double timeout_s) {
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(timeout_s));
  for (;;) {
    double left = seconds_left(deadline);
    auto p = left > 0 ? read_packet(left) : std::nullopt;
    if (!p)
      throw DeviceLost("DSACON32m on '" + opt_.device + "' did not answer packet " + hex_id(id) + " within " +
                       secs(timeout_s) + " s");
    if (p->id == id) return *p;
    // Frames of push mode arrive between command and answer; drop them.
  }
}

void DsaController::start(std::uint16_t framerate, bool rle) {
  parser_.clear();
  send(dsa::kConfigureAcquisition, dsa::encode_acquisition(true, rle, framerate));
  auto st = dsa::decode_status(await(dsa::kConfigureAcquisition, opt_.timeout_s).payload,
                               "DSACON32m configure data acquisition (0x03)");
  if (st != kE_SUCCESS)
    throw DataError("DSACON32m on '" + opt_.device + "'", "start of data acquisition refused: " + weiss_status_name(st));
}

void DsaController::stop() {
  send(dsa::kConfigureAcquisition, dsa::encode_acquisition(false, false, 0));
  await(dsa::kConfigureAcquisition, opt_.timeout_s);
}

dsa::Frame DsaController::next_frame() {
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(opt_.timeout_s));
  for (;;) {
    double left = seconds_left(deadline);
    auto p = left > 0 ? read_packet(left) : std::nullopt;
    if (!p)
      throw DeviceLost("DSACON32m on '" + opt_.device + "' sent no valid frame for " +
                       secs(opt_.timeout_s) + " s");
    if (p->id != dsa::kFullFrame) continue;
    try {
      return dsa::decode_frame(p->payload, cells_);
    } catch (const DataError& e) {
      ++bad_frames_;
      opt_.warn(std::string(e.what()) + "; frame skipped (" + std::to_string(bad_frames_) + " so far)");
    }
  }
}

}  // namespace graspml::hw
