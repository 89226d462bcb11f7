#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "graspml/data/grasp_store.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/rng.hpp"

using namespace graspml;
using namespace graspml::data;
namespace fs = std::filesystem;

namespace {

HandSpec small_hand() {
  HandSpec h;
  h.name = "test2";
  h.sensors = {{"left", 3, 2, 4095, "raw12", "left finger"}, {"right", 2, 2, 4095, "raw12", "right finger"}};
  h.joints = {{"opening", "m", 0, 0.1}, {"wrist", "rad", -1, 1}};
  return h;
}

GraspSequence make_seq(const HandSpec& h, const std::string& id, std::size_t T, util::Rng& rng) {
  GraspSequence g = GraspSequence::for_hand(h);
  g.id = id;
  g.object = "box";
  g.object_class = "box";
  g.strategy = "side";
  g.session = "s1";
  g.label = rng.uniform() < 0.5 ? Label::Stable : Label::Unstable;
  if (rng.uniform() < 0.5) g.pose = Pose{rng.normal(), rng.normal(), rng.normal(), 1, 0, 0, 0};
  g.extra = {{"quality", rng.uniform()}, {"mass", 0.25}};
  for (std::size_t t = 0; t < T; ++t) {
    g.time.push_back(0.01 * static_cast<double>(t));
    for (std::size_t s = 0; s < h.sensors.size(); ++s)
      for (int k = 0; k < h.sensors[s].taxel_count(); ++k)
        g.tactile[s].push_back(static_cast<float>(rng.uniform(0, 4095)));
    for (std::size_t j = 0; j < h.joints.size(); ++j) g.joints.push_back(static_cast<float>(rng.normal()));
  }
  return g;
}

struct TempDir {
  fs::path dir;
  TempDir() {
    dir = fs::temp_directory_path() / ("graspml-store-" + std::to_string(::getpid()) + "-" +
                                       std::to_string(reinterpret_cast<std::uintptr_t>(this)));
    fs::create_directories(dir);
  }
  ~TempDir() { fs::remove_all(dir); }
  std::string operator/(const std::string& n) const { return (dir / n).string(); }
};

}  // namespace

TEST(GraspStore, RoundTripIsBitExact) {
  TempDir tmp;
  HandSpec h = small_hand();
  util::Rng rng(42);
  Dataset ds;
  ds.hand = h;
  ds.provenance = Provenance::now("unit test");
  for (int i = 0; i < 57; ++i) ds.sequences.push_back(make_seq(h, "g" + std::to_string(i), 1 + rng.below(40), rng));
  write_dataset(tmp / "a.h5", ds);
  Dataset back = read_dataset(tmp / "a.h5");
  ASSERT_EQ(back.sequences.size(), ds.sequences.size());
  EXPECT_EQ(back.hand.to_json(), h.to_json());
  EXPECT_EQ(back.provenance, ds.provenance);
  for (std::size_t i = 0; i < ds.sequences.size(); ++i) EXPECT_TRUE(back.sequences[i] == ds.sequences[i]) << i;
  // Sub-range reads return exactly those samples.
  GraspFileReader r(tmp / "a.h5");
  const auto& s3 = ds.sequences[3];
  GraspSequence last = r.read_samples(3, s3.length() - 1, 1);
  ASSERT_EQ(last.length(), 1u);
  EXPECT_EQ(last.time[0], s3.time.back());
  EXPECT_EQ(last.tactile[1].back(), s3.tactile[1].back());
  EXPECT_EQ(r.sample_count(), ds.sample_count());
}

TEST(GraspStore, WriterRejectsBadSequencesAndLeavesNoFile) {
  TempDir tmp;
  HandSpec h = small_hand();
  util::Rng rng(1);
  {
    GraspFileWriter w(tmp / "b.h5", h, Provenance::now("t"));
    auto g = make_seq(h, "x", 3, rng);
    g.tactile[0][2] = std::nanf("");
    EXPECT_THROW(w.append(g), DataError);
    auto g2 = make_seq(h, "y", 3, rng);
    g2.time[2] = -1;
    EXPECT_THROW(w.append(g2), DataError);
    auto g3 = make_seq(h, "z", 3, rng);
    g3.tactile[1].pop_back();
    EXPECT_THROW(w.append(g3), DataError);
    GraspSequence empty = GraspSequence::for_hand(h);
    empty.id = "e";
    EXPECT_THROW(w.append(empty), DataError);
    w.append(make_seq(h, "ok", 3, rng));
    EXPECT_THROW(w.append(make_seq(h, "ok", 3, rng)), DataError);  // duplicate id
    // no commit: destructor must remove the temporary file
  }
  EXPECT_TRUE(fs::is_empty(tmp.dir));
}

