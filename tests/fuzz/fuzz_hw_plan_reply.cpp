// Fuzz the planner's robot bridge (hw/plan_world): the input is the byte
// stream a robot sends back to `plan run --world jsonl:...`. Every line goes
// through the reply parser on its own, and the whole stream drives a
// JsonlWorld for up to 8 grasps, so the hello / id / sequencing checks and
// the line splitting are fuzzed too. Contract: return normally or throw
// graspml::Error; a parsed result has one finite value per channel.
#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cmath>
#include <string>

#include "fuzz_common.hpp"
#include "graspml/hw/plan_world.hpp"

using namespace graspml;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::vector<std::string> channels = {"d1", "d2"};
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::size_t start = 0;
  for (int k = 0; k < 64 && start <= text.size(); ++k) {
    std::size_t nl = text.find('\n', start);
    if (nl == std::string::npos) nl = text.size();
    const std::string line = text.substr(start, nl - start);
    GRASPML_FUZZ_GUARD({
      const hw::PlanReply r = hw::parse_plan_reply(line, "fuzz:1", channels);
      if (r.kind == hw::PlanReply::Kind::result) {
        if (r.outcome.measurement.size() != 2) std::abort();
        for (int c = 0; c < 2; ++c)
          if (!std::isfinite(r.outcome.measurement[c])) std::abort();
        if (!std::isfinite(r.outcome.quality)) std::abort();
      }
    });
    start = nl + 1;
  }
  int in = memfd_create("robot", 0);
  int out = ::open("/dev/null", O_WRONLY);
  if (in < 0 || out < 0 || (size && write(in, data, size) != static_cast<ssize_t>(size))) std::abort();
  lseek(in, 0, SEEK_SET);
  GRASPML_FUZZ_GUARD({
    hw::JsonlWorldOptions o;
    o.object = "fuzz";
    o.channels = channels;
    o.connect_timeout_s = 0.01;
    o.reply_timeout_s = 0.01;
    hw::JsonlWorld w(o, in, out);
    for (int g = 0; g < 8; ++g) {
      const plan::GraspOutcome r = w.execute(plan::Pose(0.1 * g, -0.2, 5.0));
      if (r.measurement.size() != 2) std::abort();
    }
  });
  ::close(in);
  ::close(out);
  return 0;
}
