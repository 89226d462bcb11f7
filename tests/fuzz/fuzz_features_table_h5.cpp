// Fuzz the features.h5 reader (read_feature_table) on mutated small files.
#include "fuzz_common.hpp"
#include "fuzz_file.hpp"
#include "graspml/features/feature_table.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = fuzz_input_file(data, size, ".h5");
  GRASPML_FUZZ_GUARD({
    auto t = graspml::features::read_feature_table(path);
    // A table that loads must be internally consistent.
    if (t.label.size() != static_cast<std::size_t>(t.X.rows()) ||
        t.feature_names.size() != static_cast<std::size_t>(t.X.cols()))
      std::abort();
  });
  return 0;
}
