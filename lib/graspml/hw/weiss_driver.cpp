#include "graspml/hw/weiss_driver.hpp"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <thread>

#include "graspml/hw/device_io.hpp"
#include "graspml/hw/recorder.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"

namespace graspml::hw {
namespace {

using Clock = std::chrono::steady_clock;

// Short spec keys -> configuration keys (docs/hardware.md "Spec string").
const std::vector<std::pair<std::string, std::string>> kAliases = {
    {"hand", "hand"},
    {"on_lost", "faults.on_lost"},
    {"calibration", "dsa.calibration.mode"},
    {"fps", "dsa.framerate_hz"},
    {"rle", "dsa.rle"},
    {"home", "wsg.home_on_start"},
    {"object", "protocol.object"},
    {"hold", "protocol.hold_s"},
    {"timeout", "dsa.timeout_s"},
};

std::string fmt(double v, const char* f = "%.1f") {
  char b[48];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

std::string lower_trim(const std::string& s) {
  std::string o;
  for (char c : s)
    if (!std::isspace(static_cast<unsigned char>(c))) o += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return o;
}

}  // namespace

WeissSpec parse_weiss_spec(const std::string& text) {
  WeissSpec s;
  std::vector<std::string> known = {"wsg", "dsa", "config", "labels", "n", "pads"};
  for (auto& [k, v] : kAliases) known.push_back(k);
  std::string item;
  std::vector<std::string> items;
  for (char c : text + ",") {
    if (c == ',') {
      if (!item.empty()) items.push_back(item);
      item.clear();
    } else {
      item += c;
    }
  }
  for (const auto& it : items) {
    auto eq = it.find('=');
    if (eq == std::string::npos || eq == 0)
      throw UsageError("--hand weiss:" + text + ": '" + it + "' is not KEY=VALUE (e.g. weiss:wsg=192.168.1.20:1000,dsa=/dev/ttyACM0)");
    std::string k = it.substr(0, eq), v = it.substr(eq + 1);
    if (k == "wsg") {
      parse_host_port(v, s.wsg_host, s.wsg_port, "--hand weiss: wsg=");
    } else if (k == "dsa") {
      if (v.empty()) throw UsageError("--hand weiss: dsa= needs the serial device, e.g. dsa=/dev/ttyACM0");
      s.dsa_device = v;
    } else if (k == "config") {
      s.config_path = v;
    } else if (k == "labels") {
      if (v != "tty" && v != "stdin") throw UsageError("--hand weiss: labels=" + v + ": expected tty or stdin");
      s.labels = v;
    } else if (k == "n") {
      try {
        std::size_t pos = 0;
        long long n = std::stoll(v, &pos);
        if (pos != v.size() || n <= 0) throw std::invalid_argument(v);
        s.n = static_cast<std::size_t>(n);
      } catch (const std::exception&) {
        throw UsageError("--hand weiss: n=" + v + ": expected a positive number of grasps");
      }
    } else if (k == "pads") {
      nlohmann::json arr = nlohmann::json::array();
      for (auto& p : parse_pad_order(v)) arr.push_back(p);
      s.sets.push_back("dsa.pad_order=" + arr.dump());
    } else if (k.find('.') != std::string::npos) {
      s.sets.push_back(it);
    } else {
      bool found = false;
      for (auto& [a, full] : kAliases)
        if (a == k) {
          s.sets.push_back(full + "=" + v);
          found = true;
        }
      if (!found) {
        std::string hint = util::did_you_mean(k, known);
        throw UsageError("--hand weiss: unknown key '" + k + "'" + (hint.empty() ? "" : " (did you mean '" + hint + "'?)") +
                         "; keys: wsg, dsa, config, labels, n, pads, hand, on_lost, calibration, fps, rle, home, object, hold, timeout or a dotted config key");
      }
    }
  }
  if (s.wsg_host.empty()) throw UsageError("--hand weiss: needs wsg=HOST:PORT (the gripper's address, default port 1000)");
  if (s.dsa_device.empty()) throw UsageError("--hand weiss: needs dsa=DEVICE (the DSACON32m serial port, e.g. /dev/ttyACM0)");
  return s;
}

WeissSettings WeissSettings::from_json(const nlohmann::json& j, const std::string& where) {
  WeissSettings s;
  auto get = [&](const char* ptr, auto& out) {
    const nlohmann::json::json_pointer p(ptr);
    if (!j.contains(p)) return;  // keep the built-in default
    try {
      j.at(p).get_to(out);
    } catch (const nlohmann::json::exception&) {
      std::string key = ptr + 1;
      for (char& ch : key)
        if (ch == '/') ch = '.';
      throw DataError(where, "'" + key + "' has the wrong type: " + j.at(p).dump());
    }
  };
  get("/hand", s.hand);
  get("/dsa/baud", s.dsa_baud);
  get("/dsa/timeout_s", s.dsa_timeout_s);
  get("/dsa/framerate_hz", s.framerate_hz);
  get("/dsa/rle", s.rle);
  get("/dsa/pad_order", s.pad_order);
  get("/dsa/calibration/mode", s.calibration.mode);
  get("/dsa/calibration/unit", s.calibration.unit);
  get("/dsa/calibration/calib_pressure", s.calibration.calib_pressure);
  get("/dsa/calibration/calib_voltage", s.calibration.calib_voltage);
  get("/wsg/timeout_s", s.wsg_timeout_s);
  get("/wsg/connect_timeout_s", s.wsg_connect_timeout_s);
  get("/wsg/motion_timeout_s", s.wsg_motion_timeout_s);
  get("/wsg/home_on_start", s.home_on_start);
  get("/wsg/force_limit_n", s.force_limit_n);
  get("/wsg/open_width_mm", s.open_width_mm);
  get("/wsg/grasp_width_mm", s.grasp_width_mm);
  get("/wsg/grasp_speed_mm_s", s.grasp_speed_mm_s);
  get("/wsg/release_speed_mm_s", s.release_speed_mm_s);
  get("/protocol/hold_s", s.hold_s);
  get("/protocol/max_close_s", s.max_close_s);
  get("/protocol/object", s.object);
  get("/protocol/object_class", s.object_class);
  get("/protocol/strategy", s.strategy);
  get("/faults/on_lost", s.on_lost);
  get("/faults/reconnect_attempts", s.reconnect_attempts);
  get("/faults/reconnect_delay_s", s.reconnect_delay_s);
  if (s.on_lost != "reconnect" && s.on_lost != "exit")
    throw DataError(where, "faults.on_lost = '" + s.on_lost + "': expected reconnect or exit");
  if (s.framerate_hz <= 0 || s.framerate_hz > 1000)
    throw DataError(where, "dsa.framerate_hz = " + std::to_string(s.framerate_hz) + ": expected 1..1000");
  for (double v : {s.dsa_timeout_s, s.wsg_timeout_s, s.wsg_connect_timeout_s, s.wsg_motion_timeout_s, s.max_close_s})
    if (!(v > 0)) throw DataError(where, "timeouts (dsa.timeout_s, wsg.*timeout_s, protocol.max_close_s) must be positive");
  if (!(s.hold_s >= 0) || !(s.grasp_speed_mm_s > 0) || !(s.release_speed_mm_s > 0) || s.reconnect_attempts < 0)
    throw DataError(where, "protocol.hold_s must be >= 0, wsg speeds > 0, faults.reconnect_attempts >= 0");
  return s;
}

WeissDriver::WeissDriver(WeissOptions opt) : opt_(std::move(opt)) {
  if (!opt_.warn) opt_.warn = [](const std::string& m) { std::cerr << "record: " << m << "\n"; };
  if (opt_.session.empty()) opt_.session = "weiss";
  spec_ = parse_weiss_spec(opt_.spec);
  const std::string cfg_file = spec_.config_path.empty() ? util::config_path("hw/weiss.json") : spec_.config_path;
  config_ = util::load_json_file(cfg_file);
  util::apply_overrides(config_, spec_.sets);
  util::apply_overrides(config_, opt_.sets);
  cfg_ = WeissSettings::from_json(config_, cfg_file);
  const data::HandSpec hand = data::HandSpec::load(cfg_.hand);

  // Operator terminal first: without one nothing can be labelled, so fail
  // before touching the devices.
  if (opt_.operator_in) {
    in_ = opt_.operator_in;
    out_ = opt_.operator_out ? opt_.operator_out : &std::cerr;
  } else if (spec_.labels == "stdin") {
    in_ = &std::cin;
    out_ = &std::cerr;
  } else {
    tty_in_ = std::make_unique<std::ifstream>("/dev/tty");
    tty_out_ = std::make_unique<std::ofstream>("/dev/tty");
    if (!*tty_in_ || !*tty_out_)
      throw IoError("weiss: no terminal (/dev/tty) to label grasps on; run on a terminal or pass labels=stdin "
                    "(e.g. --hand weiss:...,labels=stdin < labels.txt)");
    in_ = tty_in_.get();
    out_ = tty_out_.get();
  }

  DsaOptions dopt;
  dopt.device = spec_.dsa_device;
  dopt.baud = cfg_.dsa_baud;
  dopt.timeout_s = cfg_.dsa_timeout_s;
  dopt.warn = opt_.warn;
  dsa_ = std::make_unique<DsaController>(dopt);

  pads_ = std::make_unique<PadMap>(hand, dsa_->matrices(), cfg_.pad_order, cfg_.calibration, cfg_file + ": dsa.pad_order");

  WsgOptions wopt;
  wopt.host = spec_.wsg_host;
  wopt.port = spec_.wsg_port;
  wopt.timeout_s = cfg_.wsg_timeout_s;
  wopt.connect_timeout_s = cfg_.wsg_connect_timeout_s;
  wopt.motion_timeout_s = cfg_.wsg_motion_timeout_s;
  wopt.warn = opt_.warn;
  wsg_ = std::make_unique<WsgGripper>(wopt);
  try {
    // A fast stop left from an earlier session is acknowledged by motion().
    if (cfg_.force_limit_n > 0) wsg_->set_force_limit(static_cast<float>(cfg_.force_limit_n));
    if (cfg_.home_on_start) {
      auto st = wsg_->homing();
      if (st != kE_SUCCESS) throw IoError("WSG gripper at " + wsg_->address() + ": homing failed: " + weiss_status_name(st));
    }
    auto st = wsg_->release(static_cast<float>(cfg_.open_width_mm), static_cast<float>(cfg_.release_speed_mm_s));
    if (st != kE_SUCCESS) throw IoError("WSG gripper at " + wsg_->address() + ": opening failed: " + weiss_status_name(st));
  } catch (const DeviceLost& e) {
    throw IoError(std::string(e.what()) + " (before recording started)");
  }
}

WeissDriver::~WeissDriver() {
  auto s = stats();
  opt_.warn("weiss: session: " + std::to_string(recorded_) + " recorded, " + std::to_string(discarded_) +
            " discarded, " + std::to_string(lost_) + " device losses; DSACON32m: " + s["dsa_crc_errors"].dump() +
            " packets with bad CRC, " + s["dsa_bad_frames"].dump() + " malformed frames skipped; WSG: " +
            s["wsg_crc_errors"].dump() + " replies with bad CRC, " + s["wsg_fast_stops"].dump() + " fast stops, " +
            s["wsg_fast_stops_acknowledged"].dump() + " acknowledged");
}

nlohmann::json WeissDriver::stats() const {
  return {{"dsa_crc_errors", dsa_ ? dsa_->crc_errors() : 0},
          {"dsa_bad_frames", dsa_ ? dsa_->bad_frames() : 0},
          {"wsg_crc_errors", wsg_ ? wsg_->crc_errors() : 0},
          {"wsg_query_retries", wsg_ ? wsg_->query_retries() : 0},
          {"wsg_fast_stops", wsg_ ? wsg_->recovery().fast_stops() : 0},
          {"wsg_fast_stops_acknowledged", wsg_ ? wsg_->recovery().acknowledged() : 0}};
}

template <class F>
auto WeissDriver::on_dsa(F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const DeviceLost& e) {
    throw Lost{false, e.what()};
  }
}

template <class F>
auto WeissDriver::on_wsg(F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const DeviceLost& e) {
    throw Lost{true, e.what()};
  }
}

