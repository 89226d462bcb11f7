#include "graspml/data/grasp_store.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <iterator>
#include <limits>
#include <sstream>
#include <unordered_set>

#include "graspml/data/hdf5_preflight.hpp"
#include "graspml/data/hdf5_util.hpp"
#include "graspml/util/atomic_file.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/memory.hpp"

namespace graspml::data {
namespace fs = std::filesystem;
using h5::Handle;

namespace {

const char* const kStringColumns[] = {"id", "object", "object_class", "strategy", "session"};
constexpr hsize_t kSequenceChunk = 256;

std::string sensor_path(const TactileSensorSpec& s) { return "/samples/tactile/" + s.name; }

/// Open a file read-only; "-" reads an HDF5 image from stdin into memory
/// (core driver), so HDF5 files flow through shell pipelines.
Handle open_image(const std::vector<char>& image, const std::string& name) {
  h5::silence_errors();
  if (image.size() < 8 || std::string(image.data(), 8) != "\x89HDF\r\n\x1a\n")
    throw FormatError(name, image.empty() ? "empty input, expected an HDF5 file" : "not an HDF5 file");
  Handle fapl(H5Pcreate(H5P_FILE_ACCESS));
  H5Pset_fapl_core(fapl, 1 << 20, 0);
  H5Pset_file_image(fapl, const_cast<char*>(image.data()), image.size());
  h5::preflight_image(std::string_view(image.data(), image.size()), name);
  hid_t f = H5Fopen("memory.h5", H5F_ACC_RDONLY, fapl);
  if (f < 0) throw FormatError(name, "not a readable HDF5 file (truncated or corrupt)");
  return Handle(f);
}

Handle open_readonly(const std::string& path, std::vector<char>* image) {
  h5::silence_errors();
  if (path == "-") {
    std::string bytes((std::istreambuf_iterator<char>(std::cin)), std::istreambuf_iterator<char>());
    image->assign(bytes.begin(), bytes.end());
    return open_image(*image, "-");
  }
  std::error_code ec;
  if (!fs::exists(path, ec)) throw IoError(path + ": no such file");
  if (fs::is_directory(path, ec)) throw IoError(path + ": is a folder, expected an HDF5 file");
  htri_t is = H5Fis_hdf5(path.c_str());
  if (is == 0) throw FormatError(path, "not an HDF5 file (expected a grasp-ml HDF5 file)");
  h5::preflight(path, path);
  hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) throw FormatError(path, "cannot open as HDF5 (truncated or corrupt file, or locked by a writer)");
  return Handle(f);
}

void check_format(hid_t file, const std::string& path, int* minor) {
  if (!h5::has_attr(file, "format"))
    throw FormatError(path, "HDF5 file without a 'format' attribute: not a grasp-ml grasps file");
  std::string format = h5::read_attr_string(file, "format", path, "/");
  if (format != kGraspFormatName)
    throw FormatError(path, "is a '" + format + "' file, expected '" + kGraspFormatName + "'");
  std::int64_t major = h5::read_attr_int(file, "schema_major", path, "/");
  std::int64_t mnr = h5::has_attr(file, "schema_minor") ? h5::read_attr_int(file, "schema_minor", path, "/") : 0;
  if (major != kGraspSchemaMajor)
    throw FormatError(path, "schema version " + std::to_string(major) + "." + std::to_string(mnr) +
                                " is not supported; this grasp-ml reads schema " + std::to_string(kGraspSchemaMajor) +
                                ".x");
  *minor = static_cast<int>(mnr);
}

}  // namespace

// ---------------------------------------------------------------- reader

struct GraspFileReader::Impl {
  std::string path;
  std::vector<char> image;  // in-memory file when reading stdin
  Handle file;
  HandSpec hand;
  Provenance prov;
  int minor = 0;
  std::vector<SequenceInfo> seqs;
  std::size_t samples = 0;
  bool uncommitted_tail = false;  // arrays longer than the committed counts (an append was cut)
  Handle time, joints;
  std::vector<Handle> tactile;

  Handle open_dataset(const std::string& p) {
    if (!h5::exists(file, p)) throw DataError(path + ":" + p, "missing dataset");
    Handle dapl(H5Pcreate(H5P_DATASET_ACCESS));
    // A larger chunk cache keeps sequential reads of many short sequences
    // from decompressing the same chunk again and again.
    H5Pset_chunk_cache(dapl, 521, 32u << 20, 1.0);
    return h5::check(H5Dopen2(file, p.c_str(), dapl), path, p, "cannot open dataset");
  }

