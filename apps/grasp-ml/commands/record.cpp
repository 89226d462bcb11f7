// grasp-ml record: run a hand driver (simulated MuJoCo hand or JSON-Lines
// bridge) and append each finished grasp durably to grasps.h5.
#include <cstdlib>
#include <ctime>
#include <iostream>
#include <memory>

#include "commands/commands.hpp"
#include "graspml/hw/recorder.hpp"
#include "graspml/sim/sim_driver.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"
#include "graspml/version.hpp"
#if __has_include("graspml/hw/jsonl_driver.hpp")
#include "graspml/hw/jsonl_driver.hpp"
#define GRASPML_HAS_JSONL 1
#endif
#if __has_include("graspml/hw/weiss_driver.hpp")
#include "graspml/hw/weiss_driver.hpp"
#define GRASPML_HAS_WEISS 1
#endif

namespace graspml::app {
namespace {

struct RecordOptions {
  std::string hand = "sim:pjg";
  std::string object = "cylinder";
  std::string strategy = "side";
  std::size_t n = 100;
  std::uint64_t seed = 0;
  std::string output;
  double scale = 1.0;
  std::optional<double> mass, friction, force, drift;
  std::string grid;
  int threads = 0;
  std::string session;
  bool append = false;
  std::string created;
  std::vector<std::string> sets;
  bool skip_errors = false;
  bool json = false;
  bool quiet = false;
  // bridge
  std::string bridge_hand = "sim_pjg";
  bool bridge_stop_on_bad_line = false;
};

std::vector<int> parse_grid(const std::string& g) {
  std::vector<int> r;
  std::string cur;
  for (char c : g + "x") {
    if (c == 'x' || c == 'X' || c == ',') {
      try {
        std::size_t pos = 0;
        int v = std::stoi(cur, &pos);
        if (pos != cur.size()) throw std::invalid_argument(cur);
        r.push_back(v);
      } catch (const std::exception&) {
        throw UsageError("--grid '" + g + "': expected NX x NZ x NTHETA, e.g. 11x11x25");
      }
      cur.clear();
    } else {
      cur += c;
    }
  }
  if (r.size() != 3) throw UsageError("--grid '" + g + "': expected three sizes NX x NZ x NTHETA, e.g. 11x11x25");
  return r;
}

/// Creation time for provenance: --created, else $SOURCE_DATE_EPOCH (the
/// reproducible-builds convention), else now. Fixing it makes a recording
/// byte-identical between runs.
std::string creation_time(const std::string& created) {
  if (!created.empty()) return created;
  if (const char* e = std::getenv("SOURCE_DATE_EPOCH"); e && *e) {
    std::time_t t = static_cast<std::time_t>(std::strtoll(e, nullptr, 10));
    std::tm tm{};
    gmtime_r(&t, &tm);
    char buf[32];
    std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%SZ", &tm);
    return buf;
  }
  return data::iso8601_now();
}

void run_record(const RecordOptions& o) {
  std::unique_ptr<hw::HandDriver> driver;
  nlohmann::json config_used;
  std::string source;
  if (o.hand.rfind("sim:", 0) == 0) {
    sim::SimOptions so;
    so.hand = o.hand.substr(4);
    so.object = o.object;
    so.scale = o.scale;
    so.strategy = o.strategy;
    so.n = o.n;
    so.seed = o.seed;
    so.session = o.session;
    so.mass = o.mass;
    so.friction = o.friction;
    so.force = o.force;
    so.drift = o.drift;
    if (!o.grid.empty()) {
      if (o.strategy != "grid") throw UsageError("--grid is only used with --strategy grid");
      so.grid = parse_grid(o.grid);
    }
    so.sets = o.sets;
    auto sd = std::make_unique<sim::SimDriver>(so);
    config_used = sd->config();
    source = "record: " + o.hand + " object " + o.object + " scale " + std::to_string(o.scale) + " strategy " +
             o.strategy + " n " + std::to_string(*sd->grasp_count()) + " seed " + std::to_string(o.seed);
    driver = std::move(sd);
  } else if (o.hand.rfind("jsonl:", 0) == 0) {
#if GRASPML_HAS_JSONL
    hw::JsonlOptions jo;
    jo.endpoint = o.hand.substr(6);
    jo.hand = data::HandSpec::load(o.bridge_hand);
    jo.stop_on_bad_line = o.bridge_stop_on_bad_line;
    jo.session = o.session;
    driver = std::make_unique<hw::JsonlDriver>(jo);
    source = "record: " + o.hand + " hand " + o.bridge_hand;
#else
    throw UsageError("the JSON-Lines bridge is not built into this grasp-ml");
#endif
  } else if (o.hand.rfind("weiss:", 0) == 0) {
#if GRASPML_HAS_WEISS
    // Real WSG gripper + DSACON32m pads (docs/hardware.md); devices are opened
    // here, so a wrong port fails before recording starts.
    hw::WeissOptions wo;
    wo.spec = o.hand.substr(6);
    wo.sets = o.sets;
    wo.session = o.session;
    auto wd = std::make_unique<hw::WeissDriver>(wo);
    config_used = wd->config();
    source = "record: " + o.hand;
    driver = std::move(wd);
#else
    throw UsageError("the Weiss real-hand driver is not built into this grasp-ml");
#endif
  } else {
    std::vector<std::string> names = {"sim:pjg", "sim:3f", "jsonl:-", "jsonl:tcp://127.0.0.1:PORT", "weiss:"};
    std::string hint = util::did_you_mean(o.hand, names);
    throw UsageError("unknown hand '" + o.hand + "'" + (hint.empty() ? "" : " (did you mean '" + hint + "'?)") +
                     "; use sim:pjg, sim:3f, jsonl:-, jsonl:tcp://HOST:PORT or weiss:wsg=HOST:PORT,dsa=DEVICE");
  }
  hw::RecorderOptions ro;
  ro.output = o.output;
  ro.append = o.append;
  ro.threads = o.threads;
  ro.stop_on_error = !o.skip_errors;
  ro.progress = !o.quiet;
  ro.provenance.source = source;
  ro.provenance.tool_version = kToolVersion;
  ro.provenance.created = creation_time(o.created);
  if (!config_used.is_null()) ro.provenance.extra = {{"config", config_used}};
  hw::RecordSummary s = hw::record(*driver, ro);
  if (o.json) std::cout << s.to_json().dump(2) << "\n";
  else if (!o.quiet) std::cerr << "record: " << s.to_text();
  if (!s.errors.empty() && !o.skip_errors) throw DataError(o.output, s.errors.front());
  if (s.recorded == 0 && !s.interrupted) throw DataError(o.output, "no grasp was recorded; no file written");
}

}  // namespace

void register_record(CLI::App& parent) {
  auto o = std::make_shared<RecordOptions>();
  auto* c = parent.add_subcommand("record", "Record grasps from a simulated hand or a JSON-Lines bridge into grasps.h5");
  c->footer(
      "Examples:\n"
      "  grasp-ml record --hand sim:pjg --object cylinder --strategy side --n 1000 --seed 7 -o grasps.h5\n"
      "  grasp-ml record --hand sim:pjg --object box --strategy grid --grid 11x11x25 -o grid.h5\n"
      "  my_driver.py | grasp-ml record --hand jsonl:- --bridge-hand sim_pjg -o real.h5\n"
      "  grasp-ml record --hand weiss:wsg=192.168.1.20:1000,dsa=/dev/ttyACM0 -o wrt102.h5   (docs/hardware.md)\n"
      "Each finished grasp is committed to the file at once (a killed recorder loses only the grasp in progress).\n"
      "Set --created or SOURCE_DATE_EPOCH for byte-identical files from the same seed.");
  c->add_option("--hand", o->hand, "sim:pjg, sim:3f, jsonl:- (stdin), jsonl:tcp://HOST:PORT or weiss:wsg=HOST:PORT,dsa=DEVICE[,...]")->capture_default_str();
  c->add_option("--object", o->object, "object of configs/sim/objects.json (box, cylinder, sphere, bottle, sauce_bottle)")
      ->capture_default_str();
  c->add_option("--strategy", o->strategy, "side, top, spherical or grid")->capture_default_str();
  c->add_option("--n", o->n, "number of grasps (grid: the grid size decides)")->capture_default_str();
  c->add_option("--seed", o->seed, "random seed (grasp i depends only on seed and i)")->capture_default_str();
  c->add_option("-o,--output", o->output, "grasps.h5 to create (or to extend with --append)")->required();
  c->add_option("--scale", o->scale, "object scale (e.g. 0.75, 1, 1.25)")->capture_default_str();
  c->add_option("--mass", o->mass, "fix the object mass (kg) instead of sampling it");
  c->add_option("--friction", o->friction, "fix the friction coefficient instead of sampling it");
  c->add_option("--force", o->force, "fix the grasp force (N) instead of sampling it");
  c->add_option("--drift", o->drift, "sensor sensitivity change per 1000 grasps (e.g. -0.1: 10% weaker)");
  c->add_option("--grid", o->grid, "grid size NXxNZxNTHETA for --strategy grid (default from config: 11x11x25)");
  c->add_option("--threads", o->threads, "worker threads (0 = all cores)")->capture_default_str();
  c->add_option("--session", o->session, "session name stored with every grasp (default s<seed>)");
  c->add_flag("--append", o->append, "add to an existing file of the same hand");
  c->add_option("--created", o->created, "provenance creation time (default: $SOURCE_DATE_EPOCH or now)");
  c->add_option("--set", o->sets, "override a value of configs/sim/<hand>.json (weiss: configs/hw/weiss.json), e.g. --set protocol.rate_hz=50");
  c->add_flag("--skip-errors", o->skip_errors, "skip grasps that fail (e.g. contact buffer overflow) instead of stopping");
  c->add_option("--bridge-hand", o->bridge_hand, "hand spec the bridge's lines are validated against")
      ->capture_default_str();
  c->add_flag("--stop-on-bad-line", o->bridge_stop_on_bad_line,
              "bridge: a malformed line stops the recording (default: report it and skip it)");
  c->add_flag("--json", o->json, "print the summary as JSON on stdout");
  c->add_flag("-q,--quiet", o->quiet, "no progress and no summary");
  c->callback([o] { run_record(*o); });
}

}  // namespace graspml::app
