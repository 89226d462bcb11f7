// Pad order and calibration (tactile_pads.hpp), the WSG fast-stop recovery
// state machine (wsg_gripper.hpp) and the weiss: spec string (weiss_driver.hpp).
#include <gtest/gtest.h>

#include "graspml/hw/tactile_pads.hpp"
#include "graspml/hw/weiss_driver.hpp"
#include "graspml/hw/wsg_gripper.hpp"
#include "graspml/util/config.hpp"
#include "graspml/util/error.hpp"

using namespace graspml;
using namespace graspml::hw;

namespace {

data::HandSpec two_pads(int rows = 3, int cols = 2) {
  data::HandSpec h;
  h.name = "t";
  for (const char* name : {"left", "right"}) {
    data::TactileSensorSpec s;
    s.name = name;
    s.rows = rows;
    s.cols = cols;
    s.full_scale = 4095;
    s.unit = "raw12";
    h.sensors.push_back(s);
  }
  data::JointSpec j;
  j.name = "opening";
  j.unit = "mm";
  j.upper = 110;
  h.joints.push_back(j);
  return h;
}

std::vector<dsa::MatrixInfo> matrices(int n, int cx = 2, int cy = 3, float fullscale = 250) {
  std::vector<dsa::MatrixInfo> m(n);
  for (auto& x : m) {
    x.cells_x = static_cast<std::uint16_t>(cx);
    x.cells_y = static_cast<std::uint16_t>(cy);
    x.fullscale = fullscale;
  }
  return m;
}

dsa::Frame counting(std::size_t n) {
  dsa::Frame f;
  for (std::size_t i = 0; i < n; ++i) f.texels.push_back(static_cast<std::uint16_t>(i));
  return f;
}

}  // namespace

TEST(PadMap, ReordersMatricesOntoNamedSensors) {
  PadCalibration raw;
  std::vector<std::vector<float>> out;
  PadMap straight(two_pads(), matrices(2), {"left", "right"}, raw, "t");
  straight.apply(counting(12), out);
  EXPECT_EQ(out[0], (std::vector<float>{0, 1, 2, 3, 4, 5}));
  EXPECT_EQ(out[1], (std::vector<float>{6, 7, 8, 9, 10, 11}));
  PadMap swapped(two_pads(), matrices(2), {"right", "left"}, raw, "t");
  swapped.apply(counting(12), out);
  EXPECT_EQ(out[0], (std::vector<float>{6, 7, 8, 9, 10, 11}));
  EXPECT_EQ(out[1], (std::vector<float>{0, 1, 2, 3, 4, 5}));
  // An SDH-like controller with extra matrices: ignore the first, skip its cells.
  PadMap skip(two_pads(), matrices(3), {"", "right", "left"}, raw, "t");
  EXPECT_EQ(skip.cells(), 18u);
  skip.apply(counting(18), out);
  EXPECT_EQ(out[0][0], 12);
  EXPECT_EQ(out[1][0], 6);
  EXPECT_EQ(skip.hand().sensors[0].unit, "raw12");
}

TEST(PadMap, RejectsOrdersThatDoNotFit) {
  PadCalibration raw;
  EXPECT_THROW(PadMap(two_pads(), matrices(3), {"left", "right"}, raw, "t"), DataError);
  EXPECT_THROW(PadMap(two_pads(), matrices(2), {"left", "thumb"}, raw, "t"), DataError);
  EXPECT_THROW(PadMap(two_pads(), matrices(2), {"left", "left"}, raw, "t"), DataError);
  EXPECT_THROW(PadMap(two_pads(), matrices(2), {"left", ""}, raw, "t"), DataError);
  // cells_y are the rows: a 3x2 sensor does not take a matrix of 3 columns x 2 rows.
  try {
    PadMap(two_pads(), matrices(2, 3, 2), {"left", "right"}, raw, "cfg.json");
    FAIL();
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("2x3 cells (rows x cols) but sensor 'left' is 3x2"), std::string::npos) << e.what();
  }
  PadCalibration bad;
  bad.mode = "volts";
  EXPECT_THROW(PadMap(two_pads(), matrices(2), {"left", "right"}, bad, "t"), DataError);
  PadCalibration fs;
  fs.mode = "fullscale";
  EXPECT_THROW(PadMap(two_pads(), matrices(2, 2, 3, 0), {"left", "right"}, fs, "t"), DataError);
}