void WeissDriver::say(const std::string& text) {
  *out_ << text << std::flush;
}

std::optional<std::string> WeissDriver::ask(const std::string& prompt) {
  say(prompt);
  std::string line;
  if (!std::getline(*in_, line)) return std::nullopt;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  return line;
}

GraspResult WeissDriver::record_grasp(std::size_t index) {
  if (quit_ || (spec_.n && index >= *spec_.n)) return {GraspStatus::EndOfStream, {}, ""};
  if (pending_loss_) {
    Lost l = *pending_loss_;
    pending_loss_.reset();
    GraspResult r = handle_lost(index, l);
    if (r.status == GraspStatus::Failed) return r;
  }
  const std::string n = std::to_string(index + 1);
  auto line = ask("grasp " + n + ": place the object and press Enter to close (or type the object's name; q to quit): ");
  if (!line || lower_trim(*line) == "q" || lower_trim(*line) == "quit") return {GraspStatus::EndOfStream, {}, ""};
  std::string object = line->empty() ? cfg_.object : *line;

  data::GraspSequence g = data::GraspSequence::for_hand(hand());
  std::string why;
  GraspResult r;
  try {
    r = close_and_record(index, object, g, why);
  } catch (const Lost& l) {
    return handle_lost(index, l);
  }
  if (r.status != GraspStatus::Recorded) {
    ++discarded_;
    opt_.warn("grasp " + n + " discarded: " + why);
    try {
      on_wsg([&] {
        return wsg_->release(static_cast<float>(cfg_.open_width_mm), static_cast<float>(cfg_.release_speed_mm_s));
      });
    } catch (const Lost& l) {
      pending_loss_ = l;
    }
    return r;
  }

  // The thesis labelled real grasps by lifting the object (4.5.1).
  data::Label label = data::Label::Unlabelled;
  bool discard = false;
  for (;;) {
    auto a = ask("grasp " + n + " (" + std::to_string(g.length()) + " samples, contact at " +
                 fmt(g.extra.value("contact_width_mm", 0.0)) + " mm): lift the object, then label it [s]table, [u]nstable or [d]iscard: ");
    if (!a) {
      discard = true;  // the operator's input ended: this grasp has no label to trust
      quit_ = true;
      break;
    }
    std::string v = lower_trim(*a);
    if (v == "d" || v == "discard") {
      discard = true;
      break;
    }
    if (auto l = data::parse_label(v); l && !v.empty() && *l != data::Label::Unlabelled) {
      label = *l;
      break;
    }
    say("please answer s, u or d\n");
  }
  try {
    on_wsg([&] {
      return wsg_->release(static_cast<float>(cfg_.open_width_mm), static_cast<float>(cfg_.release_speed_mm_s));
    });
  } catch (const Lost& l) {
    pending_loss_ = l;  // the grasp itself is complete; the loss is handled before the next one
  }
  if (discard) {
    ++discarded_;
    return {GraspStatus::Discarded, {}, ""};
  }
  g.label = label;
  g.validate(hand(), "weiss grasp " + n);
  ++recorded_;
  r.sequence = std::move(g);
  return r;
}

