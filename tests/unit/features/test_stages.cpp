#include <gtest/gtest.h>

#include "graspml/features/stages.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/rng.hpp"
#include "test_helpers.hpp"

using namespace graspml;
using namespace graspml::features;

namespace {
FeatureMatrix reference_X(const nlohmann::json& ref) {
  const int n = ref["rows"], d = ref["cols"];
  FeatureMatrix X(n, d);
  const auto v = ref["X"].get<std::vector<double>>();
  for (int i = 0; i < n * d; ++i) X.data()[i] = static_cast<float>(v[static_cast<std::size_t>(i)]);
  return X;
}

FeatureMatrix random_matrix(int n, int d, std::uint64_t seed) {
  util::Rng rng(seed);
  FeatureMatrix mix(3, d);
  for (int i = 0; i < mix.size(); ++i) mix.data()[i] = static_cast<float>(rng.normal());
  FeatureMatrix X(n, d);
  for (int r = 0; r < n; ++r) {
    const float a = static_cast<float>(rng.normal()), b = static_cast<float>(rng.normal()), c = static_cast<float>(rng.normal());
    for (int k = 0; k < d; ++k) X(r, k) = a * mix(0, k) + b * mix(1, k) + 0.3f * c * mix(2, k) + 0.05f * static_cast<float>(rng.normal());
  }
  return X;
}
}  // namespace

TEST(Pca, MatchesScikitLearn) {
  const auto ref = fixtures::load_fixture("stages_reference.json");
  const FeatureMatrix X = reference_X(ref);
  Pca p;
  p.fit(X, PcaSize::count(3));
  ASSERT_EQ(p.output_dim(), 3);
  const auto ratio = p.explained_variance_ratio();
  const auto eref = ref["pca_explained_variance_ratio"].get<std::vector<double>>();
  const auto vref = ref["pca_explained_variance"].get<std::vector<double>>();
  const auto cref = ref["pca_components"].get<std::vector<double>>();
  const auto zref = ref["pca_transform"].get<std::vector<double>>();
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(ratio[k], eref[k], 1e-5);
    EXPECT_NEAR(p.explained_variance()(k), vref[k], 1e-4 * vref[k]);
    // Eigenvectors are defined up to sign: compare after aligning with the reference.
    double dot = 0;
    for (int m = 0; m < X.cols(); ++m) dot += p.components()(k, m) * cref[k * X.cols() + m];
    const double sign = dot < 0 ? -1 : 1;
    for (int m = 0; m < X.cols(); ++m) EXPECT_NEAR(sign * p.components()(k, m), cref[k * X.cols() + m], 1e-4);
    const FeatureMatrix Z = p.transform(X);
    for (int r = 0; r < X.rows(); ++r) EXPECT_NEAR(sign * Z(r, k), zref[r * 3 + k], 1e-3);
  }
}

