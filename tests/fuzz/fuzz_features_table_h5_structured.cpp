// Structure-aware fuzzing of the features.h5 reader (issue 13), the
// companion of fuzz_data_grasps_h5_structured: the input is a recipe for a
// file that is well-formed HDF5 but whose contents deviate from the features
// format (lib/graspml/features/feature_table.hpp) — missing or mistyped
// attributes, bad JSON in hand_spec/spec, /X of another rank or of huge
// unallocated extent, per-row arrays shorter or longer than /X, labels out
// of range, NaN features, group arrays of the wrong length. The reader must
// return normally or throw graspml::Error; a table it returns must be
// internally consistent. Gating in CI.
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include "fuzz_common.hpp"
#include "fuzz_hdf5_recipe.hpp"
#include "graspml/features/feature_table.hpp"

namespace {

using namespace fuzz_hdf5;

/// Writes the file into `f`; returns false if it could not be created.
bool build_file(Recipe& r, hid_t f) {
  if (f < 0) return false;
  const int rows = r.in<int>(0, 6), cols = r.in<int>(1, 5);
  const hsize_t n = hsize_t(rows), c = hsize_t(cols);
  if (!r.deviate()) attr_string(f, "format", r.deviate() ? r.any_string() : "grasp-ml/features", r.deviate());
  if (!r.deviate()) attr_int(f, "format_version", r.deviate() ? r.any_int() : 1);
  std::string hand = R"({"name":"fz","sensors":[{"name":"s0","rows":2,"cols":2,"full_scale":4095}],"joints":[]})";
  if (r.deviate()) hand = r.deviate() ? r.any_string(120) : hand.substr(0, r.in<std::size_t>(0, hand.size()));
  if (!r.deviate()) attr_string(f, "hand_spec", hand, r.deviate());
  if (!r.deviate()) attr_string(f, "spec", r.deviate() ? r.any_string(60) : R"({"features":["moments"]})", false);
  if (!r.deviate()) attr_int(f, "sample_count", r.deviate() ? r.any_int() : rows);
  if (!r.deviate()) attr_int(f, "feature_count", r.deviate() ? r.any_int() : cols);

  std::vector<double> x;
  for (int k = 0; k < 13; ++k) x.push_back(r.deviate() ? r.any_double() : 0.25 * k);
  if (r.deviate()) {
    // A chunked /X of huge extent that stores nothing: tiny on disk, far too
    // large to load.
    hsize_t dims[2] = {hsize_t(1) << r.in<int>(20, 40), c};
    hsize_t chunk[2] = {1024, c};
    hid_t space = H5Screate_simple(2, dims, nullptr);
    hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_chunk(dcpl, 2, chunk);
    hid_t d = H5Dcreate2(f, "X", H5T_IEEE_F32LE, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
    if (d >= 0) H5Dclose(d);
    H5Pclose(dcpl);
    H5Sclose(space);
  } else if (!r.deviate()) {
    dataset(r, f, "X", numeric_type(r, H5T_IEEE_F32LE), shape(r, {n, c}), x);
  }
  std::vector<std::string> names;
  for (int k = 0; k < cols; ++k) names.push_back(r.deviate() ? r.any_string(10) : "moments/s0/m" + std::to_string(k));
  if (r.deviate() && !names.empty()) names.pop_back();
  if (!r.deviate()) strings(r, f, "feature_names", names);
  std::vector<double> label, seq, tidx;
  for (int i = 0; i < rows; ++i) {
    label.push_back(r.deviate() ? double(r.in<int>(-128, 127)) : double(i % 2));
    seq.push_back(r.deviate() ? double(r.any_int()) : double(i));
    tidx.push_back(r.deviate() ? double(r.any_int()) : 0.0);
  }
  if (!r.deviate()) dataset(r, f, "label", numeric_type(r, H5T_STD_I8LE), shape(r, {n}), label);
  if (!r.deviate()) dataset(r, f, "sequence", numeric_type(r, H5T_STD_I64LE), shape(r, {n}), seq);
  std::vector<std::string> ids;
  for (int i = 0; i < rows; ++i) ids.push_back(r.deviate() ? r.any_string(8) : "g" + std::to_string(i));
  if (r.deviate() && !ids.empty()) ids.pop_back();
  if (!r.deviate()) strings(r, f, "sequence_id", ids);
  if (!r.deviate()) dataset(r, f, "time_index", numeric_type(r, H5T_STD_I32LE), shape(r, {n}), tidx);
  hid_t g = r.deviate() ? -1 : H5Gcreate2(f, "groups", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (g >= 0) {
    for (const char* name : {"object", "session"}) {
      std::vector<std::string> v(n, "m");
      if (r.deviate()) v.resize(r.in<std::size_t>(0, 8), r.any_string(6));
      if (!r.deviate()) strings(r, g, name, v);
    }
    if (r.deviate()) {  // a member that is not a string array
      dataset(r, g, "strategy", H5T_STD_I32LE, {n}, {1.0});
    }
    H5Gclose(g);
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const bool quiet = [] { return H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr) >= 0; }();
  (void)quiet;
  FuzzedDataProvider provider(data, size);
  Recipe recipe(provider);
  ScratchFile file;
  if (!build_file(recipe, file.id())) return 0;
  const std::string path = file.close_for_reading();
  static const bool verbose = std::getenv("GRASPML_FUZZ_VERBOSE") != nullptr;  // print what the reader said
  if (verbose) {
    try {
      auto t = graspml::features::read_feature_table(path);
      std::cerr << "ok: " << t.rows() << " x " << t.cols() << "\n";
    } catch (const graspml::Error& e) {
      std::cerr << "error: " << e.what() << "\n";
    }
  }
  GRASPML_FUZZ_GUARD({
    auto t = graspml::features::read_feature_table(path);
    if (t.label.size() != t.rows() || t.sequence.size() != t.rows() || t.sequence_id.size() != t.rows() ||
        t.time_index.size() != t.rows() || t.feature_names.size() != t.cols())
      std::abort();
    for (const auto& [name, v] : t.groups)
      if (v.size() != t.rows()) std::abort();
    (void)graspml::features::describe_feature_file(path);
  });
  return 0;
}
