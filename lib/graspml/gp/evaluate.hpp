#pragma once
/// `grasp-ml gp eval`: held-out prediction error and timings of exact GP
/// versus FITC with 33 % and 5 % inducing inputs (thesis Fig. 5.9 and the
/// timings beside it), on a recorded or synthetic grid.
#include <string>
#include <vector>

#include "graspml/gp/object_model.hpp"

namespace graspml::gp {

struct EvalOptions {
  double holdout = 0.2;                  ///< fraction of grid points held out (seeded)
  std::vector<double> fractions{0.33, 0.05};  ///< FITC inducing fractions of the training set
  bool exact = true;                     ///< include the exact GP
  ObjectModelOptions model;              ///< covariance, restarts, seed, threads, ...
  int bins = 40;                         ///< histogram bins
};

struct EvalMethod {
  std::string method;      ///< "exact", "fitc33", "fitc5"
  int inducing = 0;        ///< 0 for exact
  double fit_seconds = 0;
  double predict_seconds = 0;  ///< mean + variance of every output on the test set
  std::vector<double> rmse;    ///< per output (measurements, then stability)
  std::vector<std::vector<double>> errors;  ///< per output, prediction - truth on the test set
  double measurement_rmse = 0; ///< over all measurement channels together
};

struct EvalResult {
  std::vector<std::string> outputs;
  std::size_t measurement_outputs = 0;
  std::size_t train = 0, test = 0;
  std::vector<EvalMethod> methods;
};

EvalResult evaluate_object_models(const GridData& grid, const EvalOptions& opt);
/// method,inducing,output,rmse,fit_seconds,predict_seconds,train,test (one row per method × output).
void write_eval_summary_csv(const EvalResult& r, const std::string& path);
/// Histogram counts: method,bin_low,bin_high,count (measurement errors pooled).
void write_eval_histogram_csv(const EvalResult& r, const std::string& path, int bins);
/// One panel per method, like Fig. 5.9 (OpenCV drawing).
void write_eval_histogram_png(const EvalResult& r, const std::string& path, int bins);

}  // namespace graspml::gp
