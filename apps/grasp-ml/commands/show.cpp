// grasp-ml show: render the tactile images of one grasp sample as a PNG (Fig. 4.8).
#include <filesystem>
#include <iostream>
#include <memory>

#include "commands/commands.hpp"
#include "graspml/data/grasp_store.hpp"
#include "graspml/features/viewer.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"

namespace graspml::app {
namespace {

struct ShowOptions {
  std::string input;
  std::string sequence;
  std::string time = "last";
  std::string output;
  features::ViewOptions view;
};

void run_show(const ShowOptions& o) {
  if (o.output != "-") {
    const auto dir = std::filesystem::path(o.output).parent_path();
    if (!dir.empty() && !std::filesystem::is_directory(dir))
      throw IoError(o.output + ": cannot write: folder '" + dir.string() + "' does not exist");
  }
  data::GraspFileReader reader(o.input);
  std::size_t idx = reader.sequence_count();
  std::vector<std::string> ids;
  for (std::size_t i = 0; i < reader.sequence_count(); ++i) {
    ids.push_back(reader.sequences()[i].id);
    if (ids.back() == o.sequence) idx = i;
  }
  if (idx == reader.sequence_count()) {
    const std::string hint = util::did_you_mean(o.sequence, ids);
    throw UsageError(o.input + ": no sequence '" + o.sequence + "'" +
                     (hint.empty() ? "" : " (did you mean '" + hint + "'?)") + "; grasp-ml info " + o.input +
                     " lists them");
  }
  const data::GraspSequence seq = reader.read_sequence(idx);
  std::size_t t = seq.length() - 1;
  if (o.time != "last") {
    std::size_t used = 0;
    long long v = -1;
    try {
      v = std::stoll(o.time, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != o.time.size() || v < 0) throw UsageError("--time must be 'last' or a sample index >= 0, got '" + o.time + "'");
    t = static_cast<std::size_t>(v);
  }
  const cv::Mat img = features::render_tactile(reader.hand(), seq, t, o.view);
  features::write_png(o.output, img);
  if (o.output != "-")
    std::cerr << "show: " << seq.id << " sample " << t << " (" << reader.hand().sensors.size() << " sensors) -> "
              << o.output << "\n";
}

}  // namespace

void register_show(CLI::App& parent) {
  auto o = std::make_shared<ShowOptions>();
  auto* c = parent.add_subcommand("show", "Render the tactile images of one grasp sample as a PNG");
  c->footer(
      "Examples:\n"
      "  grasp-ml show grasps.h5 --sequence g17 -o tactile.png\n"
      "  grasp-ml show grasps.h5 --sequence g17 --time 0 --colormap jet --max 2000 -o first.png\n"
      "Sensors are placed by their hand-spec \"view\" positions (as on the hand), else side by side.");
  c->add_option("input", o->input, "grasps.h5 (- for stdin)")->required();
  c->add_option("-s,--sequence", o->sequence, "sequence id")->required();
  c->add_option("-t,--time", o->time, "sample index or 'last'")->capture_default_str();
  c->add_option("-o,--output", o->output, "output PNG (- for stdout)")->required();
  c->add_option("--px", o->view.taxel_px, "pixels per taxel")->check(CLI::Range(2, 200))->capture_default_str();
  c->add_option("--max", o->view.max_value, "top of the colour scale (default: the sensor's full scale)");
  c->add_option("--colormap", o->view.colormap, "viridis, jet, hot or gray")->capture_default_str();
  c->add_flag("!--no-grid", o->view.grid, "no lines between taxels");
  c->callback([o] { run_show(*o); });
}

}  // namespace graspml::app
