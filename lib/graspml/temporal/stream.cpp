#include "graspml/temporal/stream.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>
#include <fcntl.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <deque>
#include <iostream>
#include <mutex>
#include <thread>

#include "graspml/data/grasp_store.hpp"
#include "graspml/data/json_sample.hpp"
#include "graspml/util/error.hpp"

namespace graspml::temporal {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

double us_since(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::micro>(b - a).count();
}

// %.9g numbers, "null" for a non-finite value (never invalid JSON).
void append_num(std::string& s, double v, const char* f = "%.9g") {
  if (!std::isfinite(v)) {
    s += "null";
    return;
  }
  char b[40];
  const int n = std::snprintf(b, sizeof b, f, v);
  s.append(b, static_cast<std::size_t>(n));
}

}  // namespace

// ------------------------------------------------------------------ processor

StreamProcessor::StreamProcessor(const learn::ModelBundle& model, const FilterParams& filter, FilterInput input,
                                 Emit emit, std::string where)
    : model_(model),
      hand_(model.hand),
      extractor_(model.hand, [&] {
        auto s = features::ExtractSpec::from_json(model.extraction);
        s.validate(model.hand);
        return s;
      }()),
      filter_(filter),
      input_(input),
      emit_(std::move(emit)),
      where_(std::move(where)) {
  if (!model_.model) throw FormatError("model", "the bundle holds no fitted model");
  {
    const auto& comp = extractor_.spec().compensation;
    if (comp.session_standardize)
      throw UsageError("the model uses per-session standardisation, which is transductive (fitted on a whole "
                       "session's unlabelled data) and cannot run on-line; use grasp-ml predict on the session's file");
    if (comp.baseline) baseline_.emplace(hand_, comp.contact);
  }
  if (extractor_.names() != model_.feature_names)
    throw FormatError("model", "the bundle's extraction spec gives other columns than its feature_names");
  cur_ = data::GraspSequence::for_hand(hand_);
  cur_.time.assign(1, 0.0);
  for (std::size_t s = 0; s < hand_.sensors.size(); ++s)
    cur_.tactile[s].assign(static_cast<std::size_t>(hand_.sensors[s].taxel_count()), 0.0f);
  cur_.joints.assign(hand_.joints.size(), 0.0f);
  feat_.resize(extractor_.size());
  scratch_.resize(static_cast<std::size_t>(hand_.taxel_count()));
  scratch_joints_.resize(hand_.joints.size());
}

void StreamProcessor::begin_impl(const std::string& id, const char* reason) {
  if (open_) end(reason);
  open_ = true;
  id_ = id;
  id_json_ = json(id).dump();
  t_ = 0;
  if (baseline_) baseline_->reset();
  last_time_ = -INFINITY;
  stable_ = false;
  decided_at_ = -1;
  filter_.reset();  // state resets at each grasp begin
  ++grasps_;
  std::string line = "{\"event\":\"grasp_begin\",\"sequence\":" + id_json_ + ",\"filter\":" + filter_.params().to_json().dump() + "}";
  emit_(std::move(line), false);
}

void StreamProcessor::begin(const std::string& id) { begin_impl(id, "next grasp begins"); }

void StreamProcessor::end(const std::string& reason, int label) {
  if (!open_) return;
  open_ = false;
  std::string s = "{\"event\":\"grasp_end\",\"sequence\":" + id_json_ + ",\"samples\":" + std::to_string(t_) +
                  ",\"decision\":\"" + (stable_ ? "stable" : "unstable") + "\",\"decided_at\":";
  if (stable_) {
    s += std::to_string(decided_at_) + ",\"decided_time\":";
    append_num(s, decided_time_);
    s += ",\"fraction\":";
    append_num(s, t_ ? double(decided_at_ + 1) / double(t_) : 1.0);
  } else {
    s += "null";
  }
  if (label == 0 || label == 1) s += std::string(",\"label\":\"") + (label ? "stable" : "unstable") + "\"";
  s += ",\"reason\":" + json(reason).dump() + "}";
  emit_(std::move(s), false);
}

