// grasp-ml: the one executable. Builds the CLI from the table of verbs and is
// the only place that turns errors into messages and exit codes
// (0 ok, 1 data or runtime error, 2 usage error).
#include <clocale>
#include <cstdio>
#include <iostream>

#include "commands/commands.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"
#include "graspml/version.hpp"

namespace graspml::app {

const std::vector<Verb>& verbs() {
  static const std::vector<Verb> table = {
      {"ingest", "convert CSV / JSON Lines recordings into grasps.h5", register_ingest},
      {"info", "describe a grasp-ml file (grasps, features, model, object model)", register_info},
#if GRASPML_HAS_SIM
      {"record", "record grasps from a simulated hand (MuJoCo) or a JSON-Lines bridge into grasps.h5", register_record},
#endif
#if GRASPML_HAS_FEATURES
      {"extract", "extract feature vectors (thesis 4.4) from grasps.h5 into features.h5", register_extract},
      {"show", "render the tactile images of one grasp sample as a PNG", register_show},
#endif
#if GRASPML_HAS_LEARN
      {"train", "train a grasp-stability classifier (SVM, AdaBoost, k-NN, GMM) into a model bundle", register_train},
      {"predict", "classify grasps with a model bundle: label and P(stable) per sequence", register_predict},
      {"export", "export a model bundle for libsvm's svm-predict or as JSON", register_export},
#endif
#if GRASPML_HAS_EVAL
      {"eval", "cross-validate features x classifiers: thesis result matrices, knowledge experiments, shards", register_eval},
#endif
#if GRASPML_HAS_DRIFT
      {"drift", "measure tactile sensor drift between recording sessions: per-taxel shift, gain/offset, heat maps", register_drift},
#endif
#if GRASPML_HAS_GP
      {"gp", "Gaussian-process object models from pose grids: fit, predict, eval (exact vs FITC), synth", register_gp},
#endif
#if GRASPML_HAS_PLAN
      {"plan", "plan grasps under pose uncertainty: pose posterior, Algorithm 5.1, Table 5.1 bench", register_plan},
#endif
#if GRASPML_HAS_TEMPORAL
      {"stream", "classify grasp samples in real time (JSON Lines on stdin or loopback TCP) with filters and early decisions", register_stream},
#endif
#if GRASPML_HAS_ACTION
      {"action", "embodiment-independent grasp actions: validate, translate and run an abstract state machine (thesis ch. 3)", register_action},
#endif
  };
  return table;
}

}  // namespace graspml::app

int main(int argc, char** argv) {
  // Numbers in every file are written and parsed in the C locale.
  std::setlocale(LC_ALL, "C");
  using namespace graspml;
  CLI::App app{"grasp-ml: learning grasp stability from tactile and joint data (Laaksonen 2012)", "grasp-ml"};
  app.set_version_flag("--version", std::string("grasp-ml ") + kToolVersion);
  app.require_subcommand(1);
  app.fallthrough(false);
  for (const auto& v : app::verbs()) v.add(app);

  std::string verb = "";
  try {
    try {
      app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
      return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
      return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
      return app.exit(e);
    } catch (const CLI::ParseError& e) {
      for (auto* sub : app.get_subcommands()) verb = sub->get_name();
      std::string msg = e.what();
      if (argc > 1 && std::string(argv[1]).rfind("-", 0) != 0 && verb.empty()) {
        std::vector<std::string> names;
        for (const auto& v : app::verbs()) names.push_back(v.name);
        bool known = false;
        for (auto& n : names) known |= (n == argv[1]);
        if (!known) {
          std::string hint = util::did_you_mean(argv[1], names);
          msg = std::string("unknown command '") + argv[1] + "'" +
                (hint.empty() ? "" : " (did you mean '" + hint + "'?)") + "; see grasp-ml --help";
        }
      }
      std::cerr << "grasp-ml" << (verb.empty() ? "" : " " + verb) << ": error: " << msg << "\n";
      return kExitUsage;
    }
  } catch (const Error& e) {
    for (auto* sub : app.get_subcommands()) verb = sub->get_name();
    std::cerr << "grasp-ml" << (verb.empty() ? "" : " " + verb) << ": error: " << e.what() << "\n";
    return e.exit_code();
  } catch (const std::bad_alloc&) {
    std::cerr << "grasp-ml: error: out of memory\n";
    return kExitData;
  } catch (const std::exception& e) {
    for (auto* sub : app.get_subcommands()) verb = sub->get_name();
    std::cerr << "grasp-ml" << (verb.empty() ? "" : " " + verb) << ": error: " << e.what() << "\n";
    return kExitData;
  }
  return kExitOk;
}