  void load() {
    file = image.empty() ? open_readonly(path, &image) : open_image(image, path);
    check_format(file, path, &minor);
    hand = HandSpec::from_json(
        util_parse(h5::read_attr_string(file, "hand_spec", path, "/"), path + ":/ (attribute 'hand_spec')"),
        path + ":/ (attribute 'hand_spec')");
    if (h5::has_attr(file, "provenance")) {
      try {
        prov = Provenance::from_json(nlohmann::json::parse(h5::read_attr_string(file, "provenance", path, "/")));
      } catch (const nlohmann::json::exception&) {
        throw DataError(path + ":/ (attribute 'provenance')", "invalid JSON");
      }
    }
    std::int64_t count = h5::read_attr_int(file, "sequence_count", path, "/");
    if (count < 0) throw DataError(path + ":/ (attribute 'sequence_count')", "negative sequence count");
    const auto n = static_cast<std::uint64_t>(count);

    time = open_dataset("/samples/time");
    joints = open_dataset("/samples/joints");
    for (const auto& s : hand.sensors) tactile.push_back(open_dataset(sensor_path(s)));

    // Shapes of the per-sample arrays must agree with the hand spec.
    auto total_rows = h5::dims(time, path, "/samples/time");
    if (total_rows.size() != 1) throw DataError(path + ":/samples/time", "expected a 1-D array");
    hsize_t max_rows = total_rows[0];
    auto jd = h5::dims(joints, path, "/samples/joints");
    if (jd.size() != 2 || jd[1] != hand.joints.size())
      throw DataError(path + ":/samples/joints", "expected shape [N, " + std::to_string(hand.joints.size()) + "]");
    for (std::size_t s = 0; s < hand.sensors.size(); ++s) {
      auto d = h5::dims(tactile[s], path, sensor_path(hand.sensors[s]));
      if (d.size() != 3 || d[1] != static_cast<hsize_t>(hand.sensors[s].rows) ||
          d[2] != static_cast<hsize_t>(hand.sensors[s].cols))
        throw DataError(path + ":" + sensor_path(hand.sensors[s]),
                        "expected shape [N, " + std::to_string(hand.sensors[s].rows) + ", " +
                            std::to_string(hand.sensors[s].cols) + "] as the hand spec says");
      if (d[0] < total_rows[0]) total_rows[0] = d[0];
      max_rows = std::max(max_rows, d[0]);
    }
    if (jd[0] < total_rows[0]) total_rows[0] = jd[0];
    max_rows = std::max(max_rows, jd[0]);

    Handle d_off = open_dataset("/sequences/offset"), d_len = open_dataset("/sequences/length"),
           d_lab = open_dataset("/sequences/label"), d_pose = open_dataset("/sequences/pose"),
           d_extra = open_dataset("/sequences/extra");
    // sequence_count is only trusted up to the extent of every per-sequence
    // array: a foreign or damaged file must not make us allocate for a count
    // the file cannot hold.
    hsize_t max_seq_rows = 0;
    auto check_extent = [&](hid_t d, const std::string& p) {
      const auto dd = h5::dims(d, path, p);
      if (!dd.empty()) max_seq_rows = std::max(max_seq_rows, dd[0]);
      if (dd.empty() || dd[0] < n)
        throw DataError(path + ":" + p, "has " + std::to_string(dd.empty() ? 0 : dd[0]) + " rows, expected at least " +
                                            std::to_string(n) + " (the sequence_count attribute)");
    };
    check_extent(d_off, "/sequences/offset");
    check_extent(d_len, "/sequences/length");
    check_extent(d_lab, "/sequences/label");
    check_extent(d_pose, "/sequences/pose");
    check_extent(d_extra, "/sequences/extra");
    std::vector<std::int64_t> offset(n), length(n);
    std::vector<std::int8_t> label(n);
    std::vector<double> pose(n * 7);
    h5::read_rows(d_off, H5T_NATIVE_INT64, 0, n, offset.data(), path, "/sequences/offset");
    h5::read_rows(d_len, H5T_NATIVE_INT64, 0, n, length.data(), path, "/sequences/length");
    h5::read_rows(d_lab, H5T_NATIVE_INT8, 0, n, label.data(), path, "/sequences/label");
    auto pd = h5::dims(d_pose, path, "/sequences/pose");
    if (pd.size() != 2 || pd[1] != 7) throw DataError(path + ":/sequences/pose", "expected shape [S, 7]");
    h5::read_rows(d_pose, H5T_NATIVE_DOUBLE, 0, n, pose.data(), path, "/sequences/pose");
    std::vector<std::vector<std::string>> strings;
    for (const char* c : kStringColumns) {
      std::string p = std::string("/sequences/") + c;
      Handle d = open_dataset(p);
      check_extent(d, p);
      strings.push_back(h5::read_strings(d, 0, n, path, p));
    }
    auto extra = h5::read_strings(d_extra, 0, n, path, "/sequences/extra");

    seqs.resize(n);
    std::int64_t expect = 0;
    std::unordered_set<std::string> ids;
    for (std::uint64_t i = 0; i < n; ++i) {
      SequenceInfo& si = seqs[i];
      const std::string where = path + ":/sequences (sequence " + std::to_string(i) + ")";
      si.id = strings[0][i];
      si.object = strings[1][i];
      si.object_class = strings[2][i];
      si.strategy = strings[3][i];
      si.session = strings[4][i];
      if (!ids.insert(si.id).second) throw DataError(where, "duplicate sequence id '" + si.id + "'");
      if (label[i] < -1 || label[i] > 1)
        throw DataError(where, "label " + std::to_string(label[i]) + " is not 1, 0 or -1");
      si.label = static_cast<Label>(label[i]);
      si.offset = offset[i];
      si.length = length[i];
      if (offset[i] != expect || length[i] <= 0)
        throw DataError(where, "offset " + std::to_string(offset[i]) + " / length " + std::to_string(length[i]) +
                                   " inconsistent (expected offset " + std::to_string(expect) + ", length > 0)");
      // expect <= total_rows holds throughout, so the sum cannot overflow.
      if (static_cast<std::uint64_t>(length[i]) > total_rows[0] - static_cast<std::uint64_t>(expect))
        throw DataError(path + ":/samples", "sequences need more than the " + std::to_string(total_rows[0]) +
                                                " samples the file holds (sequence " + std::to_string(i) +
                                                " has length " + std::to_string(length[i]) + "; truncated file?)");
      expect += length[i];
      const double* p = &pose[i * 7];
      if (!std::isnan(p[0])) si.pose = Pose{p[0], p[1], p[2], p[3], p[4], p[5], p[6]};
      try {
        si.extra = nlohmann::json::parse(extra[i]);
      } catch (const nlohmann::json::exception&) {
        throw DataError(path + ":/sequences/extra (sequence " + std::to_string(i) + ")", "invalid JSON");
      }
    }
    if (static_cast<hsize_t>(expect) > total_rows[0])
      throw DataError(path + ":/samples", "sequences need " + std::to_string(expect) + " samples, the file holds " +
                                              std::to_string(total_rows[0]) + " (truncated file?)");
    samples = static_cast<std::size_t>(expect);
    uncommitted_tail = max_rows > static_cast<hsize_t>(expect) || max_seq_rows > n;
  }

