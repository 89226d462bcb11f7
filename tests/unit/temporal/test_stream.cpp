// The stream protocol (processor and bounded writer) without a network:
// samples, grasp boundaries, malformed lines, end of input, buffering policy.
#include <gtest/gtest.h>
#include <unistd.h>

#include <csignal>
#include <thread>

#include "graspml/temporal/continuous.hpp"
#include "graspml/temporal/stream.hpp"
#include "graspml/util/error.hpp"
#include "synthetic.hpp"

using namespace graspml;
using namespace graspml::temporal;
using nlohmann::json;

namespace {

struct Fixture {
  data::HandSpec hand = test::tiny_hand();
  std::vector<data::GraspSequence> seqs = test::synthetic_grasps(hand, 20, 5);
  learn::ModelBundle bundle;
  SampleFeatures F;
  Fixture() {
    json spec = features::ExtractSpec::default_json();
    spec["representations"] = {"moments"};
    F = all_sample_features(hand, seqs, spec, 1);
    std::vector<std::size_t> all;
    for (std::size_t i = 0; i < seqs.size(); ++i) all.push_back(i);
    ModelChoice m;
    m.params = learn::load_classifier_config()["svm"];
    bundle.hand = hand;
    bundle.extraction = F.spec;
    bundle.feature_names = F.names;
    bundle.model = fit_continuous(F, seqs, all, m);
  }
  // The JSON line of sample t of sequence i (as ingest's JSON Lines).
  std::string line(std::size_t i, std::size_t t, const std::string& seq = "") const {
    const auto& g = seqs[i];
    json j = {{"time", g.time[t]},
              {"tactile", {{"pad", std::vector<float>(g.tactile[0].begin() + 4 * t, g.tactile[0].begin() + 4 * t + 4)}}},
              {"joints", {g.joints[t]}}};
    if (!seq.empty()) j["sequence"] = seq;
    return j.dump();
  }
};

const Fixture& fx() {
  static Fixture f;
  return f;
}

FilterParams mean5() {
  FilterParams p;
  p.kind = FilterKind::Mean;
  p.window = 5;
  p.threshold = 0.61;
  return p;
}

}  // namespace

TEST(Stream, SamplesGiveOneLineEachWithFilteredValueAndDecision) {
  const auto& f = fx();
  std::vector<json> out;
  StreamProcessor p(f.bundle, mean5(), FilterInput::Label, [&](std::string&& l, bool) { out.push_back(json::parse(l)); });
  std::size_t n = 0;
  p.process_line(R"({"event":"grasp_begin","sequence":"g0"})", ++n);
  const auto& g = f.seqs[0];  // stable
  for (std::size_t t = 0; t < g.length(); ++t) p.process_line(f.line(0, t), ++n);
  p.process_line(R"({"event":"grasp_end","sequence":"g0","label":"stable"})", ++n);
  ASSERT_EQ(out.size(), g.length() + 2);
  EXPECT_EQ(out.front()["event"], "grasp_begin");
  EXPECT_EQ(out.back()["event"], "grasp_end");
  // Filtered values are the filter of the per-sample labels; the decision is latched.
  std::vector<double> labels;
  for (std::size_t t = 0; t < g.length(); ++t) labels.push_back(out[1 + t]["label"].get<double>());
  const auto y = filter_sequence(labels, mean5());
  const Decision d = decide(labels, mean5());
  ASSERT_EQ(d.label, 1);
  for (std::size_t t = 0; t < g.length(); ++t) {
    const auto& o = out[1 + t];
    EXPECT_EQ(o["sequence"], "g0");
    EXPECT_EQ(o["t"], t);
    EXPECT_NEAR(o["filtered"].get<double>(), y[t], 1e-8);
    EXPECT_EQ(o["decision"], std::int64_t(t) >= d.time ? "stable" : "undecided") << t;
    EXPECT_GE(o["latency_us"].get<double>(), 0.0);
    const double pr = o["probability"].get<double>();
    EXPECT_NEAR(pr, f.bundle.model->probability(f.F.X.row(f.F.offset[0] + t).data()), 1e-8);
  }
  EXPECT_EQ(out.back()["decision"], "stable");
  EXPECT_EQ(out.back()["decided_at"], d.time);
  EXPECT_EQ(out.back()["label"], "stable");
  EXPECT_EQ(out.back()["samples"], g.length());
}