void StreamProcessor::classify_and_emit(Clock::time_point start, double parse_us) {
  const auto t1 = Clock::now();
  if (baseline_) {
    std::vector<const float*> fr(hand_.sensors.size());
    for (std::size_t s = 0; s < fr.size(); ++s) fr[s] = cur_.tactile[s].data();
    baseline_->push(fr);
    extractor_.extract(cur_, 0, feat_.data(), &*baseline_);
  } else {
    extractor_.extract(cur_, 0, feat_.data());
  }
  const auto t2 = Clock::now();
  const double p = model_.model->probability(feat_.data());
  const int label = model_.model->predict(feat_.data());
  const auto t3 = Clock::now();
  const double y = filter_.push(input_ == FilterInput::Label ? double(label) : p);
  const bool newly = !stable_ && y >= filter_.params().threshold;
  if (newly) {
    stable_ = true;
    decided_at_ = static_cast<std::int64_t>(t_);
    decided_time_ = cur_.time[0];
  }
  std::string s;
  s.reserve(200);
  s += "{\"sequence\":";
  s += id_json_;
  s += ",\"t\":";
  s += std::to_string(t_);
  s += ",\"time\":";
  append_num(s, cur_.time[0], "%.17g");
  s += ",\"probability\":";
  append_num(s, p);
  s += label ? ",\"label\":1,\"filtered\":" : ",\"label\":0,\"filtered\":";
  append_num(s, y);
  s += stable_ ? ",\"decision\":\"stable\",\"decided_at\":" + std::to_string(decided_at_)
               : std::string(",\"decision\":\"undecided\",\"decided_at\":null");
  const auto t4 = Clock::now();
  timing_.parse = parse_us;
  timing_.features = us_since(t1, t2);
  timing_.classify = us_since(t2, t3);
  timing_.filter = us_since(t3, t4);
  timing_.total = us_since(start, t4);
  s += ",\"latency_us\":";
  append_num(s, timing_.total, "%.1f");
  s += "}";
  ++t_;
  ++samples_total_;
  emit_(std::move(s), !newly);  // the line where the decision changes is never dropped
}

void StreamProcessor::sample(double time, const std::vector<const float*>& frames, const float* joints) {
  const auto start = Clock::now();
  if (!open_) begin_impl("grasp-" + std::to_string(++implicit_), "next grasp begins");
  cur_.time[0] = time;
  for (std::size_t s = 0; s < hand_.sensors.size(); ++s)
    std::copy_n(frames[s], cur_.tactile[s].size(), cur_.tactile[s].begin());
  std::copy_n(joints, cur_.joints.size(), cur_.joints.begin());
  last_time_ = time;
  classify_and_emit(start, 0.0);
}

