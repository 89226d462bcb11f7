// Structure-aware fuzzing of the grasps.h5 reader (issue 13). The byte-level
// target (fuzz_data_grasps_h5) mostly exercises libhdf5's own parser, whose
// open findings are not ours (tests/fuzz/known-libhdf5/). This target instead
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
#include <fuzzer/FuzzedDataProvider.h>
#include <hdf5.h>

#include <cmath>
#include <cstdint>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <cstdlib>
#include <iostream>
#include <limits>
#include <string>
#include <vector>

#include "fuzz_common.hpp"
#include "graspml/data/grasp_store.hpp"

namespace {

class Recipe {
 public:
  explicit Recipe(FuzzedDataProvider& p) : p_(p) {}
  /// True for about 1 in 16 provider bytes; false once the input is used up.
  bool deviate() { return p_.remaining_bytes() > 0 && p_.ConsumeIntegral<std::uint8_t>() >= 240; }
  template <class T>
  T in(T lo, T hi) { return p_.ConsumeIntegralInRange<T>(lo, hi); }
  std::int64_t any_int() {
    switch (in<int>(0, 5)) {
      case 0: return -1;
      case 1: return 0;
      case 2: return std::numeric_limits<std::int64_t>::max();
      case 3: return std::numeric_limits<std::int64_t>::min();
      case 4: return std::int64_t{1} << 40;
      default: return p_.ConsumeIntegral<std::int64_t>();
    }
  }
  double any_double() {
    switch (in<int>(0, 4)) {
      case 0: return std::numeric_limits<double>::quiet_NaN();
      case 1: return std::numeric_limits<double>::infinity();
      case 2: return -1e300;
      default: return p_.ConsumeFloatingPoint<double>();
    }
  }
  std::string any_string(std::size_t max = 48) { return p_.ConsumeRandomLengthString(max); }
  FuzzedDataProvider& p_;
};

// Minimal HDF5 writing helpers; failures only skip the object (the point is
// what the reader does with whatever ends up in the file).
hid_t vlen_str() {
  hid_t t = H5Tcopy(H5T_C_S1);
  H5Tset_size(t, H5T_VARIABLE);
  H5Tset_cset(t, H5T_CSET_UTF8);
  return t;
}

void attr_string(hid_t obj, const char* name, const std::string& v, bool fixed) {
  hid_t t = fixed ? H5Tcopy(H5T_C_S1) : vlen_str();
  if (fixed) H5Tset_size(t, v.empty() ? 1 : v.size());
  hid_t s = H5Screate(H5S_SCALAR);
  hid_t a = H5Acreate2(obj, name, t, s, H5P_DEFAULT, H5P_DEFAULT);
  if (a >= 0) {
    if (fixed) {
      std::string buf = v.empty() ? std::string(1, '\0') : v;
      H5Awrite(a, t, buf.data());
    } else {
      const char* c = v.c_str();
      H5Awrite(a, t, &c);
    }
    H5Aclose(a);
  }
  H5Sclose(s);
  H5Tclose(t);
}

void attr_int(hid_t obj, const char* name, std::int64_t v) {
  hid_t s = H5Screate(H5S_SCALAR);
  hid_t a = H5Acreate2(obj, name, H5T_STD_I64LE, s, H5P_DEFAULT, H5P_DEFAULT);
  if (a >= 0) {
    H5Awrite(a, H5T_NATIVE_INT64, &v);
    H5Aclose(a);
  }
  H5Sclose(s);
}

void attr_double(hid_t obj, const char* name, double v) {
  hid_t s = H5Screate(H5S_SCALAR);
  hid_t a = H5Acreate2(obj, name, H5T_IEEE_F64LE, s, H5P_DEFAULT, H5P_DEFAULT);
  if (a >= 0) {
    H5Awrite(a, H5T_NATIVE_DOUBLE, &v);
    H5Aclose(a);
  }
  H5Sclose(s);
}

/// A numeric dataset of `dims` holding `values` (cycled or cut to the element
/// count), stored as `file_type`, optionally chunked and deflated.
void dataset(Recipe& r, hid_t loc, const char* name, hid_t file_type, std::vector<hsize_t> dims,
             const std::vector<double>& values) {
  hsize_t n = 1;
  for (auto d : dims) n *= d;
  if (n > (1u << 16)) return;  // keep files small
  std::vector<double> buf(n);
  for (hsize_t i = 0; i < n; ++i) buf[i] = values.empty() ? 0.0 : values[i % values.size()];
  hid_t space = dims.empty() ? H5Screate(H5S_SCALAR) : H5Screate_simple(int(dims.size()), dims.data(), nullptr);
  hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
  // Chunked + shuffle + deflate is what grasp-ml writes; contiguous is what
  // many foreign writers produce.
  if (!dims.empty() && n > 0 && !r.deviate()) {
    std::vector<hsize_t> chunk(dims);
    chunk[0] = std::max<hsize_t>(1, std::min<hsize_t>(dims[0], r.in<hsize_t>(1, 16)));
    H5Pset_chunk(dcpl, int(chunk.size()), chunk.data());
    if (!r.deviate()) {
      H5Pset_shuffle(dcpl);
      H5Pset_deflate(dcpl, 1);
    }
  }
  hid_t d = H5Dcreate2(loc, name, file_type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
  if (d >= 0) {
    if (n > 0) H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data());
    H5Dclose(d);
  }
  H5Pclose(dcpl);
  H5Sclose(space);
}

void strings(Recipe& r, hid_t loc, const char* name, const std::vector<std::string>& v) {
  hsize_t n = v.size();
  std::vector<const char*> ptr;
  for (const auto& s : v) ptr.push_back(s.c_str());
  const bool fixed = r.deviate();  // fixed-length strings: not what the schema says
  hid_t t = fixed ? H5Tcopy(H5T_C_S1) : vlen_str();
  std::size_t width = 1;
  for (const auto& s : v) width = std::max(width, s.size());
  if (fixed) H5Tset_size(t, width);
  hid_t space = H5Screate_simple(1, &n, nullptr);
  hid_t d = H5Dcreate2(loc, name, t, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (d >= 0 && n > 0) {
    if (fixed) {
      std::vector<char> flat(n * width, '\0');
      for (hsize_t i = 0; i < n; ++i) std::copy(v[i].begin(), v[i].end(), flat.begin() + long(i * width));
      H5Dwrite(d, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, flat.data());
    } else {
      H5Dwrite(d, t, H5S_ALL, H5S_ALL, H5P_DEFAULT, ptr.data());
    }
  }
  if (d >= 0) H5Dclose(d);
  H5Sclose(space);
  H5Tclose(t);
}

hid_t numeric_type(Recipe& r, hid_t schema_type) {
  if (!r.deviate()) return schema_type;
  switch (r.in<int>(0, 4)) {
    case 0: return H5T_STD_I32LE;
    case 1: return H5T_IEEE_F64BE;
    case 2: return H5T_STD_U8LE;
    case 3: return H5T_IEEE_F32LE;
    default: return H5T_STD_I64LE;
  }
}

/// Dimensions with an optional deviation: one extent changed, or a dimension added or dropped.
std::vector<hsize_t> shape(Recipe& r, std::vector<hsize_t> dims) {
  if (!r.deviate()) return dims;
  switch (r.in<int>(0, 2)) {
    case 0:
      if (!dims.empty()) dims[r.in<std::size_t>(0, dims.size() - 1)] = r.in<hsize_t>(0, 9);
      break;
    case 1: dims.push_back(r.in<hsize_t>(1, 3)); break;
    default:
      if (!dims.empty()) dims.pop_back();
  }
  return dims;
}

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

  // Written to a real file and read back as bytes: the core driver's image of
  // a file still open is not a complete file. /dev/shm keeps it in memory.
  hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  // Superblock v2 as grasp-ml writes it.
  H5Pset_libver_bounds(fapl, H5F_LIBVER_V18, H5F_LIBVER_V18);
  static const std::string name = std::string(std::filesystem::is_directory("/dev/shm") ? "/dev/shm" : "/tmp") +
                                  "/graspml-fuzz-structured-" + std::to_string(getpid()) + ".h5";
  hid_t f = H5Fcreate(name.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl);
  std::vector<char> image;
  if (f < 0) {
    H5Pclose(fapl);
    return image;
  }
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

  H5Fclose(f);
  H5Pclose(fapl);
  std::ifstream in(name, std::ios::binary);
  image.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  std::remove(name.c_str());
  return image;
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
