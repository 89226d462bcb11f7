#include "graspml/hw/jsonl_driver.hpp"

#include "graspml/hw/device_io.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <iostream>

#include "graspml/hw/recorder.hpp"
#include "graspml/util/error.hpp"

namespace graspml::hw {
using nlohmann::json;

JsonlDriver::JsonlDriver(JsonlOptions opt) : opt_(std::move(opt)) {
  if (!opt_.warn) opt_.warn = [](const std::string& m) { std::cerr << "record: warning: " << m << std::endl; };
  if (opt_.session.empty()) opt_.session = "bridge";
  opt_.hand.validate("bridge hand spec");
  if (opt_.endpoint == "-") {
    fd_ = 0;
    return;
  }
  if (opt_.endpoint.rfind("tcp://", 0) != 0)
    throw UsageError("bridge endpoint '" + opt_.endpoint + "': expected jsonl:- or jsonl:tcp://HOST:PORT");
  std::string bound;
  listen_fd_ = tcp_listen(opt_.endpoint.substr(6), "bridge endpoint", bound, port_);
  std::cerr << "record: listening on " << bound << " for one JSON-Lines connection" << std::endl;
  fd_ = -1;
}

JsonlDriver::~JsonlDriver() {
  if (own_fd_ && fd_ >= 0) ::close(fd_);
  if (listen_fd_ >= 0) ::close(listen_fd_);
}

bool JsonlDriver::next_line(std::string& line) {
  if (fd_ < 0) {  // accept the one connection lazily, so a stop request can interrupt it
    for (;;) {
      int c = ::accept(listen_fd_, nullptr, nullptr);
      if (c >= 0) {
        fd_ = c;
        own_fd_ = true;
        break;
      }
      if (errno == EINTR && !stop_requested()) continue;
      return false;
    }
  }
  for (;;) {
    auto nl = buf_.find('\n');
    if (nl != std::string::npos) {
      line = buf_.substr(0, nl);
      buf_.erase(0, nl + 1);
      ++line_no_;
      return true;
    }
    if (eof_) {
      if (buf_.empty()) return false;
      line.swap(buf_);
      buf_.clear();
      ++line_no_;
      return true;
    }
    char tmp[65536];
    ssize_t n = ::read(fd_, tmp, sizeof(tmp));
    if (n > 0) {
      buf_.append(tmp, static_cast<std::size_t>(n));
    } else if (n == 0) {
      eof_ = true;
    } else if (errno == EINTR) {
      if (stop_requested()) return false;
    } else {
      throw IoError("bridge: read from " + opt_.endpoint + ": " + std::strerror(errno) +
                    " (a grasp in progress is discarded; finished grasps are in the file)");
    }
  }
}

data::Label JsonlDriver::ask_operator(const data::GraspSequence& g, bool& discard) {
  discard = false;
  int tty = ::open(opt_.tty.c_str(), O_RDWR | O_NOCTTY);
  if (tty < 0 || !::isatty(tty)) {
    if (tty >= 0) ::close(tty);
    return data::Label::Unlabelled;
  }
  for (;;) {
    std::string q = "grasp '" + g.id + "' (" + std::to_string(g.length()) + " samples" +
                    (g.object.empty() ? "" : ", " + g.object) + ") ended without a label: [s]table, [u]nstable, [d]iscard? ";
    if (::write(tty, q.data(), q.size()) < 0) break;
    std::string answer;
    char c;
    ssize_t n;
    while ((n = ::read(tty, &c, 1)) == 1 && c != '\n' && c != '\r') answer += c;
    if (n <= 0 && answer.empty()) break;
    std::string a;
    for (char ch : answer)
      if (!std::isspace(static_cast<unsigned char>(ch))) a += static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (a == "d" || a == "discard") {
      discard = true;
      ::close(tty);
      return data::Label::Unlabelled;
    }
    if (auto l = data::parse_label(a); l && !a.empty() && *l != data::Label::Unlabelled) {
      ::close(tty);
      return *l;
    }
  }
  ::close(tty);
  return data::Label::Unlabelled;
}

namespace {

std::vector<float> numbers(const json& v, const std::string& what) {
  std::vector<float> out;
  auto add = [&](const json& x) {
    if (!x.is_number()) throw std::runtime_error(what + " must hold numbers, got " + std::string(x.type_name()));
    double d = x.get<double>();
    if (!std::isfinite(d)) throw std::runtime_error(what + " holds a value that is not finite");
    out.push_back(static_cast<float>(d));
  };
  if (!v.is_array()) throw std::runtime_error(what + " must be an array");
  for (const auto& x : v) {
    if (x.is_array())
      for (const auto& y : x) add(y);
    else
      add(x);
  }
  return out;
}

}  // namespace

GraspResult JsonlDriver::record_grasp(std::size_t) {
  const data::HandSpec& H = opt_.hand;
  std::optional<data::GraspSequence> cur;
  std::string line;
  const std::string src = opt_.endpoint == "-" ? "stdin" : opt_.endpoint;
  while (next_line(line)) {
    const std::string where = src + ":" + std::to_string(line_no_);
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    try {
      json j;
      try {
        j = json::parse(line);
      } catch (const json::exception& e) {
        throw std::runtime_error(std::string("invalid JSON (") + e.what() + ")");
      }
      if (!j.is_object() || !j.contains("type") || !j["type"].is_string())
        throw std::runtime_error("each line must be an object with a string \"type\" (begin, sample, end, discard)");
      const std::string type = j["type"];
      if (type == "begin") {
        if (cur) opt_.warn(where + ": 'begin' while grasp '" + cur->id + "' is open; the open grasp is discarded");
        cur = data::GraspSequence::for_hand(H);
        cur->id = j.value("id", "");
        if (cur->id.empty()) cur->id = opt_.session + "-" + std::to_string(auto_id_);
        ++auto_id_;
        cur->object = j.value("object", "");
        cur->object_class = j.value("object_class", "");
        cur->strategy = j.value("strategy", "");
        cur->session = j.value("session", opt_.session);
        if (j.contains("pose") && !j["pose"].is_null()) {
          auto p = numbers(j["pose"], "'pose'");
          if (p.size() != 7) throw std::runtime_error("'pose' must be [x, y, z, qw, qx, qy, qz]");
          cur->pose = data::Pose{p[0], p[1], p[2], p[3], p[4], p[5], p[6]};
        }
        if (j.contains("extra")) {
          if (!j["extra"].is_object()) throw std::runtime_error("'extra' must be an object");
          cur->extra = j["extra"];
        }
        cur->extra["bridge_line"] = line_no_;
      } else if (type == "sample") {
        if (!cur) throw std::runtime_error("'sample' outside a grasp (send 'begin' first)");
        if (!j.contains("t") || !j["t"].is_number()) throw std::runtime_error("'sample' needs a numeric time 't' (s)");
        const double t = j["t"].get<double>();
        if (!std::isfinite(t)) throw std::runtime_error("'t' is not finite");
        if (!cur->time.empty() && t < cur->time.back())
          throw std::runtime_error("time goes backwards (" + std::to_string(t) + " after " + std::to_string(cur->time.back()) + ")");
        if (!j.contains("tactile") || !j["tactile"].is_object())
          throw std::runtime_error("'sample' needs 'tactile': {sensor: values}");
        std::vector<std::vector<float>> frames;
        for (const auto& s : H.sensors) {
          if (!j["tactile"].contains(s.name)) throw std::runtime_error("'tactile' has no sensor '" + s.name + "'");
          auto v = numbers(j["tactile"][s.name], "sensor '" + s.name + "'");
          if (static_cast<int>(v.size()) == s.reading_count() && !s.layout.empty()) {
            std::vector<float> m(s.taxel_count(), 0.f);
            for (std::size_t e = 0; e < v.size(); ++e) m[s.layout[e].first * s.cols + s.layout[e].second] = v[e];
            v.swap(m);
          }
          if (static_cast<int>(v.size()) != s.taxel_count())
            throw std::runtime_error("sensor '" + s.name + "' has " + std::to_string(v.size()) + " values, expected " +
                                     std::to_string(s.rows) + "x" + std::to_string(s.cols) + " = " +
                                     std::to_string(s.taxel_count()));
          frames.push_back(std::move(v));
        }
        for (const auto& [k, v] : j["tactile"].items())
          if (!H.sensor_index(k)) throw std::runtime_error("'tactile' has an unknown sensor '" + k + "'");
        std::vector<float> jv;
        if (j.contains("joints") && j["joints"].is_object()) {
          for (const auto& js : H.joints) {
            if (!j["joints"].contains(js.name) || !j["joints"][js.name].is_number())
              throw std::runtime_error("'joints' has no number for joint '" + js.name + "'");
            jv.push_back(j["joints"][js.name].get<float>());
          }
        } else if (j.contains("joints")) {
          jv = numbers(j["joints"], "'joints'");
        } else if (!H.joints.empty()) {
          throw std::runtime_error("'sample' needs 'joints'");
        }
        if (jv.size() != H.joints.size())
          throw std::runtime_error("'joints' has " + std::to_string(jv.size()) + " values, hand '" + H.name + "' has " +
                                   std::to_string(H.joints.size()));
        std::vector<std::span<const float>> fr;
        for (auto& f : frames) fr.emplace_back(f);
        cur->push_sample(t, fr, jv);
      } else if (type == "end") {
        if (!cur) throw std::runtime_error("'end' outside a grasp");
        if (cur->length() == 0) {
          opt_.warn(where + ": grasp '" + cur->id + "' ended without samples; discarded");
          cur.reset();
          return {GraspStatus::Discarded, {}, ""};
        }
        data::Label label = data::Label::Unlabelled;
        bool ask = true;
        if (j.contains("label") && !j["label"].is_null()) {
          std::string text = j["label"].is_string() ? j["label"].get<std::string>() : j["label"].dump();
          auto l = data::parse_label(text);
          if (!l) throw std::runtime_error("'label' must be stable, unstable or null, got " + j["label"].dump());
          label = *l;
          ask = false;
        }
        if (ask) {
          bool discard = false;
          label = ask_operator(*cur, discard);
          if (discard) {
            cur.reset();
            return {GraspStatus::Discarded, {}, ""};
          }
        }
        cur->label = label;
        cur->validate(H, where);
        GraspResult r{GraspStatus::Recorded, std::move(*cur), ""};
        return r;
      } else if (type == "discard") {
        if (!cur) throw std::runtime_error("'discard' outside a grasp");
        cur.reset();
        return {GraspStatus::Discarded, {}, ""};
      } else {
        throw std::runtime_error("unknown type '" + type + "' (expected begin, sample, end or discard)");
      }
    } catch (const std::runtime_error& e) {
      if (dynamic_cast<const Error*>(&e) && !dynamic_cast<const DataError*>(&e)) throw;
      ++bad_lines_;
      std::string msg = e.what();
      if (const auto* de = dynamic_cast<const DataError*>(&e)) msg = de->detail();
      if (opt_.stop_on_bad_line) throw DataError(where, msg);
      opt_.warn(where + ": " + msg + "; line skipped");
    } catch (const json::exception& e) {
      // A field of the wrong type ("id": null) or a number the parser cannot
      // hold: a bad line like any other (found by fuzz_hw_bridge_lines).
      ++bad_lines_;
      if (opt_.stop_on_bad_line) throw DataError(where, std::string("bad field: ") + e.what());
      opt_.warn(where + ": bad field (" + e.what() + "); line skipped");
    }
  }
  // A stream that ends inside a grasp was cut (driver crash, connection
  // closed mid-grasp): that grasp is lost, which the session reports as a
  // failure; every grasp finished before it is already in the file.
  if (cur)
    return {GraspStatus::Failed, {},
            src + ":" + std::to_string(line_no_) + ": stream ended inside grasp '" + cur->id + "' after " +
                std::to_string(cur->length()) + " samples (connection closed mid-grasp?); that grasp is discarded"};
  return {GraspStatus::EndOfStream, {}, ""};
}

}  // namespace graspml::hw