  static nlohmann::json util_parse(const std::string& text, const std::string& where) {
    try {
      return nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception&) {
      throw DataError(where, "invalid JSON");
    }
  }

  std::vector<GraspSequence> read_block(std::size_t first, std::size_t count, std::int64_t t0_in_first = -1,
                                        std::int64_t n_in_first = -1) const {
    std::vector<GraspSequence> out;
    if (count == 0) return out;
    if (first + count > seqs.size()) throw UsageError("sequence index out of range");
    std::uint64_t s0 = static_cast<std::uint64_t>(seqs[first].offset);
    std::uint64_t s1 = static_cast<std::uint64_t>(seqs[first + count - 1].offset + seqs[first + count - 1].length);
    if (t0_in_first >= 0) {  // a sub-range of one sequence
      s0 += static_cast<std::uint64_t>(t0_in_first);
      s1 = s0 + static_cast<std::uint64_t>(n_in_first);
    }
    const std::uint64_t ns = s1 - s0;
    const std::size_t J = hand.joints.size();
    std::uint64_t per_sample = sizeof(double) + sizeof(float) * J;
    for (const auto& sn : hand.sensors) per_sample += sizeof(float) * static_cast<std::uint64_t>(sn.taxel_count());
    util::check_load_size(ns, per_sample, path + ":/samples",
                          std::to_string(ns) + " samples of sequence '" + seqs[first].id + "'" + (count > 1 ? " ..." : ""));
    std::vector<double> tbuf(ns);
    std::vector<float> jbuf(ns * J);
    h5::read_rows(time, H5T_NATIVE_DOUBLE, s0, ns, tbuf.data(), path, "/samples/time");
    if (J > 0) h5::read_rows(joints, H5T_NATIVE_FLOAT, s0, ns, jbuf.data(), path, "/samples/joints");
    std::vector<std::vector<float>> tac(hand.sensors.size());
    for (std::size_t s = 0; s < hand.sensors.size(); ++s) {
      tac[s].resize(ns * static_cast<std::size_t>(hand.sensors[s].taxel_count()));
      h5::read_rows(tactile[s], H5T_NATIVE_FLOAT, s0, ns, tac[s].data(), path, sensor_path(hand.sensors[s]));
    }
    out.reserve(count);
    std::uint64_t pos = 0;
    for (std::size_t i = first; i < first + count; ++i) {
      const SequenceInfo& si = seqs[i];
      GraspSequence g;
      g.id = si.id;
      g.object = si.object;
      g.object_class = si.object_class;
      g.strategy = si.strategy;
      g.session = si.session;
      g.label = si.label;
      g.pose = si.pose;
      g.extra = si.extra;
      const std::uint64_t len = t0_in_first >= 0 ? ns : static_cast<std::uint64_t>(si.length);
      g.time.assign(tbuf.begin() + static_cast<std::ptrdiff_t>(pos), tbuf.begin() + static_cast<std::ptrdiff_t>(pos + len));
      g.joints.assign(jbuf.begin() + static_cast<std::ptrdiff_t>(pos * J),
                      jbuf.begin() + static_cast<std::ptrdiff_t>((pos + len) * J));
      g.tactile.resize(hand.sensors.size());
      for (std::size_t s = 0; s < hand.sensors.size(); ++s) {
        const std::size_t n = static_cast<std::size_t>(hand.sensors[s].taxel_count());
        g.tactile[s].assign(tac[s].begin() + static_cast<std::ptrdiff_t>(pos * n),
                            tac[s].begin() + static_cast<std::ptrdiff_t>((pos + len) * n));
      }
      pos += len;
      out.push_back(std::move(g));
    }
    return out;
  }
};

