#pragma once
/// The verbs of grasp-ml. Each verb lives in commands/<verb>.cpp with its
/// Options struct, `register_<verb>` (declares options on a CLI11 subcommand
/// and sets its callback) and `run_<verb>(const Options&)` (calls lib/ and
/// prints). No algorithm lives in apps/.
#include <CLI/CLI.hpp>
#include <string>
#include <vector>

namespace graspml::app {

struct Verb {
  const char* name;
  const char* summary;
  void (*add)(CLI::App& parent);  ///< creates the subcommand `name` on parent
};

/// The table of verbs, defined in main.cpp.
const std::vector<Verb>& verbs();

// One line per verb, in the order of the data flow (ARCHITECTURE.md).
void register_ingest(CLI::App& parent);
void register_info(CLI::App& parent);
void register_record(CLI::App& parent);
void register_extract(CLI::App& parent);
void register_show(CLI::App& parent);
void register_gp(CLI::App& parent);
void register_plan(CLI::App& parent);
void register_train(CLI::App& parent);
void register_predict(CLI::App& parent);
void register_export(CLI::App& parent);
void register_eval(CLI::App& parent);
void register_drift(CLI::App& parent);
void register_stream(CLI::App& parent);
void register_action(CLI::App& parent);

}  // namespace graspml::app
