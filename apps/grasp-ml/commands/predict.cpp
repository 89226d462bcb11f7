// grasp-ml predict: classify every sequence of a features.h5 or grasps.h5 with
// a model bundle; per-sequence label and P(stable) as CSV or JSON.
#include <cstdio>
#include <iostream>
#include <memory>

#include "commands/commands.hpp"
#include "graspml/learn/training.hpp"
#include "graspml/util/atomic_file.hpp"
#include "graspml/util/error.hpp"

namespace graspml::app {
namespace {

struct PredictCliOptions {
  learn::PredictOptions p;
  std::string output = "-";
  bool json = false;
};

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char ch : s) q += ch == '"' ? std::string("\"\"") : std::string(1, ch);
  return q + "\"";
}

void run_predict(const PredictCliOptions& o) {
  nlohmann::json summary;
  const auto rows = learn::run_prediction(o.p, &summary);
  std::string text;
  if (o.json) {
    nlohmann::json preds = nlohmann::json::array();
    for (const auto& r : rows)
      preds.push_back({{"sequence_id", r.sequence_id}, {"sequence", r.sequence}, {"time_index", r.time_index},
                       {"label", r.label}, {"probability", r.probability},
                       {"true_label", r.true_label < 0 ? nlohmann::json(nullptr) : nlohmann::json(r.true_label)}});
    summary["predictions"] = preds;
    text = summary.dump(2) + "\n";
  } else {
    text = "sequence_id,sequence,time_index,label,probability,true_label\n";
    char buf[160];
    for (const auto& r : rows) {
      std::snprintf(buf, sizeof buf, ",%lld,%d,%d,%.9g,%d\n", static_cast<long long>(r.sequence), r.time_index, r.label,
                    r.probability, r.true_label);
      text += csv_field(r.sequence_id) + buf;
    }
  }
  util::write_text_atomic(o.output, text);
}

}  // namespace

void register_predict(CLI::App& parent) {
  auto o = std::make_shared<PredictCliOptions>();
  auto* c = parent.add_subcommand("predict", "Classify grasps with a model bundle: label and P(stable) per sequence");
  c->footer(
      "Examples:\n"
      "  grasp-ml predict --model model.gmb features.h5              (CSV on stdout)\n"
      "  grasp-ml predict --model model.gmb grasps.h5 --json -o p.json (features extracted with the model's spec)\n"
      "  grasp-ml predict --model model.gmb features.h5 --all-samples\n"
      "Per sequence the final sample x_T is classified (the sample the label refers to, thesis 4.2).\n"
      "CSV columns: sequence_id,sequence,time_index,label,probability,true_label (label 1 = stable,\n"
      "probability = P(stable), true_label -1 = unlabelled).");
  c->add_option("input", o->p.input, "features.h5 or grasps.h5")->required();
  c->add_option("-m,--model", o->p.model, "model bundle (.gmb) from grasp-ml train")->required();
  c->add_option("-o,--output", o->output, "output file (default: stdout)");
  c->add_flag("--all-samples", o->p.all_samples, "one row per sample instead of per sequence");
  c->add_flag("--json", o->json, "JSON instead of CSV (with a summary and accuracy on labelled data)");
  c->add_option("--threads", o->p.threads, "worker threads for extraction (0 = all cores)")->check(CLI::NonNegativeNumber);
  c->callback([o] { run_predict(*o); });
}

}  // namespace graspml::app
