#include "graspml/data/hdf5_preflight.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <set>
#include <tuple>

#include "graspml/data/hdf5_util.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/isolate.hpp"
#include "graspml/util/memory.hpp"

namespace graspml::data::h5 {

namespace {

/// Elements read per H5Dread call: bounded memory whatever the extent.
constexpr hsize_t kSlabBytes = 1u << 20;

struct WalkState {
  std::uint64_t numeric_budget = 0;
  std::size_t objects = 0;
};

bool has_variable_parts(hid_t type) {
  return H5Tdetect_class(type, H5T_VLEN) > 0 || (H5Tget_class(type) == H5T_STRING && H5Tis_variable_str(type) > 0) ||
         H5Tdetect_class(type, H5T_REFERENCE) > 0;
}

/// Memory type libhdf5 converts to; variable-length strings stay variable.
Handle memory_type(hid_t file_type) {
  if (H5Tget_class(file_type) == H5T_STRING) {
    if (H5Tis_variable_str(file_type) > 0) return vlen_string_type();
    return Handle(H5Tcopy(file_type));
  }
  return Handle(H5Tget_native_type(file_type, H5T_DIR_ASCEND));
}

void read_attribute(hid_t attr) {
  Handle ft(H5Aget_type(attr));
  Handle space(H5Aget_space(attr));
  if (!ft.valid() || !space.valid()) return;
  const hssize_t n = H5Sget_simple_extent_npoints(space);
  if (n <= 0) return;
  Handle mt = memory_type(ft);
  if (!mt.valid()) return;
  const std::size_t size = H5Tget_size(mt);
  if (size == 0 || static_cast<std::uint64_t>(n) > (64u << 20) / size) return;  // attributes are small (64 KiB max in HDF5 1.10 compact storage)
  std::vector<unsigned char> buf(static_cast<std::size_t>(n) * size);
  if (H5Aread(attr, mt, buf.data()) >= 0 && has_variable_parts(mt))
    H5Dvlen_reclaim(mt, space, H5P_DEFAULT, buf.data());
}

/// Every attribute by index, so one that fails to open does not hide the
/// ones after it (H5Aiterate stops at the first failure).
void read_attributes(hid_t obj, hsize_t declared) {
  constexpr hsize_t kMaxAttributes = 4096;
  for (hsize_t k = 0; k < std::min(declared, kMaxAttributes); ++k) {
    for (H5_index_t index : {H5_INDEX_NAME, H5_INDEX_CRT_ORDER}) {
      Handle a(H5Aopen_by_idx(obj, ".", index, H5_ITER_INC, k, H5P_DEFAULT, H5P_DEFAULT));
      if (a.valid()) read_attribute(a);
    }
  }
}

void read_dataset(hid_t dset, WalkState& st) {
  Handle ft(H5Dget_type(dset));
  Handle space(H5Dget_space(dset));
  if (!ft.valid() || !space.valid()) return;
  const int rank = H5Sget_simple_extent_ndims(space);
  if (rank < 0 || rank > H5S_MAX_RANK) return;
  Handle mt = memory_type(ft);
  if (!mt.valid()) return;
  const std::size_t size = H5Tget_size(mt);
  if (size == 0) return;
  const bool variable = has_variable_parts(mt);
  if (rank == 0) {
    std::vector<unsigned char> buf(size);
    if (H5Dread(dset, mt, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()) >= 0 && variable)
      H5Dvlen_reclaim(mt, space, H5P_DEFAULT, buf.data());
    return;
  }
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  H5Sget_simple_extent_dims(space, dims.data(), nullptr);
  // One "row" is everything below the first dimension.
  hsize_t row = 1;
  for (int d = 1; d < rank; ++d) {
    if (dims[d] != 0 && row > (hsize_t(1) << 40) / dims[d]) return;  // absurd extent: the reader refuses it
    row *= dims[d];
  }
  if (row == 0 || dims[0] == 0) return;
  const hsize_t row_bytes = row * size;
  const hsize_t per_slab = std::max<hsize_t>(1, kSlabBytes / std::max<hsize_t>(row_bytes, 1));
  // Declared sizes beyond what a reader may allocate are refused by the
  // reader's own size check (util/memory.hpp), so walking them would only
  // spend the time limit on a fill value or absent variable-length data.
  if (row_bytes > (hsize_t(256) << 20)) return;
  if (util::checked_product(dims[0], row_bytes) > util::max_load_bytes()) return;
  std::vector<unsigned char> buf(static_cast<std::size_t>(per_slab * row_bytes));
  std::vector<hsize_t> start(dims.size(), 0), count(dims);
  for (hsize_t r0 = 0; r0 < dims[0]; r0 += per_slab) {
    const hsize_t rows = std::min(per_slab, dims[0] - r0);
    if (!variable) {
      // Numeric payload: read up to the budget. Decompression goes through
      // zlib, which checks its input; the chunk index was parsed opening the
      // dataset and is walked again by each read.
      if (st.numeric_budget < rows * row_bytes) return;
      st.numeric_budget -= rows * row_bytes;
    }
    start[0] = r0;
    count[0] = rows;
    Handle fsel(H5Scopy(space));
    if (H5Sselect_hyperslab(fsel, H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr) < 0) return;
    Handle msel(H5Screate_simple(rank, count.data(), nullptr));
    if (H5Dread(dset, mt, msel, fsel, H5P_DEFAULT, buf.data()) < 0) return;
    if (variable) H5Dvlen_reclaim(mt, msel, H5P_DEFAULT, buf.data());
  }
}

herr_t on_link(hid_t, const char* name, const H5L_info_t* info, void* data) {
  if (info->type == H5L_TYPE_HARD) static_cast<std::vector<std::string>*>(data)->push_back(name);
  return 0;
}

/// Depth-first over hard links by hand rather than H5Ovisit, which gives up
/// on the whole file when one object header fails (the root's, in one of
/// the fuzz findings) and so would leave the rest unparsed; here each object
/// that can be opened is read, whatever happened to its siblings.
void walk_object(hid_t file, const std::string& path, int depth, std::set<haddr_t>& seen, WalkState& st) {
  constexpr int kMaxDepth = 32;
  constexpr std::size_t kMaxObjects = 100000;
  if (depth > kMaxDepth || st.objects >= kMaxObjects) return;
  Handle obj(H5Oopen(file, path.c_str(), H5P_DEFAULT));
  if (!obj.valid()) return;
  ++st.objects;
  H5O_info_t info{};
  hsize_t attributes = 64;  // header unreadable: still try the first few by index
  H5I_type_t type = H5Iget_type(obj);
  if (H5Oget_info2(obj, &info, H5O_INFO_BASIC | H5O_INFO_NUM_ATTRS) >= 0) {
    if (!seen.insert(info.addr).second) return;  // a hard-link cycle or a second name
    attributes = info.num_attrs;
  }
  read_attributes(obj, attributes);
  if (type == H5I_DATASET) {
    read_dataset(obj, st);
  } else if (type == H5I_GROUP) {
    std::vector<std::string> names;
    for (H5_index_t index : {H5_INDEX_NAME, H5_INDEX_CRT_ORDER}) {
      hsize_t at = 0;
      H5Literate(obj, index, H5_ITER_INC, &at, on_link, &names);
    }
    std::sort(names.begin(), names.end());
    names.erase(std::unique(names.begin(), names.end()), names.end());
    for (const auto& n : names) walk_object(file, path == "/" ? "/" + n : path + "/" + n, depth + 1, seen, st);
  }
}

std::uint64_t env_u64(const char* name, std::uint64_t fallback) {
  const char* v = std::getenv(name);
  if (!v || !*v) return fallback;
  char* end = nullptr;
  const unsigned long long x = std::strtoull(v, &end, 10);
  return (end && *end == '\0') ? x : fallback;
}

double env_seconds(const char* name, double fallback) {
  const char* v = std::getenv(name);
  if (!v || !*v) return fallback;
  char* end = nullptr;
  const double x = std::strtod(v, &end);
  return (end && *end == '\0' && x > 0 && x < 1e6) ? x : fallback;
}

std::string seconds_text(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", s);
  return buf;
}

}  // namespace

std::size_t walk_structure(const std::string& path, const std::string_view* image, std::uint64_t numeric_budget) {
  silence_errors();
  Handle f;
  if (image) {
    if (image->size() < 8) return 0;
    Handle fapl(H5Pcreate(H5P_FILE_ACCESS));
    H5Pset_fapl_core(fapl, 1 << 20, 0);
    H5Pset_file_image(fapl, const_cast<char*>(image->data()), image->size());
    f = Handle(H5Fopen("preflight.h5", H5F_ACC_RDONLY, fapl));
  } else {
    if (H5Fis_hdf5(path.c_str()) <= 0) return 0;
    f = Handle(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT));
  }
  if (!f.valid()) return 0;
  WalkState st;
  st.numeric_budget = numeric_budget;
  std::set<haddr_t> seen;
  // The root's attributes through the file handle too, in case the root
  // group cannot be opened as an object; and by name the ones grasp-ml's
  // readers open by name, since a corrupt attribute index can hide an
  // attribute from the by-index walk that a lookup by name still reaches
  // (a fuzz finding: the walk passed, the reader then looped in H5HG_read).
  read_attributes(f, 64);
  for (const char* name : {"format", "format_version", "schema_major", "schema_minor", "sequence_count", "hand_spec",
                           "provenance", "spec"}) {
    if (H5Aexists(f, name) <= 0) continue;
    Handle a(H5Aopen(f, name, H5P_DEFAULT));
    if (a.valid()) read_attribute(a);
  }
  walk_object(f, "/", 0, seen, st);
  return st.objects;
}

