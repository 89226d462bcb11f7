// grasp-ml export: a model bundle in libsvm's own format (model + svm-scale
// restore file) or as readable JSON.
#include <iostream>
#include <memory>

#include "commands/commands.hpp"
#include "graspml/learn/model_bundle.hpp"
#include "graspml/util/atomic_file.hpp"
#include "graspml/util/error.hpp"

namespace graspml::app {
namespace {

struct ExportOptions {
  std::string format;
  std::string model;
  std::string output;
  std::string scale;
};

void run_export(const ExportOptions& o) {
  const learn::ModelBundle b = learn::load_model_bundle(o.model);
  if (o.format == "json") {
    util::write_text_atomic(o.output.empty() ? "-" : o.output, learn::export_json(b).dump(2) + "\n");
    return;
  }
  if (o.output.empty() || o.output == "-") throw UsageError("--format libsvm needs -o FILE (model; scaling goes to FILE.scale)");
  const std::string scale = o.scale.empty() ? o.output + ".scale" : o.scale;
  learn::export_libsvm(b, o.output, scale);
  std::cerr << "export: libsvm model -> " << o.output << ", scaling -> " << scale << "\n"
            << "  svm-scale -r " << scale << " data.libsvm > data.scaled && svm-predict -b 1 data.scaled " << o.output
            << " out.txt\n";
}

}  // namespace

void register_export(CLI::App& parent) {
  auto o = std::make_shared<ExportOptions>();
  auto* c = parent.add_subcommand("export", "Export a model bundle for libsvm's svm-predict or as JSON");
  c->footer(
      "Examples:\n"
      "  grasp-ml export --format libsvm model.gmb -o model.libsvm   (+ model.libsvm.scale)\n"
      "  svm-scale -r model.libsvm.scale data.libsvm > scaled && svm-predict -b 1 scaled model.libsvm out\n"
      "  grasp-ml export --format json model.gmb -o model.json\n"
      "data.libsvm holds the features.h5 columns in the bundle's order (1-based indices).");
  c->add_option("model", o->model, "model bundle (.gmb)")->required();
  c->add_option("--format", o->format, "libsvm or json")->required()->check(CLI::IsMember({"libsvm", "json"}));
  c->add_option("-o,--output", o->output, "output file (json: default stdout)");
  c->add_option("--scale", o->scale, "libsvm: svm-scale restore file (default: OUTPUT.scale)");
  c->callback([o] { run_export(*o); });
}

}  // namespace graspml::app
