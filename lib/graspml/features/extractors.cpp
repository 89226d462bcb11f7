#include "graspml/features/extractors.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "graspml/util/error.hpp"

namespace graspml::features {

void moments(const Frame& I, float* out) {
  double m00 = 0, m01 = 0, m10 = 0, m11 = 0, m20 = 0, m02 = 0;
  for (Eigen::Index y = 0; y < I.rows(); ++y) {
    // Per-row partial sums keep the double accumulation short (as OpenCV does).
    double s0 = 0, sx = 0, sxx = 0;
    for (Eigen::Index x = 0; x < I.cols(); ++x) {
      const double v = I(y, x);
      const double xd = static_cast<double>(x);
      s0 += v;
      sx += xd * v;
      sxx += xd * xd * v;
    }
    const double yd = static_cast<double>(y);
    m00 += s0;
    m10 += sx;
    m20 += sxx;
    m01 += yd * s0;
    m11 += yd * sx;
    m02 += yd * yd * s0;
  }
  out[0] = static_cast<float>(m00);
  out[1] = static_cast<float>(m01);
  out[2] = static_cast<float>(m10);
  out[3] = static_cast<float>(m11);
  out[4] = static_cast<float>(m20);
  out[5] = static_cast<float>(m02);
}

const std::vector<const char*>& moment_names() {
  static const std::vector<const char*> names = {"m00", "m01", "m10", "m11", "m20", "m02"};
  return names;
}

void histogram(const Frame& I, double full_scale, int bins, float* out) {
  std::fill(out, out + bins, 0.0f);
  const double scale = bins / full_scale;
  for (Eigen::Index y = 0; y < I.rows(); ++y)
    for (Eigen::Index x = 0; x < I.cols(); ++x) {
      // Truncation equals floor for b > 0; b <= 0 goes to bin 0 (inputs are finite).
      const double b = static_cast<double>(I(y, x)) * scale;
      const int k = b <= 0 ? 0 : (b >= bins ? bins - 1 : static_cast<int>(b));
      out[k] += 1.0f;
    }
}

int split_begin(int n, int g, int k) {
  return static_cast<int>((static_cast<long long>(k) * n) / g);
}

void partition(const Frame& I, int grid_rows, int grid_cols, float* out) {
  const int rows = static_cast<int>(I.rows()), cols = static_cast<int>(I.cols());
  for (int gr = 0; gr < grid_rows; ++gr) {
    const int r0 = split_begin(rows, grid_rows, gr), r1 = split_begin(rows, grid_rows, gr + 1);
    for (int gc = 0; gc < grid_cols; ++gc) {
      const int c0 = split_begin(cols, grid_cols, gc), c1 = split_begin(cols, grid_cols, gc + 1);
      double s = 0;
      for (int r = r0; r < r1; ++r)
        for (int c = c0; c < c1; ++c) s += I(r, c);
      out[gr * grid_cols + gc] = static_cast<float>(s);
    }
  }
}

void row_col_sums(const Frame& I, float* out) {
  const Eigen::Index rows = I.rows(), cols = I.cols();
  std::vector<double> cs(static_cast<std::size_t>(cols), 0.0);
  for (Eigen::Index r = 0; r < rows; ++r) {
    double rs = 0;
    for (Eigen::Index c = 0; c < cols; ++c) {
      const double v = I(r, c);
      rs += v;
      cs[static_cast<std::size_t>(c)] += v;
    }
    out[r] = static_cast<float>(rs);
  }
  for (Eigen::Index c = 0; c < cols; ++c) out[rows + c] = static_cast<float>(cs[static_cast<std::size_t>(c)]);
}

// ---------------------------------------------------------------- LBP

LbpOperator::LbpOperator(int points, double radius) : P_(points), R_(radius) {
  if (points < 1 || points > 32) throw UsageError("lbp.points must be in 1..32, got " + std::to_string(points));
  if (!(radius > 0)) throw UsageError("lbp.radius must be > 0");
  // Same neighbour positions as scikit-image: np.round(-R sin(2 pi i / P), 5).
  for (int i = 0; i < P_; ++i) {
    const double a = 2 * std::numbers::pi * static_cast<double>(i) / P_;
    rp_.push_back(std::nearbyint(-R_ * std::sin(a) * 1e5) / 1e5);
    cp_.push_back(std::nearbyint(R_ * std::cos(a) * 1e5) / 1e5);
  }
}

namespace {
inline double pixel(const double* img, int rows, int cols, long r, long c) {
  return (r < 0 || r >= rows || c < 0 || c >= cols) ? 0.0 : img[r * cols + c];
}
}  // namespace

int LbpOperator::code(const double* img, int rows, int cols, int r, int c) const {
  const double centre = img[r * cols + c];
  unsigned bits[32];
  for (int i = 0; i < P_; ++i) {
    // Bilinear interpolation exactly as scikit-image computes it, so that
    // neighbours equal to the centre compare the same way.
    const double rr = r + rp_[i], cc = c + cp_[i];
    const long minr = static_cast<long>(std::floor(rr)), minc = static_cast<long>(std::floor(cc));
    const long maxr = static_cast<long>(std::ceil(rr)), maxc = static_cast<long>(std::ceil(cc));
    const double dr = rr - minr, dc = cc - minc;
    const double tl = pixel(img, rows, cols, minr, minc), tr = pixel(img, rows, cols, minr, maxc);
    const double bl = pixel(img, rows, cols, maxr, minc), br = pixel(img, rows, cols, maxr, maxc);
    const double top = (1 - dc) * tl + dc * tr;
    const double bottom = (1 - dc) * bl + dc * br;
    const double v = (1 - dr) * top + dr * bottom;
    bits[i] = (v - centre >= 0) ? 1u : 0u;
  }
  return code_from_bits(bits);
}

int LbpOperator::code_from_bits(const unsigned* bits) const {
  // Bit changes along the chain 0..P-1 (not wrapped): a pattern with <= 2 such
  // changes has <= 2 circular changes too, i.e. it is uniform.
  int changes = 0;
  for (int i = 0; i + 1 < P_; ++i) changes += bits[i] != bits[i + 1];
  if (changes > 2) return P_ * (P_ - 1) + 2;
  int n_ones = 0, first_one = -1, first_zero = -1;
  for (int i = 0; i < P_; ++i) {
    if (bits[i]) {
      ++n_ones;
      if (first_one < 0) first_one = i;
    } else if (first_zero < 0) {
      first_zero = i;
    }
  }
  if (n_ones == 0) return 0;
  if (n_ones == P_) return P_ * (P_ - 1) + 1;
  // Uniform pattern with n_ones ones: its rotation index from the reference
  // position, as in scikit-image.
  const int rot = first_one == 0 ? n_ones - first_zero : P_ - first_one;
  return 1 + (n_ones - 1) * P_ + rot;
}

std::vector<int> LbpOperator::codes(const double* img, int rows, int cols) const {
  std::vector<int> out(static_cast<std::size_t>(rows) * cols);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) out[static_cast<std::size_t>(r) * cols + c] = code(img, rows, cols, r, c);
  return out;
}

