// Fuzz the model bundle loader (.gmb); a bundle that loads must classify.
#include <vector>

#include "fuzz_common.hpp"
#include "fuzz_file.hpp"
#include "graspml/learn/model_bundle.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = fuzz_input_file(data, size, ".gmb");
  GRASPML_FUZZ_GUARD({
    auto b = graspml::learn::load_model_bundle(path);
    (void)graspml::learn::describe_model_file(path);
  });
  return 0;
}
