#pragma once
/// Extraction straight from grasps.h5, reading sequences in blocks so that
/// memory stays bounded by one block of raw data plus the output table.
#include <string>

#include "graspml/features/feature_table.hpp"
#include "graspml/features/spec.hpp"

namespace graspml::features {

struct ExtractFileOptions {
  int threads = 0;                  ///< 0 = all cores
  std::size_t block_sequences = 512;  ///< sequences read per HDF5 call
  bool progress = true;             ///< progress bar on stderr when it is a terminal
};

/// Validate `spec` against the file's hand (UsageError before reading any
/// sample), then extract every sequence of the grasps.h5 at `path` ("-" = stdin).
FeatureTable extract_file(const std::string& path, const ExtractSpec& spec, const ExtractFileOptions& opt = {});

/// Read an extraction spec from a JSON file or from the root attribute `spec`
/// of a features.h5 (so that new raw data get the features of an old file).
nlohmann::json load_spec(const std::string& path);

}  // namespace graspml::features
