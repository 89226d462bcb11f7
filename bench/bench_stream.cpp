// Per-sample latency and throughput of grasp-ml stream (docs/stream.md):
// parse one JSON line + moments features + SVM (Platt probability and label)
// + exponential filter, for the SDH hand (configs/hands/sdh.json: six pads,
// 486 taxels, 7 joints). The model is trained per thesis 4.3 on synthetic SDH
// grasps (first sample unstable, last by outcome) with configs/classifiers.json's SVM.
//
//   bench_stream --benchmark_filter=Throughput   samples/s back to back on one core
//   bench_stream --benchmark_filter=Paced1kHz    p50 / p99 latency when fed at 1 kHz
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

#include "graspml/temporal/continuous.hpp"
#include "graspml/temporal/stream.hpp"
#include "graspml/util/rng.hpp"

using namespace graspml;
using nlohmann::json;

namespace {

// An SDH grasp: contact after a quarter of the grasp, pressure blob ramping to
// a plateau (high: stable, low: unstable), noisy 12-bit taxels, closing joints.
data::GraspSequence sdh_grasp(const data::HandSpec& hand, int i, bool stable, int T, util::Rng& rng) {
  data::GraspSequence g = data::GraspSequence::for_hand(hand);
  g.id = "g" + std::to_string(i);
  g.label = stable ? data::Label::Stable : data::Label::Unstable;
  const int contact = T / 4, plateau = T / 2;
  const double top = stable ? 2500 : 700;
  std::vector<std::vector<float>> frames(hand.sensors.size());
  std::vector<float> joints(hand.joints.size());
  for (int t = 0; t < T; ++t) {
    const double p = t >= plateau ? top : t >= contact ? top * (t - contact + 1) / double(plateau - contact + 1) : 0.0;
    std::vector<std::span<const float>> spans;
    for (std::size_t s = 0; s < hand.sensors.size(); ++s) {
      const auto& sp = hand.sensors[s];
      frames[s].assign(static_cast<std::size_t>(sp.taxel_count()), 0.0f);
      const int r0 = static_cast<int>(rng.below(4)), c0 = static_cast<int>(rng.below(2));
      if (p > 0)
        for (int r = r0; r < std::min(sp.rows, r0 + 8); ++r)
          for (int c = c0; c < std::min(sp.cols, c0 + 4); ++c)
            frames[s][r * sp.cols + c] = static_cast<float>(std::clamp(std::round(p + 60 * rng.normal()), 0.0, 4095.0));
      spans.emplace_back(frames[s]);
    }
    for (std::size_t j = 0; j < joints.size(); ++j)
      joints[j] = static_cast<float>(0.2 * j + 0.8 * std::min(1.0, double(t) / plateau) + 0.01 * rng.normal());
    g.push_sample(0.001 * t, spans, joints);
  }
  return g;
}

struct Setup {
  data::HandSpec hand = data::HandSpec::load("sdh");
  learn::ModelBundle bundle;
  std::vector<std::string> lines;  // one 1000-sample grasp as JSON Lines (integers, as DSACON32 gives)
  Setup() {
    util::Rng rng(11);
    std::vector<data::GraspSequence> seqs;
    for (int i = 0; i < 200; ++i) seqs.push_back(sdh_grasp(hand, i, i % 2 == 0, 60, rng));
    json spec = features::ExtractSpec::default_json();
    spec["representations"] = {"moments"};
    spec["joints"] = true;
    const auto F = temporal::all_sample_features(hand, seqs, spec, 1);
    std::vector<std::size_t> all(seqs.size());
    for (std::size_t i = 0; i < all.size(); ++i) all[i] = i;
    temporal::ModelChoice m;
    m.params = learn::load_classifier_config()["svm"];
    bundle.hand = hand;
    bundle.extraction = F.spec;
    bundle.feature_names = F.names;
    bundle.model = temporal::fit_continuous(F, seqs, all, m);
    const auto g = sdh_grasp(hand, 999, true, 1000, rng);
    for (std::size_t t = 0; t < g.length(); ++t) {
      json tac = json::object();
      for (std::size_t s = 0; s < hand.sensors.size(); ++s) {
        const std::size_t n = static_cast<std::size_t>(hand.sensors[s].taxel_count());
        std::vector<int> v(n);
        for (std::size_t k = 0; k < n; ++k) v[k] = static_cast<int>(g.tactile[s][t * n + k]);
        tac[hand.sensors[s].name] = v;
      }
      std::vector<double> jv(g.joints.begin() + t * hand.joints.size(), g.joints.begin() + (t + 1) * hand.joints.size());
      lines.push_back(json({{"sequence", "live"}, {"time", g.time[t]}, {"tactile", tac}, {"joints", jv}}).dump());
    }
  }
};

const Setup& setup() {
  static Setup s;
  return s;
}

temporal::FilterParams exp_filter() {
  temporal::FilterParams p;
  p.kind = temporal::FilterKind::Exponential;
  return p;  // alpha 0.056, thr 0.61 (Table 4.13)
}

double pct(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(std::ceil(q * v.size())) - 1)];
}

void BM_StreamThroughput(benchmark::State& st) {
  const auto& s = setup();
  std::size_t bytes = 0;
  temporal::StreamProcessor p(s.bundle, exp_filter(), temporal::FilterInput::Label,
                              [&](std::string&& l, bool) { bytes += l.size(); });
  std::size_t n = 0, line_no = 0;
  double parse = 0, feat = 0, clf = 0, filt = 0;
  for (auto _ : st) {
    p.process_line(s.lines[n], ++line_no);
    const auto& t = p.last_timing();
    parse += t.parse;
    feat += t.features;
    clf += t.classify;
    filt += t.filter;
    if (++n == s.lines.size()) {
      n = 0;
      p.end("bench");
    }
  }
  const double k = static_cast<double>(st.iterations());
  st.SetItemsProcessed(st.iterations());
  st.counters["parse_us"] = parse / k;
  st.counters["features_us"] = feat / k;
  st.counters["classify_us"] = clf / k;
  st.counters["filter_emit_us"] = filt / k;
  st.counters["line_bytes"] = static_cast<double>(s.lines[500].size());
  benchmark::DoNotOptimize(bytes);
}
BENCHMARK(BM_StreamThroughput)->Unit(benchmark::kMicrosecond)->MinTime(3.0);

void BM_Paced1kHz(benchmark::State& st) {
  const auto& s = setup();
  std::vector<double> lat;
  for (auto _ : st) {
    temporal::StreamProcessor p(s.bundle, exp_filter(), temporal::FilterInput::Label, [](std::string&&, bool) {});
    const auto t0 = std::chrono::steady_clock::now();
    for (int rep = 0; rep < 5; ++rep) {
      for (std::size_t i = 0; i < s.lines.size(); ++i) {
        std::this_thread::sleep_until(t0 + std::chrono::microseconds(1000 * (rep * s.lines.size() + i)));
        p.process_line(s.lines[i], i + 1);
        lat.push_back(p.last_timing().total);
      }
      p.end("repeat");  // the next repetition is a new grasp (time restarts)
    }
  }
  st.counters["samples"] = static_cast<double>(lat.size());
  st.counters["p50_us"] = pct(lat, 0.5);
  st.counters["p99_us"] = pct(lat, 0.99);
  st.counters["max_us"] = *std::max_element(lat.begin(), lat.end());
}
BENCHMARK(BM_Paced1kHz)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