TEST(Pca, FullReconstructionAndDiscardedVariance) {
  const FeatureMatrix X = random_matrix(200, 8, 3);
  Pca full;
  full.fit(X, PcaSize::count(8));
  const FeatureMatrix back = full.inverse_transform(full.transform(X));
  EXPECT_LT((back - X).cwiseAbs().maxCoeff(), 1e-4);
  double total = 0;
  for (double r : full.explained_variance_ratio()) total += r;
  EXPECT_NEAR(total, 1.0, 1e-9);

  // Keeping k components, the mean squared reconstruction error per row times
  // N/(N-1) equals the sum of the discarded eigenvalues.
  Pca two;
  two.fit(X, PcaSize::count(2));
  const FeatureMatrix rec = two.inverse_transform(two.transform(X));
  const double sse = (rec - X).cast<double>().squaredNorm() / (X.rows() - 1);
  double discarded = 0;
  for (int k = 2; k < 8; ++k) discarded += full.explained_variance()(k);
  EXPECT_NEAR(sse, discarded, 1e-3 * discarded + 1e-6);
  // Components are orthonormal.
  const Eigen::MatrixXd G = two.components() * two.components().transpose();
  EXPECT_LT((G - Eigen::MatrixXd::Identity(2, 2)).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Pca, VarianceFractionKeepsFewestComponents) {
  const FeatureMatrix X = random_matrix(300, 10, 4);
  Pca full;
  full.fit(X, PcaSize::count(10));
  const auto r = full.explained_variance_ratio();
  for (double f : {0.5, 0.9, 0.99}) {
    Pca p;
    p.fit(X, PcaSize::fraction(f));
    const int k = p.output_dim();
    double cum = 0, cum_less = 0;
    for (int i = 0; i < k; ++i) cum += r[i];
    for (int i = 0; i + 1 < k; ++i) cum_less += r[i];
    EXPECT_GE(cum, f - 1e-9);
    EXPECT_LT(cum_less, f);
  }
}

TEST(Pca, RefusesBadRequests) {
  const FeatureMatrix X = random_matrix(20, 4, 1);
  Pca p;
  EXPECT_THROW(p.fit(X, PcaSize::count(5)), UsageError);
  EXPECT_THROW(p.fit(X, PcaSize::fraction(1.5)), UsageError);
  EXPECT_THROW(p.fit(X.topRows(1), PcaSize::count(2)), DataError);
  FeatureMatrix bad = X;
  bad(3, 2) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(p.fit(bad, PcaSize::count(2)), DataError);
  p.fit(X, PcaSize::count(2));
  EXPECT_THROW(p.transform(bad), DataError);
  EXPECT_THROW(p.transform(FeatureMatrix::Zero(3, 5)), DataError);
}

TEST(Pca, JsonRoundTripTransformsEqually) {
  const FeatureMatrix X = random_matrix(50, 6, 8);
  Pca p;
  p.fit(X, PcaSize::count(3));
  const Pca q = Pca::from_json(nlohmann::json::parse(p.to_json().dump()));
  EXPECT_EQ(p.transform(X), q.transform(X));
  EXPECT_EQ(p.explained_variance_ratio(), q.explained_variance_ratio());
  auto j = p.to_json();
  j["version"] = 2;
  EXPECT_THROW(Pca::from_json(j), FormatError);
  EXPECT_THROW(Pca::from_json(Standardizer().to_json()), FormatError);
}

TEST(Pca, FoldFitDiffersFromWholeDataFit) {
  // Fitting inside a cross-validation fold sees only the training rows, so its
  // mean and components differ from a PCA of the whole file: the whole-file
  // PCA would leak the test rows into the features.
  FeatureMatrix X = random_matrix(100, 6, 11);
  X.bottomRows(10).array() += 3.0f;  // the held-out fold is shifted
  Pca whole, fold;
  whole.fit(X, PcaSize::count(2));
  fold.fit(X.topRows(90), PcaSize::count(2));
  EXPECT_GT((whole.mean() - fold.mean()).cwiseAbs().maxCoeff(), 0.1);
  const FeatureMatrix test = X.bottomRows(10);
  EXPECT_GT((whole.transform(test) - fold.transform(test)).cwiseAbs().maxCoeff(), 0.1);
}

TEST(Standardizer, MatchesScikitLearnWithConstantColumn) {
  const auto ref = fixtures::load_fixture("stages_reference.json");
  const FeatureMatrix X = reference_X(ref);
  Standardizer s;
  s.fit(X);
  const auto mref = ref["scaler_mean"].get<std::vector<double>>();
  const auto sref = ref["scaler_scale"].get<std::vector<double>>();
  const auto tref = ref["scaler_transform"].get<std::vector<double>>();
  for (int c = 0; c < X.cols(); ++c) {
    EXPECT_NEAR(s.mean()(c), mref[c], 1e-6);
    EXPECT_NEAR(s.scale()(c), sref[c], 1e-6 * sref[c]);
  }
  EXPECT_EQ(s.scale()(4), 1.0);  // constant column (sklearn also uses scale 1)
  const FeatureMatrix Z = s.transform(X);
  for (int i = 0; i < Z.size(); ++i) EXPECT_NEAR(Z.data()[i], tref[i], 1e-5);
  for (int c = 0; c < Z.cols(); ++c) {
    EXPECT_NEAR(Z.col(c).cast<double>().mean(), 0.0, 1e-5);
    if (c != 4) EXPECT_NEAR(std::sqrt(Z.col(c).cast<double>().array().square().mean()), 1.0, 1e-5);
  }
  const Standardizer t = Standardizer::from_json(s.to_json());
  EXPECT_EQ(t.transform(X), Z);
}

TEST(Standardizer, RejectsNonFiniteAndWrongWidth) {
  FeatureMatrix X = FeatureMatrix::Ones(4, 3);
  Standardizer s;
  s.fit(X);
  EXPECT_EQ(s.transform(X), FeatureMatrix::Zero(4, 3));
  X(1, 1) = std::numeric_limits<float>::infinity();
  EXPECT_THROW(s.fit(X), DataError);
  EXPECT_THROW(s.transform(X), DataError);
  EXPECT_THROW(s.transform(FeatureMatrix::Ones(2, 4)), DataError);
  EXPECT_THROW(s.fit(FeatureMatrix(0, 3)), DataError);
}

TEST(MinMaxScaler, MapsTrainingRangeToUnitInterval) {
  FeatureMatrix X(3, 2);
  X << 0, 5, 10, 5, 4, 5;
  MinMaxScaler m;
  m.fit(X);
  const FeatureMatrix Z = m.transform(X);
  EXPECT_FLOAT_EQ(Z(0, 0), 0);
  EXPECT_FLOAT_EQ(Z(1, 0), 1);
  EXPECT_FLOAT_EQ(Z(2, 0), 0.4f);
  EXPECT_FLOAT_EQ(Z(0, 1), 0);  // constant column -> 0
  FeatureMatrix T(1, 2);
  T << 20, 6;
  EXPECT_FLOAT_EQ(m.transform(T)(0, 0), 2);  // not clipped
  EXPECT_EQ(MinMaxScaler::from_json(m.to_json()).transform(X), Z);
}
