#pragma once
/// Stateless tactile feature extractors of thesis 4.4 (Table 4.1), computed on
/// one rows x cols tactile matrix I(y, x) (y = row, x = column) at a time.
/// Each writes a fixed number of floats to `out`; arithmetic is done in double.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "graspml/data/grasp_sequence.hpp"

namespace graspml::features {

using Frame = data::TactileFrame;

/// Number of values moments() writes.
inline constexpr int kMomentCount = 6;
/// Raw image moments m_pq = sum_x sum_y x^p y^q I(x, y) (eq. 4.6) with x the
/// column and y the row index (0-based), in the order m00, m01, m10, m11, m20, m02.
/// Equal to cv::moments(I).m00 ... (OpenCV's spatial moments).
void moments(const Frame& I, float* out);
/// Names in the order of moments(): "m00", "m01", "m10", "m11", "m20", "m02".
const std::vector<const char*>& moment_names();

/// Histogram of taxel values: `bins` equal bins over [0, full_scale]; bin
/// b = floor(v / full_scale * bins), values <= 0 count in bin 0 and values >=
/// full_scale in the last bin, so the counts sum to the taxel count.
/// Requires full_scale > 0 and bins > 0.
void histogram(const Frame& I, double full_scale, int bins, float* out);

/// First index of part k when n items are split into g parts "as evenly as
/// possible": part k covers [floor(k n / g), floor((k + 1) n / g)). Parts
/// differ by at most one item, and the larger parts come last (13 rows in 2
/// parts: 6 + 7). Requires 1 <= g <= n.
int split_begin(int n, int g, int k);
/// Spatial partitioning: taxel sums over a grid_rows x grid_cols grid of the
/// matrix (split rule: split_begin), written row-major (p00, p01, p10, p11 for 2x2).
void partition(const Frame& I, int grid_rows, int grid_cols, float* out);

/// Row sums then column sums (eqs. 4.8 and 4.7): rows + cols values,
/// sum_r_i = sum_j I(i, j) for every row i, then sum_c_j = sum_i I(i, j).
void row_col_sums(const Frame& I, float* out);

/// Uniform, non-rotation-invariant local binary patterns with P samples on a
/// circle of radius R ("nri_uniform" of scikit-image 0.19, Ojala et al. 2002):
/// neighbours at (r - R sin(2 pi i / P), c + R cos(2 pi i / P)) rounded to 5
/// decimals, read by bilinear interpolation with 0 outside the image; bit i is
/// set when the neighbour >= the centre. Uniform patterns (<= 2 bit changes)
/// get codes 0 .. P(P-1)+1, every other pattern the code P(P-1)+2, so there
/// are P(P-1)+3 codes (59 for P = 8).
class LbpOperator {
 public:
  LbpOperator(int points, double radius);
  int points() const { return P_; }
  double radius() const { return R_; }
  int bins() const { return P_ * (P_ - 1) + 3; }
  /// Code of pixel (r, c) of a rows x cols row-major double image.
  int code(const double* img, int rows, int cols, int r, int c) const;
  /// Code of a pixel from its P neighbour bits (bit i = neighbour i >= centre).
  int code_from_bits(const unsigned* bits) const;
  const std::vector<double>& row_offsets() const { return rp_; }
  const std::vector<double>& col_offsets() const { return cp_; }
  /// Codes of every pixel of the image, row-major.
  std::vector<int> codes(const double* img, int rows, int cols) const;

 private:
  int P_;
  double R_;
  std::vector<double> rp_, cp_;
};

/// The thesis coalesces all sensors into one image and takes one LBP
/// histogram of it (4.4). Tiling: sensors side by side from left to right in
/// hand-spec order, top-aligned, separated by `gap` columns of zeros
/// (gap >= ceil(R), so that no neighbourhood reaches into another sensor);
/// shorter sensors are padded with zeros below. The image is read with 0
/// outside its border. Only the taxels of sensors are counted, never padding
/// or gap pixels, so the histogram sums to the taxel count of `frames`.
class TiledLbp {
 public:
  /// `sizes`: (rows, cols) of each sensor in tiling order.
  TiledLbp(const LbpOperator& op, const std::vector<std::pair<int, int>>& sizes);
  int image_rows() const { return rows_; }
  int image_cols() const { return cols_; }
  int gap() const { return gap_; }
  /// Column of the tiled image where sensor s starts.
  int offset(std::size_t s) const { return offsets_[s]; }
  /// Tile the frames (same order and sizes as at construction) into `img`
  /// (image_rows x image_cols, row-major), zeros elsewhere.
  void tile(const std::vector<Frame>& frames, std::vector<double>& img) const;
  /// The bins() counts of LBP codes over the sensors' taxels. Same codes as
  /// LbpOperator::code on the tiled image, computed with precomputed
  /// interpolation tables on a zero-padded copy (no bounds checks).
  void histogram(const std::vector<Frame>& frames, float* out) const;

 private:
  LbpOperator op_;
  std::vector<std::pair<int, int>> sizes_;
  std::vector<int> offsets_;
  int rows_ = 0, cols_ = 0, gap_ = 1;
  // Padded image: pad_ zero rows/cols on every side.
  int pad_ = 2, prow_ = 0, pcol_ = 0;
  // Per neighbour i and image row r (column c): floor/ceil of r + rp[i] and the
  // fraction dr, exactly as LbpOperator::code computes them ([i * rows_ + r]).
  std::vector<int> minr_, maxr_, minc_, maxc_;
  std::vector<double> dr_, dc_;
  std::vector<bool> axis_;  // neighbour i has integer offsets (no interpolation)
  std::vector<std::uint16_t> lut_;  // code of each P-bit pattern (P <= 16)
};

}  // namespace graspml::features
