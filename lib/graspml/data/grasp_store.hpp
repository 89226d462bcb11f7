#pragma once
/// grasps.h5: the on-disk grasp-sequence format, HDF5 schema v1.
/// docs/data-format.md is the contract; this header is its implementation.
///
///   /                         attrs: format = "grasp-ml/grasps", schema_major = 1,
///                                    schema_minor = 0, sequence_count (committed),
///                                    hand_spec (JSON), provenance (JSON)
///   /samples/time             float64 [N]              seconds
///   /samples/joints           float32 [N, J]
///   /samples/tactile/<name>   float32 [N, rows, cols]  one per sensor, hand-spec order
///   /sequences/offset         int64   [S]  first sample of each sequence
///   /sequences/length         int64   [S]
///   /sequences/id, object, object_class, strategy, session   vlen UTF-8 strings [S]
///   /sequences/label          int8    [S]  1 stable, 0 unstable, -1 unlabelled
///   /sequences/pose           float64 [S, 7]  x y z qw qx qy qz (NaN row: unknown)
///   /sequences/extra          vlen UTF-8 JSON object per sequence [S]
///
/// N = sum of lengths. Sample arrays are chunked along N and compressed
/// (shuffle + deflate). Only the first `sequence_count` sequences are
/// committed; readers ignore anything beyond (an append killed part-way).
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "graspml/data/dataset.hpp"

namespace graspml::data {

inline constexpr const char* kGraspFormatName = "grasp-ml/grasps";
inline constexpr int kGraspSchemaMajor = 1;  ///< readers refuse another major version
inline constexpr int kGraspSchemaMinor = 0;  ///< newer minor versions only add fields

/// A sequence's metadata, without its samples.
struct SequenceInfo {
  std::string id, object, object_class, strategy, session;
  Label label = Label::Unlabelled;
  std::optional<Pose> pose;
  nlohmann::json extra = nlohmann::json::object();
  std::int64_t offset = 0;  ///< index of its first sample in /samples
  std::int64_t length = 0;
};

struct WriteOptions {
  int deflate_level = 1;       ///< 0 = no compression; 1 is fast and tactile images compress well
  std::size_t chunk_bytes = 64 * 1024;  ///< target size of one chunk of a sample array
  bool fsync_each_append = true;         ///< appender: fsync after each sequence (power-loss safety)
};

/// Reads a grasps.h5 file ("-" reads an HDF5 image from stdin). Throws
/// FormatError for files of another kind or schema, DataError naming the HDF5
/// path for inconsistent contents, IoError if it cannot be opened.
class GraspFileReader {
 public:
  explicit GraspFileReader(const std::string& path);
  /// Read an HDF5 file image held in memory; `name` is used in messages.
  static GraspFileReader from_memory(std::vector<char> image, const std::string& name);
  ~GraspFileReader();
  GraspFileReader(GraspFileReader&&) noexcept;
  GraspFileReader& operator=(GraspFileReader&&) noexcept;

  const std::string& path() const;
  const HandSpec& hand() const;
  const Provenance& provenance() const;
  int schema_minor() const;
  std::size_t sequence_count() const;
  std::size_t sample_count() const;
  const std::vector<SequenceInfo>& sequences() const;
  /// Some array is longer than the committed counts say: an append was cut
  /// before it committed (readers ignore the tail; an appender rewrites the file).
  bool has_uncommitted_tail() const;

  /// Sequence i with all its samples.
  GraspSequence read_sequence(std::size_t i) const;
  /// Sequences [first, first + count), read with one HDF5 call per array.
  std::vector<GraspSequence> read_sequences(std::size_t first, std::size_t count) const;
  /// Samples [t0, t0 + n) of sequence i only (e.g. the last sample, x_T).
  GraspSequence read_samples(std::size_t i, std::size_t t0, std::size_t n) const;
  Dataset read_all() const;

 private:
  GraspFileReader();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Writes a new grasps.h5 to a temporary file beside `path` and renames it into
/// place on commit(), so nothing is left if the writer fails or is killed.
/// "-" writes the file to stdout on commit(). Sequences are buffered and
/// written in blocks; memory stays bounded by the buffer.
class GraspFileWriter {
 public:
  GraspFileWriter(const std::string& path, const HandSpec& hand, const Provenance& prov,
                  const WriteOptions& opt = {});
  ~GraspFileWriter();
  /// Validates the sequence against the hand (DataError) and checks its id is new.
  void append(const GraspSequence& seq);
  std::size_t sequence_count() const;
  void commit();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Appends sequences to a grasps.h5 in place, one durable sequence at a time:
/// when append() returns, the sequence is on disk and committed; a process
/// killed during append() leaves every earlier sequence readable. Creates the
/// file (atomically) if it does not exist; refuses a file of another hand.
class GraspFileAppender {
 public:
  GraspFileAppender(const std::string& path, const HandSpec& hand, const Provenance& prov,
                    const WriteOptions& opt = {});
  ~GraspFileAppender();
  void append(const GraspSequence& seq);
  std::size_t sequence_count() const;
  void close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Write a whole dataset atomically.
void write_dataset(const std::string& path, const Dataset& ds, const WriteOptions& opt = {});
/// Read a whole dataset.
Dataset read_dataset(const std::string& path);

/// The value of the root attribute "format" of an HDF5 file, or "" if the file
/// is HDF5 without it; throws IoError/FormatError if it is not HDF5 at all.
/// Lets `info` describe every file kind the toolkit writes.
std::string hdf5_format_name(const std::string& path);

}  // namespace graspml::data
