#include "info_kinds.hpp"

#include <fstream>

#include "graspml/data/describe.hpp"
#include "graspml/data/grasp_store.hpp"
#include "graspml/util/error.hpp"

// Describers of other modules' file kinds, compiled in when those modules are
// part of the build.
#if GRASPML_HAS_FEATURES
#include "graspml/features/feature_table.hpp"
#endif
#if GRASPML_HAS_LEARN
#include "graspml/learn/model_bundle.hpp"
#endif
#if GRASPML_HAS_GP
#include "graspml/gp/object_model.hpp"
#endif

namespace graspml::app {
namespace {

bool starts_with_hdf5_signature(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  char sig[8] = {};
  f.read(sig, 8);
  return f.gcount() == 8 && std::string(sig, 8) == "\x89HDF\r\n\x1a\n";
}

/// The "format" member of a JSON file (model bundles, object models, results),
/// found in the first few KB without parsing the whole file.
std::string json_format_name(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::string head(8192, '\0');
  f.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(f.gcount()));
  auto first = head.find_first_not_of(" \t\r\n");
  if (first == std::string::npos || head[first] != '{') return "";
  auto k = head.find("\"format\"");
  if (k == std::string::npos) return "";
  auto q1 = head.find('"', head.find(':', k) + 1);
  auto q2 = q1 == std::string::npos ? q1 : head.find('"', q1 + 1);
  return q2 == std::string::npos ? "" : head.substr(q1 + 1, q2 - q1 - 1);
}

nlohmann::json tagged(nlohmann::json d, const char* kind) {
  d["kind"] = kind;
  return d;
}

}  // namespace

nlohmann::json describe_any_file(const std::string& path) {
  std::ifstream probe(path, std::ios::binary);
  if (!probe) throw IoError(path + ": cannot open");
  if (starts_with_hdf5_signature(path)) {
    const std::string format = data::hdf5_format_name(path);
    if (format == data::kGraspFormatName) return tagged(data::describe_grasp_file(path), "grasps");
#if GRASPML_HAS_FEATURES
    if (format == features::kFeatureFormatName) return tagged(features::describe_feature_file(path), "features");
#endif
    throw FormatError(path, format.empty() ? "HDF5 file without a grasp-ml 'format' attribute"
                                           : "HDF5 file of kind '" + format + "', which this grasp-ml cannot describe");
  }
  const std::string format = json_format_name(path);
#if GRASPML_HAS_LEARN
  if (format == learn::kModelFormatName) return tagged(learn::describe_model_file(path), "model");
#endif
#if GRASPML_HAS_GP
  if (format == gp::kObjectModelFormatName) return tagged(gp::describe_object_model(path), "object-model");
#endif
  if (!format.empty()) throw FormatError(path, "grasp-ml file of kind '" + format + "', which info cannot describe");
  throw FormatError(path, "not a grasp-ml file (expected grasps.h5, features.h5, a model bundle or an object model)");
}

std::string format_any_description(const nlohmann::json& d) {
  const std::string kind = d.value("kind", "");
  if (kind == "grasps") return data::format_grasp_description(d);
#if GRASPML_HAS_FEATURES
  if (kind == "features") return features::format_feature_description(d);
#endif
  // The other kinds print their JSON description, which is already readable.
  return d.dump(2) + "\n";
}

}  // namespace graspml::app
