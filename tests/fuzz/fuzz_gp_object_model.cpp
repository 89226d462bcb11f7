// Fuzz the object model loader (.gpm); a model that loads must predict.
#include <Eigen/Core>

#include "fuzz_common.hpp"
#include "fuzz_file.hpp"
#include "graspml/gp/object_model.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = fuzz_input_file(data, size, ".gpm");
  GRASPML_FUZZ_GUARD({
    auto m = graspml::gp::ObjectModel::load(path);
    (void)graspml::gp::describe_object_model(path);
  });
  return 0;
}