TEST(GraspStore, AppenderAddsDurablyAndTruncatesUncommittedTail) {
  TempDir tmp;
  HandSpec h = small_hand();
  util::Rng rng(7);
  std::vector<GraspSequence> seqs;
  {
    GraspFileAppender a(tmp / "c.h5", h, Provenance::now("t"));
    for (int i = 0; i < 5; ++i) {
      seqs.push_back(make_seq(h, "a" + std::to_string(i), 10, rng));
      a.append(seqs.back());
      // Each append is visible to a reader at once.
    }
  }
  {
    GraspFileAppender a(tmp / "c.h5", h, Provenance::now("t"));
    EXPECT_EQ(a.sequence_count(), 5u);
    seqs.push_back(make_seq(h, "b0", 4, rng));
    a.append(seqs.back());
    EXPECT_THROW(a.append(seqs.back()), DataError);
  }
  Dataset back = read_dataset(tmp / "c.h5");
  ASSERT_EQ(back.sequences.size(), seqs.size());
  for (std::size_t i = 0; i < seqs.size(); ++i) EXPECT_TRUE(back.sequences[i] == seqs[i]);
  HandSpec other = small_hand();
  other.sensors[0].rows = 4;
  EXPECT_THROW(GraspFileAppender(tmp / "c.h5", other, Provenance::now("t")), DataError);
}

TEST(GraspStore, AppenderCommitsByRenamingAStagingCopy) {
  TempDir tmp;
  HandSpec h = small_hand();
  util::Rng rng(11);
  const std::string file = tmp / "c.h5", stage = tmp / ".c.h5.append";
  {
    std::ofstream f(stage);  // left by a killed appender: never trusted
    f << "half-written staging copy";
  }
  std::vector<GraspSequence> seqs;
  {
    GraspFileAppender a(file, h, Provenance::now("t"));
    EXPECT_TRUE(fs::exists(stage));
    for (int i = 0; i < 4; ++i) {
      seqs.push_back(make_seq(h, "s" + std::to_string(i), 3 + i, rng));
      a.append(seqs.back());
      // After every append the file under its name is a complete file with
      // every sequence so far (read from a byte copy: the appender holds a lock).
      fs::copy_file(file, tmp / "snap.h5", fs::copy_options::overwrite_existing);
      Dataset snap = read_dataset(tmp / "snap.h5");
      ASSERT_EQ(snap.sequences.size(), seqs.size());
      EXPECT_TRUE(snap.sequences.back() == seqs.back());
    }
    // A second writer is refused, naming the file; the first goes on.
    try {
      GraspFileAppender b(file, h, Provenance::now("t"));
      ADD_FAILURE() << "a second appender opened the file";
    } catch (const IoError& e) {
      EXPECT_NE(std::string(e.what()).find(file), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("in use"), std::string::npos) << e.what();
    }
    seqs.push_back(make_seq(h, "s4", 2, rng));
    a.append(seqs.back());
  }
  EXPECT_FALSE(fs::exists(stage));
  // Through a symbolic link the file it points to is appended to; the link stays.
  fs::create_symlink(file, tmp / "link.h5");
  {
    GraspFileAppender a(tmp / "link.h5", h, Provenance::now("t"));
    seqs.push_back(make_seq(h, "s5", 2, rng));
    a.append(seqs.back());
  }
  EXPECT_TRUE(fs::is_symlink(tmp / "link.h5"));
  EXPECT_FALSE(fs::exists(stage));
  Dataset back = read_dataset(file);
  ASSERT_EQ(back.sequences.size(), seqs.size());
  for (std::size_t i = 0; i < seqs.size(); ++i) EXPECT_TRUE(back.sequences[i] == seqs[i]);
}

TEST(GraspStore, RefusesOtherFormatsAndSchemas) {
  TempDir tmp;
  {
    std::ofstream f(tmp / "not.h5");
    f << "hello, this is not HDF5";
  }
  EXPECT_THROW(GraspFileReader(tmp / "not.h5"), FormatError);
  EXPECT_THROW(GraspFileReader(tmp / "missing.h5"), IoError);
  // Truncated file.
  HandSpec h = small_hand();
  util::Rng rng(3);
  Dataset ds{h, {}, Provenance::now("t")};
  for (int i = 0; i < 30; ++i) ds.sequences.push_back(make_seq(h, std::to_string(i), 50, rng));
  write_dataset(tmp / "t.h5", ds);
  auto size = fs::file_size(tmp / "t.h5");
  fs::copy_file(tmp / "t.h5", tmp / "cut.h5");
  fs::resize_file(tmp / "cut.h5", size / 2);
  EXPECT_THROW(read_dataset(tmp / "cut.h5"), DataError);
}

