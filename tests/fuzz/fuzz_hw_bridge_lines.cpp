// Fuzz the JSON-Lines bridge driver: the input is the byte stream an external
// driver sends; it arrives on fd 0 as in `record --hand jsonl:-`. Bad lines
// are skipped (the default), so every input must end in EndOfStream with each
// recorded grasp valid for the hand.
#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>

#include "fuzz_common.hpp"
#include "graspml/hw/jsonl_driver.hpp"

using namespace graspml;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const data::HandSpec hand = [] {
    data::HandSpec h;
    h.name = "fuzz";
    h.sensors = {{"left", 2, 2, 4095, "raw12", ""}, {"right", 2, 3, 4095, "raw12", ""}};
    h.joints = {{"opening", "mm", 0, 110}};
    return h;
  }();
  int fd = memfd_create("bridge", 0);
  if (fd < 0 || (size && write(fd, data, size) != static_cast<ssize_t>(size))) std::abort();
  lseek(fd, 0, SEEK_SET);
  int saved = dup(0);
  dup2(fd, 0);
  close(fd);
  GRASPML_FUZZ_GUARD({
    hw::JsonlOptions opt;
    opt.hand = hand;
    opt.tty = "";  // no operator: unlabelled grasps stay unlabelled
    opt.warn = [](const std::string&) {};
    hw::JsonlDriver drv(opt);
    for (std::size_t i = 0; i < 100000; ++i) {
      auto r = drv.record_grasp(i);
      if (r.status == hw::GraspStatus::EndOfStream) break;
      if (r.status == hw::GraspStatus::Recorded) r.sequence.validate(hand, "fuzz");
    }
  });
  dup2(saved, 0);
  close(saved);
  return 0;
}
