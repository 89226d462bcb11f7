#include "graspml/hw/tactile_pads.hpp"

#include <set>

#include "graspml/util/error.hpp"

namespace graspml::hw {

PadMap::PadMap(const data::HandSpec& hand, const std::vector<dsa::MatrixInfo>& matrices,
               const std::vector<std::string>& pad_order, const PadCalibration& cal, const std::string& where)
    : hand_(hand), source_(hand.sensors.size()) {
  if (pad_order.size() != matrices.size())
    throw DataError(where, "pad_order names " + std::to_string(pad_order.size()) + " matrices but the DSACON32m reports " +
                               std::to_string(matrices.size()));
  if (cal.mode != "raw" && cal.mode != "fullscale" && cal.mode != "linear")
    throw DataError(where, "calibration mode '" + cal.mode + "' is not raw, fullscale or linear");
  std::vector<bool> assigned(hand.sensors.size(), false);
  std::size_t offset = 0;
  for (std::size_t m = 0; m < matrices.size(); ++m) {
    const auto& mi = matrices[m];
    const std::string& name = pad_order[m];
    if (!name.empty()) {
      auto s = hand.sensor_index(name);
      if (!s) throw DataError(where, "pad_order[" + std::to_string(m) + "] = '" + name + "' is not a sensor of hand '" + hand.name + "'");
      if (assigned[*s]) throw DataError(where, "pad_order names sensor '" + name + "' twice");
      assigned[*s] = true;
      const auto& spec = hand.sensors[*s];
      if (mi.cells_y != spec.rows || mi.cells_x != spec.cols)
        throw DataError(where, "DSACON32m matrix " + std::to_string(m) + " has " + std::to_string(mi.cells_y) + "x" +
                                   std::to_string(mi.cells_x) + " cells (rows x cols) but sensor '" + name + "' is " +
                                   std::to_string(spec.rows) + "x" + std::to_string(spec.cols));
      Source src;
      src.offset = offset;
      auto& out = hand_.sensors[*s];
      if (cal.mode == "raw") {
        src.scale = 1;
        out.unit = "raw12";
        out.full_scale = dsa::kTexelMax;
      } else if (cal.mode == "fullscale") {
        if (!(mi.fullscale > 0))
          throw DataError(where, "calibration 'fullscale' needs a positive full scale, matrix " + std::to_string(m) +
                                     " reports " + std::to_string(mi.fullscale));
        src.scale = mi.fullscale / dsa::kTexelMax;
        out.unit = cal.unit;
        out.full_scale = mi.fullscale;
      } else {
        if (!(cal.calib_voltage > 0) || !(cal.calib_pressure > 0))
          throw DataError(where, "calibration 'linear' needs positive calib_pressure and calib_voltage");
        src.scale = cal.calib_pressure / cal.calib_voltage * 1000.0;  // N/mm² = MPa -> kPa
        out.unit = "kPa";
        out.full_scale = dsa::kTexelMax * src.scale;
      }
      source_[*s] = src;
    }
    offset += mi.cells();
  }
  cells_ = offset;
  for (std::size_t s = 0; s < assigned.size(); ++s)
    if (!assigned[s]) throw DataError(where, "pad_order gives no DSACON32m matrix to sensor '" + hand.sensors[s].name + "'");
}

void PadMap::apply(const dsa::Frame& f, std::vector<std::vector<float>>& out) const {
  if (f.texels.size() != cells_)
    throw DataError("DSACON32m full frame", std::to_string(f.texels.size()) + " texels, expected " + std::to_string(cells_));
  out.resize(hand_.sensors.size());
  for (std::size_t s = 0; s < hand_.sensors.size(); ++s) {
    const std::size_t n = static_cast<std::size_t>(hand_.sensors[s].taxel_count());
    out[s].resize(n);
    const auto& src = source_[s];
    for (std::size_t i = 0; i < n; ++i) out[s][i] = static_cast<float>(f.texels[src.offset + i] * src.scale);
  }
}

std::vector<std::string> parse_pad_order(const std::string& text) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : text + ",") {
    if (c == ',' || c == ';' || c == '/') {
      out.push_back(cur == "-" ? "" : cur);
      cur.clear();
    } else if (c != ' ') {
      cur += c;
    }
  }
  return out;
}

}  // namespace graspml::hw