GraspResult WeissDriver::close_and_record(std::size_t index, const std::string& object, data::GraspSequence& g,
                                          std::string& why) {
  g.id = opt_.session + "-" + std::to_string(index + 1);
  g.object = object;
  g.object_class = cfg_.object_class;
  g.strategy = cfg_.strategy;
  g.session = opt_.session;
  const double hold_s = cfg_.hold_s;
  const double max_close_s = cfg_.max_close_s;

  on_dsa([&] { dsa_->start(static_cast<std::uint16_t>(cfg_.framerate_hz), cfg_.rle); });
  on_wsg([&] {
    wsg_->start_grasp(static_cast<float>(cfg_.grasp_width_mm), static_cast<float>(cfg_.grasp_speed_mm_s));
  });
  const auto t0 = Clock::now();
  std::optional<double> contact_t;
  float contact_width = 0;
  std::vector<std::vector<float>> frames;
  const std::size_t crc0 = dsa_->crc_errors(), bad0 = dsa_->bad_frames();
  std::uint32_t first_ts = 0, last_ts = 0;
  for (;;) {
    if (stop_requested()) {
      on_wsg([&] { return wsg_->stop(); });
      on_dsa([&] { dsa_->stop(); });
      why = "interrupted";
      return {GraspStatus::Discarded, {}, ""};
    }
    dsa::Frame f = on_dsa([&] { return dsa_->next_frame(); });
    float width = on_wsg([&] { return wsg_->opening_width(); });
    const double t = std::chrono::duration<double>(Clock::now() - t0).count();
    pads_->apply(f, frames);
    std::vector<std::span<const float>> spans(frames.begin(), frames.end());
    const float joints[1] = {width};
    g.push_sample(t, spans, std::span<const float>(joints, hand().joints.size() >= 1 ? 1 : 0));
    if (g.length() == 1) first_ts = f.timestamp;
    last_ts = f.timestamp;
    if (!contact_t) {
      if (auto st = wsg_->motion_result(wsg::kGrasp)) {
        if (*st != kE_SUCCESS) {
          on_dsa([&] { dsa_->stop(); });
          why = "the gripper found no object (grasp answered " + weiss_status_name(*st) + " at " + fmt(width) + " mm)";
          return {GraspStatus::Discarded, {}, ""};
        }
        contact_t = t;
        contact_width = width;
      }
    }
    if (contact_t && t - *contact_t >= hold_s) break;
    if (!contact_t && t > max_close_s) {
      on_wsg([&] { return wsg_->stop(); });
      on_dsa([&] { dsa_->stop(); });
      why = "no contact within protocol.max_close_s = " + fmt(max_close_s) + " s";
      return {GraspStatus::Discarded, {}, ""};
    }
  }
  on_dsa([&] { dsa_->stop(); });
  g.extra = {{"driver", "weiss"},
             {"contact_time_s", *contact_t},
             {"contact_width_mm", contact_width},
             {"dsa_timestamp_ms", {first_ts, last_ts}},
             {"dsa_crc_errors", dsa_->crc_errors() - crc0},
             {"dsa_bad_frames", dsa_->bad_frames() - bad0}};
  return {GraspStatus::Recorded, {}, ""};
}

