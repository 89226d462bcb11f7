#include "info_kinds.hpp"

#include <fstream>

#include "graspml/data/describe.hpp"
#include "graspml/data/grasp_store.hpp"
#include "graspml/util/error.hpp"

// Describers of other modules' file kinds, present once those modules exist.
#if __has_include("graspml/features/feature_table.hpp")
#include "graspml/features/feature_table.hpp"
#endif

namespace graspml::app {

static bool starts_with_hdf5_signature(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  char sig[8] = {};
  f.read(sig, 8);
  return f.gcount() == 8 && std::string(sig, 8) == "\x89HDF\r\n\x1a\n";
}

nlohmann::json describe_any_file(const std::string& path) {
  std::ifstream probe(path, std::ios::binary);
  if (!probe) throw IoError(path + ": cannot open");
  if (starts_with_hdf5_signature(path)) {
    std::string format = data::hdf5_format_name(path);
    nlohmann::json d;
    if (format == data::kGraspFormatName) {
      d = data::describe_grasp_file(path);
      d["kind"] = "grasps";
      return d;
    }
    throw FormatError(path, format.empty() ? "HDF5 file without a grasp-ml 'format' attribute"
                                           : "HDF5 file of kind '" + format + "', which this grasp-ml cannot describe");
  }
  throw FormatError(path, "not a grasp-ml file (expected grasps.h5, features.h5, a model bundle or an object model)");
}

std::string format_any_description(const nlohmann::json& d) {
  const std::string kind = d.value("kind", "");
  if (kind == "grasps") return data::format_grasp_description(d);
  return d.dump(2) + "\n";
}

}  // namespace graspml::app
