#include "graspml/data/hdf5_util.hpp"

#include <mutex>

#include "graspml/util/error.hpp"

namespace graspml::data::h5 {

void Handle::reset() {
  if (id_ < 0) return;
  if (H5Iis_valid(id_) <= 0) {  // already closed elsewhere
    id_ = H5I_INVALID_HID;
    return;
  }
  switch (H5Iget_type(id_)) {
    case H5I_FILE: H5Fclose(id_); break;
    case H5I_GROUP: H5Gclose(id_); break;
    case H5I_DATASET: H5Dclose(id_); break;
    case H5I_DATASPACE: H5Sclose(id_); break;
    case H5I_DATATYPE: H5Tclose(id_); break;
    case H5I_ATTR: H5Aclose(id_); break;
    case H5I_GENPROP_LST: H5Pclose(id_); break;
    default: break;
  }
  id_ = H5I_INVALID_HID;
}

void silence_errors() {
  static std::once_flag once;
  std::call_once(once, [] {
    // No library clean-up at exit: every file grasp-ml writes is closed
    // explicitly, and HDF5 1.10's exit handler crashes on a file whose close
    // failed (disk full), after the error has been reported cleanly.
    H5dont_atexit();
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  });
}

Handle check(hid_t id, const std::string& file, const std::string& path, const std::string& what) {
  if (id < 0) throw DataError(file + ":" + path, what);
  return Handle(id);
}

void check_status(herr_t st, const std::string& file, const std::string& path, const std::string& what) {
  if (st < 0) throw DataError(file + ":" + path, what);
}

Handle vlen_string_type() {
  hid_t t = H5Tcopy(H5T_C_S1);
  H5Tset_size(t, H5T_VARIABLE);
  H5Tset_cset(t, H5T_CSET_UTF8);
  return Handle(t);
}

Handle create_group(hid_t loc, const std::string& name, const std::string& file) {
  Handle gcpl(H5Pcreate(H5P_GROUP_CREATE));
  H5Pset_obj_track_times(gcpl, 0);
  hid_t g = H5Gcreate2(loc, name.c_str(), H5P_DEFAULT, gcpl, H5P_DEFAULT);
  if (g < 0) throw IoError(file + ": cannot create group " + name);
  return Handle(g);
}

bool exists(hid_t loc, const std::string& path) {
  // Check each component so that a missing group is not an HDF5 error.
  std::size_t pos = 0;
  while (true) {
    pos = path.find('/', pos + 1);
    std::string prefix = path.substr(0, pos);
    if (!prefix.empty() && prefix != "/" && H5Lexists(loc, prefix.c_str(), H5P_DEFAULT) <= 0) return false;
    if (pos == std::string::npos) return true;
  }
}

void write_attr_string(hid_t obj, const std::string& name, const std::string& value) {
  if (H5Aexists(obj, name.c_str()) > 0) H5Adelete(obj, name.c_str());
  Handle type = vlen_string_type();
  Handle space(H5Screate(H5S_SCALAR));
  Handle attr(H5Acreate2(obj, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT));
  if (!attr.valid()) throw IoError("cannot create HDF5 attribute " + name);
  const char* p = value.c_str();
  if (H5Awrite(attr, type, &p) < 0) throw IoError("cannot write HDF5 attribute " + name);
}

void write_attr_int(hid_t obj, const std::string& name, std::int64_t value) {
  Handle attr;
  if (H5Aexists(obj, name.c_str()) > 0) {
    attr = Handle(H5Aopen(obj, name.c_str(), H5P_DEFAULT));
  } else {
    Handle space(H5Screate(H5S_SCALAR));
    attr = Handle(H5Acreate2(obj, name.c_str(), H5T_STD_I64LE, space, H5P_DEFAULT, H5P_DEFAULT));
  }
  if (!attr.valid() || H5Awrite(attr, H5T_NATIVE_INT64, &value) < 0)
    throw IoError("cannot write HDF5 attribute " + name);
}

bool has_attr(hid_t obj, const std::string& name) { return H5Aexists(obj, name.c_str()) > 0; }

std::string read_attr_string(hid_t obj, const std::string& name, const std::string& file, const std::string& path) {
  const std::string where = path + " (attribute '" + name + "')";
  if (H5Aexists(obj, name.c_str()) <= 0) throw DataError(file + ":" + where, "missing attribute");
  Handle attr = check(H5Aopen(obj, name.c_str(), H5P_DEFAULT), file, where, "cannot open attribute");
  Handle ftype = check(H5Aget_type(attr), file, where, "cannot read attribute type");
  if (H5Tget_class(ftype) != H5T_STRING) throw DataError(file + ":" + where, "expected a string attribute");
  Handle space = check(H5Aget_space(attr), file, where, "cannot read attribute space");
  if (H5Sget_simple_extent_npoints(space) != 1) throw DataError(file + ":" + where, "expected a scalar string");
  if (H5Tis_variable_str(ftype) > 0) {
    Handle mtype = vlen_string_type();
    char* p = nullptr;
    check_status(H5Aread(attr, mtype, &p), file, where, "cannot read attribute");
    std::string s = p ? p : "";
    H5free_memory(p);
    return s;
  }
  std::size_t n = H5Tget_size(ftype);
  if (n > (1u << 26)) throw DataError(file + ":" + where, "string attribute too large");
  Handle mtype(H5Tcopy(H5T_C_S1));
  H5Tset_size(mtype, n);
  std::string s(n, '\0');
  check_status(H5Aread(attr, mtype, s.data()), file, where, "cannot read attribute");
  while (!s.empty() && s.back() == '\0') s.pop_back();
  return s;
}

std::int64_t read_attr_int(hid_t obj, const std::string& name, const std::string& file, const std::string& path) {
  const std::string where = path + " (attribute '" + name + "')";
  if (H5Aexists(obj, name.c_str()) <= 0) throw DataError(file + ":" + where, "missing attribute");
  Handle attr = check(H5Aopen(obj, name.c_str(), H5P_DEFAULT), file, where, "cannot open attribute");
  Handle ftype = check(H5Aget_type(attr), file, where, "cannot read attribute type");
  if (H5Tget_class(ftype) != H5T_INTEGER) throw DataError(file + ":" + where, "expected an integer attribute");
  Handle space = check(H5Aget_space(attr), file, where, "cannot read attribute space");
  if (H5Sget_simple_extent_npoints(space) != 1) throw DataError(file + ":" + where, "expected a scalar integer");
  std::int64_t v = 0;
  check_status(H5Aread(attr, H5T_NATIVE_INT64, &v), file, where, "cannot read attribute");
  return v;
}

std::vector<hsize_t> dims(hid_t dset, const std::string& file, const std::string& path) {
  Handle space = check(H5Dget_space(dset), file, path, "cannot read dataspace");
  int nd = H5Sget_simple_extent_ndims(space);
  if (nd < 0 || nd > 8) throw DataError(file + ":" + path, "invalid dataspace");
  std::vector<hsize_t> d(static_cast<std::size_t>(nd));
  if (nd > 0) H5Sget_simple_extent_dims(space, d.data(), nullptr);
  return d;
}

namespace {
Handle row_selection(hid_t dset, std::uint64_t first, std::uint64_t count, Handle* memspace, const std::string& file,
                     const std::string& path) {
  Handle space = check(H5Dget_space(dset), file, path, "cannot read dataspace");
  int nd = H5Sget_simple_extent_ndims(space);
  if (nd < 1 || nd > 8) throw DataError(file + ":" + path, "expected an array dataset");
  std::vector<hsize_t> d(static_cast<std::size_t>(nd));
  H5Sget_simple_extent_dims(space, d.data(), nullptr);
  if (first + count > d[0])
    throw DataError(file + ":" + path, "has " + std::to_string(d[0]) + " rows, expected at least " +
                                           std::to_string(first + count));
  std::vector<hsize_t> start(d.size(), 0), cnt = d;
  start[0] = first;
  cnt[0] = count;
  check_status(H5Sselect_hyperslab(space, H5S_SELECT_SET, start.data(), nullptr, cnt.data(), nullptr), file, path,
               "cannot select rows");
  *memspace = Handle(H5Screate_simple(nd, cnt.data(), nullptr));
  return space;
}
}  // namespace

void read_rows(hid_t dset, hid_t memtype, std::uint64_t first, std::uint64_t count, void* buf, const std::string& file,
               const std::string& path) {
  if (count == 0) return;
  Handle mem;
  Handle space = row_selection(dset, first, count, &mem, file, path);
  check_status(H5Dread(dset, memtype, mem, space, H5P_DEFAULT, buf), file, path,
               "cannot read data (truncated or corrupt file?)");
}

std::vector<std::string> read_strings(hid_t dset, std::uint64_t first, std::uint64_t count, const std::string& file,
                                      const std::string& path) {
  std::vector<std::string> out;
  if (count == 0) return out;
  Handle ftype = check(H5Dget_type(dset), file, path, "cannot read type");
  if (H5Tget_class(ftype) != H5T_STRING || H5Tis_variable_str(ftype) <= 0)
    throw DataError(file + ":" + path, "expected variable-length strings");
  Handle mtype = vlen_string_type();
  Handle mem;
  Handle space = row_selection(dset, first, count, &mem, file, path);
  std::vector<char*> ptrs(count, nullptr);
  check_status(H5Dread(dset, mtype, mem, space, H5P_DEFAULT, ptrs.data()), file, path,
               "cannot read strings (truncated or corrupt file?)");
  out.reserve(count);
  for (char* p : ptrs) out.emplace_back(p ? p : "");
  H5Dvlen_reclaim(mtype, mem, H5P_DEFAULT, ptrs.data());
  return out;
}

void append_rows(hid_t dset, hid_t memtype, std::uint64_t first, std::uint64_t count, const void* buf,
                 const std::string& file, const std::string& path) {
  if (count == 0) return;
  std::vector<hsize_t> d = dims(dset, file, path);
  d[0] = first + count;
  if (H5Dset_extent(dset, d.data()) < 0) throw IoError(file + ":" + path + ": cannot extend dataset");
  Handle mem;
  Handle space = row_selection(dset, first, count, &mem, file, path);
  if (H5Dwrite(dset, memtype, mem, space, H5P_DEFAULT, buf) < 0)
    throw IoError(file + ":" + path + ": write failed (disk full?)");
}

void append_strings(hid_t dset, std::uint64_t first, const std::vector<std::string>& values, const std::string& file,
                    const std::string& path) {
  std::vector<const char*> ptrs;
  ptrs.reserve(values.size());
  for (const auto& v : values) ptrs.push_back(v.c_str());
  Handle mtype = vlen_string_type();
  append_rows(dset, mtype, first, values.size(), ptrs.data(), file, path);
}

Handle create_extendible(hid_t loc, const std::string& name, hid_t type, const std::vector<hsize_t>& tail,
                         hsize_t chunk_rows, int deflate_level, const std::string& file) {
  std::vector<hsize_t> cur{0}, max{H5S_UNLIMITED}, chunk{std::max<hsize_t>(chunk_rows, 1)};
  for (hsize_t t : tail) {
    cur.push_back(t);
    max.push_back(t);
    chunk.push_back(t);
  }
  Handle space(H5Screate_simple(static_cast<int>(cur.size()), cur.data(), max.data()));
  Handle dcpl(H5Pcreate(H5P_DATASET_CREATE));
  // No object modification times: the same data give byte-identical files.
  H5Pset_obj_track_times(dcpl, 0);
  H5Pset_chunk(dcpl, static_cast<int>(chunk.size()), chunk.data());
  const bool vlen = H5Tis_variable_str(type) > 0;
  // Rows are always written before they are read, so skip fill values
  // (HDF5 does not allow that for variable-length types).
  if (!vlen) H5Pset_fill_time(dcpl, H5D_FILL_TIME_NEVER);
  if (deflate_level > 0 && !vlen) {
    H5Pset_shuffle(dcpl);
    H5Pset_deflate(dcpl, static_cast<unsigned>(deflate_level));
  }
  hid_t d = H5Dcreate2(loc, name.c_str(), type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
  if (d < 0) throw IoError(file + ": cannot create dataset " + name);
  return Handle(d);
}

}  // namespace graspml::data::h5