TEST(GraspStore, FrozenSchemaV1FileKeepsLoading) {
  // Written by grasp-ml 0.1.0 from tests/fuzz/corpus/fuzz_data_csv_ingest/long.csv
  // (hand "fuzz": two 2x2 pads, one joint). Never regenerate it: it is the
  // compatibility check for readers of schema 1.x.
  GraspFileReader r(std::string(GRASPML_FIXTURES) + "/data/grasps_v1.h5");
  EXPECT_EQ(r.hand().name, "fuzz");
  ASSERT_EQ(r.sequence_count(), 2u);
  EXPECT_EQ(r.sample_count(), 4u);
  GraspSequence g2 = r.read_sequence(1);
  EXPECT_EQ(g2.id, "g2");
  EXPECT_EQ(g2.object, "cyl, big");
  EXPECT_EQ(g2.label, Label::Unstable);
  ASSERT_EQ(g2.length(), 2u);
  EXPECT_EQ(g2.time[1], 0.5);
  EXPECT_EQ(g2.tactile[0][4], 1000.0f);  // left_0 of the second sample: 1e3
  EXPECT_EQ(g2.tactile[0][7], 4095.0f);
  EXPECT_EQ(g2.joints[1], 59.0f);
}

// ---------------------------------------------------------------- preflight

#include <cstdlib>

#include "graspml/data/hdf5_preflight.hpp"

namespace {
std::string corrupt(const char* name) { return std::string(GRASPML_FIXTURES) + "/data/corrupt-hdf5/" + name; }

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const FormatError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(HdfPreflight, EveryKnownLibhdf5CrashIsContained) {
  // One file per crash the byte-level fuzz targets found; in one of them the
  // root's object header is unreadable, so a walk with H5Ovisit saw nothing
  // and the reader crashed in-process afterwards.
  int files = 0;
  for (const auto& e : fs::directory_iterator(std::string(GRASPML_FIXTURES) + "/data/corrupt-hdf5")) {
    const std::string f = e.path().string();
    if (e.path().filename().string().rfind("grasps-segv-", 0) != 0) continue;
    ++files;
    const std::string msg = error_of([&] { GraspFileReader r(f); });
    EXPECT_NE(msg.find(f + ": corrupt HDF5 file: libhdf5 crashed"), std::string::npos) << f << ": " << msg;
  }
  EXPECT_GE(files, 2);
}

TEST(HdfPreflight, CrashInsideLibhdf5IsAFormatErrorNamingTheFile) {
  // This file makes Debian's libhdf5 1.10.8 dereference a bad global-heap
  // address (SIGSEGV in H5HG_read) while reading the vlen 'format' attribute.
  const std::string f = corrupt("grasps-segv-in-H5HG_read.h5");
  const std::string msg = error_of([&] { GraspFileReader r(f); });
  EXPECT_NE(msg.find(f), std::string::npos) << msg;
  EXPECT_NE(msg.find("libhdf5 crashed (SIGSEGV"), std::string::npos) << msg;
  // The same bytes through the in-memory path (stdin).
  std::ifstream in(f, std::ios::binary);
  std::vector<char> image((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string msg2 = error_of([&] { GraspFileReader::from_memory(image, "piped.h5"); });
  EXPECT_NE(msg2.find("piped.h5: corrupt HDF5 file: libhdf5 crashed"), std::string::npos) << msg2;
}

TEST(HdfPreflight, EndlessLoopInsideLibhdf5TimesOut) {
  // libhdf5 loops forever in H5C_protect on this file's global heap.
  // In the second, a corrupt attribute index hides 'format' from a walk by
  // index; only the lookup by name reaches the loop.
  setenv("GRASPML_HDF5_PREFLIGHT_TIMEOUT", "1", 1);
  for (const char* name : {"features-loop-in-H5C_protect.h5", "features-loop-attribute-by-name.h5"}) {
    const std::string f = corrupt(name);
    const std::string msg = error_of([&] { GraspFileReader r(f); });
    EXPECT_NE(msg.find("did not finish parsing its structure within 1 s"), std::string::npos) << name << ": " << msg;
  }
  unsetenv("GRASPML_HDF5_PREFLIGHT_TIMEOUT");
}

TEST(HdfPreflight, WalkReadsEveryObjectOfAValidFile) {
  // The frozen v1 fixture: /, /samples, /samples/time, /samples/joints,
  // /samples/tactile, two pads, /sequences and its ten datasets.
  const std::string f = std::string(GRASPML_FIXTURES) + "/data/grasps_v1.h5";
  const std::size_t n = h5::walk_structure(f, nullptr, 1u << 20);
  EXPECT_GE(n, 15u);
  EXPECT_NO_THROW(h5::preflight(f, f));
  GraspFileReader r(f);
  EXPECT_EQ(r.sequence_count(), 2u);
}