TEST(PadMap, Calibration) {
  std::vector<std::vector<float>> out;
  dsa::Frame f;
  f.texels.assign(12, 0);
  f.texels[0] = 4095;
  f.texels[1] = 2048;
  f.texels[6] = 592;
  PadCalibration fs;
  fs.mode = "fullscale";
  fs.unit = "kPa";
  PadMap a(two_pads(), matrices(2, 2, 3, 250), {"left", "right"}, fs, "t");
  a.apply(f, out);
  EXPECT_FLOAT_EQ(out[0][0], 250.f);                      // saturation = the matrix full scale
  EXPECT_NEAR(out[0][1], 2048.0 / 4095.0 * 250.0, 1e-3);  // linear in between
  EXPECT_EQ(a.hand().sensors[0].unit, "kPa");
  EXPECT_DOUBLE_EQ(a.hand().sensors[0].full_scale, 250);
  PadCalibration lin;
  lin.mode = "linear";
  PadMap b(two_pads(), matrices(2), {"left", "right"}, lin, "t");
  b.apply(f, out);
  // SDH library VoltageToPressure: 592.1 counts = 0.000473 N/mm² = 0.473 kPa.
  EXPECT_NEAR(out[1][0], 592.0 * 0.000473 / 592.1 * 1000.0, 1e-5);
  EXPECT_EQ(b.hand().sensors[1].unit, "kPa");
  EXPECT_THROW(b.apply(counting(11), out), DataError);
}

TEST(PadOrder, Parse) {
  EXPECT_EQ(parse_pad_order("right/left"), (std::vector<std::string>{"right", "left"}));
  EXPECT_EQ(parse_pad_order("-,a, b"), (std::vector<std::string>{"", "a", "b"}));
}

TEST(WsgRecovery, FastStopAfterTimeoutIsAcknowledgedBeforeTheNextMotion) {
  WsgRecovery r;
  EXPECT_FALSE(r.needs_ack());
  EXPECT_FALSE(r.on_motion_reply(kE_CMD_PENDING));
  r.on_lost("no answer to grasp within 1 s");
  EXPECT_EQ(r.state(), WsgRecovery::State::FastStopSent);
  EXPECT_TRUE(r.needs_ack());
  r.on_fast_stop_reply(kE_SUCCESS);
  EXPECT_EQ(r.state(), WsgRecovery::State::FastStopped);
  r.on_reconnect();
  EXPECT_TRUE(r.needs_ack());  // a reconnect does not clear a fast stop
  r.on_ack_reply(kE_SUCCESS);
  EXPECT_EQ(r.state(), WsgRecovery::State::Ready);
  EXPECT_EQ(r.fast_stops(), 1u);
  EXPECT_EQ(r.acknowledged(), 1u);
  auto ev = r.take_events();
  ASSERT_EQ(ev.size(), 4u);
  EXPECT_NE(ev[0].find("fast stop issued"), std::string::npos);
  EXPECT_NE(ev[3].find("acknowledged"), std::string::npos);
  EXPECT_TRUE(r.take_events().empty());
}

TEST(WsgRecovery, FastStopDiscoveredFromARefusedMotion) {
  WsgRecovery r;
  EXPECT_TRUE(r.on_motion_reply(kE_ACCESS_DENIED));  // e.g. the gripper stopped on a lost connection
  EXPECT_TRUE(r.needs_ack());
  r.on_ack_reply(kE_SUCCESS);
  EXPECT_FALSE(r.needs_ack());
  EXPECT_EQ(r.fast_stops(), 1u);
  // An ack that is refused is an error the operator must see.
  EXPECT_TRUE(r.on_motion_reply(kE_ACCESS_DENIED));
  EXPECT_THROW(r.on_ack_reply(kE_ACCESS_DENIED), IoError);
  // An ack without a pending fast stop is harmless.
  WsgRecovery q;
  q.on_lost("x");
  q.on_ack_reply(kE_NOT_AVAILABLE);
  EXPECT_EQ(q.state(), WsgRecovery::State::Ready);
  EXPECT_EQ(q.acknowledged(), 0u);
}

