// graspml-hw-emulator: a Weiss DSACON32m tactile sensor controller on a
// pseudo-terminal and a Weiss WSG gripper on 127.0.0.1, sharing one simulated
// gripper so that the tactile frames show contact when the fingers reach the
// object. It speaks the protocols of lib/graspml/hw/dsa_protocol.hpp and
// wsg_protocol.hpp byte for byte (the same framing and CRC code the driver
// uses; the unit tests check that code against independent test vectors) and
// injects faults on request: CRC errors, dropped bytes, silence, disconnects
// in the middle of a grasp and firmware quirks. docs/hardware.md shows how to
// use it with `grasp-ml record --hand weiss:...`.
//
// On start it prints one JSON line on stdout:
//   {"dsa": "/dev/pts/N", "wsg_port": P}
// and runs until SIGINT/SIGTERM or --exit-after seconds.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <string>
#include <vector>

#include "graspml/hw/dsa_protocol.hpp"
#include "graspml/hw/weiss_protocol.hpp"
#include "graspml/hw/wsg_protocol.hpp"
#include "graspml/util/rng.hpp"

using namespace graspml;
using namespace graspml::hw;
using Clock = std::chrono::steady_clock;

namespace {

volatile sig_atomic_t g_quit = 0;
extern "C" void on_signal(int) { g_quit = 1; }

struct Options {
  int port = 0;
  std::vector<double> object_widths = {40.0};
  double max_width = 110.0;
  double force_ramp_s = 0.2;
  std::uint64_t seed = 1;
  std::string matrices = "6x14,6x14";
  double fullscale = 250.0;
  // faults
  int dsa_crc_every = 0, dsa_drop_every = 0, dsa_silent_in_grasp = 0;
  double dsa_silent_s = 1.5;
  int wsg_crc_every = 0, wsg_silent_in_grasp = 0, wsg_disconnect_in_grasp = 0;
  std::vector<std::string> quirks;
  double exit_after = 600;
  bool verbose = false;
};

double now_s(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// ---- the simulated gripper ---------------------------------------------------

struct Gripper {
  double width = 80, speed = 0, target = 80, force = 0, force_limit = 20;
  std::uint8_t motion = 0;   // command id of the motion in progress, 0 = none
  bool grasp_contact = false, holding = false, fast_stop = false;
  double contact_time = 0, object_width = 0;
  int grasps = 0;            // grasp commands received
};

class Emulator {
 public:
  explicit Emulator(const Options& o) : o_(o), rng_(o.seed), dsa_parser_(Framing::Dsa), wsg_parser_(Framing::Wsg) {
    for (const auto& m : split(o.matrices)) {
      dsa::MatrixInfo mi;
      int x = 0, y = 0;
      if (std::sscanf(m.c_str(), "%dx%d", &x, &y) != 2 || x <= 0 || y <= 0 || x > 64 || y > 64) {
        std::cerr << "graspml-hw-emulator: --matrices '" << o.matrices << "': expected CELLS_XxCELLS_Y,...\n";
        std::exit(2);
      }
      mi.cells_x = static_cast<std::uint16_t>(x);
      mi.cells_y = static_cast<std::uint16_t>(y);
      mi.texel_width = mi.texel_height = 3.4f;
      mi.fullscale = static_cast<float>(o.fullscale);
      mi.uid[5] = static_cast<std::uint8_t>(matrices_.size());
      matrices_.push_back(mi);
    }
    for (const auto& q : o.quirks) {
      if (q == "swap-pads") swap_pads_ = true;
      else if (q == "rle") force_rle_ = true;
      else {
        std::cerr << "graspml-hw-emulator: unknown --quirk '" << q << "' (swap-pads, rle)\n";
        std::exit(2);
      }
    }
  }

  int run();

 private:
  static std::vector<std::string> split(const std::string& s) {
    std::vector<std::string> out;
    std::string cur;
    for (char c : s + ",") {
      if (c == ',') {
        if (!cur.empty()) out.push_back(cur);
        cur.clear();
      } else {
        cur += c;
      }
    }
    return out;
  }
  void log(const std::string& m) {
    if (o_.verbose) std::cerr << "emulator: " << m << "\n";
  }

  // WSG
  void wsg_accept();
  void wsg_input();
  void wsg_close_client(const std::string& why);
  void wsg_send(std::uint8_t id, std::uint16_t status, const std::vector<std::uint8_t>& params = {});
  void wsg_handle(const Packet& p);
  void finish_motion(std::uint16_t status);
  void step(double dt);
  // DSA
  void dsa_input();
  void dsa_handle(const Packet& p);
  void dsa_write(std::vector<std::uint8_t> bytes);
  void dsa_send(std::uint8_t id, const std::vector<std::uint8_t>& payload);
  void dsa_frame();
  bool dsa_silent() const {
    return dsa_silent_until_ > 0 && now_s(t0_) < dsa_silent_until_;
  }

  Options o_;
  util::Rng rng_;
  Gripper g_;
  Clock::time_point t0_ = Clock::now();
  std::vector<dsa::MatrixInfo> matrices_;
  bool swap_pads_ = false, force_rle_ = false;
  // DSA state
  int master_ = -1, slave_keep_ = -1;
  PacketParser dsa_parser_;
  bool acq_run_ = false, acq_rle_ = false, acq_single_ = false;
  int framerate_ = 0;
  double next_frame_ = 0, dsa_silent_until_ = 0;
  long frames_sent_ = 0;
  // WSG state
  int listen_ = -1, client_ = -1;
  PacketParser wsg_parser_;
  bool wsg_silent_ = false;
  long replies_sent_ = 0;
  double disconnect_at_ = -1;
};

void Emulator::wsg_accept() {
  int fd = ::accept4(listen_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
  if (fd < 0) return;
  if (client_ >= 0) wsg_close_client("replaced by a new connection");
  client_ = fd;
  int one = 1;
  ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  wsg_parser_.clear();
  wsg_silent_ = false;  // a silent gripper answers again after a reconnect
  log("WSG client connected");
}

void Emulator::wsg_close_client(const std::string& why) {
  if (client_ < 0) return;
  ::close(client_);
  client_ = -1;
  // Losing the connection while the fingers move puts the gripper into fast
  // stop, which must be acknowledged (0x24) before the next motion.
  if (g_.motion) {
    g_.motion = 0;
    g_.fast_stop = true;
  }
  log("WSG client closed: " + why);
}

void Emulator::wsg_send(std::uint8_t id, std::uint16_t status, const std::vector<std::uint8_t>& params) {
  if (client_ < 0 || wsg_silent_) return;
  auto bytes = wsg::encode_reply(id, status, params);
  // Corrupt measurement replies only: a corrupted motion outcome would be
  // lost for good (the gripper sends it once), which --wsg-silent-in-grasp
  // already covers.
  if (id == wsg::kGetWidth || id == wsg::kGetSpeed || id == wsg::kGetForce) {
    ++replies_sent_;
    if (o_.wsg_crc_every > 0 && replies_sent_ % o_.wsg_crc_every == 0) bytes.back() ^= 0x5A;
  }
  ssize_t n = ::send(client_, bytes.data(), bytes.size(), MSG_NOSIGNAL);
  if (n != static_cast<ssize_t>(bytes.size())) wsg_close_client("write failed");
}

void Emulator::finish_motion(std::uint16_t status) {
  std::uint8_t id = g_.motion;
  g_.motion = 0;
  g_.speed = 0;
  if (id) wsg_send(id, status);
}

void Emulator::wsg_handle(const Packet& p) {
  if (wsg_silent_) return;
  wsg::Request q;
  try {
    q = wsg::decode_request(p);
  } catch (const std::exception&) {
    wsg_send(p.id, kE_CMD_FORMAT_ERROR);
    return;
  }
  if (wsg::is_motion(q.id)) {
    if (g_.fast_stop) {
      wsg_send(q.id, kE_ACCESS_DENIED);
      return;
    }
    if (g_.motion) finish_motion(kE_CMD_ABORTED);
    double speed = q.speed > 0 ? q.speed : 200.0;
    switch (q.id) {
      case wsg::kHoming:
        g_.target = o_.max_width;
        speed = 200.0;
        g_.holding = false;
        break;
      case wsg::kPrePosition:
      case wsg::kRelease:
        g_.target = std::clamp<double>(q.width, 0.0, o_.max_width);
        g_.holding = false;
        g_.grasp_contact = false;
        g_.force = 0;
        break;
      case wsg::kGrasp: {
        ++g_.grasps;
        g_.object_width = o_.object_widths[static_cast<std::size_t>(g_.grasps - 1) % o_.object_widths.size()];
        g_.target = std::clamp<double>(q.width, 0.0, o_.max_width);
        g_.grasp_contact = false;
        g_.force = 0;
        if (o_.wsg_silent_in_grasp == g_.grasps) {
          log("WSG goes silent in grasp " + std::to_string(g_.grasps));
          wsg_send(q.id, kE_CMD_PENDING);
          wsg_silent_ = true;
          g_.motion = q.id;
          g_.speed = speed;
          return;
        }
        if (o_.wsg_disconnect_in_grasp == g_.grasps) disconnect_at_ = now_s(t0_) + 0.15;
        if (o_.dsa_silent_in_grasp == g_.grasps) dsa_silent_until_ = now_s(t0_) + 0.1 + o_.dsa_silent_s;
        break;
      }
    }
    g_.motion = q.id;
    g_.speed = speed;
    wsg_send(q.id, kE_CMD_PENDING);
    return;
  }
  switch (q.id) {
    case wsg::kStop:
      if (g_.motion) finish_motion(kE_CMD_ABORTED);
      wsg_send(q.id, kE_SUCCESS);
      break;
    case wsg::kFastStop:
      if (g_.motion) finish_motion(kE_CMD_ABORTED);
      g_.fast_stop = true;
      wsg_send(q.id, kE_SUCCESS);
      break;
    case wsg::kAckFastStop:
      if (!q.ack_ok) {
        wsg_send(q.id, kE_CMD_FORMAT_ERROR);
      } else {
        g_.fast_stop = false;
        wsg_send(q.id, kE_SUCCESS);
      }
      break;
    case wsg::kSetForceLimit:
      if (q.force <= 0) wsg_send(q.id, kE_RANGE_ERROR);
      else {
        g_.force_limit = q.force;
        wsg_send(q.id, kE_SUCCESS);
      }
      break;
    case wsg::kGetWidth:
    case wsg::kGetSpeed:
    case wsg::kGetForce: {
      std::vector<std::uint8_t> v;
      put_f32(v, static_cast<float>(q.id == wsg::kGetWidth ? g_.width : q.id == wsg::kGetSpeed ? g_.speed : g_.force));
      wsg_send(q.id, kE_SUCCESS, v);
      break;
    }
    default:
      wsg_send(q.id, kE_CMD_UNKNOWN);
  }
}

void Emulator::wsg_input() {
  std::uint8_t buf[4096];
  ssize_t n = ::read(client_, buf, sizeof buf);
  if (n <= 0) {
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) return;
    wsg_close_client("peer closed");
    return;
  }
  wsg_parser_.feed(std::span<const std::uint8_t>(buf, static_cast<std::size_t>(n)));
  const std::size_t crc_before = wsg_parser_.crc_errors;
  while (auto p = wsg_parser_.next()) wsg_handle(*p);
  if (wsg_parser_.crc_errors > crc_before) wsg_send(0, kE_CHECKSUM_ERROR);
}

void Emulator::step(double dt) {
  if (disconnect_at_ > 0 && now_s(t0_) >= disconnect_at_) {
    disconnect_at_ = -1;
    wsg_close_client("injected disconnect in grasp " + std::to_string(g_.grasps));
  }
  if (g_.holding && g_.grasp_contact) {
    g_.force = g_.force_limit * std::min(1.0, (now_s(t0_) - g_.contact_time) / o_.force_ramp_s);
  }
  if (!g_.motion) return;
  const double dir = g_.target < g_.width ? -1 : 1;
  double next = g_.width + dir * g_.speed * dt;
  if (g_.motion == wsg::kGrasp && g_.object_width > 0 && next <= g_.object_width && g_.width >= g_.object_width) {
    g_.width = g_.object_width;
    g_.grasp_contact = true;
    g_.holding = true;
    g_.contact_time = now_s(t0_);
    finish_motion(kE_SUCCESS);
    return;
  }
  if ((dir < 0 && next <= g_.target) || (dir > 0 && next >= g_.target)) {
    g_.width = g_.target;
    // A grasp that reaches its target without meeting the object found nothing.
    finish_motion(g_.motion == wsg::kGrasp ? kE_CMD_FAILED : kE_SUCCESS);
    return;
  }
  g_.width = next;
}

void Emulator::dsa_write(std::vector<std::uint8_t> bytes) {
  if (master_ < 0) return;
  // Non-blocking: with nobody reading, the pty buffer fills and frames are
  // lost, as on a real serial line without a listener.
  ssize_t n = ::write(master_, bytes.data(), bytes.size());
  (void)n;
}

void Emulator::dsa_send(std::uint8_t id, const std::vector<std::uint8_t>& payload) {
  if (dsa_silent()) return;
  dsa_write(encode_packet(Framing::Dsa, id, payload));
}

void Emulator::dsa_handle(const Packet& p) {
  if (dsa_silent()) return;
  switch (p.id) {
    case dsa::kQueryControllerConfig: {
      dsa::ControllerInfo c;
      c.serial_no = 0x0E2A;
      c.hw_version = 0x12;
      c.sw_version = 304;
      c.status_flags = 0x80;
      c.feature_flags = 0x40;
      c.active_interface = 1;
      dsa_send(p.id, dsa::encode_controller_info(c));
      break;
    }
    case dsa::kQuerySensorConfig: {
      dsa::SensorInfo s;
      s.nb_matrices = static_cast<std::uint16_t>(matrices_.size());
      s.generated_by = 288;
      s.hw_revision = 1;
      s.serial_no = 0xBEEF;
      dsa_send(p.id, dsa::encode_sensor_info(s));
      break;
    }
    case dsa::kQueryMatrixConfig: {
      if (p.payload.size() != 1 || p.payload[0] >= matrices_.size()) {
        dsa::MatrixInfo bad;
        bad.error_code = kE_INDEX_OUT_OF_BOUNDS;
        dsa_send(p.id, dsa::encode_matrix_info(bad));
        break;
      }
      dsa_send(p.id, dsa::encode_matrix_info(matrices_[p.payload[0]]));
      break;
    }
    case dsa::kConfigureAcquisition: {
      try {
        auto a = dsa::decode_acquisition(p.payload);
        acq_run_ = a.run;
        acq_rle_ = a.rle;
        framerate_ = a.framerate;
        acq_single_ = a.run && a.framerate == 0;
        next_frame_ = now_s(t0_);
        dsa_send(p.id, dsa::encode_status(kE_SUCCESS));
      } catch (const std::exception&) {
        dsa_send(p.id, dsa::encode_status(kE_CMD_FORMAT_ERROR));
      }
      break;
    }
    default:
      dsa_send(p.id, dsa::encode_status(kE_CMD_UNKNOWN));
  }
}

void Emulator::dsa_input() {
  std::uint8_t buf[4096];
  ssize_t n = ::read(master_, buf, sizeof buf);
  if (n <= 0) return;
  dsa_parser_.feed(std::span<const std::uint8_t>(buf, static_cast<std::size_t>(n)));
  while (auto p = dsa_parser_.next()) dsa_handle(*p);
}

void Emulator::dsa_frame() {
  dsa::Frame f;
  f.timestamp = static_cast<std::uint32_t>(now_s(t0_) * 1000.0);
  const double amp = g_.grasp_contact ? 0.85 * 4095.0 * std::min(1.0, g_.force / std::max(1e-6, g_.force_limit)) : 0.0;
  for (std::size_t wire = 0; wire < matrices_.size(); ++wire) {
    // Physical pad k appears as matrix k, or swapped by the firmware quirk.
    std::size_t pad = swap_pads_ && matrices_.size() >= 2 && wire < 2 ? 1 - wire : wire;
    const auto& m = matrices_[wire];
    // Distinguishable pads: the contact sits higher on pad 0 than on pad 1.
    const double cy = (pad % 2 == 0 ? 0.35 : 0.65) * (m.cells_y - 1), cx = 0.5 * (m.cells_x - 1);
    for (int y = 0; y < m.cells_y; ++y)
      for (int x = 0; x < m.cells_x; ++x) {
        double v = 0;
        if (amp > 0) {
          const double d2 = (x - cx) * (x - cx) + (y - cy) * (y - cy);
          v = amp * std::exp(-d2 / (2 * 1.6 * 1.6));
          if (v > 30) v += 40.0 * (rng_.uniform() - 0.5);  // sensor noise where there is pressure
          if (v < 15) v = 0;                                // the controller's threshold
        }
        f.texels.push_back(static_cast<std::uint16_t>(std::clamp(std::lround(v), 0L, 4095L)));
      }
  }
  auto bytes = encode_packet(Framing::Dsa, dsa::kFullFrame, dsa::encode_frame(f, acq_rle_ || force_rle_));
  ++frames_sent_;
  if (o_.dsa_crc_every > 0 && frames_sent_ % o_.dsa_crc_every == 0) bytes.back() ^= 0xA5;
  if (o_.dsa_drop_every > 0 && frames_sent_ % o_.dsa_drop_every == 0 && bytes.size() > 16)
    bytes.erase(bytes.begin() + 10, bytes.begin() + 13);
  if (!dsa_silent()) dsa_write(std::move(bytes));
}

int Emulator::run() {
  // DSACON32m on a pseudo-terminal.
  master_ = ::posix_openpt(O_RDWR | O_NOCTTY);
  if (master_ < 0 || ::grantpt(master_) != 0 || ::unlockpt(master_) != 0) {
    std::perror("graspml-hw-emulator: posix_openpt");
    return 1;
  }
  const char* pts = ::ptsname(master_);
  std::string pts_path = pts ? pts : "";
  // Keep the terminal side open ourselves so that the master does not see a
  // hang-up between driver sessions, and make it raw (no echo, no CR/LF
  // translation) until the driver configures it.
  slave_keep_ = ::open(pts_path.c_str(), O_RDWR | O_NOCTTY);
  if (slave_keep_ >= 0) {
    termios t{};
    ::tcgetattr(slave_keep_, &t);
    ::cfmakeraw(&t);
    ::tcsetattr(slave_keep_, TCSANOW, &t);
  }
  ::fcntl(master_, F_SETFL, ::fcntl(master_, F_GETFL) | O_NONBLOCK);

  // WSG on 127.0.0.1.
  listen_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  int one = 1;
  ::setsockopt(listen_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<std::uint16_t>(o_.port));
  if (::bind(listen_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || ::listen(listen_, 4) != 0) {
    std::perror("graspml-hw-emulator: bind 127.0.0.1");
    return 1;
  }
  socklen_t len = sizeof a;
  ::getsockname(listen_, reinterpret_cast<sockaddr*>(&a), &len);
  std::printf("{\"dsa\": \"%s\", \"wsg_port\": %d}\n", pts_path.c_str(), ntohs(a.sin_port));
  std::fflush(stdout);

  double last = now_s(t0_);
  while (!g_quit && now_s(t0_) < o_.exit_after) {
    pollfd fds[3] = {{master_, POLLIN, 0}, {listen_, POLLIN, 0}, {client_, POLLIN, 0}};
    int nfds = client_ >= 0 ? 3 : 2;
    ::poll(fds, static_cast<nfds_t>(nfds), 2);
    if (fds[0].revents & POLLIN) dsa_input();
    if (fds[1].revents & POLLIN) wsg_accept();
    if (nfds == 3 && client_ >= 0 && (fds[2].revents & (POLLIN | POLLHUP | POLLERR))) wsg_input();
    const double t = now_s(t0_);
    step(t - last);
    last = t;
    if (acq_run_ && (acq_single_ || (framerate_ > 0 && t >= next_frame_))) {
      dsa_frame();
      if (acq_single_) acq_run_ = false;
      next_frame_ += framerate_ > 0 ? 1.0 / framerate_ : 0;
      if (next_frame_ < t) next_frame_ = t;  // do not burst after a pause
    }
  }
  if (client_ >= 0) ::close(client_);
  ::close(listen_);
  if (slave_keep_ >= 0) ::close(slave_keep_);
  ::close(master_);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Weiss DSACON32m (pseudo-terminal) + WSG gripper (127.0.0.1) emulator for grasp-ml record --hand weiss:"};
  Options o;
  app.add_option("--port", o.port, "WSG TCP port on 127.0.0.1 (0 = any free port, printed)")->capture_default_str();
  app.add_option("--object-width", o.object_widths, "object width(s) in mm, one per grasp, cycled; 0 = no object")
      ->delimiter(',');
  app.add_option("--matrices", o.matrices, "tactile matrices CELLS_XxCELLS_Y,... in controller order")->capture_default_str();
  app.add_option("--fullscale", o.fullscale, "full-scale value reported for every matrix (query 0x0B)")->capture_default_str();
  app.add_option("--seed", o.seed, "seed of the sensor noise")->capture_default_str();
  app.add_option("--dsa-crc-error-every", o.dsa_crc_every, "corrupt the CRC of every Nth tactile frame");
  app.add_option("--dsa-drop-bytes-every", o.dsa_drop_every, "drop 3 bytes from every Nth tactile frame");
  app.add_option("--dsa-silent-in-grasp", o.dsa_silent_in_grasp, "the controller stops answering during grasp K (1-based)");
  app.add_option("--dsa-silent-seconds", o.dsa_silent_s, "how long it stays silent")->capture_default_str();
  app.add_option("--wsg-crc-error-every", o.wsg_crc_every, "corrupt the CRC of every Nth width/speed/force reply");
  app.add_option("--wsg-silent-in-grasp", o.wsg_silent_in_grasp,
                 "the gripper stops answering during grasp K until the client reconnects");
  app.add_option("--wsg-disconnect-in-grasp", o.wsg_disconnect_in_grasp,
                 "the gripper drops the connection during grasp K (and enters fast stop)");
  app.add_option("--quirk", o.quirks, "firmware quirk: swap-pads (first two matrices swapped), rle (always RLE frames)");
  app.add_option("--exit-after", o.exit_after, "stop after this many seconds (safety for scripts)")->capture_default_str();
  app.add_flag("-v,--verbose", o.verbose, "log protocol events on stderr");
  CLI11_PARSE(app, argc, argv);
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  signal(SIGPIPE, SIG_IGN);
  Emulator e(o);
  return e.run();
}