void StreamProcessor::process_line(std::string_view line, std::size_t line_no) {
  const auto start = Clock::now();
  const std::string where = where_ + ":" + std::to_string(line_no);
  std::size_t a = 0;
  while (a < line.size() && (line[a] == ' ' || line[a] == '\t' || line[a] == '\r')) ++a;
  if (a == line.size()) return;  // blank lines are allowed (keep-alives)
  json j;
  try {
    j = json::parse(line.begin(), line.end());
  } catch (const json::parse_error& e) {
    std::string what = e.what();
    const auto k = what.find("syntax error");
    throw DataError(where, "not valid JSON (" + (k == std::string::npos ? what : what.substr(k)) + ")");
  }
  if (!j.is_object()) throw DataError(where, "expected a JSON object (a sample or a grasp_begin / grasp_end event)");
  std::string seq;
  if (j.contains("sequence") || j.contains("id")) {
    const json& sj = j.contains("sequence") ? j["sequence"] : j["id"];
    if (sj.is_string())
      seq = sj.get<std::string>();
    else if (sj.is_number_integer())
      seq = std::to_string(sj.get<long long>());
    else
      throw DataError(where, "'sequence' must be a string");
  }
  // "event" (this tool's names) or "type" (docs/bridge-protocol.md: begin, sample, end, discard).
  const json* ev = j.contains("event") ? &j["event"] : j.contains("type") ? &j["type"] : nullptr;
  if (ev && !ev->is_string()) throw DataError(where, "'event' / 'type' must be a string");
  if (ev && ev->get<std::string>() != "sample") {
    const std::string e = ev->get<std::string>();
    if (e == "discard") {
      if (!open_) throw DataError(where, "discard without an open grasp");
      end("discard");
      return;
    }
    if (e == "grasp_begin" || e == "begin") {
      begin_impl(seq.empty() ? "grasp-" + std::to_string(++implicit_) : seq, "next grasp begins");
      return;
    }
    if (e == "grasp_end" || e == "end") {
      if (!open_) throw DataError(where, "grasp_end without an open grasp (no grasp_begin or sample before it)");
      if (!seq.empty() && seq != id_)
        throw DataError(where, "grasp_end for '" + seq + "' but the open grasp is '" + id_ + "'");
      int label = -1;
      if (j.contains("label") && !j["label"].is_null()) {
        std::optional<data::Label> l;
        if (j["label"].is_string()) l = data::parse_label(j["label"].get<std::string>());
        else if (j["label"].is_number_integer()) l = data::parse_label(std::to_string(j["label"].get<int>()));
        else if (j["label"].is_boolean()) l = j["label"].get<bool>() ? data::Label::Stable : data::Label::Unstable;
        if (!l) throw DataError(where, "unknown label " + j["label"].dump() + " (expected stable, unstable or unlabelled)");
        label = static_cast<int>(*l);
      }
      end("grasp_end", label);
      return;
    }
    throw DataError(where, "unknown event '" + e + "' (expected grasp_begin / begin, sample, grasp_end / end or discard)");
  }

  // A sample: validate everything into scratch buffers first, then commit.
  const double time = data::parse_json_sample(j, hand_, where, scratch_.data(), scratch_joints_.data());
  const bool continues = open_ && (seq.empty() || seq == id_);
  if (continues && time < last_time_)
    throw DataError(where, "timestamp " + std::to_string(time) + " goes backwards in sequence '" + id_ + "' (previous " +
                               std::to_string(last_time_) + ")");
  // Valid: commit. A new sequence name ends the open grasp (contiguous rows, as ingest).
  if (!continues) begin_impl(seq.empty() ? "grasp-" + std::to_string(++implicit_) : seq, "next grasp begins");
  const double parse_us = us_since(start, Clock::now());
  cur_.time[0] = time;
  last_time_ = time;
  std::size_t base = 0;
  for (std::size_t si = 0; si < hand_.sensors.size(); ++si) {
    std::copy_n(scratch_.begin() + base, cur_.tactile[si].size(), cur_.tactile[si].begin());
    base += cur_.tactile[si].size();
  }
  std::copy(scratch_joints_.begin(), scratch_joints_.end(), cur_.joints.begin());
  classify_and_emit(start, parse_us);
}

// ------------------------------------------------------------------ bounded writer

struct BoundedWriter::Impl {
  int fd;
  std::size_t capacity;
  OnFull policy;
  bool socket;
  std::mutex m;
  std::condition_variable not_empty, not_full;
  std::deque<std::pair<std::string, bool>> q;  // line, droppable
  std::size_t dropped = 0, dropped_unreported = 0, high = 0;
  bool closing = false, broken = false;
  std::thread th;

  bool write_all(const std::string& s) {
    std::size_t off = 0;
    while (off < s.size()) {
      const ssize_t n = socket ? ::send(fd, s.data() + off, s.size() - off, MSG_NOSIGNAL)
                               : ::write(fd, s.data() + off, s.size() - off);
      if (n < 0) {
        if (errno == EINTR) continue;
        return false;
      }
      off += static_cast<std::size_t>(n);
    }
    return true;
  }

  void run() {
    std::string batch;
    for (;;) {
      {
        std::unique_lock<std::mutex> lk(m);
        not_empty.wait(lk, [&] { return !q.empty() || closing; });
        batch.clear();
        if (q.empty() && closing) {
          // Drops after the last written line are still reported.
          if (dropped_unreported) {
            batch = "{\"event\":\"dropped\",\"count\":" + std::to_string(dropped_unreported) + "}\n";
            dropped_unreported = 0;
            lk.unlock();
            write_all(batch);
          }
          return;
        }
        // Take everything queued: one write() per batch keeps up with fast producers.
        while (!q.empty()) {
          if (dropped_unreported) {
            batch += "{\"event\":\"dropped\",\"count\":" + std::to_string(dropped_unreported) + "}\n";
            dropped_unreported = 0;
          }
          batch += q.front().first;
          batch += '\n';
          q.pop_front();
        }
        not_full.notify_all();
      }
      if (!write_all(batch)) {
        std::lock_guard<std::mutex> lk(m);
        broken = true;
        q.clear();
        not_full.notify_all();
        return;
      }
    }
  }
};

