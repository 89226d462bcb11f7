#pragma once
/// Reading pose grids for object models (thesis 5.3.2) from the recorder's
/// grasps.h5 (grid strategy) or from CSV, and pose tables for `gp predict`.
///
/// grasps.h5: per sequence the relative pose /sequences/pose (x y z qw qx qy qz,
/// metres) gives x, z and θ = the rotation about the y axis (the table normal
/// when x, z span the table plane, as in the thesis); the output "joints" is
/// the joint vector of the sequence's last sample (fingers closed), one channel
/// per hand joint; "stability" (or "quality") is the number under key
/// "quality" of the sequence's `extra` JSON; "label" uses the stable/unstable
/// label as 1/0.
///
/// CSV: a header row naming columns; the three input columns (default x, z,
/// theta) and each output column. An output name that is not a column but a
/// prefix of columns (e.g. "joints" or "joint" for joint0, joint1, ...) takes
/// all of them in order. The output named stability, quality or label is the
/// stability GP's target; every other output is a measurement channel.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "graspml/gp/object_model.hpp"

namespace graspml::gp {

struct GridReadOptions {
  std::vector<std::string> inputs{"x", "z", "theta"};
  std::vector<std::string> outputs{"joints", "stability"};
  bool theta_in_degrees = false;  ///< CSV only: θ column in degrees
};

/// Read a grid from grasps.h5 (by content) or CSV. DataError naming the file
/// and line / HDF5 path and the output for missing or non-finite values.
GridData read_grid(const std::string& path, const GridReadOptions& opt);

/// A numeric CSV table: header names and values (rows × columns).
struct NumericTable {
  std::vector<std::string> names;
  Eigen::MatrixXd values;
};
/// Read columns `wanted` of a CSV file with a header ("-" = stdin); DataError
/// naming file:line and column for a missing column or a non-number.
NumericTable read_csv_columns(const std::string& path, const std::vector<std::string>& wanted);

/// Predictions at the poses as CSV: x, z, theta, then <channel>_mean and
/// <channel>_var per measurement channel, then (with a stability GP)
/// <stability>_mean, <stability>_var and p_stable = Φ((mean - threshold) / sd).
void write_predictions_csv(const ObjectModel& m, const Eigen::MatrixXd& poses, const std::string& path, int threads);

/// ObjectModelOptions from configs/gp.json's keys (unknown keys ignored here;
/// util::apply_overrides checks --set keys against the file).
ObjectModelOptions object_model_options_from_json(const nlohmann::json& j);

/// Write a grid as CSV (x, z, theta, measurement names..., stability).
void write_grid_csv(const GridData& g, const std::string& path);

}  // namespace graspml::gp
