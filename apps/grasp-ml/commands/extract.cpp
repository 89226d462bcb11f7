// grasp-ml extract: grasps.h5 -> features.h5 (thesis 4.4, Table 4.1).
#include <filesystem>
#include <iostream>
#include <memory>

#include "graspml/util/strings.hpp"
#include "commands/commands.hpp"
#include "graspml/features/extract_file.hpp"
#include "graspml/features/per_feature_rate.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"

namespace graspml::app {
namespace {

struct ExtractOptions {
  std::string input;
  std::string output;
  std::string features;
  std::string samples;
  std::string sensors;
  std::string spec;
  std::vector<std::string> sets;
  bool no_joints = false;
  int threads = 0;
  std::string rate_csv;
  std::string rate_png;
  std::uint64_t seed = 0;
  bool json = false;
  bool print_spec = false;
  bool quiet = false;
};

std::vector<std::string> split_list(const std::string& s) { return graspml::util::split_list(s); }

void require_folder(const std::string& path, const char* what) {
  if (path.empty() || path == "-") return;
  const auto dir = std::filesystem::path(path).parent_path();
  if (!dir.empty() && !std::filesystem::is_directory(dir))
    throw IoError(path + ": cannot write " + what + ": folder '" + dir.string() + "' does not exist");
}

void run_extract(const ExtractOptions& o) {
  if (o.output.empty() && o.rate_csv.empty() && !o.print_spec)
    throw UsageError("give -o/--output and/or --per-feature-rate CSV");
  // Effective spec: configs/features.json <- --spec file <- --set <- flags.
  nlohmann::json cfg = features::ExtractSpec::default_json();
  if (!o.spec.empty()) cfg.merge_patch(features::load_spec(o.spec));
  util::apply_overrides(cfg, o.sets);
  if (!o.features.empty()) cfg["representations"] = split_list(o.features);
  if (o.no_joints) cfg["joints"] = false;
  if (!o.samples.empty()) cfg["samples"] = o.samples;
  if (!o.sensors.empty()) cfg["sensors"] = split_list(o.sensors);
  const features::ExtractSpec spec = features::ExtractSpec::from_json(cfg);
  if (o.print_spec) {
    std::cout << spec.to_json().dump(2) << "\n";
    return;
  }
  features::PerFeatureRateOptions ropt;
  if (cfg.contains("per_feature_rate")) {
    ropt.k = cfg["per_feature_rate"].value("k", 3);
    ropt.folds = cfg["per_feature_rate"].value("folds", 10);
  }
  ropt.seed = o.seed;
  ropt.threads = o.threads;
  if (!o.rate_csv.empty() && (ropt.k < 1 || ropt.folds < 2))
    throw UsageError("per_feature_rate.k must be >= 1 and per_feature_rate.folds >= 2");
  require_folder(o.output, "features");
  require_folder(o.rate_csv, "the per-feature rates");
  std::string png = o.rate_png;
  if (!o.rate_csv.empty() && png.empty() && o.rate_csv != "-")
    png = std::filesystem::path(o.rate_csv).replace_extension(".png").string();
  require_folder(png, "the plot");

  features::ExtractFileOptions eopt;
  eopt.threads = o.threads;
  const features::FeatureTable table = features::extract_file(o.input, spec, eopt);

  std::vector<features::FeatureRate> rates;
  if (!o.rate_csv.empty()) rates = features::per_feature_rate(table, ropt);
  if (!o.output.empty()) features::write_feature_table(o.output, table);
  if (!o.rate_csv.empty()) {
    features::write_rate_csv(o.rate_csv, rates);
    if (!png.empty())
      features::write_rate_plot(png, rates,
                                "per-feature classification rate (" + std::to_string(ropt.k) + "-NN, " +
                                    std::to_string(ropt.folds) + "-fold CV), " + std::to_string(table.rows()) + " samples");
  }
  if (o.json && o.output != "-") {
    nlohmann::json j = {{"output", o.output}, {"samples", table.rows()}, {"features", table.cols()},
                        {"spec", table.spec}};
    if (!rates.empty()) {
      std::size_t best = 0;
      for (std::size_t i = 1; i < rates.size(); ++i)
        if (rates[i].rate() > rates[best].rate()) best = i;
      j["per_feature_rate"] = {{"csv", o.rate_csv}, {"png", png}, {"best_feature", rates[best].name},
                               {"best_rate", rates[best].rate()}};
    }
    std::cout << j.dump(2) << "\n";
  } else if (!o.quiet) {
    std::cerr << "extract: " << table.rows() << " samples x " << table.cols() << " features";
    if (!o.output.empty() && o.output != "-") std::cerr << " -> " << o.output;
    if (!o.rate_csv.empty()) std::cerr << "; per-feature rates -> " << o.rate_csv << (png.empty() ? "" : " and " + png);
    std::cerr << "\n";
  }
}

}  // namespace

void register_extract(CLI::App& parent) {
  auto o = std::make_shared<ExtractOptions>();
  auto* c = parent.add_subcommand("extract", "Extract feature vectors (thesis 4.4) from grasps.h5 into features.h5");
  c->footer(
      "Examples:\n"
      "  grasp-ml extract grasps.h5 --features moments,hist -o features.h5\n"
      "  grasp-ml extract grasps.h5 --features raw --samples first_last --no-joints -o f.h5\n"
      "  grasp-ml extract grasps.h5 --features lbp --sensors f1_distal,thumb_distal,f3_distal -o f.h5\n"
      "  grasp-ml extract new.h5 --spec old_features.h5 -o new_features.h5   (same features as an old file)\n"
      "  grasp-ml extract grasps.h5 --features moments --per-feature-rate rates.csv   (+ rates.png)\n"
      "Representations: raw, pca (raw taxels; the PCA is fitted per fold by train/eval), moments,\n"
      "histogram (hist), partition (part), lbp, rowcol (rc). Defaults: configs/features.json;\n"
      "docs/features.md describes every column.");
  c->add_option("input", o->input, "grasps.h5 (- for stdin)")->required();
  c->add_option("-o,--output", o->output, "output features.h5 (- for stdout)");
  c->add_option("-f,--features", o->features, "comma-separated representations, in column order");
  c->add_flag("--no-joints", o->no_joints, "do not append the joint angles");
  c->add_option("--samples", o->samples, "last (default), first_last, all or every:K");
  c->add_option("--sensors", o->sensors, "comma-separated sensor names (default: all sensors of the hand)");
  c->add_option("--spec", o->spec, "start from the spec of a features.h5 or a JSON file");
  c->add_option("--set", o->sets, "override a configs/features.json value, e.g. histogram.bins=20");
  c->add_option("--threads", o->threads, "worker threads (0 = all cores)")->check(CLI::NonNegativeNumber);
  c->add_option("--per-feature-rate", o->rate_csv, "write the 3-NN 10-fold rate of each feature alone as CSV");
  c->add_option("--plot", o->rate_png, "PNG for the per-feature rates (default: the CSV path with .png)");
  c->add_option("--seed", o->seed, "seed of the cross-validation folds")->capture_default_str();
  c->add_flag("--json", o->json, "print a JSON summary on stdout");
  c->add_flag("--print-spec", o->print_spec, "print the effective extraction spec and exit");
  c->add_flag("-q,--quiet", o->quiet, "no summary on stderr");
  c->callback([o] { run_extract(*o); });
}

}  // namespace graspml::app
