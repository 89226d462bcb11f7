// features.h5 reading and writing (layout: feature_table.hpp, docs/features.md).
#include "graspml/features/feature_table.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>

#include "graspml/data/hdf5_preflight.hpp"
#include "graspml/features/compensation.hpp"
#include "graspml/util/atomic_file.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/memory.hpp"

namespace graspml::features {
using nlohmann::json;

namespace {

/// Owns an HDF5 identifier and closes it with the right function.
class Hid {
 public:
  Hid() = default;
  Hid(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  Hid(const Hid&) = delete;
  Hid& operator=(const Hid&) = delete;
  Hid(Hid&& o) noexcept : id_(o.id_), close_(o.close_) { o.id_ = -1; }
  Hid& operator=(Hid&& o) noexcept {
    std::swap(id_, o.id_);
    std::swap(close_, o.close_);
    return *this;
  }
  ~Hid() {
    if (id_ >= 0 && close_) close_(id_);
  }
  operator hid_t() const { return id_; }
  bool ok() const { return id_ >= 0; }

 private:
  hid_t id_ = -1;
  herr_t (*close_)(hid_t) = nullptr;
};

void quiet_hdf5() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

std::string where(const std::string& file, const std::string& path) { return file + ":" + path; }

Hid string_type() {
  Hid t(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(t, H5T_VARIABLE);
  H5Tset_cset(t, H5T_CSET_UTF8);
  return t;
}

// ---------------------------------------------------------------- writing

void write_attr_string(hid_t obj, const char* name, const std::string& value) {
  Hid type = string_type();
  Hid space(H5Screate(H5S_SCALAR), H5Sclose);
  Hid a(H5Acreate2(obj, name, type, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  const char* p = value.c_str();
  if (!a.ok() || H5Awrite(a, type, &p) < 0) throw IoError(std::string("cannot write HDF5 attribute ") + name);
}

void write_attr_int(hid_t obj, const char* name, std::int64_t value) {
  Hid space(H5Screate(H5S_SCALAR), H5Sclose);
  Hid a(H5Acreate2(obj, name, H5T_STD_I64LE, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (!a.ok() || H5Awrite(a, H5T_NATIVE_INT64, &value) < 0)
    throw IoError(std::string("cannot write HDF5 attribute ") + name);
}

/// A chunked, shuffled + deflated dataset of rank 1 or 2 (rows unlimited).
Hid create_dataset(hid_t loc, const char* name, hid_t file_type, hsize_t rows, hsize_t cols, bool compress) {
  const int rank = cols == 0 ? 1 : 2;
  hsize_t dims[2] = {rows, cols}, maxdims[2] = {H5S_UNLIMITED, cols};
  Hid space(H5Screate_simple(rank, dims, maxdims), H5Sclose);
  Hid dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
  // Chunks of about 256 KiB along the rows.
  const hsize_t row_bytes = std::max<hsize_t>(1, (cols == 0 ? 1 : cols) * 8);
  hsize_t chunk[2] = {std::clamp<hsize_t>(256 * 1024 / row_bytes, 1, std::max<hsize_t>(rows, 1)), std::max<hsize_t>(cols, 1)};
  H5Pset_chunk(dcpl, rank, chunk);
  if (compress) {
    H5Pset_shuffle(dcpl);
    H5Pset_deflate(dcpl, 1);
  }
  Hid d(H5Dcreate2(loc, name, file_type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT), H5Dclose);
  if (!d.ok()) throw IoError(std::string("cannot create HDF5 dataset ") + name);
  return d;
}

template <class T>
void write_numeric(hid_t loc, const char* name, hid_t file_type, hid_t mem_type, const std::vector<T>& v) {
  Hid d = create_dataset(loc, name, file_type, v.size(), 0, true);
  if (!v.empty() && H5Dwrite(d, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
    throw IoError(std::string("cannot write HDF5 dataset ") + name);
}

void write_strings(hid_t loc, const char* name, const std::vector<std::string>& v) {
  Hid type = string_type();
  Hid d = create_dataset(loc, name, type, v.size(), 0, true);
  std::vector<const char*> p(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) p[i] = v[i].c_str();
  if (!v.empty() && H5Dwrite(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, p.data()) < 0)
    throw IoError(std::string("cannot write HDF5 dataset ") + name);
}

// ---------------------------------------------------------------- reading

struct Reader {
  std::string file;
  Hid f;
  std::string image;  // HDF5 file image read from stdin

  explicit Reader(const std::string& path) : file(path == "-" ? "<stdin>" : path) {
    quiet_hdf5();
    if (path == "-") {
      image = util::read_text("-");
      Hid fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
      H5Pset_fapl_core(fapl, 1 << 20, 0);
      H5Pset_file_image(fapl, image.data(), image.size());
      data::h5::preflight_image(image, file);
      f = Hid(H5Fopen("stdin.h5", H5F_ACC_RDONLY, fapl), H5Fclose);
      if (!f.ok()) throw FormatError(file, "standard input is not an HDF5 file");
    } else {
      FILE* probe = std::fopen(path.c_str(), "rb");
      if (!probe) throw IoError("cannot open '" + path + "': " + std::strerror(errno));
      std::fclose(probe);
      if (H5Fis_hdf5(path.c_str()) <= 0) throw FormatError(file, "not an HDF5 file");
      data::h5::preflight(path, file);
      f = Hid(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
      if (!f.ok()) throw IoError("cannot open HDF5 file '" + path + "'");
    }
  }

  bool has_attr(const char* name) const { return H5Aexists(f, name) > 0; }

  std::string attr_string(const char* name) const {
    if (!has_attr(name)) throw DataError(where(file, std::string("/@") + name), "missing attribute");
    Hid a(H5Aopen(f, name, H5P_DEFAULT), H5Aclose);
    Hid ft(H5Aget_type(a), H5Tclose);
    if (H5Tget_class(ft) != H5T_STRING) throw DataError(where(file, std::string("/@") + name), "expected a string");
    if (H5Tis_variable_str(ft) > 0) {
      Hid mt = string_type();
      char* p = nullptr;
      if (H5Aread(a, mt, &p) < 0) throw DataError(where(file, std::string("/@") + name), "cannot read");
      std::string s = p ? p : "";
      Hid space(H5Aget_space(a), H5Sclose);
      H5Dvlen_reclaim(mt, space, H5P_DEFAULT, &p);
      return s;
    }
    const std::size_t n = H5Tget_size(ft);
    std::string s(n, '\0');
    Hid mt(H5Tcopy(ft), H5Tclose);
    if (H5Aread(a, mt, s.data()) < 0) throw DataError(where(file, std::string("/@") + name), "cannot read");
    s.resize(std::strlen(s.c_str()));
    return s;
  }

  std::int64_t attr_int(const char* name) const {
    if (!has_attr(name)) throw DataError(where(file, std::string("/@") + name), "missing attribute");
    Hid a(H5Aopen(f, name, H5P_DEFAULT), H5Aclose);
    Hid ft(H5Aget_type(a), H5Tclose);
    if (H5Tget_class(ft) != H5T_INTEGER) throw DataError(where(file, std::string("/@") + name), "expected an integer");
    std::int64_t v = 0;
    if (H5Aread(a, H5T_NATIVE_INT64, &v) < 0) throw DataError(where(file, std::string("/@") + name), "cannot read");
    return v;
  }

  json attr_json(const char* name) const {
    const std::string text = attr_string(name);
    try {
      return json::parse(text);
    } catch (const json::exception& e) {
      throw DataError(where(file, std::string("/@") + name), std::string("invalid JSON: ") + e.what());
    }
  }

  Hid open(const std::string& path, std::vector<hsize_t>& dims) const {
    if (H5Lexists(f, path.c_str(), H5P_DEFAULT) <= 0) throw DataError(where(file, path), "missing dataset");
    Hid d(H5Dopen2(f, path.c_str(), H5P_DEFAULT), H5Dclose);
    if (!d.ok()) throw DataError(where(file, path), "cannot open dataset");
    Hid space(H5Dget_space(d), H5Sclose);
    const int rank = H5Sget_simple_extent_ndims(space);
    dims.assign(static_cast<std::size_t>(std::max(rank, 0)), 0);
    H5Sget_simple_extent_dims(space, dims.data(), nullptr);
    return d;
  }

  template <class T>
  std::vector<T> numeric(const std::string& path, hid_t mem_type, std::size_t expect) const {
    std::vector<hsize_t> dims;
    Hid d = open(path, dims);
    if (dims.size() != 1 || dims[0] != expect)
      throw DataError(where(file, path), "expected " + std::to_string(expect) + " values in one dimension");
    Hid ft(H5Dget_type(d), H5Tclose);
    if (H5Tget_class(ft) != H5T_INTEGER && H5Tget_class(ft) != H5T_FLOAT)
      throw DataError(where(file, path), "expected numbers");
    std::vector<T> v(expect);
    if (expect && H5Dread(d, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
      throw DataError(where(file, path), "cannot read");
    return v;
  }

  std::vector<std::string> strings(const std::string& path, std::size_t expect) const {
    std::vector<hsize_t> dims;
    Hid d = open(path, dims);
    if (dims.size() != 1 || dims[0] != expect)
      throw DataError(where(file, path), "expected " + std::to_string(expect) + " strings in one dimension");
    Hid ft(H5Dget_type(d), H5Tclose);
    if (H5Tget_class(ft) != H5T_STRING || H5Tis_variable_str(ft) <= 0)
      throw DataError(where(file, path), "expected variable-length strings");
    std::vector<std::string> out(expect);
    if (!expect) return out;
    Hid mt = string_type();
    std::vector<char*> p(expect, nullptr);
    if (H5Dread(d, mt, H5S_ALL, H5S_ALL, H5P_DEFAULT, p.data()) < 0) throw DataError(where(file, path), "cannot read");
    for (std::size_t i = 0; i < expect; ++i) out[i] = p[i] ? p[i] : "";
    Hid space(H5Dget_space(d), H5Sclose);
    H5Dvlen_reclaim(mt, space, H5P_DEFAULT, p.data());
    return out;
  }

  std::vector<std::string> group_members(const std::string& path) const {
    std::vector<std::string> names;
    if (H5Lexists(f, path.c_str(), H5P_DEFAULT) <= 0) return names;
    Hid g(H5Gopen2(f, path.c_str(), H5P_DEFAULT), H5Gclose);
    if (!g.ok()) throw DataError(where(file, path), "expected a group");
    H5G_info_t info;
    H5Gget_info(g, &info);
    for (hsize_t i = 0; i < info.nlinks; ++i) {
      const ssize_t n = H5Lget_name_by_idx(g, ".", H5_INDEX_NAME, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT);
      std::string s(static_cast<std::size_t>(n) + 1, '\0');
      H5Lget_name_by_idx(g, ".", H5_INDEX_NAME, H5_ITER_INC, i, s.data(), s.size(), H5P_DEFAULT);
      s.resize(static_cast<std::size_t>(n));
      names.push_back(s);
    }
    return names;
  }

  void check_format() const {
    if (!has_attr("format"))
      throw FormatError(file, "not a grasp-ml features file (no root attribute 'format'; expected '" +
                                  std::string(kFeatureFormatName) + "')");
    const std::string fmt = attr_string("format");
    if (fmt != kFeatureFormatName)
      throw FormatError(file, "is a '" + fmt + "' file, expected a features file ('" + kFeatureFormatName +
                                  "'); make one with grasp-ml extract");
    const auto v = attr_int("format_version");
    if (v < 1 || v > kFeatureFormatVersion)
      throw FormatError(where(file, "/@format_version"), "format version " + std::to_string(v) +
                                                              " is not supported (this tool reads up to " +
                                                              std::to_string(kFeatureFormatVersion) + ")");
  }
};

void check_table(const FeatureTable& t) {
  const std::size_t n = t.rows(), f = t.cols();
  auto bad = [&](const std::string& what) { throw DataError("features table", what); };
  if (t.feature_names.size() != f)
    bad(std::to_string(t.feature_names.size()) + " feature names for " + std::to_string(f) + " columns");
  if (t.label.size() != n || t.sequence.size() != n || t.sequence_id.size() != n || t.time_index.size() != n)
    bad("label, sequence, sequence_id and time_index must have one entry per row (" + std::to_string(n) + ")");
  for (const auto& [g, v] : t.groups)
    if (v.size() != n) bad("group '" + g + "' has " + std::to_string(v.size()) + " entries for " + std::to_string(n) + " rows");
  for (std::size_t r = 0; r < n; ++r)
    for (std::size_t c = 0; c < f; ++c)
      if (!std::isfinite(t.X(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c))))
        bad("X[" + std::to_string(r) + ", " + std::to_string(c) + "] ('" + t.feature_names[c] + "') is not finite");
}

}  // namespace

void write_feature_table(const std::string& path, const FeatureTable& t) {
  check_table(t);
  quiet_hdf5();
  util::AtomicOutput out(path);
  {
    Hid f(H5Fcreate(out.temp_path().c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
    if (!f.ok()) throw IoError("cannot create '" + out.temp_path() + "'");
    write_attr_string(f, "format", kFeatureFormatName);
    write_attr_int(f, "format_version", kFeatureFormatVersion);
    write_attr_string(f, "hand_spec", t.hand.to_json().dump());
    write_attr_string(f, "spec", t.spec.dump());
    write_attr_int(f, "sample_count", static_cast<std::int64_t>(t.rows()));
    write_attr_int(f, "feature_count", static_cast<std::int64_t>(t.cols()));
    {
      Hid d = create_dataset(f, "X", H5T_IEEE_F32LE, t.rows(), t.cols(), true);
      if (t.rows() && t.cols() && H5Dwrite(d, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, t.X.data()) < 0)
        throw IoError("cannot write /X to '" + out.temp_path() + "'");
    }
    write_strings(f, "feature_names", t.feature_names);
    write_numeric(f, "label", H5T_STD_I8LE, H5T_NATIVE_INT8, t.label);
    write_numeric(f, "sequence", H5T_STD_I64LE, H5T_NATIVE_INT64, t.sequence);
    write_strings(f, "sequence_id", t.sequence_id);
    write_numeric(f, "time_index", H5T_STD_I32LE, H5T_NATIVE_INT32, t.time_index);
    Hid g(H5Gcreate2(f, "groups", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
    for (const auto& [name, v] : t.groups) write_strings(g, name.c_str(), v);
    if (H5Fflush(f, H5F_SCOPE_GLOBAL) < 0) throw IoError("cannot write '" + out.temp_path() + "'");
  }
  out.commit();
}

namespace {
/// with_x = false leaves X empty (0 x F) but checks its shape: `info` does
/// not need to load a large matrix.
FeatureTable read_table(const std::string& path, bool with_x) {
  Reader r(path);
  r.check_format();
  FeatureTable t;
  t.hand = data::HandSpec::from_json(r.attr_json("hand_spec"), where(r.file, "/@hand_spec"));
  t.spec = r.attr_json("spec");
  std::vector<hsize_t> dims;
  Hid d = r.open("/X", dims);
  if (dims.size() != 2) throw DataError(where(r.file, "/X"), "expected a 2-D array (samples x features)");
  const std::size_t n = dims[0], f = dims[1];
  // The per-row arrays below are checked against the same n.
  util::check_load_size(util::checked_product(n, f), with_x ? sizeof(float) : 0, where(r.file, "/X"),
                        std::to_string(n) + " x " + std::to_string(f) + " features");
  util::check_load_size(n, 64, where(r.file, "/X"), std::to_string(n) + " rows");
  t.X.resize(with_x ? static_cast<Eigen::Index>(n) : 0, static_cast<Eigen::Index>(f));
  if (with_x && n && f && H5Dread(d, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, t.X.data()) < 0)
    throw DataError(where(r.file, "/X"), "cannot read");
  t.feature_names = r.strings("/feature_names", f);
  t.label = r.numeric<std::int8_t>("/label", H5T_NATIVE_INT8, n);
  t.sequence = r.numeric<std::int64_t>("/sequence", H5T_NATIVE_INT64, n);
  t.sequence_id = r.strings("/sequence_id", n);
  t.time_index = r.numeric<std::int32_t>("/time_index", H5T_NATIVE_INT32, n);
  for (const auto& g : r.group_members("/groups")) t.groups[g] = r.strings("/groups/" + g, n);
  for (std::size_t i = 0; i < n; ++i) {
    if (t.label[i] < -1 || t.label[i] > 1)
      throw DataError(where(r.file, "/label"), "row " + std::to_string(i) + ": label " + std::to_string(t.label[i]) +
                                                   " is not 1, 0 or -1");
    if (!with_x) continue;
    for (std::size_t c = 0; c < f; ++c)
      if (!std::isfinite(t.X(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(c))))
        throw DataError(where(r.file, "/X"), "row " + std::to_string(i) + " column " + std::to_string(c) + " ('" +
                                                 t.feature_names[c] + "') is not finite");
  }
  return t;
}
}  // namespace

FeatureTable read_feature_table(const std::string& path) { return read_table(path, true); }

json describe_feature_file(const std::string& path) {
  const FeatureTable t = read_table(path, false);
  const std::size_t samples = t.label.size();
  json j;
  j["kind"] = "features";
  j["path"] = path;
  j["format"] = kFeatureFormatName;
  j["format_version"] = kFeatureFormatVersion;
  j["hand"] = t.hand.name;
  j["samples"] = samples;
  j["features"] = t.feature_names.size();
  // Columns per representation, in column order.
  json reps = json::array();
  for (const auto& n : t.feature_names) {
    const std::string rep = n.substr(0, n.find('/'));
    if (reps.empty() || reps.back()["name"] != rep) reps.push_back({{"name", rep}, {"columns", 0}});
    reps.back()["columns"] = reps.back()["columns"].get<int>() + 1;
  }
  j["representations"] = reps;
  std::size_t st = 0, un = 0, ul = 0;
  for (auto l : t.label) (l == 1 ? st : l == 0 ? un : ul)++;
  j["labels"] = {{"stable", st}, {"unstable", un}, {"unlabelled", ul}};
  std::vector<std::int64_t> seqs = t.sequence;
  std::sort(seqs.begin(), seqs.end());
  j["sequences"] = static_cast<std::size_t>(std::unique(seqs.begin(), seqs.end()) - seqs.begin());
  for (const auto& [g, v] : t.groups) {
    std::vector<std::string> u = v;
    std::sort(u.begin(), u.end());
    u.erase(std::unique(u.begin(), u.end()), u.end());
    j["groups"][g] = u.size();
  }
  j["spec"] = t.spec;
  return j;
}

std::string format_feature_description(const json& d) {
  auto num = [&](const json& j, const char* k) { return j.contains(k) ? j[k].dump() : std::string("?"); };
  std::string out = "features.h5 (" + d.value("format", std::string(kFeatureFormatName)) + " v" +
                    num(d, "format_version") + "): " + d.value("path", std::string()) + "\n";
  out += "  hand: " + d.value("hand", std::string("?")) + "   samples: " + num(d, "samples") + " (from " +
         num(d, "sequences") + " sequences)   features: " + num(d, "features") + "\n";
  if (d.contains("labels"))
    out += "  labels: " + num(d["labels"], "stable") + " stable, " + num(d["labels"], "unstable") + " unstable, " +
           num(d["labels"], "unlabelled") + " unlabelled\n";
  if (d.contains("representations")) {
    out += "  columns:";
    for (const auto& r : d["representations"])
      out += " " + r.value("name", std::string("?")) + " " + num(r, "columns") + ",";
    out.back() = '\n';
  }
  if (d.contains("spec") && d["spec"].is_object()) {
    const json& s = d["spec"];
    std::string samples = "?";
    if (s.contains("samples") && s["samples"].is_object()) {
      samples = s["samples"].value("mode", std::string("?"));
      if (samples == "every") samples += ":" + num(s["samples"], "k");
    }
    std::string sensors = "all";
    if (s.contains("sensors") && s["sensors"].is_array() && !s["sensors"].empty()) {
      sensors.clear();
      for (const auto& n : s["sensors"]) sensors += (sensors.empty() ? "" : ",") + n.get<std::string>();
    }
    out += "  samples: " + samples + "   joints: " + (s.value("joints", true) ? "yes" : "no") + "   sensors: " + sensors +
           "\n";
    if (s.contains("compensation") && s["compensation"].is_object()) {
      // Drift compensation (compensation.hpp); shown by name, e.g. baseline+robust.
      try {
        out += "  drift compensation: " + Compensation::from_json(s["compensation"]).name() + "\n";
      } catch (const Error&) {
        out += "  drift compensation: (unreadable)\n";
      }
    }
    bool pca = false;
    if (s.contains("representations"))
      for (const auto& r : s["representations"]) pca |= r == "pca";
    if (pca && s.contains("pca")) {
      const json& p = s["pca"];
      out += "  pca (fitted per training fold by train/eval): " +
             (p.value("variance", 0.0) > 0 ? "variance " + num(p, "variance") : num(p, "components") + " components") +
             "\n";
    }
  }
  if (d.contains("groups") && d["groups"].is_object()) {
    out += "  groups (distinct values):";
    for (auto it = d["groups"].begin(); it != d["groups"].end(); ++it) out += " " + it.key() + " " + it.value().dump() + ",";
    out.back() = '\n';
  }
  return out;
}

}  // namespace graspml::features
