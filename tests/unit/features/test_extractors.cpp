#include <gtest/gtest.h>

#include <numeric>
#include <opencv2/imgproc.hpp>

#include "graspml/features/extractors.hpp"
#include "graspml/util/rng.hpp"
#include "test_helpers.hpp"

using namespace graspml;
using namespace graspml::features;
using Mat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

static Frame frame_of(const Mat& m) { return Frame(m.data(), m.rows(), m.cols()); }

TEST(Moments, HandComputedTwoByThree) {
  // I = [[1 2 0], [0 0 3]]: x = column, y = row.
  Mat m(2, 3);
  m << 1, 2, 0, 0, 0, 3;
  float out[6];
  moments(frame_of(m), out);
  EXPECT_FLOAT_EQ(out[0], 6);   // m00 = 1 + 2 + 3
  EXPECT_FLOAT_EQ(out[1], 3);   // m01 = sum y I = 1*3
  EXPECT_FLOAT_EQ(out[2], 8);   // m10 = sum x I = 1*2 + 2*3
  EXPECT_FLOAT_EQ(out[3], 6);   // m11 = 2*1*3
  EXPECT_FLOAT_EQ(out[4], 14);  // m20 = 1*2 + 4*3
  EXPECT_FLOAT_EQ(out[5], 3);   // m02 = 1*3
}

