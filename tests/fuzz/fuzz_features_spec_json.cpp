// Fuzz the extraction-spec reader with its drift "compensation" section and
// the session standardiser's JSON (issue #14): any JSON must parse or throw
// graspml::Error; a spec that parses must survive a round trip.
#include <nlohmann/json.hpp>
#include <string>

#include "fuzz_common.hpp"
#include "graspml/features/compensation.hpp"
#include "graspml/features/spec.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const nlohmann::json j = nlohmann::json::parse(std::string(reinterpret_cast<const char*>(data), size), nullptr, false);
  if (j.is_discarded()) return 0;
  GRASPML_FUZZ_GUARD({
    const auto s = graspml::features::ExtractSpec::from_json(j);
    (void)graspml::features::ExtractSpec::from_json(s.to_json());
  });
  GRASPML_FUZZ_GUARD({ (void)graspml::features::Compensation::from_json(j); });
  GRASPML_FUZZ_GUARD({ (void)graspml::features::SessionStandardizer::from_json(j).to_json(); });
  return 0;
}
