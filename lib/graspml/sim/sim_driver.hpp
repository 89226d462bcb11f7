#pragma once
/// Simulated hands on MuJoCo (headless) behind the hw::HandDriver interface:
/// `sim:pjg` (parallel jaw, 2 × 14×6 taxels) and `sim:3f` (three fingers,
/// 7 DOF, 3 × 13×6 distal taxels, optionally 3 × 14×6 proximal), with the
/// grasp protocol of thesis 4.5.2–4.5.3: approach with pose noise → preshape
/// → guarded close (to contact and the force limit) → hold → lift → rotate
/// ±90° about two axes → label unstable if the object moved relative to the
/// hand beyond a threshold. The sequence is recorded from before contact to
/// the end of closing at a fixed rate.
///
/// Deterministic: grasp i depends only on (seed, i) through util::Rng, and
/// every grasp starts from a reset mjData, so any thread count gives the same
/// data. Parameters come from configs/sim/<hand>.json (+ --set overrides).
#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "graspml/hw/hand_driver.hpp"
#include "graspml/sim/objects.hpp"

namespace graspml::sim {

struct SimOptions {
  std::string hand = "pjg";        ///< "pjg" or "3f" (the part after "sim:")
  std::string object = "cylinder"; ///< configs/sim/objects.json name
  double scale = 1.0;
  std::string strategy = "side";   ///< side, top, spherical, grid
  std::size_t n = 100;             ///< grasps (ignored by grid: its size decides)
  std::uint64_t seed = 0;
  std::string session;             ///< session name; "" = "s<seed>"
  std::optional<double> mass, friction, force;  ///< fix instead of sampling from `randomize`
  std::optional<double> drift;     ///< sensor.drift_per_1000 override
  std::vector<int> grid;           ///< grid size (nx, nz, ntheta); empty = config
  std::vector<std::string> sets;   ///< --set key=value on the hand's sim config
};

/// Everything that decides one grasp; sampled from (seed, index) or given.
struct TrialParams {
  double force = 5, mass = 0.3, friction = 0.8;
  std::array<double, 3> grasp_pos{};   ///< grasp centre G in the world (m)
  std::array<double, 9> grasp_rot{};   ///< rows of R_world_G (columns = G's axes)
  nlohmann::json info = nlohmann::json::object();  ///< strategy-specific description
};

/// Diagnostics of a simulated grasp beyond the recorded sequence.
struct TrialOutcome {
  hw::GraspResult result;
  double shift = 0;         ///< max object displacement relative to the hand after closing (m)
  double rotation_deg = 0;  ///< max relative rotation (deg)
  double quality = 0;       ///< in [0, 1]; stable iff > 0.5
  bool lifted = false;
  int contacts_sensed = 0;  ///< taxels loaded at the end of closing
  /// Taxel forces in N at the end of closing, per sensor, no noise or units.
  std::vector<std::vector<double>> force_image;
  double max_contacts = 0;  ///< peak d->ncon
};

class SimDriver : public hw::HandDriver {
 public:
  /// Validates everything up front (UsageError: unknown hand/object/strategy,
  /// impossible parameters) and compiles the MuJoCo model.
  explicit SimDriver(const SimOptions& opt);
  ~SimDriver() override;

  const data::HandSpec& hand() const override;
  std::string name() const override { return "sim:" + opt_.hand; }
  std::optional<std::size_t> grasp_count() const override;
  hw::GraspResult record_grasp(std::size_t index) override;
  std::unique_ptr<hw::HandDriver> clone() const override;

  /// The parameters of grasp `index` (pose noise, force, mass, friction).
  TrialParams sample(std::size_t index) const;
  /// Run one grasp with explicit parameters (tests, grids).
  TrialOutcome run(std::size_t index, const TrialParams& p);
  /// The grid strategy's grasp at any relative pose: the hand at (x, z) on the
  /// table plane (m, object frame) turned θ about the vertical, with the
  /// grid's nominal force, mass and friction. Equal to sample(i) at a grid
  /// point; between grid points it is what plan's sim world executes
  /// (thesis 5.3.2). UsageError unless the driver's strategy is "grid".
  TrialParams grid_params(double x, double z, double theta_deg) const;

  const nlohmann::json& config() const;
  const ObjectSpec& object() const;

 private:
  struct Impl;
  SimDriver(const SimDriver& other);
  SimOptions opt_;
  std::unique_ptr<Impl> impl_;
};

/// Hand kinds after "sim:".
std::vector<std::string> sim_hand_names();
std::vector<std::string> strategy_names();

}  // namespace graspml::sim
