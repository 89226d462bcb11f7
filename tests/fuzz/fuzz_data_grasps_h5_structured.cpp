// Structure-aware fuzzing of the grasps.h5 reader (issue 13). The byte-level
// target (fuzz_data_grasps_h5) mostly exercises libhdf5's own parser, whose
// crashes and hangs are contained by the preflight check (docs/reliability.md). This target instead
// reads the fuzz input as a recipe and writes, through the HDF5 API, a file
// that HDF5 itself considers well formed but whose *contents* break the
// schema v1 contract (docs/data-format.md) in every way a foreign writer
// could: wrong or missing attributes, wrong datatypes and ranks, dimensions
// that disagree with the hand spec, offsets and lengths out of range,
// sequence_count beyond the arrays, NaN and decreasing timestamps, duplicate
// or invalid-UTF-8 ids, bad JSON in hand_spec and extra, chunked or
// contiguous, compressed or not. The reader must return normally or throw a
// graspml::Error on every one of them, so this target gates CI.
//
// Empty input gives a valid file; every deviation is one provider byte, so
// libFuzzer's mutations walk from valid files outward.
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include "fuzz_common.hpp"
#include "fuzz_hdf5_recipe.hpp"
#include "graspml/data/grasp_store.hpp"

namespace {

using namespace fuzz_hdf5;

std::vector<char> build_file(Recipe& r) {
  // The hand: 1-2 sensors of at most 4x4 taxels, 0-3 joints.
  const int sensors = r.in<int>(1, 2), joints = r.in<int>(0, 3);
  std::vector<std::pair<int, int>> size;
  std::string spec = R"({"name":"fz","sensors":[)";
  for (int s = 0; s < sensors; ++s) {
    size.emplace_back(r.in<int>(1, 4), r.in<int>(1, 4));
    spec += (s ? "," : "") + std::string(R"({"name":"s)") + std::to_string(s) + R"(","rows":)" +
            std::to_string(size[s].first) + R"(,"cols":)" + std::to_string(size[s].second) + R"(,"full_scale":4095})";
  }
  spec += R"(],"joints":[)";
  for (int j = 0; j < joints; ++j) spec += (j ? "," : "") + std::string(R"({"name":"j)") + std::to_string(j) + R"("})";
  spec += "]}";
  if (r.deviate()) spec = r.deviate() ? r.any_string(200) : spec.substr(0, r.in<std::size_t>(0, spec.size()));

  // The sequences: 0-5 of 1-8 samples.
  const int seqs = r.in<int>(0, 5);
  std::vector<std::int64_t> length, offset;
  std::int64_t total = 0;
  for (int i = 0; i < seqs; ++i) {
    length.push_back(r.in<std::int64_t>(1, 8));
    offset.push_back(total);
    total += length.back();
  }
  for (auto& v : length)
    if (r.deviate()) v = r.any_int();
  for (auto& v : offset)
    if (r.deviate()) v = r.any_int();
  const hsize_t N = hsize_t(total), S = hsize_t(seqs);

  ScratchFile file;
  const hid_t f = file.id();
  if (f < 0) return {};
  // Root attributes.
  if (!r.deviate()) {
    if (r.deviate()) attr_int(f, "format", 7);
    else attr_string(f, "format", r.deviate() ? r.any_string() : "grasp-ml/grasps", r.deviate());
  }
  if (!r.deviate()) {
    if (r.deviate()) attr_double(f, "schema_major", 1.0);
    else attr_int(f, "schema_major", r.deviate() ? r.any_int() : 1);
  }
  if (!r.deviate()) attr_int(f, "schema_minor", r.deviate() ? r.any_int() : 0);
  if (!r.deviate()) {
    if (r.deviate()) attr_string(f, "sequence_count", "3", false);
    else attr_int(f, "sequence_count", r.deviate() ? r.any_int() : seqs);
  }
  if (!r.deviate()) attr_string(f, "hand_spec", spec, r.deviate());
  if (!r.deviate())
    attr_string(f, "provenance", r.deviate() ? r.any_string() : R"({"source":"fuzz","tool_version":"0","created":""})",
                false);

  // /samples
  hid_t samples = r.deviate() ? -1 : H5Gcreate2(f, "samples", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (samples >= 0) {
    std::vector<double> time(N);
    for (hsize_t i = 0; i < N; ++i) time[i] = 0.01 * double(i);
    for (auto& t : time)
      if (r.deviate()) t = r.any_double();
    if (!r.deviate()) dataset(r, samples, "time", numeric_type(r, H5T_IEEE_F64LE), shape(r, {N}), time);
    std::vector<double> jv;
    for (int k = 0; k < 8; ++k) jv.push_back(r.deviate() ? r.any_double() : 0.5 * k);
    if (!r.deviate()) dataset(r, samples, "joints", numeric_type(r, H5T_IEEE_F32LE), shape(r, {N, hsize_t(joints)}), jv);
    hid_t tact = r.deviate() ? -1 : H5Gcreate2(samples, "tactile", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    if (tact >= 0) {
      for (int s = 0; s < sensors; ++s) {
        std::vector<double> tv;
        for (int k = 0; k < 11; ++k) tv.push_back(r.deviate() ? r.any_double() : double(r.in<int>(0, 4095)));
        std::string sname = r.deviate() ? r.any_string(8) : "s" + std::to_string(s);
        if (!r.deviate())
          dataset(r, tact, sname.c_str(), numeric_type(r, H5T_IEEE_F32LE),
                  shape(r, {N, hsize_t(size[s].first), hsize_t(size[s].second)}), tv);
      }
      H5Gclose(tact);
    }
    H5Gclose(samples);
  }

  // /sequences
  hid_t sq = r.deviate() ? -1 : H5Gcreate2(f, "sequences", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (sq >= 0) {
    auto as_double = [](const std::vector<std::int64_t>& v) { return std::vector<double>(v.begin(), v.end()); };
    if (!r.deviate()) dataset(r, sq, "offset", numeric_type(r, H5T_STD_I64LE), shape(r, {S}), as_double(offset));
    if (!r.deviate()) dataset(r, sq, "length", numeric_type(r, H5T_STD_I64LE), shape(r, {S}), as_double(length));
    std::vector<std::string> ids;
    for (int i = 0; i < seqs; ++i) {
      std::string id = "g" + std::to_string(i);
      if (r.deviate()) id = r.deviate() ? (ids.empty() ? "" : ids.front()) : r.any_string(12);
      ids.push_back(id);
    }
    if (!r.deviate()) strings(r, sq, "id", ids);
    for (const char* meta : {"object", "object_class", "strategy", "session"}) {
      std::vector<std::string> v(S, r.deviate() ? r.any_string(12) : std::string("m"));
      if (!r.deviate()) strings(r, sq, meta, v);
    }
    std::vector<double> labels;
    for (int i = 0; i < seqs; ++i) labels.push_back(r.deviate() ? double(r.in<int>(-128, 127)) : double(i % 2));
    if (!r.deviate()) dataset(r, sq, "label", numeric_type(r, H5T_STD_I8LE), shape(r, {S}), labels);
    std::vector<double> pose(7, std::numeric_limits<double>::quiet_NaN());
    if (r.deviate()) pose = {r.any_double(), 0, 0, r.any_double(), 0, 0, 0};
    if (!r.deviate()) dataset(r, sq, "pose", numeric_type(r, H5T_IEEE_F64LE), shape(r, {S, 7}), pose);
    std::vector<std::string> extra(S, "{}");
    for (auto& e : extra)
      if (r.deviate()) e = r.any_string(40);
    if (!r.deviate()) strings(r, sq, "extra", extra);
    H5Gclose(sq);
  }

  return file.finish();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const bool quiet = [] { return H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr) >= 0; }();
  (void)quiet;
  FuzzedDataProvider provider(data, size);
  Recipe recipe(provider);
  std::vector<char> image = build_file(recipe);
  if (image.empty()) return 0;
  // GRASPML_FUZZ_VERBOSE=1 prints what the reader said (to see how far a
  // recipe gets, or to read a finding's message).
  static const bool verbose = std::getenv("GRASPML_FUZZ_VERBOSE") != nullptr;
  if (verbose) {
    if (const char* dump = std::getenv("GRASPML_FUZZ_DUMP")) {  // the generated file, for h5dump
      FILE* out = std::fopen(dump, "wb");
      if (out) {
        std::fwrite(image.data(), 1, image.size(), out);
        std::fclose(out);
      }
    }
    try {
      auto r = graspml::data::GraspFileReader::from_memory(image, "fuzz.h5");
      std::size_t samples = 0;
      for (std::size_t i = 0; i < r.sequence_count(); ++i) samples += r.read_sequence(i).length();
      std::cerr << "ok: " << r.sequence_count() << " sequences, " << samples << " samples\n";
    } catch (const graspml::Error& e) {
      std::cerr << "error: " << e.what() << "\n";
    }
  }
  GRASPML_FUZZ_GUARD({
    using graspml::data::GraspFileReader;
    GraspFileReader r = GraspFileReader::from_memory(std::move(image), "fuzz.h5");
    for (std::size_t i = 0; i < r.sequence_count(); ++i) r.read_sequence(i).validate(r.hand(), "fuzz");
    if (r.sequence_count() > 0) {
      auto all = r.read_sequences(0, r.sequence_count());
      (void)all;
      auto part = r.read_samples(0, 0, 1);
      (void)part;
    }
  });
  return 0;
}
