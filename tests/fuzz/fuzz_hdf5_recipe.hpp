#pragma once
// Shared by the structure-aware HDF5 fuzz targets: a Recipe reads the fuzz
// input as a sequence of choices (empty input = every choice the valid one;
// a deviation costs one provider byte), and small helpers write HDF5 objects
// through the library so the file is well formed at the HDF5 level and only
// its contents deviate from the grasp-ml schema.
#include <fuzzer/FuzzedDataProvider.h>
#include <hdf5.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

namespace fuzz_hdf5 {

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
inline hid_t vlen_str() {
  hid_t t = H5Tcopy(H5T_C_S1);
  H5Tset_size(t, H5T_VARIABLE);
  H5Tset_cset(t, H5T_CSET_UTF8);
  return t;
}

inline void attr_string(hid_t obj, const char* name, const std::string& v, bool fixed) {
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

inline void attr_int(hid_t obj, const char* name, std::int64_t v) {
  hid_t s = H5Screate(H5S_SCALAR);
  hid_t a = H5Acreate2(obj, name, H5T_STD_I64LE, s, H5P_DEFAULT, H5P_DEFAULT);
  if (a >= 0) {
    H5Awrite(a, H5T_NATIVE_INT64, &v);
    H5Aclose(a);
  }
  H5Sclose(s);
}

inline void attr_double(hid_t obj, const char* name, double v) {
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
inline void dataset(Recipe& r, hid_t loc, const char* name, hid_t file_type, std::vector<hsize_t> dims,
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

inline void strings(Recipe& r, hid_t loc, const char* name, const std::vector<std::string>& v) {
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

inline hid_t numeric_type(Recipe& r, hid_t schema_type) {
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
inline std::vector<hsize_t> shape(Recipe& r, std::vector<hsize_t> dims) {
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


/// A new HDF5 file (superblock v2, as grasp-ml writes it) in /dev/shm; its
/// bytes are read back by finish(). A real file rather than the core
/// driver's image: the image of a file still open is not a complete file.
class ScratchFile {
 public:
  ScratchFile() {
    fapl_ = H5Pcreate(H5P_FILE_ACCESS);
    H5Pset_libver_bounds(fapl_, H5F_LIBVER_V18, H5F_LIBVER_V18);
    static const std::string name = std::string(std::filesystem::is_directory("/dev/shm") ? "/dev/shm" : "/tmp") +
                                    "/graspml-fuzz-structured-" + std::to_string(getpid()) + ".h5";
    name_ = name;
    id_ = H5Fcreate(name_.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl_);
  }
  ScratchFile(const ScratchFile&) = delete;
  ScratchFile& operator=(const ScratchFile&) = delete;
  ~ScratchFile() {
    close();
    std::remove(name_.c_str());
  }
  hid_t id() const { return id_; }
  /// Close the file and return its bytes (empty if it could not be created).
  std::vector<char> finish() {
    if (id_ < 0) return {};
    close();
    std::ifstream in(name_, std::ios::binary);
    std::vector<char> image{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
    std::remove(name_.c_str());
    return image;
  }
  /// Close the file and return its path, for readers that take a path; the
  /// file is removed with this object.
  const std::string& close_for_reading() {
    close();
    return name_;
  }

 private:
  void close() {
    if (id_ >= 0) H5Fclose(id_);
    if (fapl_ >= 0) H5Pclose(fapl_);
    id_ = fapl_ = -1;
  }
  std::string name_;
  hid_t fapl_ = -1, id_ = -1;
};

}  // namespace fuzz_hdf5
