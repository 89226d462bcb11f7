#pragma once
/// Mapping of the DSACON32m's matrices onto a hand spec's tactile sensors and
/// calibration of their 12-bit texels.
///
/// The controller numbers its matrices in the order they are wired, which is
/// not the order a hand spec (or a person) names the pads: the SDH ROS node
/// reorders its six matrices with the table {2, 3, 4, 5, 0, 1} to publish them
/// as t1, t2, f11, f12, f21, f22. Here the order is always
/// explicit configuration (configs/hw/weiss.json "dsa.pad_order": the hand
/// sensor each controller matrix feeds, "" for a matrix to ignore) and is
/// checked against the matrix sizes the controller reports, so a wrong order
/// or a wrong hand spec is an error before recording, not silently swapped data.
#include <string>
#include <vector>

#include "graspml/data/hand_spec.hpp"
#include "graspml/hw/dsa_protocol.hpp"

namespace graspml::hw {

struct PadCalibration {
  /// "raw": 12-bit counts as sent (unit "raw12", full scale 4095);
  /// "fullscale": counts / 4095 × the matrix full-scale value the controller
  ///   reports (query 0x0B), in `unit`;
  /// "linear": the SDH library's linear conversion, counts × calib_pressure /
  ///   calib_voltage N/mm², stored in kPa (× 1000).
  std::string mode = "raw";
  std::string unit = "kPa";           ///< unit name for "fullscale"
  double calib_pressure = 0.000473;   ///< N/mm² at calib_voltage (SDH library default)
  double calib_voltage = 592.1;       ///< counts at calib_pressure (SDH library default)
};

class PadMap {
 public:
  /// `pad_order[i]` names the hand sensor fed by controller matrix i ("" =
  /// ignore that matrix). Throws DataError(where, ...) when the order's length
  /// differs from the matrix count, a name is unknown or repeats, a hand
  /// sensor gets no matrix, a matrix's cells_y × cells_x differ from the
  /// sensor's rows × cols, or the calibration cannot be applied.
  PadMap(const data::HandSpec& hand, const std::vector<dsa::MatrixInfo>& matrices,
         const std::vector<std::string>& pad_order, const PadCalibration& cal, const std::string& where);

  /// Total texels of all matrices (the size of a full frame).
  std::size_t cells() const { return cells_; }
  /// Fill out[s] (rows*cols values, row-major) for every hand sensor s.
  void apply(const dsa::Frame& f, std::vector<std::vector<float>>& out) const;
  /// The hand spec with the calibrated unit and full scale of each sensor.
  const data::HandSpec& hand() const { return hand_; }

 private:
  struct Source {
    std::size_t offset = 0;  ///< first texel of the matrix in a frame
    double scale = 1;        ///< counts -> unit
  };
  data::HandSpec hand_;
  std::vector<Source> source_;  ///< per hand sensor
  std::size_t cells_ = 0;
};

/// Parse "left,right" (or "left/right"; "-" = ignore the matrix) into a pad order.
std::vector<std::string> parse_pad_order(const std::string& text);

}  // namespace graspml::hw
