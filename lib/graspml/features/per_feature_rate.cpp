#include "graspml/features/per_feature_rate.hpp"

#include <algorithm>
#include <cstdio>
#include <map>
#include <numeric>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "graspml/util/atomic_file.hpp"
#include "graspml/util/error.hpp"
#include "graspml/util/parallel.hpp"
#include "graspml/util/rng.hpp"

namespace graspml::features {

std::vector<FeatureRate> per_feature_rate(const FeatureTable& t, const PerFeatureRateOptions& opt) {
  if (opt.k < 1) throw UsageError("per-feature rate: k must be >= 1");
  if (opt.folds < 2) throw UsageError("per-feature rate: folds must be >= 2");
  // Labelled rows, and a fold per sequence.
  std::vector<std::size_t> rows;
  std::map<std::int64_t, int> fold_of;
  for (std::size_t r = 0; r < t.rows(); ++r)
    if (t.label[r] == 0 || t.label[r] == 1) {
      rows.push_back(r);
      fold_of.emplace(t.sequence[r], 0);
    }
  if (fold_of.size() < static_cast<std::size_t>(opt.folds))
    throw DataError("features table", "per-feature rate needs at least " + std::to_string(opt.folds) +
                                          " labelled sequences for " + std::to_string(opt.folds) +
                                          "-fold cross-validation, found " + std::to_string(fold_of.size()));
  std::vector<std::int64_t> seqs;
  for (auto& [s, f] : fold_of) seqs.push_back(s);
  util::Rng rng(opt.seed);
  rng.shuffle(seqs);
  for (std::size_t i = 0; i < seqs.size(); ++i) fold_of[seqs[i]] = static_cast<int>(i % static_cast<std::size_t>(opt.folds));
  std::vector<int> fold(rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) fold[i] = fold_of[t.sequence[rows[i]]];

  std::vector<FeatureRate> out(t.cols());
  util::parallel_for(
      t.cols(),
      [&](std::size_t c) {
        FeatureRate& fr = out[c];
        fr.name = t.feature_names[c];
        fr.column = c;
        std::vector<std::pair<double, int>> train;
        std::vector<int> prefix;
        for (int f = 0; f < opt.folds; ++f) {
          train.clear();
          for (std::size_t i = 0; i < rows.size(); ++i)
            if (fold[i] != f)
              train.emplace_back(t.X(static_cast<Eigen::Index>(rows[i]), static_cast<Eigen::Index>(c)), t.label[rows[i]]);
          if (train.empty()) continue;
          std::sort(train.begin(), train.end());
          prefix.assign(train.size() + 1, 0);
          for (std::size_t i = 0; i < train.size(); ++i) prefix[i + 1] = prefix[i] + train[i].second;
          const int n = static_cast<int>(train.size());
          const int majority = 2 * prefix[n] >= n ? 1 : 0;
          const int k = std::min(opt.k, n);
          for (std::size_t i = 0; i < rows.size(); ++i) {
            if (fold[i] != f) continue;
            const double x = t.X(static_cast<Eigen::Index>(rows[i]), static_cast<Eigen::Index>(c));
            const int pos = static_cast<int>(std::lower_bound(train.begin(), train.end(), std::make_pair(x, -1)) - train.begin());
            int l = pos - 1, r = pos;
            double dk = 0;
            for (int got = 0; got < k; ++got) {
              const double dl = l >= 0 ? x - train[l].first : 1e300;
              const double dr = r < n ? train[r].first - x : 1e300;
              if (dl <= dr) {
                dk = dl;
                --l;
              } else {
                dk = dr;
                ++r;
              }
            }
            // Everything within distance dk votes.
            const auto lo = std::partition_point(train.begin(), train.begin() + pos,
                                                 [&](const auto& v) { return x - v.first > dk; }) - train.begin();
            const auto hi = std::partition_point(train.begin() + pos, train.end(),
                                                 [&](const auto& v) { return v.first - x <= dk; }) - train.begin();
            const int votes = static_cast<int>(hi - lo), stable = prefix[hi] - prefix[lo];
            const int pred = 2 * stable > votes ? 1 : (2 * stable < votes ? 0 : majority);
            fr.total++;
            fr.correct += pred == t.label[rows[i]];
          }
        }
      },
      opt.threads);
  return out;
}

void write_rate_csv(const std::string& path, const std::vector<FeatureRate>& rates) {
  std::string text = "column,feature,rate,correct,total\n";
  char buf[64];
  for (const auto& r : rates) {
    std::snprintf(buf, sizeof buf, "%.6f", r.rate());
    text += std::to_string(r.column) + "," + r.name + "," + buf + "," + std::to_string(r.correct) + "," +
            std::to_string(r.total) + "\n";
  }
  util::write_text_atomic(path, text);
}

void write_rate_plot(const std::string& path, const std::vector<FeatureRate>& rates, const std::string& title) {
  const int n = static_cast<int>(rates.size());
  const int bar = std::clamp(2400 / std::max(n, 1), 1, 16);
  const int left = 60, right = 20, top = 40, bottom = 70, h = 300;
  const int width = left + right + std::max(n * bar, 200);
  cv::Mat img(top + h + bottom, width, CV_8UC3, cv::Scalar(255, 255, 255));
  auto y_of = [&](double rate) { return top + static_cast<int>(std::lround((1.0 - rate) * h)); };
  // Axis, grid every 0.1, chance level dashed.
  for (int g = 0; g <= 10; ++g) {
    const int y = y_of(g / 10.0);
    cv::line(img, {left, y}, {width - right, y}, cv::Scalar(225, 225, 225), 1);
    if (g % 2 == 0)
      cv::putText(img, cv::format("%.1f", g / 10.0), {8, y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1,
                  cv::LINE_AA);
  }
  for (int x = left; x < width - right; x += 10) cv::line(img, {x, y_of(0.5)}, {x + 5, y_of(0.5)}, cv::Scalar(0, 0, 200), 1);
  static const cv::Scalar palette[] = {{180, 119, 31}, {14, 127, 255}, {44, 160, 44}, {40, 39, 214},
                                       {189, 103, 148}, {75, 86, 140}, {194, 119, 227}, {127, 127, 127}};
  std::string group;
  int gi = -1, group_start = left;
  auto label_group = [&](int end) {
    if (gi >= 0)
      cv::putText(img, group, {group_start, top + h + 18 + 14 * (gi % 3)}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                  palette[gi % 8], 1, cv::LINE_AA);
    (void)end;
  };
  for (int i = 0; i < n; ++i) {
    const std::string g = rates[i].name.substr(0, rates[i].name.find('/'));
    if (g != group) {
      label_group(left + i * bar);
      group = g;
      ++gi;
      group_start = left + i * bar;
    }
    const int x = left + i * bar;
    cv::rectangle(img, cv::Point(x, y_of(rates[i].rate())), cv::Point(x + std::max(bar - 2, 0), top + h),
                  palette[gi % 8], cv::FILLED);
  }
  label_group(left + n * bar);
  cv::line(img, {left, top}, {left, top + h}, cv::Scalar(0, 0, 0), 1);
  cv::line(img, {left, top + h}, {width - right, top + h}, cv::Scalar(0, 0, 0), 1);
  cv::putText(img, title, {left, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(img, "feature dimension", {width / 2 - 60, top + h + bottom - 6}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  std::vector<unsigned char> png;
  if (!cv::imencode(".png", img, png)) throw IoError("cannot encode PNG for " + path);
  util::write_text_atomic(path, std::string(png.begin(), png.end()));
}

}  // namespace graspml::features
