// grasp-ml drift: sensor drift between two recording sessions (issue #14).
#include <iostream>
#include <memory>

#include "commands/commands.hpp"
#include "graspml/drift/drift.hpp"
#include "graspml/util/strings.hpp"

namespace graspml::app {
namespace {

struct DriftCliOptions {
  drift::DriftOptions o;
  std::string sessions;
  bool json = false, quiet = false;
};

void run_drift_cli(DriftCliOptions& c) {
  if (!c.sessions.empty()) c.o.sessions = util::split_list(c.sessions);
  std::vector<std::string> written;
  const drift::DriftReport r = drift::run_drift(c.o, &written);
  if (c.json) std::cout << r.to_json().dump(2) << "\n";
  else if (!c.quiet) std::cout << r.markdown();
  if (!c.quiet && !written.empty()) std::cerr << "drift: wrote " << written.size() << " files to " << c.o.output << "\n";
}

}  // namespace

void register_drift(CLI::App& parent) {
  auto c = std::make_shared<DriftCliOptions>();
  auto* cmd = parent.add_subcommand("drift", "Measure tactile sensor drift between two recording sessions");
  cmd->footer(
      "Examples:\n"
      "  grasp-ml drift day1.h5 day2.h5 -o drift/\n"
      "  grasp-ml drift all.h5 --sessions s1,s2 --json\n"
      "Per taxel: shift of (a) the pre-contact baseline and (b) the in-contact readings (one value per\n"
      "sequence), Kolmogorov-Smirnov with Benjamini-Hochberg q, standardised mean difference; per sensor a\n"
      "gain/offset estimate; an overall drift score. -o writes drift.json, drift.md, heatmap_<sensor>.png.\n"
      "Defaults: configs/drift.json (contact detection). docs/drift.md explains the statistics.");
  cmd->add_option("inputs", c->o.inputs, "grasps.h5: A.h5 B.h5, or one file with --sessions")->required();
  cmd->add_option("--sessions", c->sessions, "two sessions to compare, S1,S2 (within the file(s))");
  cmd->add_option("-o,--output", c->o.output, "output folder (drift.json, drift.md, heat maps)");
  cmd->add_option("--set", c->o.sets, "override configs/drift.json, e.g. contact.threshold=0.05");
  cmd->add_flag("--json", c->json, "print the JSON report on stdout");
  cmd->add_flag("-q,--quiet", c->quiet, "print nothing on success");
  cmd->callback([c] { run_drift_cli(*c); });
}

}  // namespace graspml::app
