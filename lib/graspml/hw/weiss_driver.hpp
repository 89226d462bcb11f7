#pragma once
/// The real-hand driver "weiss:": a Weiss WSG gripper (TCP) whose fingers
/// carry Weiss tactile pads read through a DSACON32m controller (serial), as
/// the thesis's WRT-102 experiments (4.5.1). Spec string (docs/hardware.md):
///
///   weiss:wsg=HOST:PORT,dsa=/dev/ttyACM0[,KEY=VALUE...]
///
/// with KEY one of config (a JSON file instead of configs/hw/weiss.json),
/// hand, labels (tty | stdin), on_lost (reconnect | exit), pads (pad order,
/// e.g. right/left), calibration (raw | fullscale | linear), fps, rle (true/false),
/// home (true/false), object, n (grasps, default: until the operator quits), or a
/// dotted config key (protocol.hold_s=0.3).
///
/// Each grasp runs the thesis protocol: the operator places the object and
/// presses Enter; the gripper closes with the grasp command until it reports
/// contact, every tactile frame is recorded with the opening width (the joint
/// measurement of the WRT-102 spec) while closing and for `protocol.hold_s`
/// after contact; then the operator lifts the object and labels the grasp
/// stable / unstable / discard; the gripper opens again.
///
/// Faults: a corrupted frame is counted, reported and skipped (the grasp goes
/// on); a device that stops answering ends the grasp in progress as
/// discarded with a message naming the device, halts the fingers (fast stop),
/// and then reconnects (acknowledging the fast stop) or ends the session as
/// `faults.on_lost` says; grasps already recorded stay in the file. A wrong
/// port or address fails in the constructor, before anything is recorded.
#include <fstream>
#include <functional>
#include <iosfwd>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "graspml/hw/dsa_controller.hpp"
#include "graspml/hw/hand_driver.hpp"
#include "graspml/hw/tactile_pads.hpp"
#include "graspml/hw/wsg_gripper.hpp"

namespace graspml::hw {

struct WeissOptions {
  std::string spec;                ///< the part after "weiss:"
  std::vector<std::string> sets;   ///< --set overrides of the configuration
  std::string session;             ///< stored with every grasp; default "weiss"
  /// Operator input/output (tests script them); when null, `labels` decides:
  /// tty = /dev/tty, stdin = std::cin, prompts on the terminal or stderr.
  std::istream* operator_in = nullptr;
  std::ostream* operator_out = nullptr;
  std::function<void(const std::string&)> warn;  ///< default: stderr
};

/// configs/hw/weiss.json resolved and type-checked once (docs/hardware.md).
struct WeissSettings {
  std::string hand = "wrt102";
  int dsa_baud = 115200;
  double dsa_timeout_s = 1.0;
  int framerate_hz = 30;
  bool rle = false;
  std::vector<std::string> pad_order;
  PadCalibration calibration;
  double wsg_timeout_s = 1.0, wsg_connect_timeout_s = 2.0, wsg_motion_timeout_s = 10.0;
  bool home_on_start = true;
  double force_limit_n = 0, open_width_mm = 100, grasp_width_mm = 0, grasp_speed_mm_s = 40, release_speed_mm_s = 100;
  double hold_s = 0.5, max_close_s = 8.0;
  std::string object = "object", object_class, strategy = "side";
  std::string on_lost = "reconnect";
  int reconnect_attempts = 3;
  double reconnect_delay_s = 0.5;
  /// Throws DataError(where, ...) naming the key of a missing or mistyped value.
  static WeissSettings from_json(const nlohmann::json& j, const std::string& where);
};

/// The parsed spec string: required endpoints plus overrides.
struct WeissSpec {
  std::string wsg_host;
  int wsg_port = 0;
  std::string dsa_device;
  std::string config_path;  ///< empty = configs/hw/weiss.json
  std::string labels = "tty";
  std::optional<std::size_t> n;
  std::vector<std::string> sets;  ///< the other keys as config overrides
};
/// Throws UsageError for a missing wsg= / dsa=, an unknown key (with a
/// did-you-mean) or a malformed value.
WeissSpec parse_weiss_spec(const std::string& spec);

class WeissDriver : public HandDriver {
 public:
  explicit WeissDriver(WeissOptions opt);
  ~WeissDriver() override;
  const data::HandSpec& hand() const override { return pads_->hand(); }
  std::string name() const override { return "weiss:" + opt_.spec; }
  std::optional<std::size_t> grasp_count() const override { return spec_.n; }
  GraspResult record_grasp(std::size_t index) override;

  const nlohmann::json& config() const { return config_; }
  /// Counters of the session so far.
  nlohmann::json stats() const;

 private:
  struct Lost {
    bool wsg;
    std::string message;
  };
  template <class F>
  auto on_dsa(F&& f) -> decltype(f());
  template <class F>
  auto on_wsg(F&& f) -> decltype(f());
  GraspResult close_and_record(std::size_t index, const std::string& object, data::GraspSequence& g, std::string& why);
  GraspResult handle_lost(std::size_t index, const Lost& lost);
  std::optional<std::string> ask(const std::string& prompt);
  void say(const std::string& text);

  WeissOptions opt_;
  WeissSpec spec_;
  nlohmann::json config_;
  WeissSettings cfg_;
  std::unique_ptr<DsaController> dsa_;
  std::unique_ptr<WsgGripper> wsg_;
  std::unique_ptr<PadMap> pads_;
  std::unique_ptr<std::ifstream> tty_in_;
  std::unique_ptr<std::ofstream> tty_out_;
  std::istream* in_ = nullptr;
  std::ostream* out_ = nullptr;
  std::optional<Lost> pending_loss_;
  bool quit_ = false;
  std::size_t recorded_ = 0, discarded_ = 0, lost_ = 0;
};

}  // namespace graspml::hw