TiledLbp::TiledLbp(const LbpOperator& op, const std::vector<std::pair<int, int>>& sizes) : op_(op), sizes_(sizes) {
  gap_ = std::max(1, static_cast<int>(std::ceil(op.radius())));
  int x = 0;
  for (std::size_t s = 0; s < sizes.size(); ++s) {
    if (s > 0) x += gap_;
    offsets_.push_back(x);
    x += sizes[s].second;
    rows_ = std::max(rows_, sizes[s].first);
  }
  cols_ = x;
  pad_ = static_cast<int>(std::ceil(op.radius())) + 1;
  prow_ = rows_ + 2 * pad_;
  pcol_ = cols_ + 2 * pad_;
  const int P = op.points();
  minr_.resize(static_cast<std::size_t>(P) * rows_);
  maxr_.resize(minr_.size());
  dr_.resize(minr_.size());
  minc_.resize(static_cast<std::size_t>(P) * cols_);
  maxc_.resize(minc_.size());
  dc_.resize(minc_.size());
  if (P <= 16) {
    // Code of every bit pattern, so that a pixel costs one table look-up.
    lut_.resize(std::size_t{1} << P);
    unsigned bits[32];
    for (std::size_t pat = 0; pat < lut_.size(); ++pat) {
      for (int i = 0; i < P; ++i) bits[i] = (pat >> i) & 1u;
      lut_[pat] = static_cast<std::uint16_t>(op.code_from_bits(bits));
    }
  }
  for (int i = 0; i < P; ++i) {
    axis_.push_back(op.row_offsets()[i] == std::floor(op.row_offsets()[i]) &&
                    op.col_offsets()[i] == std::floor(op.col_offsets()[i]));
    for (int r = 0; r < rows_; ++r) {
      const double rr = r + op.row_offsets()[i];
      const std::size_t k = static_cast<std::size_t>(i) * rows_ + r;
      minr_[k] = static_cast<int>(std::floor(rr));
      maxr_[k] = static_cast<int>(std::ceil(rr));
      dr_[k] = rr - minr_[k];
    }
    for (int c = 0; c < cols_; ++c) {
      const double cc = c + op.col_offsets()[i];
      const std::size_t k = static_cast<std::size_t>(i) * cols_ + c;
      minc_[k] = static_cast<int>(std::floor(cc));
      maxc_[k] = static_cast<int>(std::ceil(cc));
      dc_[k] = cc - minc_[k];
    }
  }
}

