// grasp-ml ingest: CSV / JSON Lines / ROS bag recordings -> grasps.h5.
#include <filesystem>
#include <iostream>
#include <memory>

#include "commands/commands.hpp"
#include "graspml/data/grasp_store.hpp"
#include "graspml/data/ingest.hpp"
#include "graspml/util/error.hpp"

namespace graspml::app {
namespace {

struct IngestOptions {
  std::vector<std::string> inputs;
  std::string output;
  std::string mapping;
  std::string hand;
  std::string session;
  std::string format;
  int deflate = 1;
  bool quiet = false;
  bool append = false;
  bool verbose = false;
};

void run_ingest(const IngestOptions& o) {
  data::IngestMapping mapping;
  if (!o.mapping.empty()) mapping = data::IngestMapping::load(o.mapping);
  if (!o.format.empty()) mapping.format = data::parse_input_format(o.format, "--format");
  data::HandSpec hand;
  if (!o.hand.empty()) hand = data::HandSpec::load(o.hand);
  else if (mapping.hand) hand = *mapping.hand;
  else throw UsageError("no hand spec: give --hand NAME (configs/hands) or \"hand\" in the mapping");
  if (!o.hand.empty() && mapping.hand) {
    std::string diff;
    if (!mapping.hand->compatible_with(hand, &diff))
      throw UsageError("--hand '" + o.hand + "' differs from the mapping's hand (" + diff + ")");
  }
  std::string source = "ingest:";
  for (const auto& in : o.inputs) source += " " + in;
  data::WriteOptions wopt;
  wopt.deflate_level = o.deflate;
  // A new file is written whole and renamed into place; --append adds each
  // sequence to an existing file durably, one at a time.
  std::unique_ptr<data::GraspFileWriter> writer;
  std::unique_ptr<data::GraspFileAppender> appender;
  if (o.append) appender = std::make_unique<data::GraspFileAppender>(o.output, hand, data::Provenance::now(source), wopt);
  else writer = std::make_unique<data::GraspFileWriter>(o.output, hand, data::Provenance::now(source), wopt);
  std::map<std::string, std::string> first_file;  // id -> input that had it
  std::size_t total = 0;
  for (const auto& in : o.inputs) {
    // One recording session per input file unless the data say otherwise.
    std::string session = o.session.empty() ? std::filesystem::path(in).stem().string() : o.session;
    std::size_t n = 0;
    data::ingest_file(in, hand, mapping, session, [&](data::GraspSequence&& g) {
      auto [it, fresh] = first_file.emplace(g.id, in);
      if (!fresh)
        throw DataError(in, "sequence id '" + g.id + "' is also in " + it->second + "; ids must be unique across inputs");
      if (appender) {
        appender->append(g);
        if (o.verbose) std::cerr << "ingest: appended " << g.id << std::endl;
      } else {
        writer->append(g);
      }
      ++n;
    });
    if (!o.quiet) std::cerr << "ingest: " << in << ": " << n << " sequences\n";
    total += n;
  }
  if (total == 0 && !appender) throw DataError(o.inputs.front(), "no sequences found in the input");
  if (writer) writer->commit();
  if (appender) appender->close();
  if (!o.quiet && o.output != "-")
    std::cerr << "ingest: wrote " << total << " sequences to " << o.output << "\n";
}

}  // namespace

void register_ingest(CLI::App& parent) {
  auto o = std::make_shared<IngestOptions>();
  auto* c = parent.add_subcommand("ingest", "Convert CSV / JSON Lines / ROS bag recordings into grasps.h5");
  c->footer(
      "Examples:\n"
      "  grasp-ml ingest samples.csv --mapping configs/ingest/long_csv.json -o grasps.h5\n"
      "  grasp-ml ingest a.jsonl b.jsonl --hand wrt102 -o grasps.h5\n"
      "  grasp-ml ingest session1.bag --mapping configs/ingest/rosbag_sdh.json -o grasps.h5\n"
      "Formats: csv-long (one row per sample), csv-wide (one row per grasp), jsonl (one sample or one\n"
      "sequence per line), rosbag (ROS 1 bag, found by its magic; topics in the mapping's \"rosbag\"\n"
      "section); see docs/data-format.md and docs/rosbag.md.");
  c->add_option("inputs", o->inputs, "input files (- for stdin)")->required();
  c->add_option("-o,--output", o->output, "output grasps.h5 (- for stdout)")->required();
  c->add_option("-m,--mapping", o->mapping, "JSON column mapping (configs/ingest/*.json)");
  c->add_option("--hand", o->hand, "hand spec name in configs/hands or a path to one");
  c->add_option("--format", o->format, "input format: csv-long, csv-wide, jsonl or rosbag (default: the mapping's, "
                                       "else a bag's magic or the file extension)")
      ->check(CLI::IsMember({"csv-long", "csv", "csv-wide", "jsonl", "rosbag"}));
  c->add_option("--session", o->session, "session id for all inputs (default: each input's file name)");
  c->add_option("--deflate", o->deflate, "compression level 0-9")->check(CLI::Range(0, 9))->capture_default_str();
  c->add_flag("-q,--quiet", o->quiet, "no summary on stderr");
  c->add_flag("--append", o->append, "append to an existing grasps.h5 (created if missing), durably per sequence");
  c->add_flag("-v,--verbose", o->verbose, "with --append: report each sequence once it is on disk");
  c->callback([o] { run_ingest(*o); });
}

}  // namespace graspml::app