namespace {

void run_preflight(const std::string& path, const std::string& name, const std::string_view* image) {
  const char* on = std::getenv("GRASPML_HDF5_PREFLIGHT");
  if (on && std::string(on) == "0") return;

  using Key = std::tuple<dev_t, ino_t, off_t, std::int64_t, std::int64_t>;
  static std::mutex mu;
  static std::set<Key> checked;
  Key key{};
  bool cacheable = false;
  if (!image) {
    struct stat sb {};
    if (::stat(path.c_str(), &sb) != 0) return;  // the reader reports the missing file
    if (!S_ISREG(sb.st_mode)) return;
    key = Key{sb.st_dev, sb.st_ino, sb.st_size, sb.st_mtim.tv_sec, sb.st_mtim.tv_nsec};
    cacheable = true;
  }
  std::lock_guard<std::mutex> lock(mu);
  if (cacheable && checked.count(key)) return;

  // The walk reads metadata, strings and at most the numeric budget, so its
  // time grows slowly with the file: 10 s plus 1 s per 100 MB (a 2 GB file of
  // 20,000 sequences walks in well under a second).
  const std::uint64_t bytes = image ? image->size() : static_cast<std::uint64_t>(std::get<2>(key));
  const double secs =
      env_seconds("GRASPML_HDF5_PREFLIGHT_TIMEOUT", 10.0 + static_cast<double>(bytes / 100'000'000));
  const std::uint64_t budget = env_u64("GRASPML_HDF5_PREFLIGHT_BYTES", 16u << 20);
  const auto out = util::run_isolated([&] { walk_structure(path, image, budget); },
                                      std::chrono::milliseconds(static_cast<long long>(secs * 1000)));
  using K = util::IsolatedOutcome::Kind;
  switch (out.kind) {
    case K::Finished:
    case K::Threw:  // an exception from the walk is an HDF5 problem the reader will name
    case K::NotRun:  // no fork (resource limit): read in-process as before
      break;
    case K::Crashed:
      throw FormatError(name, "corrupt HDF5 file: libhdf5 crashed (" +
                                  (out.signal ? util::signal_description(out.signal) : out.message) +
                                  ") parsing its structure in grasp-ml's preflight check; nothing was read from it");
    case K::TimedOut:
      throw FormatError(name, "corrupt HDF5 file: libhdf5 did not finish parsing its structure within " +
                                  seconds_text(secs) +
                                  " s in grasp-ml's preflight check (a cycle in its metadata?); raise "
                                  "GRASPML_HDF5_PREFLIGHT_TIMEOUT if the file is valid and very large");
  }
  if (cacheable && out.kind == K::Finished) checked.insert(key);
}

}  // namespace

void preflight(const std::string& path, const std::string& name) { run_preflight(path, name, nullptr); }

void preflight_image(std::string_view image, const std::string& name) { run_preflight("", name, &image); }

}  // namespace graspml::data::h5