BoundedWriter::BoundedWriter(int fd, std::size_t capacity, OnFull policy, bool socket)
    : impl_(std::make_unique<Impl>()) {
  impl_->fd = fd;
  impl_->capacity = std::max<std::size_t>(1, capacity);
  impl_->policy = policy;
  impl_->socket = socket;
  impl_->th = std::thread([this] { impl_->run(); });
}

BoundedWriter::~BoundedWriter() { close(); }

bool BoundedWriter::push(std::string&& line, bool droppable) {
  std::unique_lock<std::mutex> lk(impl_->m);
  if (impl_->broken) return false;
  if (impl_->q.size() >= impl_->capacity) {
    if (impl_->policy == OnFull::Block) {
      impl_->not_full.wait(lk, [&] { return impl_->q.size() < impl_->capacity || impl_->broken; });
      if (impl_->broken) return false;
    } else {
      // Drop the oldest droppable line; if none is queued, drop this one when
      // it is droppable, else keep it (events are rare and never dropped).
      auto it = std::find_if(impl_->q.begin(), impl_->q.end(), [](const auto& e) { return e.second; });
      if (it != impl_->q.end()) {
        impl_->q.erase(it);
        ++impl_->dropped;
        ++impl_->dropped_unreported;
      } else if (droppable) {
        ++impl_->dropped;
        ++impl_->dropped_unreported;
        return true;
      }
    }
  }
  impl_->q.emplace_back(std::move(line), droppable);
  impl_->high = std::max(impl_->high, impl_->q.size());
  impl_->not_empty.notify_one();
  return true;
}

void BoundedWriter::close() {
  {
    std::lock_guard<std::mutex> lk(impl_->m);
    if (!impl_->th.joinable()) return;
    impl_->closing = true;
    impl_->not_empty.notify_all();
  }
  impl_->th.join();
}

std::size_t BoundedWriter::dropped() const {
  std::lock_guard<std::mutex> lk(impl_->m);
  return impl_->dropped;
}
bool BoundedWriter::broken() const {
  std::lock_guard<std::mutex> lk(impl_->m);
  return impl_->broken;
}
std::size_t BoundedWriter::high_water() const {
  std::lock_guard<std::mutex> lk(impl_->m);
  return impl_->high;
}

// ------------------------------------------------------------------ run_stream

namespace {

// Line reader over a file descriptor; a line longer than max_bytes is skipped
// (reported as too long) without ever holding more than max_bytes of it.
class LineReader {
 public:
  LineReader(int fd, std::size_t max_bytes) : fd_(fd), max_(max_bytes), buf_(1 << 16) {}
  /// Next line; false at end of input. `too_long` set when the line was cut.
  bool next(std::string& line, bool& too_long) {
    line.clear();
    too_long = false;
    for (;;) {
      while (pos_ < len_) {
        const char* s = buf_.data() + pos_;
        const char* nl = static_cast<const char*>(std::memchr(s, '\n', len_ - pos_));
        const std::size_t n = nl ? static_cast<std::size_t>(nl - s) : len_ - pos_;
        if (!too_long) {
          if (line.size() + n > max_) {
            too_long = true;
            line.clear();
          } else {
            line.append(s, n);
          }
        }
        pos_ += n + (nl ? 1 : 0);
        if (nl) return true;
      }
      const ssize_t r = ::read(fd_, buf_.data(), buf_.size());
      if (r < 0) {
        if (errno == EINTR) continue;
        throw IoError(std::string("read failed: ") + std::strerror(errno));
      }
      pos_ = 0;
      len_ = static_cast<std::size_t>(r);
      if (r == 0) return !line.empty() || too_long;  // a last line without newline still counts
    }
  }

 private:
  int fd_;
  std::size_t max_;
  std::vector<char> buf_;
  std::size_t pos_ = 0, len_ = 0;
};

struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

double percentile(std::vector<float> v, double q) {
  if (v.empty()) return 0;
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(std::ceil(q * double(v.size()))) - (q > 0 ? 1 : 0));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

}  // namespace

std::string StreamSummary::to_text() const {
  char b[320];
  std::snprintf(b, sizeof b,
                "%zu lines, %zu samples, %zu grasps, %zu bad lines, %zu output lines dropped; latency p50 %.1f us, p99 %.1f us, max %.1f us%s",
                lines, samples, grasps, errors, dropped, p50_us, p99_us, max_us, consumer_gone ? "; consumer went away" : "");
  return b;
}

