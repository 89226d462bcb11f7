#include <gtest/gtest.h>
#include <hdf5.h>

#include <filesystem>

#include "graspml/features/feature_table.hpp"
#include "graspml/features/spec.hpp"
#include "graspml/util/error.hpp"
#include "test_helpers.hpp"

using namespace graspml;
using namespace graspml::features;
namespace fs = std::filesystem;

namespace {
struct TempDir {
  fs::path p;
  TempDir() {
    p = fs::temp_directory_path() / ("graspml-ft-" + std::to_string(::getpid()) + "-" +
                                     ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(p);
  }
  ~TempDir() { fs::remove_all(p); }
  std::string file(const std::string& n) const { return (p / n).string(); }
};

FeatureTable sample_table() {
  const auto h = fixtures::small_hand();
  std::vector<data::GraspSequence> seqs;
  for (int i = 0; i < 5; ++i)
    seqs.push_back(fixtures::random_sequence(h, "g" + std::to_string(i), 3, 10 + i,
                                             i % 2 ? data::Label::Stable : data::Label::Unlabelled));
  ExtractSpec s;
  s.representations = {"moments", "rowcol"};
  s.samples = SampleSelection::parse("first_last");
  return extract_features(h, seqs, s, 1);
}

void set_root_attr(const std::string& path, const char* name, long long v) {
  hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  H5Adelete(f, name);
  hid_t sp = H5Screate(H5S_SCALAR);
  hid_t a = H5Acreate2(f, name, H5T_STD_I64LE, sp, H5P_DEFAULT, H5P_DEFAULT);
  H5Awrite(a, H5T_NATIVE_LLONG, &v);
  H5Aclose(a);
  H5Sclose(sp);
  H5Fclose(f);
}
}  // namespace

TEST(FeatureTable, WriteReadRoundTrip) {
  TempDir d;
  const FeatureTable t = sample_table();
  ASSERT_EQ(t.rows(), 10u);
  write_feature_table(d.file("f.h5"), t);
  const FeatureTable r = read_feature_table(d.file("f.h5"));
  EXPECT_EQ(r.X, t.X);
  EXPECT_EQ(r.feature_names, t.feature_names);
  EXPECT_EQ(r.label, t.label);
  EXPECT_EQ(r.sequence, t.sequence);
  EXPECT_EQ(r.sequence_id, t.sequence_id);
  EXPECT_EQ(r.time_index, t.time_index);
  EXPECT_EQ(r.groups, t.groups);
  EXPECT_EQ(r.spec, t.spec);
  EXPECT_EQ(r.hand.to_json(), t.hand.to_json());
  // The saved spec rebuilds the same features.
  EXPECT_NO_THROW(ExtractSpec::from_json(r.spec).validate(r.hand));
  // No temporary files remain beside the output.
  int n = 0;
  for (auto& e : fs::directory_iterator(d.p)) (void)e, ++n;
  EXPECT_EQ(n, 1);
}

TEST(FeatureTable, DescribeCountsRepresentationsAndLabels) {
  TempDir d;
  write_feature_table(d.file("f.h5"), sample_table());
  const auto j = describe_feature_file(d.file("f.h5"));
  EXPECT_EQ(j["kind"], "features");
  EXPECT_EQ(j["samples"], 10);
  EXPECT_EQ(j["sequences"], 5);
  EXPECT_EQ(j["representations"][0]["name"], "moments");
  EXPECT_EQ(j["representations"][0]["columns"], 12);
  EXPECT_EQ(j["representations"][1]["name"], "rowcol");
  EXPECT_EQ(j["representations"][1]["columns"], 3 + 4 + 5 + 3);
  EXPECT_EQ(j["representations"][2]["name"], "joints");
  // first_last: 5 first samples unstable; last samples: 2 stable, 3 unlabelled.
  EXPECT_EQ(j["labels"]["unstable"], 5);
  EXPECT_EQ(j["labels"]["stable"], 2);
  EXPECT_EQ(j["labels"]["unlabelled"], 3);
  const std::string text = format_feature_description(j);
  EXPECT_NE(text.find("samples: 10 (from 5 sequences)"), std::string::npos) << text;
  EXPECT_NE(text.find("columns: moments 12, rowcol 15, joints 2"), std::string::npos) << text;
  EXPECT_NE(text.find("samples: first_last   joints: yes   sensors: all"), std::string::npos) << text;
}

TEST(FeatureTable, RefusesNanAndInconsistentColumns) {
  TempDir d;
  FeatureTable t = sample_table();
  t.X(3, 2) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(write_feature_table(d.file("nan.h5"), t), DataError);
  EXPECT_FALSE(fs::exists(d.file("nan.h5")));
  FeatureTable u = sample_table();
  u.label.pop_back();
  EXPECT_THROW(write_feature_table(d.file("short.h5"), u), DataError);
  EXPECT_TRUE(fs::is_empty(d.p));
}

TEST(FeatureTable, RefusesOtherFormatsAndNewerVersions) {
  TempDir d;
  write_feature_table(d.file("f.h5"), sample_table());
  set_root_attr(d.file("f.h5"), "format_version", 99);
  try {
    read_feature_table(d.file("f.h5"));
    FAIL() << "newer version accepted";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("format version 99"), std::string::npos) << e.what();
  }
  hid_t f = H5Fcreate(d.file("plain.h5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  H5Fclose(f);
  EXPECT_THROW(read_feature_table(d.file("plain.h5")), FormatError);
  std::FILE* txt = std::fopen(d.file("x.txt").c_str(), "w");
  std::fputs("hello", txt);
  std::fclose(txt);
  EXPECT_THROW(read_feature_table(d.file("x.txt")), FormatError);
  EXPECT_THROW(read_feature_table(d.file("missing.h5")), IoError);
}