GraspFileReader::GraspFileReader(const std::string& path) : impl_(std::make_unique<Impl>()) {
  impl_->path = path;
  impl_->load();
}
GraspFileReader::GraspFileReader() : impl_(std::make_unique<Impl>()) {}

GraspFileReader GraspFileReader::from_memory(std::vector<char> image, const std::string& name) {
  if (image.empty()) throw FormatError(name, "empty input, expected an HDF5 file");
  GraspFileReader r;
  r.impl_->path = name;
  r.impl_->image = std::move(image);
  r.impl_->load();
  return r;
}

bool GraspFileReader::has_uncommitted_tail() const { return impl_->uncommitted_tail; }

GraspFileReader::~GraspFileReader() = default;
GraspFileReader::GraspFileReader(GraspFileReader&&) noexcept = default;
GraspFileReader& GraspFileReader::operator=(GraspFileReader&&) noexcept = default;

const std::string& GraspFileReader::path() const { return impl_->path; }
const HandSpec& GraspFileReader::hand() const { return impl_->hand; }
const Provenance& GraspFileReader::provenance() const { return impl_->prov; }
int GraspFileReader::schema_minor() const { return impl_->minor; }
std::size_t GraspFileReader::sequence_count() const { return impl_->seqs.size(); }
std::size_t GraspFileReader::sample_count() const { return impl_->samples; }
const std::vector<SequenceInfo>& GraspFileReader::sequences() const { return impl_->seqs; }

GraspSequence GraspFileReader::read_sequence(std::size_t i) const { return std::move(impl_->read_block(i, 1)[0]); }

std::vector<GraspSequence> GraspFileReader::read_sequences(std::size_t first, std::size_t count) const {
  return impl_->read_block(first, count);
}

GraspSequence GraspFileReader::read_samples(std::size_t i, std::size_t t0, std::size_t n) const {
  if (i >= impl_->seqs.size()) throw UsageError("sequence index out of range");
  if (n == 0 || t0 + n > static_cast<std::size_t>(impl_->seqs[i].length))
    throw UsageError("sample range out of range for sequence '" + impl_->seqs[i].id + "'");
  return std::move(impl_->read_block(i, 1, static_cast<std::int64_t>(t0), static_cast<std::int64_t>(n))[0]);
}

Dataset GraspFileReader::read_all() const {
  Dataset ds;
  ds.hand = impl_->hand;
  ds.provenance = impl_->prov;
  ds.sequences.reserve(impl_->seqs.size());
  constexpr std::size_t kBlock = 512;
  for (std::size_t i = 0; i < impl_->seqs.size(); i += kBlock) {
    auto block = impl_->read_block(i, std::min(kBlock, impl_->seqs.size() - i));
    std::move(block.begin(), block.end(), std::back_inserter(ds.sequences));
  }
  return ds;
}

// ---------------------------------------------------------------- writing core

namespace {

/// An open grasps.h5 being written: creation, reopening for append, and the
/// block append that both GraspFileWriter and GraspFileAppender use.
struct H5GraspFile {
  std::string path;     // the file HDF5 writes (a temporary file for the writer)
  std::string display;  // the name people know (for messages)
  HandSpec hand;
  Handle file, time, joints;
  std::vector<Handle> tactile;
  Handle off, len, lab, pose, extra;
  std::vector<Handle> strings;
  std::uint64_t n_seq = 0, n_samples = 0;
  /// Set when a write failed part-way (disk full, I/O error): the in-memory
  /// HDF5 state then holds a half-written block that must never be flushed
  /// over the committed file, so the file is abandoned instead of closed.
  bool broken = false;

  static hsize_t chunk_rows_for(std::size_t row_bytes, const WriteOptions& opt) {
    std::size_t rows = opt.chunk_bytes / std::max<std::size_t>(row_bytes, 1);
    return static_cast<hsize_t>(std::clamp<std::size_t>(rows, 16, 65536));
  }

