// Fuzz `grasp-ml stream`'s input reader (temporal/stream.hpp StreamProcessor):
// the input is the JSON Lines a client sends on stdin or the socket, events
// and samples (docs/stream.md), for the hand of a frozen k-NN bundle (two pads
// 5x4 and 4x3, two joints). A bad line must be a DataError after which the
// processor goes on (same state as before the line); every output line must
// be JSON. Nothing may crash, hang or throw anything else.
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "fuzz_common.hpp"
#include "graspml/learn/model_bundle.hpp"
#include "graspml/temporal/stream.hpp"

using namespace graspml;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const learn::ModelBundle model =
      learn::load_model_bundle(GRASPML_SOURCE_DIR "/tests/fixtures/learn/model_v1_knn.gmb");
  temporal::FilterParams filter;
  filter.kind = temporal::FilterKind::Mean;
  filter.window = 3;
  std::size_t lines_out = 0;
  GRASPML_FUZZ_GUARD({
    temporal::StreamProcessor p(model, filter, temporal::FilterInput::Label,
                                [&](std::string&& line, bool) {
                                  if (!nlohmann::json::accept(line)) std::abort();  // output must be JSON
                                  ++lines_out;
                                });
    const std::string_view in(reinterpret_cast<const char*>(data), size);
    std::size_t pos = 0;
    std::size_t line_no = 0;
    while (pos <= in.size() && line_no < 10000) {
      std::size_t nl = in.find('\n', pos);
      if (nl == std::string_view::npos) nl = in.size();
      ++line_no;
      try {
        p.process_line(in.substr(pos, nl - pos), line_no);
      } catch (const DataError&) {
        // reported and skipped; the stream goes on
      }
      pos = nl + 1;
    }
    p.finish();
  });
  return 0;
}