TEST(WeissSpec, ParsesEndpointsAliasesAndOverrides) {
  auto s = parse_weiss_spec("wsg=127.0.0.1:1000,dsa=/dev/ttyACM0,labels=stdin,n=3,pads=right/left,on_lost=exit,protocol.hold_s=0.2");
  EXPECT_EQ(s.wsg_host, "127.0.0.1");
  EXPECT_EQ(s.wsg_port, 1000);
  EXPECT_EQ(s.dsa_device, "/dev/ttyACM0");
  EXPECT_EQ(s.labels, "stdin");
  EXPECT_EQ(*s.n, 3u);
  EXPECT_EQ(s.sets, (std::vector<std::string>{"dsa.pad_order=[\"right\",\"left\"]", "faults.on_lost=exit", "protocol.hold_s=0.2"}));
}

TEST(WeissSpec, ClearUsageErrors) {
  auto msg = [](const std::string& spec) {
    try {
      parse_weiss_spec(spec);
    } catch (const UsageError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(msg("dsa=/dev/x").find("needs wsg=HOST:PORT"), std::string::npos);
  EXPECT_NE(msg("wsg=h:1").find("needs dsa=DEVICE"), std::string::npos);
  EXPECT_NE(msg("wsg=h,dsa=/dev/x").find("expected HOST:PORT"), std::string::npos);
  EXPECT_NE(msg("wsg=h:99999,dsa=/dev/x").find("1..65535"), std::string::npos);
  EXPECT_NE(msg("wsg=h:1,dsa=/dev/x,lables=stdin").find("did you mean 'labels'"), std::string::npos);
  EXPECT_NE(msg("wsg=h:1,dsa=/dev/x,labels=paper").find("tty or stdin"), std::string::npos);
  EXPECT_NE(msg("wsg=h:1,dsa=/dev/x,n=0").find("positive"), std::string::npos);
  EXPECT_NE(msg("wsg=h:1,dsa=/dev/x,oops").find("KEY=VALUE"), std::string::npos);
}

TEST(WeissSettings, ShippedConfigAndTypeErrors) {
  auto j = util::load_json_file(std::string(GRASPML_SOURCE_DIR) + "/configs/hw/weiss.json");
  auto s = WeissSettings::from_json(j, "weiss.json");
  EXPECT_EQ(s.hand, "wrt102");
  EXPECT_EQ(s.pad_order, (std::vector<std::string>{"left", "right"}));
  EXPECT_EQ(s.calibration.mode, "raw");
  EXPECT_EQ(s.on_lost, "reconnect");
  auto msg = [&](const char* ptr, nlohmann::json v) {
    auto k = j;
    k[nlohmann::json::json_pointer(ptr)] = v;
    try {
      WeissSettings::from_json(k, "weiss.json");
    } catch (const DataError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(msg("/dsa/rle", "yes").find("'dsa.rle' has the wrong type"), std::string::npos);
  EXPECT_NE(msg("/dsa/pad_order", "left").find("'dsa.pad_order' has the wrong type"), std::string::npos);
  EXPECT_NE(msg("/faults/on_lost", "panic").find("expected reconnect or exit"), std::string::npos);
  EXPECT_NE(msg("/dsa/framerate_hz", 0).find("1..1000"), std::string::npos);
  EXPECT_NE(msg("/wsg/timeout_s", -1).find("must be positive"), std::string::npos);
  EXPECT_EQ(msg("/protocol/hold_s", 0.25), "no error");
}