  void create(const HandSpec& h, const Provenance& prov, const WriteOptions& opt) {
    h5::silence_errors();
    hand = h;
    Handle fcpl(H5Pcreate(H5P_FILE_CREATE));
    // Never reuse freed file space: an append that rewrites a partly filled
    // chunk then puts it at the end of the file instead of over space that the
    // last committed metadata may still point to, which keeps every committed
    // sequence intact if the process dies mid-append (docs/data-format.md).
    H5Pset_file_space_strategy(fcpl, H5F_FSPACE_STRATEGY_NONE, 0, 1);
    H5Pset_obj_track_times(fcpl, 0);  // root group: no timestamps either
    // With the default (earliest) format bounds this gives superblock v2,
    // which h5py and HDF5 1.8 read and which has no "file open for write"
    // flag that would lock a file after a killed writer.
    hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, fcpl, H5P_DEFAULT);
    if (f < 0) throw IoError(display + ": cannot create HDF5 file");
    file = Handle(f);
    h5::write_attr_string(file, "format", kGraspFormatName);
    h5::write_attr_int(file, "schema_major", kGraspSchemaMajor);
    h5::write_attr_int(file, "schema_minor", kGraspSchemaMinor);
    h5::write_attr_int(file, "sequence_count", 0);
    h5::write_attr_string(file, "hand_spec", hand.to_json().dump());
    h5::write_attr_string(file, "provenance", prov.to_json().dump());
    h5::create_group(file, "/samples", display);
    h5::create_group(file, "/samples/tactile", display);
    h5::create_group(file, "/sequences", display);
    const int lvl = opt.deflate_level;
    h5::create_extendible(file, "/samples/time", H5T_IEEE_F64LE, {}, chunk_rows_for(8, opt), lvl, display);
    h5::create_extendible(file, "/samples/joints", H5T_IEEE_F32LE, {hand.joints.size()},
                          chunk_rows_for(4 * std::max<std::size_t>(hand.joints.size(), 1), opt), lvl, display);
    for (const auto& s : hand.sensors)
      h5::create_extendible(file, sensor_path(s), H5T_IEEE_F32LE,
                            {static_cast<hsize_t>(s.rows), static_cast<hsize_t>(s.cols)},
                            chunk_rows_for(4 * static_cast<std::size_t>(s.taxel_count()), opt), lvl, display);
    h5::create_extendible(file, "/sequences/offset", H5T_STD_I64LE, {}, kSequenceChunk, lvl, display);
    h5::create_extendible(file, "/sequences/length", H5T_STD_I64LE, {}, kSequenceChunk, lvl, display);
    h5::create_extendible(file, "/sequences/label", H5T_STD_I8LE, {}, kSequenceChunk, lvl, display);
    h5::create_extendible(file, "/sequences/pose", H5T_IEEE_F64LE, {7}, kSequenceChunk, lvl, display);
    Handle st = h5::vlen_string_type();
    for (const char* c : kStringColumns)
      h5::create_extendible(file, std::string("/sequences/") + c, st, {}, kSequenceChunk, 0, display);
    h5::create_extendible(file, "/sequences/extra", st, {}, kSequenceChunk, 0, display);
    open_datasets();
  }

  /// Validate an existing file before appending to it, and take its hand,
  /// counts and ids. A file with arrays longer than its committed counts (left
  /// by a killed append of grasp-ml before 0.4, which appended in place) is
  /// first rewritten from its committed sequences, renamed over the old one.
  void inspect_existing(std::unordered_set<std::string>* ids, const WriteOptions& opt) {
    h5::silence_errors();
    bool rebuild = false;
    {
      GraspFileReader r(path);  // validates format, schema and consistency
      hand = r.hand();
      n_seq = r.sequence_count();
      n_samples = r.sample_count();
      for (const auto& s : r.sequences()) ids->insert(s.id);
      rebuild = r.has_uncommitted_tail();
    }
    if (rebuild) rebuild_committed(opt);
  }