TEST(Stream, MalformedLinesThrowWithLineNumberAndLeaveStateUnchanged) {
  const auto& f = fx();
  std::vector<json> out;
  StreamProcessor p(f.bundle, mean5(), FilterInput::Label, [&](std::string&& l, bool) { out.push_back(json::parse(l)); });
  p.process_line(f.line(0, 0, "a"), 1);
  auto expect_bad = [&](const std::string& line, std::size_t no, const std::string& what) {
    try {
      p.process_line(line, no);
      ADD_FAILURE() << "accepted: " << line;
    } catch (const DataError& e) {
      EXPECT_EQ(e.where(), "stdin:" + std::to_string(no));
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  expect_bad("{not json", 2, "not valid JSON");
  expect_bad("[1,2]", 3, "expected a JSON object");
  expect_bad(R"({"time":0.5,"tactile":{"pad":[1,2,3]},"joints":[1]})", 4, "3 taxel values, expected 4");
  expect_bad(R"({"time":0.5,"tactile":{"pad":[1,2,3,4],"palm":[1]},"joints":[1]})", 5, "unknown sensor 'palm'");
  expect_bad(R"({"time":0.5,"tactile":{"pad":[1,2,3,"x"]},"joints":[1]})", 6, "not a number");
  expect_bad(R"({"time":0.5,"tactile":{"pad":[1,2,3,4]}})", 7, "no 'joints'");
  expect_bad(R"({"time":-1,"tactile":{"pad":[1,2,3,4]},"joints":[1]})", 8, "goes backwards");
  expect_bad(R"({"tactile":{"pad":[1,2,3,4]},"joints":[1]})", 9, "no 'time'");
  expect_bad(R"({"event":"explode"})", 10, "unknown event");
  expect_bad(R"({"event":"grasp_end","sequence":"zzz"})", 11, "open grasp is 'a'");
  expect_bad(R"({"event":"grasp_end","label":"maybe"})", 12, "unknown label");
  p.process_line("   ", 13);  // blank: ignored
  p.process_line(f.line(0, 1, "a"), 14);
  ASSERT_EQ(out.size(), 3u);  // begin + two samples: bad lines emitted nothing
  EXPECT_EQ(out[2]["t"], 1);  // the bad lines did not advance the grasp
  p.process_line(R"({"event":"grasp_end"})", 15);
  expect_bad(R"({"event":"grasp_end"})", 16, "without an open grasp");
}

TEST(Stream, GraspBoundariesResetTheFilter) {
  const auto& f = fx();
  std::vector<json> out;
  FilterParams e;
  e.kind = FilterKind::Exponential;
  e.alpha = 0.5;
  e.threshold = 0.61;
  StreamProcessor p(f.bundle, e, FilterInput::Label, [&](std::string&& l, bool) { out.push_back(json::parse(l)); });
  const auto& g = f.seqs[0];
  const std::size_t T = g.length();
  for (std::size_t t = 0; t < T; ++t) p.process_line(f.line(0, t, "one"), t + 1);
  // A sample naming another sequence ends "one" and begins "two" (contiguous rows, as ingest).
  p.process_line(f.line(0, 0, "two"), T + 1);
  p.process_line(R"({"event":"grasp_begin","sequence":"three"})", T + 2);  // ends "two"
  p.process_line(f.line(0, 0), T + 3);  // belongs to "three"
  p.finish();                            // end of input ends "three"
  std::vector<json> ends, begins;
  for (const auto& o : out) {
    if (o.value("event", "") == "grasp_end") ends.push_back(o);
    if (o.value("event", "") == "grasp_begin") begins.push_back(o);
  }
  ASSERT_EQ(begins.size(), 3u);
  ASSERT_EQ(ends.size(), 3u);
  EXPECT_EQ(ends[0]["sequence"], "one");
  EXPECT_EQ(ends[0]["samples"], T);
  EXPECT_EQ(ends[0]["reason"], "next grasp begins");
  EXPECT_EQ(ends[1]["sequence"], "two");
  EXPECT_EQ(ends[2]["sequence"], "three");
  EXPECT_EQ(ends[2]["reason"], "end of input");
  EXPECT_EQ(ends[2]["decision"], "unstable");
  // The first sample after each begin restarts at t = 0 with y = alpha * x (y(0) = 0).
  for (const auto& o : out)
    if (o.contains("t") && o["t"] == 0) { EXPECT_DOUBLE_EQ(o["filtered"].get<double>(), 0.5 * o["label"].get<double>()); }
  EXPECT_EQ(p.grasps(), 3u);
  EXPECT_FALSE(p.open());
}

TEST(Stream, ReplaySamplesMatchParsedLines) {
  const auto& f = fx();
  std::vector<json> a, b;
  StreamProcessor pa(f.bundle, mean5(), FilterInput::Label, [&](std::string&& l, bool) { a.push_back(json::parse(l)); });
  StreamProcessor pb(f.bundle, mean5(), FilterInput::Label, [&](std::string&& l, bool) { b.push_back(json::parse(l)); });
  const auto& g = f.seqs[3];
  pa.begin(g.id);
  pb.begin(g.id);
  for (std::size_t t = 0; t < g.length(); ++t) {
    pa.process_line(f.line(3, t), t + 1);
    const float* frame = g.tactile[0].data() + 4 * t;
    pb.sample(g.time[t], {frame}, g.joints.data() + t);
  }
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 1; k < a.size(); ++k) {
    EXPECT_EQ(a[k]["probability"], b[k]["probability"]);
    EXPECT_EQ(a[k]["filtered"], b[k]["filtered"]);
  }
}

namespace {
std::string drain(int fd) {
  std::string s;
  char buf[65536];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n <= 0) break;
    s.append(buf, static_cast<std::size_t>(n));
  }
  return s;
}
}  // namespace