GraspResult WeissDriver::handle_lost(std::size_t index, const Lost& lost) {
  ++lost_;
  ++discarded_;
  const std::string n = std::to_string(index + 1);
  const std::string what = "grasp " + n + " discarded: " + lost.message;
  opt_.warn(what);
  // Halt the fingers whichever device went silent: a grasp must not go on
  // blind. Over a broken connection this is best effort.
  wsg_->fast_stop(lost.wsg ? "connection lost or no answer" : "tactile controller lost during a grasp");
  const std::string kept = std::to_string(recorded_) + " earlier grasp(s) are kept in the file";
  if (cfg_.on_lost == "exit")
    return {GraspStatus::Failed, {}, what + "; recording stopped (faults.on_lost = exit); " + kept};
  const int attempts = cfg_.reconnect_attempts;
  const double delay = cfg_.reconnect_delay_s;
  std::string last;
  for (int a = 1; a <= attempts; ++a) {
    std::this_thread::sleep_for(std::chrono::duration<double>(delay));
    try {
      if (lost.wsg) wsg_->reconnect();
      else wsg_->acknowledge();
      dsa_->reopen();
      auto st = wsg_->release(static_cast<float>(cfg_.open_width_mm), static_cast<float>(cfg_.release_speed_mm_s));
      if (st != kE_SUCCESS) throw IoError("opening after reconnect failed: " + weiss_status_name(st));
      opt_.warn("weiss: reconnected (attempt " + std::to_string(a) + "); recording goes on");
      return {GraspStatus::Discarded, {}, ""};
    } catch (const DeviceLost& e) {
      last = e.what();
    } catch (const Error& e) {
      last = e.what();
    }
    opt_.warn("weiss: reconnect attempt " + std::to_string(a) + "/" + std::to_string(attempts) + " failed: " + last);
  }
  return {GraspStatus::Failed, {}, what + "; could not reconnect after " + std::to_string(attempts) + " attempts (" + last + "); " + kept};
}

}  // namespace graspml::hw