  /// Open `path` for writing. HDF5's own file lock is off: the appender holds
  /// util::FileLock on both of its files, which HDF5's lock from a second
  /// descriptor in this process would collide with.
  void open_for_append(std::uint64_t sequences, std::uint64_t samples) {
    h5::silence_errors();
    Handle fapl(H5Pcreate(H5P_FILE_ACCESS));
    H5Pset_file_locking(fapl, 0, 1);
    hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, fapl);
    if (f < 0) throw IoError(display + ": cannot open " + path + " for appending");
    file = Handle(f);
    broken = false;
    n_seq = sequences;
    n_samples = samples;
    open_datasets();
    truncate_to_committed();
  }

  void rebuild_committed(const WriteOptions& opt) {
    GraspFileReader r(path);
    GraspFileWriter w(path, r.hand(), r.provenance(), opt);
    const std::size_t block = 256;
    for (std::size_t i = 0; i < r.sequence_count(); i += block)
      for (const auto& g : r.read_sequences(i, std::min(block, r.sequence_count() - i))) w.append(g);
    w.commit();
  }

  void open_datasets() {
    auto open = [&](const std::string& p) {
      hid_t d = H5Dopen2(file, p.c_str(), H5P_DEFAULT);
      if (d < 0) throw DataError(display + ":" + p, "missing dataset");
      return Handle(d);
    };
    time = open("/samples/time");
    joints = open("/samples/joints");
    tactile.clear();
    for (const auto& s : hand.sensors) tactile.push_back(open(sensor_path(s)));
    off = open("/sequences/offset");
    len = open("/sequences/length");
    lab = open("/sequences/label");
    pose = open("/sequences/pose");
    extra = open("/sequences/extra");
    strings.clear();
    for (const char* c : kStringColumns) strings.push_back(open(std::string("/sequences/") + c));
  }

  void set_rows(hid_t d, const std::string& p, std::uint64_t rows) {
    auto dm = h5::dims(d, display, p);
    if (dm[0] == rows) return;
    dm[0] = rows;
    if (H5Dset_extent(d, dm.data()) < 0) throw IoError(display + ":" + p + ": cannot resize dataset");
  }

  void truncate_to_committed() {
    set_rows(time, "/samples/time", n_samples);
    set_rows(joints, "/samples/joints", n_samples);
    for (std::size_t s = 0; s < hand.sensors.size(); ++s) set_rows(tactile[s], sensor_path(hand.sensors[s]), n_samples);
    set_rows(off, "/sequences/offset", n_seq);
    set_rows(len, "/sequences/length", n_seq);
    set_rows(lab, "/sequences/label", n_seq);
    set_rows(pose, "/sequences/pose", n_seq);
    set_rows(extra, "/sequences/extra", n_seq);
    for (std::size_t k = 0; k < strings.size(); ++k) set_rows(strings[k], std::string("/sequences/") + kStringColumns[k], n_seq);
  }

  /// Write a block of sequences: samples first, then the per-sequence
  /// columns. The committed count is raised separately (commit_count), so a
  /// reader never sees a sequence whose samples are not all there.
  void append_block(const std::vector<const GraspSequence*>& block) {
    if (block.empty()) return;
    if (broken) throw IoError(display + ": an earlier write failed; the file is no longer written");
    try {
      append_block_unchecked(block);
    } catch (...) {
      broken = true;
      throw;
    }
  }

  void append_block_unchecked(const std::vector<const GraspSequence*>& block) {
    std::uint64_t ns = 0;
    for (auto* g : block) ns += g->length();
    const std::size_t J = hand.joints.size();
    std::vector<double> tbuf;
    tbuf.reserve(ns);
    std::vector<float> jbuf;
    jbuf.reserve(ns * J);
    for (auto* g : block) {
      tbuf.insert(tbuf.end(), g->time.begin(), g->time.end());
      jbuf.insert(jbuf.end(), g->joints.begin(), g->joints.end());
    }
    h5::append_rows(time, H5T_NATIVE_DOUBLE, n_samples, ns, tbuf.data(), display, "/samples/time");
    h5::append_rows(joints, H5T_NATIVE_FLOAT, n_samples, ns, J ? jbuf.data() : nullptr, display, "/samples/joints");
    for (std::size_t s = 0; s < hand.sensors.size(); ++s) {
      std::vector<float> buf;
      buf.reserve(ns * static_cast<std::size_t>(hand.sensors[s].taxel_count()));
      for (auto* g : block) buf.insert(buf.end(), g->tactile[s].begin(), g->tactile[s].end());
      h5::append_rows(tactile[s], H5T_NATIVE_FLOAT, n_samples, ns, buf.data(), display, sensor_path(hand.sensors[s]));
    }
    const std::size_t nb = block.size();
    std::vector<std::int64_t> o(nb), l(nb);
    std::vector<std::int8_t> lb(nb);
    std::vector<double> p(nb * 7, std::numeric_limits<double>::quiet_NaN());
    std::vector<std::vector<std::string>> cols(std::size(kStringColumns));
    std::vector<std::string> ex;
    std::uint64_t pos = n_samples;
    for (std::size_t i = 0; i < nb; ++i) {
      const GraspSequence& g = *block[i];
      o[i] = static_cast<std::int64_t>(pos);
      l[i] = static_cast<std::int64_t>(g.length());
      pos += g.length();
      lb[i] = static_cast<std::int8_t>(g.label);
      if (g.pose) {
        const Pose& q = *g.pose;
        double v[7] = {q.x, q.y, q.z, q.qw, q.qx, q.qy, q.qz};
        std::copy(v, v + 7, &p[i * 7]);
      }
      cols[0].push_back(g.id);
      cols[1].push_back(g.object);
      cols[2].push_back(g.object_class);
      cols[3].push_back(g.strategy);
      cols[4].push_back(g.session);
      ex.push_back(g.extra.is_null() ? "{}" : g.extra.dump());
    }
    h5::append_rows(off, H5T_NATIVE_INT64, n_seq, nb, o.data(), display, "/sequences/offset");
    h5::append_rows(len, H5T_NATIVE_INT64, n_seq, nb, l.data(), display, "/sequences/length");
    h5::append_rows(lab, H5T_NATIVE_INT8, n_seq, nb, lb.data(), display, "/sequences/label");
    h5::append_rows(pose, H5T_NATIVE_DOUBLE, n_seq, nb, p.data(), display, "/sequences/pose");
    for (std::size_t k = 0; k < cols.size(); ++k)
      h5::append_strings(strings[k], n_seq, cols[k], display, std::string("/sequences/") + kStringColumns[k]);
    h5::append_strings(extra, n_seq, ex, display, "/sequences/extra");
    n_seq += nb;
    n_samples += ns;
  }

  /// Raise the committed count to the sequences appended so far. Readers use
  /// only the first `sequence_count` sequences; a file reaches its own name
  /// only once complete (renamed by the writer, exchanged by the appender),
  /// so the count and the arrays it counts are written by one HDF5 close.
  void commit_count() { h5::write_attr_int(file, "sequence_count", static_cast<std::int64_t>(n_seq)); }

  void flush() {
    if (broken) throw IoError(display + ": an earlier write failed; the file is no longer written");
    if (H5Fflush(file, H5F_SCOPE_GLOBAL) < 0) {
      broken = true;
      throw IoError(display + ": flush failed (disk full?)");
    }
  }

  /// Drop every handle without letting HDF5 write anything more.
  void abandon() {
    for (auto& h : tactile) h.release();
    for (auto& h : strings) h.release();
    for (Handle* h : {&time, &joints, &off, &len, &lab, &pose, &extra, &file}) h->release();
  }

  void close() {
    if (!file.valid()) return;
    if (broken) {
      abandon();
      return;
    }
    tactile.clear();
    strings.clear();
    for (Handle* h : {&time, &joints, &off, &len, &lab, &pose, &extra}) h->reset();
    herr_t st = H5Fclose(file.release());
    if (st < 0) {
      broken = true;
      throw IoError(display + ": closing failed (disk full?)");
    }
  }
};

}  // namespace

