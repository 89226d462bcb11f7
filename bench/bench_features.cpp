// Feature extraction speed: 18,000 SDH sequences, last sample (issue 4 goal:
// all seven representations in under 2 s on 2 cores).
//   build-*/bench/bench_features
// "Time" is wall-clock, "CPU" is the CPU time of all threads of the process.
#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>

#include "graspml/data/grasp_store.hpp"
#include "graspml/features/extract_file.hpp"
#include "graspml/features/spec.hpp"
#include "graspml/util/rng.hpp"

using namespace graspml;

namespace {
constexpr int kSequences = 18000;

const data::HandSpec& sdh() {
  static const data::HandSpec h = data::HandSpec::load("sdh");
  return h;
}

/// One-sample sequences (x_T only) with sparse contact like real grasps.
const std::vector<data::GraspSequence>& sequences() {
  static const std::vector<data::GraspSequence> seqs = [] {
    std::vector<data::GraspSequence> v;
    util::Rng rng(42);
    const auto& h = sdh();
    for (int i = 0; i < kSequences; ++i) {
      auto q = data::GraspSequence::for_hand(h);
      q.id = "g" + std::to_string(i);
      q.label = i % 2 ? data::Label::Stable : data::Label::Unstable;
      std::vector<std::vector<float>> frames;
      for (const auto& s : h.sensors) {
        std::vector<float> f(static_cast<std::size_t>(s.taxel_count()), 0.0f);
        for (auto& x : f)
          if (rng.uniform() < 0.3) x = static_cast<float>(std::floor(rng.uniform(0, s.full_scale)));
        frames.push_back(std::move(f));
      }
      std::vector<std::span<const float>> spans(frames.begin(), frames.end());
      std::vector<float> j(h.joints.size(), 0.5f);
      q.push_sample(1.0, spans, j);
      v.push_back(std::move(q));
    }
    return v;
  }();
  return seqs;
}

features::ExtractSpec spec_for(std::vector<std::string> reps) {
  features::ExtractSpec s = features::ExtractSpec::from_json(features::ExtractSpec::default_json());
  s.representations = std::move(reps);
  return s;
}

void run(benchmark::State& st, std::vector<std::string> reps) {
  const auto& seqs = sequences();
  const auto spec = spec_for(reps);
  const int threads = static_cast<int>(st.range(0));
  for (auto _ : st) {
    auto t = features::extract_features(sdh(), seqs, spec, threads);
    benchmark::DoNotOptimize(t.X.data());
    st.counters["features"] = static_cast<double>(t.cols());
  }
  st.counters["seq/s"] = benchmark::Counter(static_cast<double>(kSequences) * st.iterations(), benchmark::Counter::kIsRate);
}

void BM_Raw(benchmark::State& s) { run(s, {"raw"}); }
void BM_Pca(benchmark::State& s) { run(s, {"pca"}); }
void BM_Moments(benchmark::State& s) { run(s, {"moments"}); }
void BM_Histogram(benchmark::State& s) { run(s, {"histogram"}); }
void BM_Partition(benchmark::State& s) { run(s, {"partition"}); }
void BM_Lbp(benchmark::State& s) { run(s, {"lbp"}); }
void BM_RowCol(benchmark::State& s) { run(s, {"rowcol"}); }
void BM_AllSeven(benchmark::State& s) { run(s, {"raw", "pca", "moments", "histogram", "partition", "lbp", "rowcol"}); }

/// The same through grasps.h5 (read x_T of each sequence + extract), as `grasp-ml extract` runs.
void BM_AllSevenFromFile(benchmark::State& st) {
  const std::string path = (std::filesystem::temp_directory_path() / "graspml_bench_features.h5").string();
  data::Dataset ds;
  ds.hand = sdh();
  ds.sequences = sequences();
  data::write_dataset(path, ds);
  const auto spec = spec_for({"raw", "pca", "moments", "histogram", "partition", "lbp", "rowcol"});
  features::ExtractFileOptions opt;
  opt.threads = static_cast<int>(st.range(0));
  opt.progress = false;
  for (auto _ : st) {
    auto t = features::extract_file(path, spec, opt);
    benchmark::DoNotOptimize(t.X.data());
  }
  std::filesystem::remove(path);
}
}  // namespace

BENCHMARK(BM_Raw)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK(BM_Pca)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK(BM_Moments)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK(BM_Histogram)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK(BM_Partition)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK(BM_Lbp)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK(BM_RowCol)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK(BM_AllSeven)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK(BM_AllSevenFromFile)->Arg(2)->Unit(benchmark::kMillisecond)->Iterations(2)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK_MAIN();
