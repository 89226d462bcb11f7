// Fuzz the abstract state machine reader of `grasp-ml action` (XML parse,
// validation) and, for inputs that validate, the translation for both
// platforms and a short kinematic run: any input must return normally or throw graspml::Error.
#include <string>

#include "fuzz_common.hpp"
#include "graspml/action/asm.hpp"
#include "graspml/action/platforms.hpp"
#include "graspml/util/config.hpp"

using namespace graspml::action;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const nlohmann::json config =
      graspml::util::load_json_file(std::string(GRASPML_SOURCE_DIR) + "/configs/actions/platforms.json");
  const std::string text(reinterpret_cast<const char*>(data), size);
  GRASPML_FUZZ_GUARD({
    std::vector<AsmIssue> issues;
    auto m = parse_asm(text, "fuzz.xml", issues);
    validate_asm(m, issues);
    if (issues.empty()) {
      for (const char* id : {"sim:pjg", "sim:3f"}) {
        auto p = make_platform(id, config);
        auto csm = translate(m, *p.factory);
        (void)format_report(csm.report);
      }
      // And a short run of the runtime in the kinematic world.
      auto p = make_platform("kin:3f", config);
      auto csm = translate(m, *p.factory);
      KinWorld world(p.spec, m.object, KinWorldConfig::from_json(config["kin_world"], "kin_world"));
      RunOptions ro;
      ro.max_time = 0.5;
      (void)run_csm(csm, world, ro).to_json(csm);
    }
  });
  return 0;
}
