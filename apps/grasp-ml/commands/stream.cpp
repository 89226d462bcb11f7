// grasp-ml stream: per-sample grasp stability in real time (thesis 4.3).
#include <iostream>
#include <memory>

#include "commands/commands.hpp"
#include "graspml/temporal/stream.hpp"

namespace graspml::app {
namespace {

struct StreamCmdOptions {
  temporal::StreamOptions s;
  bool quiet = false;
};

void run_stream(const StreamCmdOptions& o) {
  const temporal::StreamSummary sum = temporal::run_stream(o.s);
  if (o.s.stats || (!o.quiet && sum.errors > 0)) std::cerr << "grasp-ml stream: " << sum.to_text() << "\n";
}

}  // namespace

void register_stream(CLI::App& parent) {
  auto o = std::make_shared<StreamCmdOptions>();
  auto* c = parent.add_subcommand("stream", "Classify grasp samples in real time with filters and early decisions (thesis 4.3)");
  c->footer(
      "Examples:\n"
      "  my_driver | grasp-ml stream --model model.gmb > decisions.jsonl\n"
      "  grasp-ml stream --model model.gmb --listen 127.0.0.1:5000      (one TCP connection; replies on it)\n"
      "  grasp-ml stream --model model.gmb --replay grasps.h5 --filter mean --stats\n"
      "Input lines: {\"event\":\"grasp_begin\",\"sequence\":\"g1\"}, samples as in grasp-ml ingest's JSON Lines,\n"
      "{\"event\":\"grasp_end\"}. One JSON line out per sample (probability, filtered value, decision,\n"
      "latency). Bad lines are reported on stderr with their line number and skipped.\n"
      "Defaults: configs/temporal.json (filters, stream buffering). docs/stream.md is the protocol.");
  c->add_option("-m,--model", o->s.model, "model bundle (.gmb), e.g. from grasp-ml eval --continuous --save-model")->required();
  c->add_option("-i,--input", o->s.input, "JSON Lines file (default - = stdin)");
  c->add_option("--listen", o->s.listen, "serve one TCP connection on 127.0.0.1:PORT (0 = any free port)");
  c->add_option("--reply", o->s.reply, "with --listen: write results to 'socket' (default) or 'stdout'");
  c->add_option("--replay", o->s.replay, "run the sequences of a recorded grasps.h5 through the stream");
  c->add_option("--rate", o->s.rate, "replay pacing in samples per second (0 = as fast as possible)");
  c->add_option("--filter", o->s.filter, "none, mean or exponential (default: stream.filter of configs/temporal.json)");
  c->add_option("--set", o->s.sets, "override a configs/temporal.json value, e.g. filters.exponential.alpha=0.1");
  c->add_flag("--stats", o->s.stats, "print counts and latency percentiles on stderr at the end");
  c->add_flag("-q,--quiet", o->quiet, "no summary on stderr after bad lines");
  c->callback([o] { run_stream(*o); });
}

}  // namespace graspml::app