void TiledLbp::tile(const std::vector<Frame>& frames, std::vector<double>& img) const {
  img.assign(static_cast<std::size_t>(rows_) * cols_, 0.0);
  for (std::size_t s = 0; s < frames.size(); ++s) {
    const Frame& f = frames[s];
    for (Eigen::Index r = 0; r < f.rows(); ++r)
      for (Eigen::Index c = 0; c < f.cols(); ++c)
        img[static_cast<std::size_t>(r) * cols_ + offsets_[s] + c] = f(r, c);
  }
}

void TiledLbp::histogram(const std::vector<Frame>& frames, float* out) const {
  // Zero-padded tiled image: reads outside the tiled image give 0, as in
  // scikit-image's constant mode, without bounds checks.
  thread_local std::vector<double> img;
  img.assign(static_cast<std::size_t>(prow_) * pcol_, 0.0);
  for (std::size_t s = 0; s < frames.size(); ++s) {
    const Frame& f = frames[s];
    for (Eigen::Index r = 0; r < f.rows(); ++r) {
      double* row = img.data() + static_cast<std::size_t>(r + pad_) * pcol_ + pad_ + offsets_[s];
      for (Eigen::Index c = 0; c < f.cols(); ++c) row[c] = f(r, c);
    }
  }
  std::fill(out, out + op_.bins(), 0.0f);
  const int P = op_.points();
  unsigned bits[32];
  for (std::size_t s = 0; s < frames.size(); ++s)
    for (int r = 0; r < sizes_[s].first; ++r)
      for (int c0 = 0; c0 < sizes_[s].second; ++c0) {
        const int c = offsets_[s] + c0;
        const double centre = img[static_cast<std::size_t>(r + pad_) * pcol_ + c + pad_];
        unsigned pattern = 0;
        for (int i = 0; i < P; ++i) {
          const std::size_t kr = static_cast<std::size_t>(i) * rows_ + r, kc = static_cast<std::size_t>(i) * cols_ + c;
          if (axis_[static_cast<std::size_t>(i)]) {
            // Integer offset: dr = dc = 0 and the interpolation is the pixel itself, exactly.
            const double v = img[static_cast<std::size_t>(minr_[kr] + pad_) * pcol_ + pad_ + minc_[kc]];
            bits[i] = (v - centre >= 0) ? 1u : 0u;
            pattern |= bits[i] << i;
            continue;
          }
          const double* top_row = img.data() + static_cast<std::size_t>(minr_[kr] + pad_) * pcol_ + pad_;
          const double* bot_row = img.data() + static_cast<std::size_t>(maxr_[kr] + pad_) * pcol_ + pad_;
          const double dr = dr_[kr], dc = dc_[kc];
          // Same operations in the same order as LbpOperator::code (bit-exact).
          const double top = (1 - dc) * top_row[minc_[kc]] + dc * top_row[maxc_[kc]];
          const double bottom = (1 - dc) * bot_row[minc_[kc]] + dc * bot_row[maxc_[kc]];
          const double v = (1 - dr) * top + dr * bottom;
          bits[i] = (v - centre >= 0) ? 1u : 0u;
          pattern |= bits[i] << i;
        }
        out[lut_.empty() ? op_.code_from_bits(bits) : lut_[pattern]] += 1.0f;
      }
}

}  // namespace graspml::features
