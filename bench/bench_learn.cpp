// Side-by-side benchmark of the four classifiers (thesis 4.2, Table 4.2):
// ten-fold cross-validation time and accuracy, and single-sample prediction
// latency, on data and folds written by scripts/bench/learn_vs_sklearn.py
// (which runs scikit-learn on the same files). Not a Google Benchmark: the
// quantities are whole CV runs, printed as one JSON object on stdout.
//
//   bench_learn DATA.bin [--threads N] [--classifiers svm,adaboost,knn,gmm] [--latency-only]
//               [--svm-solver own|libsvm]
//
// --svm-solver sets svm.solver (default: configs/classifiers.json's), so the
// own SMO solver and libsvm's svm_train can be timed on the same binary.
// --latency-only skips the cross-validation (cv fields 0): one fit on all
// samples and the latency of its predictions.
//
// DATA.bin: int64 n, int64 d, float32 X[n*d] (row-major), int8 y[n], int32 fold[n].
#include <chrono>
#include <ctime>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "graspml/learn/cross_validation.hpp"
#include "graspml/learn/gmm.hpp"
#include "graspml/learn/model_bundle.hpp"
#include "graspml/learn/svm.hpp"

using namespace graspml;
using Clock = std::chrono::steady_clock;

namespace {
// CPU time of this thread: on a shared machine the wall time of a short call
// includes waiting for the CPU; both are reported.
double cpu_seconds(clockid_t clock) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
double thread_cpu_seconds() { return cpu_seconds(CLOCK_THREAD_CPUTIME_ID); }
// All threads of the process: the CPU cost of a cross-validation run.
double process_cpu_seconds() { return cpu_seconds(CLOCK_PROCESS_CPUTIME_ID); }
}  // namespace

// XOR of every word: a reduction the compiler may reorder and vectorise
// freely, so its time is that of reading the memory (the floor of any exact
// SVM evaluation that must read every support vector).
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
__attribute__((target_clones("avx512f", "avx2", "default")))
#endif
std::uint32_t xor_all(const std::uint32_t* w, std::size_t n) {
  std::uint32_t x = 0;
  for (std::size_t i = 0; i < n; ++i) x ^= w[i];
  return x;
}

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: bench_learn DATA.bin [--threads N] [--classifiers a,b] [--latency-only] [--svm-solver own|libsvm]\n";
    return 2;
  }
  int threads = 1;
  bool latency_only = false;
  std::string svm_solver;
  std::vector<std::string> types = {"svm", "adaboost", "knn", "gmm"};
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--latency-only") latency_only = true;
    if (i + 1 >= argc) continue;
    if (a == "--threads") threads = std::stoi(argv[++i]);
    if (a == "--svm-solver") svm_solver = argv[++i];
    if (a == "--classifiers") {
      types.clear();
      std::string s = argv[++i], item;
      for (char c : s + ",") {
        if (c == ',') {
          if (!item.empty()) types.push_back(item);
          item.clear();
        } else {
          item += c;
        }
      }
    }
  }
  std::ifstream f(argv[1], std::ios::binary);
  std::int64_t n = 0, d = 0;
  f.read(reinterpret_cast<char*>(&n), 8);
  f.read(reinterpret_cast<char*>(&d), 8);
  learn::Matrix X(n, d);
  f.read(reinterpret_cast<char*>(X.data()), static_cast<std::streamsize>(sizeof(float) * n * d));
  std::vector<std::int8_t> y8(n);
  std::vector<std::int32_t> fold32(n);
  f.read(reinterpret_cast<char*>(y8.data()), n);
  f.read(reinterpret_cast<char*>(fold32.data()), 4 * n);
  if (!f) {
    std::cerr << "bench_learn: cannot read " << argv[1] << "\n";
    return 1;
  }
  std::vector<int> y(y8.begin(), y8.end()), fold(fold32.begin(), fold32.end());
  std::vector<std::string> names;
  for (std::int64_t j = 0; j < d; ++j) names.push_back("f/" + std::to_string(j));
  const nlohmann::json spec = {{"normalise", {{"default", "standardize"}}}};

  nlohmann::json out = {{"samples", n}, {"dims", d}, {"threads", threads}, {"results", nlohmann::json::array()}};
  for (const auto& type : types) {
    nlohmann::json params = nlohmann::json::object();
    if (type == "svm" && !svm_solver.empty()) params["solver"] = svm_solver;
    auto make = [&] { return std::unique_ptr<learn::Classifier>(new learn::Pipeline(names, spec, type, params)); };
    learn::FitOptions fo;
    const double p0 = process_cpu_seconds();
    const auto t0 = Clock::now();
    const double acc = latency_only ? 0.0 : learn::cross_validation_accuracy(make, X, y, fold, fo, threads);
    const double cv_s = std::chrono::duration<double>(Clock::now() - t0).count();
    const double cv_cpu_s = process_cpu_seconds() - p0;
    // Latency: one model fitted on all samples, one sample at a time.
    auto m = make();
    m->fit(X, y, fo);
    const int reps = 2000;
    volatile double sink = 0;
    for (int r = 0; r < 100; ++r) sink = sink + m->probability(X.row(r % n).data());  // warm caches
    const double c1 = thread_cpu_seconds();
    const auto t1 = Clock::now();
    for (int r = 0; r < reps; ++r) sink = sink + m->probability(X.row(r % n).data());
    const double lat_us = std::chrono::duration<double, std::micro>(Clock::now() - t1).count() / reps;
    const double lat_cpu_us = (thread_cpu_seconds() - c1) * 1e6 / reps;
    nlohmann::json row = {{"classifier", type}, {"params", params}, {"cv_seconds", cv_s}, {"cv_cpu_seconds", cv_cpu_s}, {"accuracy", acc},
                          {"latency_us", lat_us}, {"latency_cpu_us", lat_cpu_us}};
    if (type == "svm") {
      const std::size_t l =
          dynamic_cast<const learn::SvmClassifier&>(dynamic_cast<learn::Pipeline&>(*m).classifier()).support_vector_count();
      row["support_vectors"] = l;
      // The floor for any exact evaluation: one pass over the support vectors
      // as floats (l x d x 4 bytes), summed, warm, on this core.
      std::vector<std::uint32_t> sv(l * static_cast<std::size_t>(d), 1u);
      std::uint32_t acc_x = xor_all(sv.data(), sv.size());
      const auto t2 = Clock::now();
      const int passes = 500;
      for (int r = 0; r < passes; ++r) acc_x ^= xor_all(sv.data(), sv.size());
      sink = sink + acc_x;
      row["sv_read_floor_us"] = std::chrono::duration<double, std::micro>(Clock::now() - t2).count() / passes;
    }
    if (type == "gmm") {
      const auto& g = dynamic_cast<const learn::GmmClassifier&>(dynamic_cast<learn::Pipeline&>(*m).classifier());
      row["components"] = {g.components(0), g.components(1)};
    }
    out["results"].push_back(row);
    std::cerr << type << ": cv " << cv_s << " s, accuracy " << acc << " %, latency " << lat_us << " us\n";
  }
  std::cout << out.dump(2) << "\n";
  return 0;
}