StreamSummary run_stream(const StreamOptions& opt) {
  // Options and configuration first (usage errors before any I/O).
  if (opt.model.empty()) throw UsageError("--model is required (a .gmb, e.g. from grasp-ml eval --continuous --save-model)");
  const int sources = (!opt.listen.empty()) + (!opt.replay.empty()) + (opt.input != "-" && !opt.input.empty());
  if (sources > 1) throw UsageError("give one input: stdin (default), --input FILE, --listen 127.0.0.1:PORT or --replay grasps.h5");
  if (!opt.reply.empty() && opt.listen.empty()) throw UsageError("--reply applies to --listen only");
  if (!opt.reply.empty() && opt.reply != "socket" && opt.reply != "stdout")
    throw UsageError("--reply must be 'socket' or 'stdout'");
  if (!(opt.rate >= 0) || !std::isfinite(opt.rate)) throw UsageError("--rate must be >= 0 samples per second");
  if (opt.rate > 0 && opt.replay.empty()) throw UsageError("--rate applies to --replay only");
  const json cfg = load_temporal_config(opt.sets);
  const json& scfg = cfg.at("stream");
  const FilterKind kind = parse_filter_kind(opt.filter.empty() ? scfg.value("filter", std::string("exponential")) : opt.filter);
  const FilterParams fp = FilterParams::from_config(cfg.at("filters"), kind);
  const FilterInput input = parse_filter_input(cfg.at("filters").value("input", std::string("label")));
  const long long cap = scfg.value("buffer_lines", 4096LL);
  if (cap < 1) throw UsageError("stream.buffer_lines must be >= 1");
  const std::string on_full = scfg.value("on_full", std::string("drop"));
  if (on_full != "drop" && on_full != "block") throw UsageError("stream.on_full must be 'drop' or 'block'");
  const long long max_line = scfg.value("max_line_bytes", 4194304LL);
  if (max_line < 64) throw UsageError("stream.max_line_bytes must be >= 64");
  std::string host;
  int port = -1;
  if (!opt.listen.empty()) {
    const auto colon = opt.listen.rfind(':');
    if (colon == std::string::npos) throw UsageError("--listen expects 127.0.0.1:PORT, got '" + opt.listen + "'");
    host = opt.listen.substr(0, colon);
    try {
      std::size_t used = 0;
      port = std::stoi(opt.listen.substr(colon + 1), &used);
      if (used != opt.listen.size() - colon - 1) port = -1;
    } catch (const std::exception&) {
      port = -1;
    }
    if (port < 0 || port > 65535) throw UsageError("--listen: bad port in '" + opt.listen + "'");
    if (host == "localhost") host = "127.0.0.1";
    // Loopback only: the stream has no authentication.
    if (host != "127.0.0.1") throw UsageError("--listen: only the loopback address 127.0.0.1 is allowed (got '" + host + "')");
  }

  const learn::ModelBundle model = learn::load_model_bundle(opt.model);
  std::signal(SIGPIPE, SIG_IGN);  // a closed consumer shows up as EPIPE, handled below

  StreamSummary sum;
  std::vector<float> lat;
  lat.reserve(1 << 16);
  Fd listen_fd, conn_fd, in_fd;
  int in = 0, out = 1;
  bool out_socket = false;
  std::string where = opt.input == "-" || opt.input.empty() ? "stdin" : opt.input;
  if (!opt.listen.empty()) {
    listen_fd.fd = ::socket(AF_INET, SOCK_STREAM, 0);
    if (listen_fd.fd < 0) throw IoError(std::string("socket: ") + std::strerror(errno));
    int one = 1;
    ::setsockopt(listen_fd.fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<std::uint16_t>(port));
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::bind(listen_fd.fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0)
      throw IoError("cannot listen on " + opt.listen + ": " + std::strerror(errno));
    if (::listen(listen_fd.fd, 1) < 0) throw IoError("listen: " + std::string(std::strerror(errno)));
    socklen_t alen = sizeof addr;
    ::getsockname(listen_fd.fd, reinterpret_cast<sockaddr*>(&addr), &alen);
    const int bound = ntohs(addr.sin_port);
    std::cerr << "grasp-ml stream: listening on 127.0.0.1:" << bound << std::endl;
    if (opt.on_listening) opt.on_listening(bound);
    for (;;) {
      conn_fd.fd = ::accept(listen_fd.fd, nullptr, nullptr);
      if (conn_fd.fd >= 0) break;
      if (errno != EINTR) throw IoError(std::string("accept: ") + std::strerror(errno));
    }
    int nodelay = 1;
    ::setsockopt(conn_fd.fd, IPPROTO_TCP, TCP_NODELAY, &nodelay, sizeof nodelay);
    in = conn_fd.fd;
    if (opt.reply != "stdout") {
      out = conn_fd.fd;
      out_socket = true;
    }
    where = "tcp 127.0.0.1:" + std::to_string(bound);
  } else if (opt.replay.empty() && where != "stdin") {
    in_fd.fd = ::open(opt.input.c_str(), O_RDONLY | O_CLOEXEC);
    if (in_fd.fd < 0) throw IoError(opt.input + ": cannot open: " + std::strerror(errno));
    in = in_fd.fd;
  }

  BoundedWriter writer(out, static_cast<std::size_t>(cap), on_full == "block" ? OnFull::Block : OnFull::Drop, out_socket);
  bool gone = false;
  StreamProcessor proc(
      model, fp, input, [&](std::string&& line, bool droppable) { gone |= !writer.push(std::move(line), droppable); }, where);

  if (!opt.replay.empty()) {
    data::GraspFileReader r(opt.replay);
    model.check_hand(r.hand(), opt.replay);
    const auto& hand = model.hand;
    // Map the file's sensors/joints to the model's order by name.
    std::vector<std::size_t> smap, jmap;
    for (const auto& s : hand.sensors) smap.push_back(*r.hand().sensor_index(s.name));
    for (const auto& jt : hand.joints) jmap.push_back(*r.hand().joint_index(jt.name));
    std::vector<const float*> frames(hand.sensors.size());
    std::vector<float> jbuf(hand.joints.size());
    const auto t0 = Clock::now();
    std::size_t n = 0;
    for (std::size_t i = 0; i < r.sequence_count() && !gone; ++i) {
      const data::GraspSequence g = r.read_sequence(i);
      proc.begin(g.id);
      const std::size_t J = r.hand().joints.size();
      for (std::size_t t = 0; t < g.length() && !gone; ++t) {
        if (opt.rate > 0) std::this_thread::sleep_until(t0 + std::chrono::duration<double>(double(n) / opt.rate));
        for (std::size_t s = 0; s < smap.size(); ++s)
          frames[s] = g.tactile[smap[s]].data() + t * static_cast<std::size_t>(hand.sensors[s].taxel_count());
        for (std::size_t q = 0; q < jmap.size(); ++q) jbuf[q] = g.joints[t * J + jmap[q]];
        proc.sample(g.time[t], frames, jbuf.data());
        lat.push_back(static_cast<float>(proc.last_timing().total));
        ++n;
      }
      proc.end("end of recorded sequence", static_cast<int>(g.label));
    }
  } else {
    LineReader reader(in, static_cast<std::size_t>(max_line));
    std::string line;
    bool too_long = false;
    std::size_t line_no = 0;
    while (!gone && reader.next(line, too_long)) {
      ++line_no;
      ++sum.lines;
      if (too_long) {
        ++sum.errors;
        std::cerr << "grasp-ml stream: " << where << ":" << line_no << ": line longer than stream.max_line_bytes ("
                  << max_line << "); skipped" << std::endl;
        continue;
      }
      const std::size_t before = proc.samples();
      try {
        proc.process_line(line, line_no);
      } catch (const DataError& e) {
        ++sum.errors;
        std::cerr << "grasp-ml stream: " << e.what() << std::endl;
        continue;
      }
      if (proc.samples() != before) lat.push_back(static_cast<float>(proc.last_timing().total));
    }
  }
  if (!gone) proc.finish();
  writer.close();
  sum.samples = proc.samples();
  sum.grasps = proc.grasps();
  sum.dropped = writer.dropped();
  sum.consumer_gone = gone || writer.broken();
  sum.p50_us = percentile(lat, 0.5);
  sum.p99_us = percentile(lat, 0.99);
  sum.max_us = lat.empty() ? 0 : *std::max_element(lat.begin(), lat.end());
  return sum;
}

}  // namespace graspml::temporal
