#pragma once
/// Small RAII and I/O helpers over the HDF5 C API, shared by the readers and
/// writers of grasp-ml's HDF5 files (grasps.h5 here; features.h5 and others
/// may use them too). Every failure becomes a DataError naming the file and
/// HDF5 path, never HDF5's own error-stack print-out.
#include <hdf5.h>

#include <cstdint>
#include <string>
#include <vector>

namespace graspml::data::h5 {

/// Owns one HDF5 identifier and closes it with the matching H5*close.
class Handle {
 public:
  Handle() = default;
  explicit Handle(hid_t id) : id_(id) {}
  ~Handle() { reset(); }
  Handle(Handle&& o) noexcept : id_(o.id_) { o.id_ = H5I_INVALID_HID; }
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = o.id_;
      o.id_ = H5I_INVALID_HID;
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  hid_t get() const { return id_; }
  operator hid_t() const { return id_; }
  bool valid() const { return id_ >= 0; }
  void reset();
  /// Give up ownership without closing.
  hid_t release() {
    hid_t id = id_;
    id_ = H5I_INVALID_HID;
    return id;
  }

 private:
  hid_t id_ = H5I_INVALID_HID;
};

/// Turn off HDF5's automatic error printing and its exit handler (once per
/// process, before any other HDF5 call); grasp-ml reports errors itself.
void silence_errors();

/// Throws DataError(file + ":" + path, what) if id < 0; returns a Handle otherwise.
Handle check(hid_t id, const std::string& file, const std::string& path, const std::string& what);
void check_status(herr_t st, const std::string& file, const std::string& path, const std::string& what);

/// Variable-length UTF-8 string type.
Handle vlen_string_type();

bool exists(hid_t loc, const std::string& path);

/// Create a group without modification times (byte-identical output).
Handle create_group(hid_t loc, const std::string& name, const std::string& file);

// Scalar attributes on an object.
void write_attr_string(hid_t obj, const std::string& name, const std::string& value);
void write_attr_int(hid_t obj, const std::string& name, std::int64_t value);
bool has_attr(hid_t obj, const std::string& name);
std::string read_attr_string(hid_t obj, const std::string& name, const std::string& file, const std::string& path);
std::int64_t read_attr_int(hid_t obj, const std::string& name, const std::string& file, const std::string& path);

/// Current extent of a dataset.
std::vector<hsize_t> dims(hid_t dset, const std::string& file, const std::string& path);

/// Read rows [first, first+count) of a dataset with `row_elems` elements per row.
void read_rows(hid_t dset, hid_t memtype, std::uint64_t first, std::uint64_t count, void* buf,
               const std::string& file, const std::string& path);
/// Read rows [first, first+count) of a 1-D vlen string dataset.
std::vector<std::string> read_strings(hid_t dset, std::uint64_t first, std::uint64_t count, const std::string& file,
                                      const std::string& path);

/// Extend dataset to `new_rows` along dim 0 and write `count` rows at `first`.
void append_rows(hid_t dset, hid_t memtype, std::uint64_t first, std::uint64_t count, const void* buf,
                 const std::string& file, const std::string& path);
void append_strings(hid_t dset, std::uint64_t first, const std::vector<std::string>& values, const std::string& file,
                    const std::string& path);

/// Create an extendible, chunked (and optionally compressed) dataset with
/// shape [0, tail...].
Handle create_extendible(hid_t loc, const std::string& name, hid_t type, const std::vector<hsize_t>& tail,
                         hsize_t chunk_rows, int deflate_level, const std::string& file);

}  // namespace graspml::data::h5
