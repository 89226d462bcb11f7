// Benchmark for issue 2: write and read 20,000 sequences x 50 samples for the
// Schunk Dextrous Hand (6 sensors, 7 joints) through grasps.h5.
//   build/bench/bench_store [--sequences N] [--samples T] [--dir DIR]
// Tactile images are synthetic contact blobs (mostly zeros, like real grasps),
// so compression behaves as on recorded data.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>

#include "graspml/data/grasp_store.hpp"
#include "graspml/util/rng.hpp"

using namespace graspml;
using namespace graspml::data;

static GraspSequence synth(const HandSpec& h, std::size_t i, std::size_t T, util::Rng& rng) {
  GraspSequence g = GraspSequence::for_hand(h);
  g.id = "g" + std::to_string(i);
  g.object = "cylinder";
  g.object_class = "cylinder";
  g.strategy = "side";
  g.label = (i % 2) ? Label::Stable : Label::Unstable;
  for (std::size_t t = 0; t < T; ++t) {
    g.time.push_back(0.01 * static_cast<double>(t));
    const double press = static_cast<double>(t) / static_cast<double>(T);
    for (std::size_t s = 0; s < h.sensors.size(); ++s) {
      const auto& sp = h.sensors[s];
      const double cr = rng.uniform(0, sp.rows), cc = rng.uniform(0, sp.cols);
      for (int r = 0; r < sp.rows; ++r)
        for (int c = 0; c < sp.cols; ++c) {
          double d2 = (r - cr) * (r - cr) + (c - cc) * (c - cc);
          double v = d2 < 6 ? press * 3000.0 * (1 - d2 / 6) : 0.0;
          g.tactile[s].push_back(static_cast<float>(std::floor(v)));
        }
    }
    for (std::size_t j = 0; j < h.joints.size(); ++j) g.joints.push_back(static_cast<float>(rng.uniform(-1, 1)));
  }
  return g;
}

int main(int argc, char** argv) {
  std::size_t n = 20000, T = 50;
  std::string dir = std::filesystem::temp_directory_path().string();
  bool keep = false;  // --keep 1: leave the file, e.g. to time `grasp-ml info` and its HDF5 preflight on it
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--keep")) keep = std::strcmp(argv[i + 1], "0") != 0;
    if (!std::strcmp(argv[i], "--sequences")) n = std::stoul(argv[i + 1]);
    if (!std::strcmp(argv[i], "--samples")) T = std::stoul(argv[i + 1]);
    if (!std::strcmp(argv[i], "--dir")) dir = argv[i + 1];
  }
  HandSpec hand = HandSpec::load("sdh");
  std::string path = dir + "/bench_store_sdh.h5";
  util::Rng rng(1);
  std::vector<GraspSequence> seqs;
  seqs.reserve(1000);
  for (std::size_t i = 0; i < 1000; ++i) seqs.push_back(synth(hand, i, T, rng));

  auto t0 = std::chrono::steady_clock::now();
  {
    GraspFileWriter w(path, hand, Provenance::now("bench_store"));
    for (std::size_t i = 0; i < n; ++i) {
      GraspSequence& g = seqs[i % seqs.size()];
      g.id = "g" + std::to_string(i);
      w.append(g);
    }
    w.commit();
  }
  auto t1 = std::chrono::steady_clock::now();
  std::size_t samples = 0;
  double checksum = 0;
  {
    GraspFileReader r(path);
    for (std::size_t i = 0; i < r.sequence_count(); i += 500) {
      auto block = r.read_sequences(i, std::min<std::size_t>(500, r.sequence_count() - i));
      for (auto& g : block) {
        samples += g.length();
        checksum += g.tactile[0].back();
        benchmark::DoNotOptimize(g);
      }
    }
  }
  auto t2 = std::chrono::steady_clock::now();
  const double w = std::chrono::duration<double>(t1 - t0).count(), r = std::chrono::duration<double>(t2 - t1).count();
  const double raw_mb = static_cast<double>(samples) * (hand.taxel_count() + hand.joints.size()) * 4 / 1e6;
  std::printf("sequences %zu x %zu samples, SDH (%d taxels, %zu joints): raw %.0f MB, file %.0f MB\n", n, T,
              hand.taxel_count(), hand.joints.size(), raw_mb,
              static_cast<double>(std::filesystem::file_size(path)) / 1e6);
  std::printf("write %.2f s (%.0f seq/s, %.0f MB/s raw)\nread  %.2f s (%.0f seq/s, %.0f MB/s raw)  [checksum %.0f]\n",
              w, n / w, raw_mb / w, r, n / r, raw_mb / r, checksum);
  if (keep)
    std::printf("kept %s\n", path.c_str());
  else
    std::filesystem::remove(path);
  return 0;
}