// ---------------------------------------------------------------- writer

struct GraspFileWriter::Impl {
  util::AtomicOutput out;
  H5GraspFile h5;
  WriteOptions opt;
  std::vector<GraspSequence> buffer;
  std::size_t buffered_samples = 0, count = 0;
  std::unordered_set<std::string> ids;
  bool committed = false;
  explicit Impl(const std::string& path) : out(path) {}

  void flush_buffer() {
    std::vector<const GraspSequence*> ptrs;
    for (auto& g : buffer) ptrs.push_back(&g);
    h5.append_block(ptrs);
    h5.commit_count();  // a new file is renamed into place only when complete
    buffer.clear();
    buffered_samples = 0;
  }
};

GraspFileWriter::GraspFileWriter(const std::string& path, const HandSpec& hand, const Provenance& prov,
                                 const WriteOptions& opt)
    : impl_(std::make_unique<Impl>(path)) {
  hand.validate(path);
  impl_->opt = opt;
  impl_->h5.path = impl_->out.temp_path();
  impl_->h5.display = path;
  impl_->h5.create(hand, prov, opt);
}

GraspFileWriter::~GraspFileWriter() {
  if (impl_ && !impl_->committed) {
    try {
      impl_->h5.close();
    } catch (...) {
    }
  }
}

void GraspFileWriter::append(const GraspSequence& seq) {
  seq.validate(impl_->h5.hand, impl_->h5.display + " (sequence '" + seq.id + "')");
  if (!impl_->ids.insert(seq.id).second)
    throw DataError(impl_->h5.display, "duplicate sequence id '" + seq.id + "'");
  impl_->buffered_samples += seq.length();
  impl_->buffer.push_back(seq);
  ++impl_->count;
  if (impl_->buffered_samples >= 16384) impl_->flush_buffer();
}

std::size_t GraspFileWriter::sequence_count() const { return impl_->count; }

void GraspFileWriter::commit() {
  impl_->flush_buffer();
  impl_->h5.flush();
  impl_->h5.close();
  impl_->out.commit();
  impl_->committed = true;
}

// ---------------------------------------------------------------- appender

// An append never writes to the file under its own name. HDF5 1.10 writes its
// metadata cache in no fixed order, so a process killed during an in-place
// append could leave committed sequences pointing at chunks past the end of
// the file the superblock records (seen in CI: "cannot read data" on
// /samples/time after a SIGKILL). Instead the appender keeps a staging copy
// `.<name>.append` beside the file, in step with it between appends: a
// sequence is written to the copy, which is closed and fsynced and then
// exchanged with the file (one atomic rename); the previous file, now under the
// staging name, receives the same sequence and becomes the next copy. A kill
// at any moment leaves the file either as it was or with the new sequence,
// every byte of it written by a completed HDF5 close (docs/data-format.md).
struct GraspFileAppender::Impl {
  H5GraspFile h5;     // the staging copy, open between appends
  std::string path;     // the file (a symbolic link resolved)
  std::string display;  // its name as given, for messages
  std::string stage;    // the staging copy's name
  WriteOptions opt;
  std::unordered_set<std::string> ids;
  util::FileLock lock_file, lock_stage;  // the two files, whichever name each has
  bool broken = false;

  void fail(const std::string& why) {
    broken = true;
    h5.abandon();
    throw IoError(display + ": " + why);
  }
};

namespace {
std::string staging_path(const std::string& path) {
  fs::path p(path);
  return (p.parent_path() / ("." + p.filename().string() + ".append")).string();
}
}  // namespace

