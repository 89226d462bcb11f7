#pragma once
/// Thesis-style renderings of eval results: the result matrix of Tables
/// 4.4/4.5 (Markdown, CSV), the Table 4.3 summary, the row-normalised
/// confusion matrices of Tables 4.11–4.16, and the log-likelihood-ratio
/// histograms of Fig. 4.15 (PNG). All deterministic functions of Results.
#include <string>
#include <vector>

#include "graspml/eval/results.hpp"
#include "graspml/eval/stats.hpp"

namespace graspml::eval {

/// Display names as in the thesis tables ("SVM", "AdaBoost", "R&C Sums", ...).
std::string classifier_title(const std::string& type);
std::string feature_title(const std::string& rep);

/// The marks of every row: marks[feature][unit][classifier], by the rule of
/// mark_row with the significance test and confidence of the run's config.
std::vector<std::vector<std::vector<Mark>>> mark_results(const Results& r);

/// The Mean row of each feature block: per classifier the unweighted mean of
/// its rates over the units where it has a result, and the pooled counts
/// (Σ correct, Σ tested over the same units). Marked by the data-set rows'
/// rule (mark_row, non-overlapping Agresti–Coull intervals at the run's
/// confidence) applied to the pooled counts; always the interval rule, since
/// McNemar's pairing does not carry over to a pool of different data sets.
struct MeanRow {
  std::vector<double> mean;       ///< per classifier; < 0 = no result in any unit
  std::vector<RowEntry> pooled;   ///< per classifier
  std::vector<Mark> marks;        ///< per classifier
};
std::vector<MeanRow> mean_rows(const Results& r);

/// Table 4.4/4.5: one block of rows per feature ("D1, Moments"), one column per
/// classifier; a cell "75.5% [74.4, 76.5]" (rate and Agresti–Coull interval),
/// **bold** best, *italic* worst; "-" for a skipped cell; a Mean row per block.
std::string render_matrix_markdown(const Results& r);
/// One line per cell: feature,data,part,classifier,status,n,correct,rate,ci_low,ci_high,mark,
/// then the confusion counts and the per-class rates.
std::string render_matrix_csv(const Results& r);
/// Table 4.3: per unit the (balanced) sample size, the best rate, and the
/// classifier + feature that reached it (ties joined with " / ").
std::string render_summary_markdown(const Results& r);
/// Row-normalised confusion matrix of every cell (rows: true class).
std::string render_confusion_markdown(const Results& r);

/// Histogram of x = log((1 - P(S)) / P(S)) for the stable and the unstable
/// test samples of a cell (Fig. 4.15): outlines in light blue (stable) and red
/// (unstable), the misclassified side of each filled. P is clipped to
/// [clip, 1 - clip]. Bins are symmetric around 0 so that 0 is a bin edge.
struct LogRatioHistogram {
  std::vector<double> edges;            ///< bins + 1 edges
  std::vector<std::size_t> stable, unstable;
  std::vector<std::size_t> stable_err, unstable_err;  ///< counts of misclassified samples per bin
};
LogRatioHistogram log_ratio_histogram(const std::string& truth, const std::string& pred, const std::vector<float>& prob,
                                      int bins, double clip);
/// PNG of one histogram, atomically.
void write_histogram_png(const std::string& path, const LogRatioHistogram& h, const std::string& title);
/// One PNG per ok cell of a probabilistic classifier (config histogram.classifiers)
/// into `folder` (created); returns the paths.
std::vector<std::string> write_histograms(const Results& r, const std::string& folder);

}  // namespace graspml::eval