TEST(Moments, EqualOpenCvSpatialMoments) {
  util::Rng rng(5);
  for (int trial = 0; trial < 20; ++trial) {
    const int rows = 1 + static_cast<int>(rng.below(14)), cols = 1 + static_cast<int>(rng.below(8));
    Mat m(rows, cols);
    for (int i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(std::floor(rng.uniform(0, 4096)));
    // CV_64F: OpenCV reads an N x 2 CV_32F matrix as a point set (contour
    // moments), not as an image.
    cv::Mat cvm;
    cv::Mat(rows, cols, CV_32F, m.data()).convertTo(cvm, CV_64F);
    const cv::Moments ref = cv::moments(cvm, false);
    float out[6];
    moments(frame_of(m), out);
    const double expect[6] = {ref.m00, ref.m01, ref.m10, ref.m11, ref.m20, ref.m02};
    for (int k = 0; k < 6; ++k) EXPECT_NEAR(out[k], expect[k], 1e-6 * std::abs(expect[k]) + 1e-3) << "moment " << k;
  }
}

TEST(Histogram, HandComputedAndClamped) {
  Mat m(2, 3);
  m << 0, 0.99f, 1, 9.99f, 10, 12;  // full scale 10, 10 bins of width 1
  float out[10];
  histogram(frame_of(m), 10, 10, out);
  const float expect[10] = {2, 1, 0, 0, 0, 0, 0, 0, 0, 3};
  for (int b = 0; b < 10; ++b) EXPECT_EQ(out[b], expect[b]) << "bin " << b;
  Mat neg(1, 1);
  neg << -5;
  histogram(frame_of(neg), 10, 10, out);
  EXPECT_EQ(out[0], 1);
}

TEST(Histogram, CountsSumToTaxelCount) {
  util::Rng rng(1);
  Mat m(13, 6);
  for (int i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(rng.uniform(-10, 5000));
  float out[7];
  histogram(frame_of(m), 4095, 7, out);
  EXPECT_EQ(std::accumulate(out, out + 7, 0.0f), 78.0f);
}

TEST(Partition, SplitRuleLargerPartsLast) {
  EXPECT_EQ(split_begin(13, 2, 0), 0);
  EXPECT_EQ(split_begin(13, 2, 1), 6);
  EXPECT_EQ(split_begin(13, 2, 2), 13);
  EXPECT_EQ(split_begin(7, 3, 1), 2);  // 2 + 2 + 3
  EXPECT_EQ(split_begin(7, 3, 2), 4);
  for (int n = 1; n < 30; ++n)
    for (int g = 1; g <= n; ++g)
      for (int k = 0; k < g; ++k) {
        const int size = split_begin(n, g, k + 1) - split_begin(n, g, k);
        EXPECT_TRUE(size == n / g || size == n / g + 1);
      }
}

TEST(Partition, HandComputedUnevenGrid) {
  // 3x3 in 2x2: rows {0}, {1,2}; cols {0}, {1,2}.
  Mat m(3, 3);
  m << 1, 2, 3, 4, 5, 6, 7, 8, 9;
  float out[4];
  partition(frame_of(m), 2, 2, out);
  EXPECT_EQ(out[0], 1);
  EXPECT_EQ(out[1], 2 + 3);
  EXPECT_EQ(out[2], 4 + 7);
  EXPECT_EQ(out[3], 5 + 6 + 8 + 9);
}

TEST(RowColSums, HandComputed) {
  Mat m(2, 3);
  m << 1, 2, 3, 4, 5, 6;
  float out[5];
  row_col_sums(frame_of(m), out);
  const float expect[5] = {6, 15, 5, 7, 9};
  for (int i = 0; i < 5; ++i) EXPECT_EQ(out[i], expect[i]);
}

TEST(Invariants, PartitionAndRowColSumsEqualM00) {
  util::Rng rng(9);
  for (int trial = 0; trial < 30; ++trial) {
    const int rows = 2 + static_cast<int>(rng.below(13)), cols = 2 + static_cast<int>(rng.below(7));
    Mat m(rows, cols);
    for (int i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(std::floor(rng.uniform(0, 4096)));
    float mom[6], part[4];
    std::vector<float> rc(static_cast<std::size_t>(rows + cols));
    moments(frame_of(m), mom);
    partition(frame_of(m), 2, 2, part);
    row_col_sums(frame_of(m), rc.data());
    const double psum = std::accumulate(part, part + 4, 0.0);
    const double rsum = std::accumulate(rc.begin(), rc.begin() + rows, 0.0);
    const double csum = std::accumulate(rc.begin() + rows, rc.end(), 0.0);
    EXPECT_DOUBLE_EQ(psum, mom[0]);
    EXPECT_DOUBLE_EQ(rsum, mom[0]);
    EXPECT_DOUBLE_EQ(csum, mom[0]);
  }
}

TEST(Lbp, BinCountIsFiftyNineForEightPoints) {
  EXPECT_EQ(LbpOperator(8, 1).bins(), 59);
  EXPECT_EQ(LbpOperator(4, 1).bins(), 15);
}

TEST(Lbp, HandComputedCodes) {
  // Constant image: interior pixels see all neighbours equal -> all ones -> P(P-1)+1 = 57;
  // zero border raises no bit at the image corner: neighbours 0 < 7.
  std::vector<double> img(9, 7.0);
  LbpOperator op(8, 1);
  EXPECT_EQ(op.code(img.data(), 3, 3, 1, 1), 57);
  // Bright centre, darker neighbours: no bit set -> 0.
  std::vector<double> spot = {0, 0, 0, 0, 5, 0, 0, 0, 0};
  EXPECT_EQ(op.code(spot.data(), 3, 3, 1, 1), 0);
  // Only the right neighbour (i = 0) >= centre: n_ones = 1, first_one = 0, first_zero = 1
  // -> rot = 0 -> code 1. The diagonals i = 1, 7 interpolate at (1 -+ 0.70711, 1.70711):
  // 0.29289 * (0.29289 * 1 + 0.70711 * 2) = 0.5 < 1, so their bits stay 0.
  std::vector<double> right = {0, 0, 0, 0, 1, 2, 0, 0, 0};
  EXPECT_EQ(op.code(right.data(), 3, 3, 1, 1), 1);
  // With 9 on the right the diagonals reach 0.29289 * (0.29289 + 0.70711 * 9) = 1.95 >= 1:
  // bits 0, 1, 7 set = 1 1 0 0 0 0 0 1, n_ones = 3, first_zero = 2 -> rot = 1 -> 1 + 2 * 8 + 1.
  std::vector<double> right9 = {0, 0, 0, 0, 1, 9, 0, 0, 0};
  EXPECT_EQ(op.code(right9.data(), 3, 3, 1, 1), 18);
  // Non-uniform: only the right (i = 0) and left (i = 4) neighbours >= centre. The
  // diagonals interpolate to 0.29289 * (0.29289 * 5 + 0.70711 * 9) = 2.29 < 5, so the bits
  // are 1 0 0 0 1 0 0 0: 3 changes -> code P(P-1)+2 = 58.
  std::vector<double> lr = {0, 0, 0, 9, 5, 9, 0, 0, 0};
  EXPECT_EQ(op.code(lr.data(), 3, 3, 1, 1), 58);
}

TEST(Lbp, MatchesScikitImageNriUniform) {
  const auto ref = fixtures::load_fixture("lbp_reference.json");
  LbpOperator op(8, 1);
  ASSERT_GE(ref["cases"].size(), 5u);
  for (const auto& c : ref["cases"]) {
    const int rows = c["rows"].get<int>(), cols = c["cols"].get<int>();
    const auto img = c["image"].get<std::vector<double>>();
    const auto expect = c["codes"].get<std::vector<int>>();
    EXPECT_EQ(op.codes(img.data(), rows, cols), expect) << c["name"];
  }
}

TEST(Lbp, TiledHandMatchesScikitImage) {
  const auto ref = fixtures::load_fixture("lbp_reference.json")["hand"];
  std::vector<Mat> mats;
  std::vector<std::pair<int, int>> sizes;
  for (const auto& s : ref["sensors"]) {
    const int rows = s["rows"].get<int>(), cols = s["cols"].get<int>();
    Mat m(rows, cols);
    const auto v = s["image"].get<std::vector<float>>();
    std::copy(v.begin(), v.end(), m.data());
    mats.push_back(m);
    sizes.emplace_back(rows, cols);
  }
  std::vector<Frame> frames;
  for (const auto& m : mats) frames.push_back(frame_of(m));
  TiledLbp tl(LbpOperator(8, 1), sizes);
  EXPECT_EQ(tl.image_rows(), ref["tiled_rows"].get<int>());
  EXPECT_EQ(tl.image_cols(), ref["tiled_cols"].get<int>());
  std::vector<double> img;
  tl.tile(frames, img);
  LbpOperator op(8, 1);
  EXPECT_EQ(op.codes(img.data(), tl.image_rows(), tl.image_cols()), ref["tiled_codes"].get<std::vector<int>>());
  std::vector<float> hist(59);
  tl.histogram(frames, hist.data());
  const auto expect = ref["histogram"].get<std::vector<float>>();
  EXPECT_EQ(hist, expect);
  int taxels = 0;
  for (auto [r, c] : sizes) taxels += r * c;
  EXPECT_EQ(std::accumulate(hist.begin(), hist.end(), 0.0f), static_cast<float>(taxels));
}

TEST(Lbp, FastTiledHistogramEqualsPixelByPixelCodes) {
  // The padded, table-driven histogram must give the codes of LbpOperator::code
  // on the tiled image, for other P and R too (ties from small integer values).
  util::Rng rng(77);
  for (auto [P, R] : {std::pair{8, 1.0}, std::pair{16, 2.0}, std::pair{4, 1.5}}) {
    const std::vector<std::pair<int, int>> sizes = {{13, 6}, {14, 6}, {5, 7}};
    std::vector<Mat> mats;
    for (auto [r, c] : sizes) {
      Mat m(r, c);
      for (int i = 0; i < m.size(); ++i) m.data()[i] = static_cast<float>(rng.below(4));
      mats.push_back(m);
    }
    std::vector<Frame> frames;
    for (const auto& m : mats) frames.push_back(frame_of(m));
    LbpOperator op(P, R);
    TiledLbp tl(op, sizes);
    std::vector<double> img;
    tl.tile(frames, img);
    std::vector<float> expect(static_cast<std::size_t>(op.bins()), 0.0f), got(expect.size());
    for (std::size_t s = 0; s < sizes.size(); ++s)
      for (int r = 0; r < sizes[s].first; ++r)
        for (int c = 0; c < sizes[s].second; ++c)
          expect[static_cast<std::size_t>(op.code(img.data(), tl.image_rows(), tl.image_cols(), r, tl.offset(s) + c))] += 1;
    tl.histogram(frames, got.data());
    EXPECT_EQ(got, expect) << "P=" << P << " R=" << R;
  }
}