GraspFileAppender::GraspFileAppender(const std::string& path, const HandSpec& hand, const Provenance& prov,
                                     const WriteOptions& opt)
    : impl_(std::make_unique<Impl>()) {
  if (path == "-") throw UsageError("appending needs a file, not stdout");
  hand.validate(path);
  Impl& m = *impl_;
  m.opt = opt;
  std::error_code ec;
  // Through a symbolic link, append to the file it points to (the exchange
  // would otherwise replace the link itself).
  m.path = fs::is_symlink(path, ec) ? fs::canonical(path, ec).string() : path;
  if (m.path.empty()) throw IoError(path + ": broken symbolic link");
  m.stage = staging_path(m.path);
  m.display = path;
  if (!fs::exists(m.path, ec)) {
    // Create the empty file atomically, then append to it.
    GraspFileWriter w(m.path, hand, prov, opt);
    w.commit();
  }
  const char* holder = "another record or ingest --append, or a program reading it";
  // Fail with "in use" rather than as an unreadable file when another program
  // has it; the lock is taken for good after the reader below has closed it
  // (HDF5's shared lock from the reader would collide with ours).
  { util::FileLock probe(m.path, holder); }
  m.h5.path = m.path;
  m.h5.display = path;
  m.h5.inspect_existing(&m.ids, opt);
  std::string diff;
  if (!m.h5.hand.compatible_with(hand, &diff, true))
    throw DataError(path, "cannot append: the file is for hand '" + m.h5.hand.name + "', not '" + hand.name + "' (" +
                              diff + ")");
  m.lock_file = util::FileLock(m.path, holder);
  // A staging copy left by a killed appender is stale: start from the file.
  fs::remove(m.stage, ec);
  try {
    fs::copy_file(m.path, m.stage, fs::copy_options::overwrite_existing);
  } catch (const fs::filesystem_error& e) {
    fs::remove(m.stage, ec);
    throw IoError(path + ": cannot make the staging copy " + m.stage + " for appending (disk full?): " +
                  e.code().message());
  }
  m.lock_stage = util::FileLock(m.stage, holder);
  m.h5.path = m.stage;
  try {
    m.h5.open_for_append(m.h5.n_seq, m.h5.n_samples);
  } catch (...) {
    m.h5.abandon();
    fs::remove(m.stage, ec);
    throw;
  }
}

GraspFileAppender::~GraspFileAppender() {
  try {
    close();
  } catch (...) {
  }
}

void GraspFileAppender::append(const GraspSequence& seq) {
  Impl& m = *impl_;
  if (m.broken) throw IoError(m.display + ": an earlier append failed; restart to append more (the file is intact)");
  if (!m.h5.file.valid()) throw Error("append after close");
  seq.validate(m.h5.hand, m.display + " (sequence '" + seq.id + "')");
  if (m.ids.count(seq.id)) throw DataError(m.display, "duplicate sequence id '" + seq.id + "'");
  const std::uint64_t seq0 = m.h5.n_seq, samples0 = m.h5.n_samples;
  // 1. The staging copy gets the sequence and is closed (HDF5 writes all it
  //    will ever write) and made durable.
  try {
    m.h5.append_block({&seq});
    m.h5.commit_count();
    m.h5.close();
  } catch (const Error& e) {
    m.fail(std::string("append failed, the file is unchanged: ") + e.what());
  }
  if (m.opt.fsync_each_append) util::fsync_path(m.stage);
  // 2. The commit: the copy becomes the file in one rename.
  try {
    util::exchange_files(m.stage, m.path);
  } catch (const Error& e) {
    m.broken = true;
    throw;
  }
  if (m.opt.fsync_each_append) util::fsync_parent(m.path);
  m.ids.insert(seq.id);
  // 3. The previous file, now the staging copy, catches up.
  try {
    m.h5.open_for_append(seq0, samples0);
    m.h5.append_block({&seq});
    m.h5.commit_count();
  } catch (const Error& e) {
    m.fail(std::string("sequence '") + seq.id + "' is appended, but updating the staging copy " + m.stage +
           " failed, so no more can be: " + e.what());
  }
}

std::size_t GraspFileAppender::sequence_count() const { return impl_->h5.n_seq; }

void GraspFileAppender::close() {
  if (!impl_) return;
  Impl& m = *impl_;
  if (m.stage.empty()) return;
  // The staging copy is only ever a copy: close it (abandoned if broken) and
  // remove it; the file itself has been complete since the last commit.
  std::error_code ec;
  if (m.broken) {
    m.h5.abandon();
  } else if (m.h5.file.valid()) {
    try {
      m.h5.close();
    } catch (const Error&) {
    }
  }
  fs::remove(m.stage, ec);
  m.stage.clear();
  m.lock_stage = util::FileLock();
  m.lock_file = util::FileLock();
}

// ---------------------------------------------------------------- whole files

void write_dataset(const std::string& path, const Dataset& ds, const WriteOptions& opt) {
  GraspFileWriter w(path, ds.hand, ds.provenance, opt);
  for (const auto& s : ds.sequences) w.append(s);
  w.commit();
}

Dataset read_dataset(const std::string& path) { return GraspFileReader(path).read_all(); }

std::string hdf5_format_name(const std::string& path) {
  std::vector<char> image;
  Handle f = open_readonly(path, &image);
  if (!h5::has_attr(f, "format")) return "";
  return h5::read_attr_string(f, "format", path, "/");
}

}  // namespace graspml::data
