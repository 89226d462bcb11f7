// grasp-ml info: describe any file the toolkit writes.
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <memory>

#include "commands/commands.hpp"
#include "graspml/data/describe.hpp"
#include "graspml/data/grasp_store.hpp"
#include "graspml/util/atomic_file.hpp"
#include "graspml/util/error.hpp"
#include "info_kinds.hpp"

namespace graspml::app {
namespace {

struct InfoOptions {
  std::vector<std::string> files;
  bool json = false;
};

void run_info(const InfoOptions& o) {
  nlohmann::json all = nlohmann::json::array();
  for (const auto& f : o.files) {
    std::string path = f;
    std::unique_ptr<util::AtomicOutput> stdin_copy;
    if (f == "-") {  // read stdin once into a temporary file so each probe can open it
      stdin_copy = std::make_unique<util::AtomicOutput>(
          (std::filesystem::temp_directory_path() / "grasp-ml-info-stdin").string());
      std::ofstream out(stdin_copy->temp_path(), std::ios::binary);
      out << std::cin.rdbuf();
      path = stdin_copy->temp_path();
    }
    nlohmann::json d = describe_any_file(path);
    if (f == "-") d["file"] = "-";
    if (o.json) all.push_back(d);
    else std::cout << format_any_description(d) << (o.files.size() > 1 ? "\n" : "");
  }
  if (o.json) std::cout << (all.size() == 1 ? all[0] : all).dump(2) << "\n";
}

}  // namespace

void register_info(CLI::App& parent) {
  auto o = std::make_shared<InfoOptions>();
  auto* c = parent.add_subcommand("info", "Describe grasp-ml files (grasps.h5, features.h5, model bundles, object models)");
  c->footer("Example:\n  grasp-ml info grasps.h5\n  grasp-ml info grasps.h5 --json | jq .labels");
  c->add_option("files", o->files, "files to describe (- for stdin)")->required();
  c->add_flag("--json", o->json, "machine-readable output");
  c->callback([o] { run_info(*o); });
}

}  // namespace graspml::app
