// Model bundles: frozen version-1 files keep loading and predicting the same,
// save -> load round trips exactly, and describe_model_file summarises.
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>

#include "graspml/features/feature_table.hpp"
#include "graspml/learn/model_bundle.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"

using namespace graspml;
using namespace graspml::learn;

namespace {
const std::string kDir = std::string(GRASPML_FIXTURES) + "/learn/";
}

TEST(FrozenBundles, Version1KeepsLoading) {
  // Frozen by tests/fixtures/learn/make_fixtures.py; never regenerate to make this pass.
  const auto table = features::read_feature_table(kDir + "features_v1.h5");
  const auto expected = util::load_json_file(kDir + "model_v1_expected.json");
  for (const char* c : {"svm", "knn"}) {
    const ModelBundle b = load_model_bundle(kDir + "model_v1_" + c + ".gmb");
    EXPECT_EQ(b.model->type(), c);
    b.check_hand(table.hand, "fixture");
    b.check_columns(table.feature_names, "fixture");
    const auto& e = expected[c];
    ASSERT_EQ(e.size(), table.rows());
    for (std::size_t i = 0; i < table.rows(); ++i)
      EXPECT_DOUBLE_EQ(b.model->probability(table.X.row(i).data()), e[i].get<double>()) << c << " row " << i;
  }
}

TEST(Bundle, SaveLoadRoundTripIsExact) {
  const auto table = features::read_feature_table(kDir + "features_v1.h5");
  const ModelBundle a = load_model_bundle(kDir + "model_v1_svm.gmb");
  const std::string path = ::testing::TempDir() + "/graspml_roundtrip.gmb";
  save_model_bundle(a, path);
  const ModelBundle b = load_model_bundle(path);
  for (std::size_t i = 0; i < table.rows(); ++i) {
    const double pa = a.model->probability(table.X.row(i).data()), pb = b.model->probability(table.X.row(i).data());
    ASSERT_EQ(std::memcmp(&pa, &pb, sizeof pa), 0);
  }
  EXPECT_EQ(b.provenance, a.provenance);
  EXPECT_EQ(b.feature_names, a.feature_names);
}

TEST(Bundle, DescribeAndRefusals) {
  const auto d = describe_model_file(kDir + "model_v1_svm.gmb");
  EXPECT_EQ(d["kind"], "model");
  EXPECT_EQ(d["format_version"], 1);
  EXPECT_EQ(d["classifier"]["type"], "svm");
  EXPECT_GT(d["classifier"]["support_vectors"].get<int>(), 0);
  EXPECT_EQ(d["hand"], "cli2");
  // Truncated: every cut of the file is refused as a FormatError, never loaded.
  std::ifstream f(kDir + "model_v1_knn.gmb");
  const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const std::string path = ::testing::TempDir() + "/graspml_cut.gmb";
  for (std::size_t cut : {std::size_t{1}, text.size() / 3, text.size() / 2, text.size() - 3}) {
    std::ofstream(path) << text.substr(0, cut);
    EXPECT_THROW(load_model_bundle(path), FormatError) << cut;
  }
}