TEST(Stream, DropPolicyBoundsTheQueueForASlowConsumer) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const std::string big(8000, 'x');  // a pipe holds ~64 KB: the writer blocks after a few lines
  std::size_t pushed_undroppable = 0;
  {
    BoundedWriter w(fds[1], 4, OnFull::Drop, false);
    for (int i = 0; i < 200; ++i) {
      const bool droppable = i % 50 != 0;
      if (!droppable) ++pushed_undroppable;
      ASSERT_TRUE(w.push("{\"i\":" + std::to_string(i) + ",\"pad\":\"" + big + "\"}", droppable));
    }
    EXPECT_LE(w.high_water(), 4u + pushed_undroppable);
    // The consumer starts only now.
    std::string got;
    std::thread consume([&] { got = drain(fds[0]); });
    w.close();
    const std::size_t dropped = w.dropped();
    ::close(fds[1]);
    consume.join();
    EXPECT_GT(dropped, 100u);
    std::size_t lines = 0, events = 0, undroppable_seen = 0;
    std::size_t reported = 0;
    std::size_t pos = 0;
    while (pos < got.size()) {
      const auto nl = got.find('\n', pos);
      const json j = json::parse(got.substr(pos, nl - pos));
      pos = nl + 1;
      if (j.contains("event")) {
        ++events;
        reported += j["count"].get<std::size_t>();
      } else {
        ++lines;
        if (j["i"].get<int>() % 50 == 0) ++undroppable_seen;
      }
    }
    EXPECT_EQ(lines + dropped, 200u);
    EXPECT_EQ(reported, dropped);  // every drop is reported in a "dropped" line
    EXPECT_GT(events, 0u);
    EXPECT_EQ(undroppable_seen, pushed_undroppable);  // events / decisions are never dropped
  }
  ::close(fds[0]);
}

TEST(Stream, BlockPolicyDeliversEverythingInOrder) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  std::string got;
  std::thread consume([&] { got = drain(fds[0]); });
  {
    BoundedWriter w(fds[1], 2, OnFull::Block, false);
    for (int i = 0; i < 500; ++i) ASSERT_TRUE(w.push(std::to_string(i) + std::string(500, ' '), true));
    w.close();
    EXPECT_EQ(w.dropped(), 0u);
    EXPECT_LE(w.high_water(), 2u);
  }
  ::close(fds[1]);
  consume.join();
  std::size_t pos = 0;
  for (int i = 0; i < 500; ++i) {
    const auto nl = got.find('\n', pos);
    ASSERT_NE(nl, std::string::npos);
    EXPECT_EQ(std::stoi(got.substr(pos, nl - pos)), i);
    pos = nl + 1;
  }
  EXPECT_EQ(pos, got.size());
  ::close(fds[0]);
}

TEST(Stream, ConsumerGoneIsReportedNotFatal) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  ::close(fds[0]);
  std::signal(SIGPIPE, SIG_IGN);
  BoundedWriter w(fds[1], 4, OnFull::Block, false);
  bool ok = true;
  for (int i = 0; i < 100 && ok; ++i) {
    ok = w.push("line", true);
    if (ok) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  w.close();
  EXPECT_TRUE(w.broken());
  ::close(fds[1]);
}

TEST(Stream, AcceptsTheRecorderBridgeProtocol) {
  // docs/bridge-protocol.md: "type" begin / sample / end / discard, "id", "t".
  const auto& f = fx();
  std::vector<json> out;
  StreamProcessor p(f.bundle, mean5(), FilterInput::Label, [&](std::string&& l, bool) { out.push_back(json::parse(l)); });
  std::size_t n = 0;
  p.process_line(R"({"type":"begin","id":"b1","object":"cup","pose":null})", ++n);
  for (std::size_t t = 0; t < 3; ++t) {
    json j = json::parse(f.line(0, t));
    j["type"] = "sample";
    j["t"] = j["time"];
    j.erase("time");
    p.process_line(j.dump(), ++n);
  }
  p.process_line(R"({"type":"end","label":null})", ++n);
  p.process_line(R"({"type":"begin"})", ++n);
  p.process_line(f.line(0, 0), ++n);
  p.process_line(R"({"type":"discard"})", ++n);
  ASSERT_EQ(out.size(), 1u + 3u + 1u + 1u + 1u + 1u);
  EXPECT_EQ(out[0]["sequence"], "b1");
  EXPECT_EQ(out[3]["t"], 2);
  EXPECT_EQ(out[4]["event"], "grasp_end");
  EXPECT_FALSE(out[4].contains("label"));  // null label: unknown outcome
  EXPECT_EQ(out[7]["reason"], "discard");
  EXPECT_THROW(p.process_line(R"({"type":"discard"})", ++n), DataError);
}
