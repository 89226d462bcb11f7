// ROS bag 2.0 reader, message deserialisers and bag -> grasp conversion on
// hand-built bytes (the layouts of wiki.ros.org/Bags/Format/2.0 and of the ROS
// serialization: little-endian, uint32 lengths before strings and arrays).
// The CLI test checks the same code against bags written by python3-rosbag.
#include <bzlib.h>
#include <gtest/gtest.h>

#include <cstring>
#include <sstream>

#include "graspml/data/ingest.hpp"
#include "graspml/data/rosbag.hpp"
#include "graspml/util/error.hpp"

using namespace graspml;
using namespace graspml::data;
using namespace graspml::data::rosbag;

namespace {

// ------------------------------------------------------------------ byte builders

std::string u32(std::uint32_t v) {
  std::string s(4, '\0');
  for (int i = 0; i < 4; ++i) s[i] = static_cast<char>(v >> (8 * i));
  return s;
}
std::string u64(std::uint64_t v) { return u32(static_cast<std::uint32_t>(v)) + u32(static_cast<std::uint32_t>(v >> 32)); }
std::string i16(std::int16_t v) { return std::string{static_cast<char>(v & 0xff), static_cast<char>((v >> 8) & 0xff)}; }
std::string f32(float v) {
  std::uint32_t b;
  std::memcpy(&b, &v, 4);
  return u32(b);
}
std::string f64(double v) {
  std::uint64_t b;
  std::memcpy(&b, &v, 8);
  return u64(b);
}
std::string str(const std::string& s) { return u32(static_cast<std::uint32_t>(s.size())) + s; }
std::string stamp(std::uint32_t sec, std::uint32_t nsec) { return u32(sec) + u32(nsec); }
std::string fld(const std::string& name, const std::string& value) { return str(name + "=" + value); }
std::string op(std::uint8_t o) { return fld("op", std::string(1, static_cast<char>(o))); }
std::string record(const std::string& header, const std::string& data) { return str(header) + str(data); }

std::string conn_record(std::uint32_t id, const std::string& topic, const std::string& type, const std::string& md5) {
  return record(op(0x07) + fld("conn", u32(id)) + fld("topic", topic),
                fld("topic", topic) + fld("type", type) + fld("md5sum", md5) + fld("message_definition", "..."));
}
std::string msg_record(std::uint32_t conn, std::uint32_t sec, std::uint32_t nsec, const std::string& data) {
  return record(op(0x02) + fld("conn", u32(conn)) + fld("time", stamp(sec, nsec)), data);
}
std::string bag_header(std::uint64_t index_pos = 0, std::uint32_t chunks = 0) {
  return record(op(0x03) + fld("index_pos", u64(index_pos)) + fld("conn_count", u32(0)) + fld("chunk_count", u32(chunks)),
                std::string(64, ' '));
}
std::string bz2(const std::string& in) {
  std::string out(in.size() + in.size() / 100 + 700, '\0');
  unsigned n = static_cast<unsigned>(out.size());
  EXPECT_EQ(BZ2_bzBuffToBuffCompress(out.data(), &n, const_cast<char*>(in.data()), static_cast<unsigned>(in.size()), 9, 0, 0), BZ_OK);
  out.resize(n);
  return out;
}
std::string chunk(const std::string& inner, const std::string& compression = "none", std::int64_t size = -1) {
  const std::string data = compression == "bz2" ? bz2(inner) : inner;
  return record(op(0x05) + fld("compression", compression) +
                    fld("size", u32(size < 0 ? static_cast<std::uint32_t>(inner.size()) : static_cast<std::uint32_t>(size))),
                data);
}
std::string bag(const std::string& records) { return std::string(kBagMagic) + bag_header() + records; }

std::string header_msg(std::uint32_t sec, std::uint32_t nsec, const std::string& frame = "f") {
  return u32(7) + stamp(sec, nsec) + str(frame);
}
std::string joint_state(std::uint32_t sec, std::uint32_t nsec, const std::vector<std::string>& names,
                        const std::vector<double>& pos) {
  std::string s = header_msg(sec, nsec) + u32(static_cast<std::uint32_t>(names.size()));
  for (const auto& n : names) s += str(n);
  s += u32(static_cast<std::uint32_t>(pos.size()));
  for (double p : pos) s += f64(p);
  return s + u32(0) + u32(0);  // no velocity, no effort
}
std::string tactile_state(std::uint32_t sec, std::uint32_t nsec,
                          const std::vector<std::pair<std::string, std::vector<float>>>& sensors) {
  std::string s = header_msg(sec, nsec) + u32(static_cast<std::uint32_t>(sensors.size()));
  for (const auto& [n, v] : sensors) {
    s += str(n) + u32(static_cast<std::uint32_t>(v.size()));
    for (float x : v) s += f32(x);
  }
  return s;
}
std::string tactile_sensor(std::uint32_t sec, std::uint32_t nsec,
                           const std::vector<std::tuple<std::uint32_t, int, int, std::vector<std::int16_t>>>& mats) {
  std::string s = header_msg(sec, nsec) + u32(static_cast<std::uint32_t>(mats.size()));
  for (const auto& [id, cx, cy, v] : mats) {
    s += u32(id) + i16(static_cast<std::int16_t>(cx)) + i16(static_cast<std::int16_t>(cy)) + u32(static_cast<std::uint32_t>(v.size()));
    for (auto x : v) s += i16(x);
  }
  return s;
}

std::span<const std::uint8_t> bytes(const std::string& s) {
  return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()};
}

// A message copied out of the visitor (MessageRecord points into the reader).
struct Msg {
  Connection conn;
  RosTime time;
  std::string data, where;
};

std::vector<Msg> read_all(const std::string& b) {
  std::istringstream in(b);
  BagReader r(in, "t.bag");
  std::vector<Msg> out;
  r.for_each_message([&](const MessageRecord& m) {
    out.push_back({*m.connection, m.time, std::string(reinterpret_cast<const char*>(m.data.data()), m.data.size()), m.where});
  });
  return out;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const DataError& e) {
    return e.what();
  }
  return "(no DataError)";
}

const std::string kTs = "tactile_msgs/TactileState", kJs = "sensor_msgs/JointState";

}  // namespace

// ------------------------------------------------------------------ records

TEST(RosbagRecords, HeaderFields) {
  const std::string h = fld("op", "\x02") + fld("topic", "/a=b");
  auto f = parse_header_fields(bytes(h), "w");
  EXPECT_EQ(f.at("op"), "\x02");
  EXPECT_EQ(f.at("topic"), "/a=b");  // only the first '=' separates
  EXPECT_NE(error_of([&] { parse_header_fields(bytes(u32(50) + "op=x"), "w"); }).find("bad header field length"), std::string::npos);
  EXPECT_NE(error_of([&] { parse_header_fields(bytes(str("noequals")), "w"); }).find("has no '='"), std::string::npos);
  EXPECT_NE(error_of([&] { parse_header_fields(bytes(h + fld("op", "x")), "w"); }).find("'op' appears twice"), std::string::npos);
  EXPECT_NE(error_of([&] { parse_header_fields(bytes(h + "ab"), "w"); }).find("cut off"), std::string::npos);
}

TEST(RosbagRecords, UncompressedAndBz2ChunksGiveTheSameMessages) {
  const std::string inner = conn_record(0, "/a", "std_msgs/String", std::string(kStringMd5)) + msg_record(0, 5, 250, str("hello")) +
                            conn_record(3, "/b", "std_msgs/Bool", std::string(kBoolMd5)) + msg_record(3, 6, 0, "\x01") +
                            msg_record(0, 7, 999999999, str("second"));
  for (const std::string comp : {"none", "bz2"}) {
    SCOPED_TRACE(comp);
    auto msgs = read_all(bag(chunk(inner, comp)));
    ASSERT_EQ(msgs.size(), 3u);
    EXPECT_EQ(msgs[0].conn.topic, "/a");
    EXPECT_EQ(msgs[0].conn.type, "std_msgs/String");
    EXPECT_EQ(msgs[0].conn.message_definition, "...");
    EXPECT_EQ(msgs[0].time.sec, 5u);
    EXPECT_EQ(msgs[0].time.nsec, 250u);
    EXPECT_EQ(decode_string_msg(bytes(msgs[0].data), "w"), "hello");
    EXPECT_EQ(msgs[1].conn.id, 3u);
    EXPECT_EQ(msgs[1].data, "\x01");
    EXPECT_EQ(msgs[2].time.ns(), 7999999999);
    const std::string chunk_at = "t.bag: chunk at byte " + std::to_string(kBagMagic.size() + bag_header().size());
    EXPECT_NE(msgs[2].where.find(chunk_at + ", record at offset "), std::string::npos) << msgs[2].where;
    EXPECT_NE(msgs[2].where.find("(topic '/a')"), std::string::npos);
  }
}

TEST(RosbagRecords, IndexRecordsAfterChunksAreCheckedAndSkipped) {
  const std::string inner = conn_record(0, "/a", "std_msgs/String", "*") + msg_record(0, 1, 0, str("x"));
  const std::string idx = record(op(0x04) + fld("ver", u32(1)) + fld("conn", u32(0)) + fld("count", u32(1)), stamp(1, 0) + u32(0));
  const std::string info = record(op(0x06) + fld("ver", u32(1)) + fld("chunk_pos", u64(0)) + fld("start_time", stamp(1, 0)) +
                                      fld("end_time", stamp(1, 0)) + fld("count", u32(1)),
                                  u32(0) + u32(1));
  const std::string body = chunk(inner) + idx + conn_record(0, "/a", "std_msgs/String", "*") + info;
  std::string head = bag_header(1, 1);
  const std::string b = std::string(kBagMagic) + head + body;
  EXPECT_EQ(read_all(b).size(), 1u);
  // a connection redeclared with another type is corrupt
  const std::string b2 = std::string(kBagMagic) + head + chunk(inner) + idx + conn_record(0, "/a", "std_msgs/Bool", "*") + info;
  EXPECT_NE(error_of([&] { read_all(b2); }).find("redeclared"), std::string::npos);
  // the header counts 2 chunks, there is one
  const std::string b3 = std::string(kBagMagic) + bag_header(1, 2) + body;
  EXPECT_NE(error_of([&] { read_all(b3); }).find("declares 2 chunks, the file holds 1"), std::string::npos);
}

TEST(RosbagRecords, MalformedBags) {
  const std::string inner = conn_record(0, "/a", "std_msgs/String", "*") + msg_record(0, 1, 0, str("x"));
  auto err = [&](const std::string& b) { return error_of([&] { read_all(b); }); };
  EXPECT_NE(err("#ROSBAG V1.2\nxxxx").find("format 1.2 is not supported"), std::string::npos);
  EXPECT_NE(err("col1,col2\n1,2\n").find("t.bag: byte 0: not a ROS bag"), std::string::npos);
  const std::string at = "record at byte " + std::to_string(kBagMagic.size() + bag_header().size());
  EXPECT_NE(err(bag(chunk(inner, "xz"))).find(at + ": unknown chunk compression 'xz'"), std::string::npos);
  EXPECT_NE(err(bag(chunk(inner, "none", 3))).find("header says 3"), std::string::npos);
  EXPECT_NE(err(bag(chunk(inner, "bz2", static_cast<std::int64_t>(inner.size()) - 1))).find("inflates to more than"), std::string::npos);
  EXPECT_NE(err(bag(chunk(inner, "bz2", static_cast<std::int64_t>(inner.size()) + 1))).find("inflates to " + std::to_string(inner.size())),
            std::string::npos);
  EXPECT_NE(err(bag(chunk(inner, "none", 0x7fffffff))).find("more than the limit"), std::string::npos);
  EXPECT_NE(err(std::string(kBagMagic) + chunk(inner)).find("expected the bag header"), std::string::npos);
  EXPECT_NE(err(bag(record(op(0x09), ""))).find("unknown record op 0x09"), std::string::npos);
  EXPECT_NE(err(bag(chunk(msg_record(4, 1, 0, "")))).find("connection 4, which no connection record declared"), std::string::npos);
  EXPECT_NE(err(bag(chunk(record(op(0x02) + fld("conn", "abc") + fld("time", stamp(1, 0)), "")))).find("'conn' is 3 bytes, expected 4"),
            std::string::npos);
  EXPECT_NE(err(bag(chunk(record(op(0x02) + fld("conn", u32(0)) + fld("time", stamp(1, 1000000000)), "")))).find("nanoseconds"),
            std::string::npos);
  EXPECT_NE(err(bag(chunk(record(op(0x03), "")))).find("op 0x03 inside a chunk"), std::string::npos);
  EXPECT_NE(err(bag(chunk(inner) + bag_header())).find("second bag header"), std::string::npos);
  // every cut of a bag either reads (at a record boundary) or names the truncation
  const std::string full = bag(chunk(inner, "bz2") + chunk(inner));
  for (std::size_t cut = 0; cut < full.size(); ++cut) {
    std::istringstream in(full.substr(0, cut));
    try {
      BagReader r(in, "cut.bag");
      r.for_each_message([](const MessageRecord&) {});
    } catch (const DataError& e) {
      EXPECT_NE(std::string(e.what()).find("cut.bag: "), std::string::npos);
    }
  }
  const std::string cut_msg = err(full.substr(0, full.size() - 5));
  EXPECT_NE(cut_msg.find("truncated record"), std::string::npos) << cut_msg;
}

// ------------------------------------------------------------------ deserialisers

TEST(RosbagMessages, JointState) {
  std::string d = header_msg(3, 4, "base") + u32(2) + str("a") + str("bb") + u32(2) + f64(0.5) + f64(-1.25) + u32(0) + u32(1) + f64(9);
  auto m = decode_joint_state(bytes(d), "w");
  EXPECT_EQ(m.header.seq, 7u);
  EXPECT_EQ(m.header.stamp.sec, 3u);
  EXPECT_EQ(m.header.frame_id, "base");
  EXPECT_EQ(m.name, (std::vector<std::string>{"a", "bb"}));
  EXPECT_EQ(m.position, (std::vector<double>{0.5, -1.25}));
  EXPECT_TRUE(m.velocity.empty());
  EXPECT_EQ(m.effort, (std::vector<double>{9}));
  for (std::size_t n = 0; n < d.size(); ++n) {
    const std::string e = error_of([&] { decode_joint_state(bytes(d.substr(0, n)), "x.bag (topic '/j')"); });
    EXPECT_NE(e.find("x.bag (topic '/j'): sensor_msgs/JointState message is " + std::to_string(n) + " bytes, shorter than its fields"),
              std::string::npos)
        << e;
  }
  EXPECT_NE(error_of([&] { decode_joint_state(bytes(d + "z"), "w"); }).find("1 bytes after its last field"), std::string::npos);
  // an array count beyond the message is refused before allocating
  std::string huge = header_msg(1, 0) + u32(0) + u32(0x40000000);
  EXPECT_NE(error_of([&] { decode_joint_state(bytes(huge), "w"); }).find("'position' needs 8589934592 bytes"), std::string::npos);
}

TEST(RosbagMessages, TactileStateAndTactileSensor) {
  auto ts = decode_tactile_state(bytes(tactile_state(1, 2, {{"left", {1.5f, 2.5f}}, {"r", {}}})), "w");
  ASSERT_EQ(ts.sensors.size(), 2u);
  EXPECT_EQ(ts.sensors[0].name, "left");
  EXPECT_EQ(ts.sensors[0].values, (std::vector<float>{1.5f, 2.5f}));
  EXPECT_TRUE(ts.sensors[1].values.empty());
  auto sd = decode_tactile_sensor(bytes(tactile_sensor(1, 2, {{5, 2, 3, {1, -2, 3, 4, 5, 4095}}})), "w");
  ASSERT_EQ(sd.tactile_matrix.size(), 1u);
  EXPECT_EQ(sd.tactile_matrix[0].matrix_id, 5u);
  EXPECT_EQ(sd.tactile_matrix[0].cells_x, 2);
  EXPECT_EQ(sd.tactile_matrix[0].cells_y, 3);
  EXPECT_EQ(sd.tactile_matrix[0].tactile_array, (std::vector<std::int16_t>{1, -2, 3, 4, 5, 4095}));
  const std::string d = tactile_sensor(1, 2, {{0, 1, 1, {7}}});
  EXPECT_NE(error_of([&] { decode_tactile_sensor(bytes(d.substr(0, d.size() - 1)), "w"); })
                .find("'tactile_matrix[].tactile_array' needs 2 bytes"),
            std::string::npos);
  EXPECT_NE(error_of([&] { decode_tactile_state(bytes(header_msg(1, 0) + u32(0xffffffff)), "w"); }).find("'sensors' needs"),
            std::string::npos);
}

TEST(RosbagMessages, StdMsgs) {
  EXPECT_EQ(decode_string_msg(bytes(str("stable")), "w"), "stable");
  EXPECT_EQ(decode_integer_msg("std_msgs/Bool", bytes("\x01"), "w"), 1);
  EXPECT_NE(error_of([&] { decode_integer_msg("std_msgs/Bool", bytes("\x02"), "w"); }).find("expected 0 or 1"), std::string::npos);
  EXPECT_EQ(decode_integer_msg("std_msgs/Int32", bytes(u32(0xffffffff)), "w"), -1);
  EXPECT_EQ(decode_integer_msg("std_msgs/UInt32", bytes(u32(0xffffffff)), "w"), 4294967295);
  EXPECT_EQ(decode_integer_msg("std_msgs/Int8", bytes("\xff"), "w"), -1);
  EXPECT_NE(error_of([&] { decode_integer_msg("std_msgs/Int32", bytes("ab"), "w"); }).find("shorter than its fields"), std::string::npos);
  EXPECT_NE(error_of([&] { decode_integer_msg("std_msgs/Float32", bytes(u32(0)), "w"); }).find("not a std_msgs Bool"), std::string::npos);
}

// ------------------------------------------------------------------ bag -> grasps

namespace {

HandSpec small_hand() {
  HandSpec h;
  h.name = "small";
  h.sensors = {{"pad", 2, 2, 4095, "raw12", ""}};
  h.joints = {{"q", "rad", 0, 0}};
  return h;
}

RosbagMapping mapping(const nlohmann::json& extra = nlohmann::json::object()) {
  nlohmann::json j = {{"tactile", {{{"topic", "/tac"}, {"sensors", {{"pad", "p"}}}}}},
                      {"joints", {{"topic", "/js"}, {"names", {{"q", "joint_q"}}}}}};
  j.update(extra);
  return RosbagMapping::from_json(j, "m.json");
}

// Frames at 1.0, 1.1, ... 1.0+0.1*(n-1) s carrying value 10*k at every taxel;
// joint samples at the given times with value = time.
std::string grasp_bag(int frames, const std::vector<double>& joint_times, const std::string& more = "",
                      const std::string& tactile_md5 = std::string(kTactileStateMd5)) {
  std::vector<std::pair<std::int64_t, std::string>> msgs;
  for (int k = 0; k < frames; ++k) {
    const std::int64_t ns = 1000000000LL + k * 100000000LL;
    const float v = 10.0f * static_cast<float>(k);
    msgs.emplace_back(ns, msg_record(0, static_cast<std::uint32_t>(ns / 1000000000), static_cast<std::uint32_t>(ns % 1000000000),
                                     tactile_state(static_cast<std::uint32_t>(ns / 1000000000), static_cast<std::uint32_t>(ns % 1000000000),
                                                   {{"p", {v, v + 1, v + 2, v + 3}}})));
  }
  for (double t : joint_times) {
    const auto ns = static_cast<std::int64_t>(std::llround(t * 1e9));
    const auto sec = static_cast<std::uint32_t>(ns / 1000000000), nsec = static_cast<std::uint32_t>(ns % 1000000000);
    msgs.emplace_back(ns, msg_record(1, sec, nsec, joint_state(sec, nsec, {"other", "joint_q"}, {99.0, t})));
  }
  std::string inner = conn_record(0, "/tac", kTs, tactile_md5) + conn_record(1, "/js", kJs, std::string(kJointStateMd5)) +
                      conn_record(2, "/ev", "std_msgs/String", std::string(kStringMd5)) +
                      conn_record(3, "/lab", "std_msgs/Bool", std::string(kBoolMd5));
  for (const auto& [t, r] : msgs) inner += r;
  return bag(chunk(inner + more, "bz2"));
}

std::vector<GraspSequence> ingest(const std::string& b, const RosbagMapping& m) {
  std::istringstream in(b);
  std::vector<GraspSequence> out;
  ingest_rosbag(in, "g.bag", small_hand(), m, "s", [&](GraspSequence&& g) { out.push_back(std::move(g)); });
  return out;
}

std::string event(std::uint32_t sec, std::uint32_t nsec, const std::string& s) { return msg_record(2, sec, nsec, str(s)); }

}  // namespace

TEST(RosbagIngest, WholeBagIsOneGraspWithPreviousJointSample) {
  // joints at 0.95, 1.04, 1.16, 1.25 s; frames at 1.0 .. 1.3 s
  auto gs = ingest(grasp_bag(4, {0.95, 1.04, 1.16, 1.25}), mapping());
  ASSERT_EQ(gs.size(), 1u);
  const auto& g = gs[0];
  EXPECT_EQ(g.id, "s_0");
  EXPECT_EQ(g.session, "s");
  EXPECT_EQ(g.label, Label::Unlabelled);
  ASSERT_EQ(g.length(), 4u);
  for (std::size_t t = 0; t < 4; ++t) EXPECT_NEAR(g.time[t], 0.1 * static_cast<double>(t), 1e-12);
  // previous: 1.0 -> 0.95, 1.1 -> 1.04, 1.2 -> 1.16, 1.3 -> 1.25
  EXPECT_EQ(g.joints, (std::vector<float>{0.95f, 1.04f, 1.16f, 1.25f}));
  EXPECT_EQ(g.tactile[0][4 * 2 + 3], 23.0f);  // frame 2, cell (1,1)
  EXPECT_DOUBLE_EQ(g.extra["ros_bag"]["start_time"].get<double>(), 1.0);
}

TEST(RosbagIngest, NearestAlignmentAndAbsoluteTime) {
  auto gs = ingest(grasp_bag(4, {0.95, 1.04, 1.16, 1.25}),
                   mapping({{"align", {{"method", "nearest"}}}, {"time_origin", "absolute"}}));
  ASSERT_EQ(gs.size(), 1u);
  // nearest: 1.0 -> 1.04 (0.04 s, 0.95 is 0.05 s away); 1.1 -> 1.04 (0.06 s either side: the earlier);
  // 1.2 -> 1.16; 1.3 -> 1.25
  EXPECT_EQ(gs[0].joints, (std::vector<float>{1.04f, 1.04f, 1.16f, 1.25f}));
  EXPECT_NEAR(gs[0].time[3], 1.3, 1e-12);
}

TEST(RosbagIngest, SkewBeyondTheLimitIsAnErrorOrADroppedFrame) {
  const std::string b = grasp_bag(4, {1.05, 1.28});  // frame 1.0 has no earlier sample; 1.2 is 0.15 s after 1.05
  const std::string e = error_of([&] { ingest(b, mapping()); });
  EXPECT_NE(e.find("g.bag: chunk at byte " + std::to_string(kBagMagic.size() + bag_header().size()) + ", record at offset"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("no sample of joint 'joint_q' on '/js' within 0.1"), std::string::npos) << e;
  auto gs = ingest(b, mapping({{"align", {{"on_missing", "drop"}}}}));
  ASSERT_EQ(gs.size(), 1u);
  EXPECT_EQ(gs[0].joints, (std::vector<float>{1.05f, 1.28f}));  // frames 1.1 and 1.3
  EXPECT_NEAR(gs[0].time[1], 0.2, 1e-12);
  EXPECT_EQ(gs[0].extra["ros_bag"]["dropped_frames"].get<int>(), 2);
}

TEST(RosbagIngest, GapRuleAndMinFrames) {
  // frames every 0.1 s; a gap rule of 0.05 s splits every frame; 0.15 keeps one grasp
  auto one = ingest(grasp_bag(5, {0.99}), mapping({{"grasps", {{"gap", 0.15}}}, {"align", {{"max_skew", 1.0}}}}));
  EXPECT_EQ(one.size(), 1u);
  auto each = ingest(grasp_bag(5, {0.99}), mapping({{"grasps", {{"gap", 0.05}}}, {"align", {{"max_skew", 1.0}}}}));
  ASSERT_EQ(each.size(), 5u);
  EXPECT_EQ(each[4].id, "s_4");
  EXPECT_TRUE(ingest(grasp_bag(5, {0.99}), mapping({{"grasps", {{"gap", 0.05}, {"min_frames", 2}}}, {"align", {{"max_skew", 1.0}}}}))
                  .empty());
}

TEST(RosbagIngest, EventTopicBoundariesAndLabelTopic) {
  // grasp A 1.05..1.25 (frames 1.1, 1.2), grasp B 1.3..1.5 (frames 1.3, 1.4, 1.5); labels after each
  const std::string more = event(1, 50000000, "begin") + event(1, 100000000, "status: closing") + event(1, 250000000, "end") +
                           msg_record(3, 1, 270000000, "\x01") + event(1, 300000000, "begin") + event(1, 500000000, "end") +
                           msg_record(3, 1, 600000000, std::string(1, '\0')) + msg_record(3, 1, 610000000, "\x01") /* correction */;
  auto m = mapping({{"grasps", {{"topic", "/ev"}}}, {"labels", {{"topic", "/lab"}}}, {"id", "bag7-{index}"}, {"object", "mug"}});
  auto gs = ingest(grasp_bag(7, {0.9, 1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6}, more), m);
  ASSERT_EQ(gs.size(), 2u);
  EXPECT_EQ(gs[0].id, "bag7-0");
  EXPECT_EQ(gs[0].length(), 2u);
  EXPECT_EQ(gs[0].tactile[0][0], 10.0f);
  EXPECT_EQ(gs[0].label, Label::Stable);
  EXPECT_EQ(gs[0].object, "mug");
  EXPECT_EQ(gs[0].object_class, "mug");
  EXPECT_EQ(gs[1].length(), 3u);
  EXPECT_EQ(gs[1].label, Label::Stable);  // the later label wins
  EXPECT_NEAR(gs[1].time[2], 0.2, 1e-12);
  // an open grasp at the end of the bag
  const std::string open = more + event(1, 550000000, "begin");
  EXPECT_NE(error_of([&] { ingest(grasp_bag(7, {0.9}, open), m); }).find("never ends"), std::string::npos);
  auto md = mapping({{"grasps", {{"topic", "/ev"}, {"unterminated", "drop"}}}, {"align", {{"max_skew", 1.0}}}});
  EXPECT_EQ(ingest(grasp_bag(7, {0.9}, open), md).size(), 2u);
  EXPECT_NE(error_of([&] { ingest(grasp_bag(7, {0.9}, event(1, 0, "end")), m); }).find("without a begin"), std::string::npos);
  EXPECT_NE(error_of([&] { ingest(grasp_bag(7, {0.9}, event(1, 0, "begin") + event(1, 1, "begin")), m); }).find("is open"),
            std::string::npos);
  // a label before any grasp
  EXPECT_NE(error_of([&] { ingest(grasp_bag(7, {0.9}, msg_record(3, 0, 5, "\x01") + more), m); }).find("before the first grasp"),
            std::string::npos);
  // a grasp whose span holds no frame (e.g. header stamps on another clock)
  EXPECT_NE(error_of([&] { ingest(grasp_bag(7, {0.9}, event(5, 0, "begin") + event(6, 0, "end")), m); }).find("has no frame"),
            std::string::npos);
}

TEST(RosbagIngest, TopicTypeMd5AndContentChecks) {
  EXPECT_NE(error_of([&] { ingest(grasp_bag(2, {0.99, 1.09}), mapping({{"labels", {{"topic", "/nothere"}}}})); })
                .find("g.bag: bag has no topic '/nothere' (labels in the mapping); its topics: /ev, /js, /lab, /tac"),
            std::string::npos);
  const std::string wrong_md5 = grasp_bag(2, {0.99, 1.09}, "", "0123456789abcdef0123456789abcdef");
  EXPECT_NE(error_of([&] { ingest(wrong_md5, mapping()); }).find("has md5sum 0123456789abcdef0123456789abcdef"), std::string::npos);
  EXPECT_EQ(ingest(wrong_md5, mapping({{"check_md5", false}})).size(), 1u);
  // a TactileState without the mapped sensor name
  auto m = mapping();
  m.tactile[0].sensors["pad"] = "q";
  EXPECT_NE(error_of([&] { ingest(grasp_bag(2, {0.99, 1.09}), m); }).find("no sensor named 'q' (for hand sensor 'pad'); the message has: 'p'"),
            std::string::npos);
  // the wrong type on the joint topic
  auto mj = mapping();
  mj.joint_topic = "/ev";
  EXPECT_NE(error_of([&] { ingest(grasp_bag(2, {0.99, 1.09}, event(1, 0, "x")), mj); }).find("has type 'std_msgs/String', expected sensor_msgs/JointState"),
            std::string::npos);
  // header.stamp 0: an unset stamp is not taken for 1970
  std::string inner = conn_record(0, "/tac", kTs, std::string(kTactileStateMd5)) + msg_record(0, 5, 0, tactile_state(0, 0, {{"p", {1, 2, 3, 4}}}));
  EXPECT_NE(error_of([&] { ingest(bag(chunk(inner)), mapping()); }).find("header.stamp is 0"), std::string::npos);
  // wrong reading count
  std::string inner2 = conn_record(0, "/tac", kTs, std::string(kTactileStateMd5)) + msg_record(0, 5, 0, tactile_state(5, 0, {{"p", {1, 2, 3}}}));
  EXPECT_NE(error_of([&] { ingest(bag(chunk(inner2)), mapping()); }).find("sensor 'p' has 3 values, hand sensor 'pad' needs 4 (2x2)"),
            std::string::npos);
}

TEST(RosbagIngest, TactileSensorLayoutByMatrixId) {
  HandSpec h;
  h.name = "two";
  h.sensors = {{"a", 2, 1, 4095, "raw12", ""}, {"b", 1, 2, 4095, "raw12", ""}};
  const std::string inner = conn_record(0, "/dsa", "schunk_sdh/TactileSensor", std::string(kTactileSensorMd5)) +
                            msg_record(0, 2, 0, tactile_sensor(2, 0, {{9, 2, 1, {5, 6}}, {4, 1, 2, {7, 8}}}));
  auto m = RosbagMapping::from_json({{"tactile", {{{"topic", "/dsa"}, {"sensors", {{"a", 4}, {"b", 9}}}}}}}, "m");
  std::istringstream in(bag(chunk(inner)));
  std::vector<GraspSequence> out;
  ingest_rosbag(in, "d.bag", h, m, "s", [&](GraspSequence&& g) { out.push_back(std::move(g)); });
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].tactile[0], (std::vector<float>{7, 8}));  // a = matrix 4: cells_y 2 rows x cells_x 1
  EXPECT_EQ(out[0].tactile[1], (std::vector<float>{5, 6}));
  auto bad = RosbagMapping::from_json({{"tactile", {{{"topic", "/dsa"}, {"sensors", {{"a", 9}, {"b", 4}}}}}}}, "m");
  std::istringstream in2(bag(chunk(inner)));
  EXPECT_NE(error_of([&] { ingest_rosbag(in2, "d.bag", h, bad, "s", [](GraspSequence&&) {}); })
                .find("matrix 9 is 1 rows x 2 columns, hand sensor 'a' is 2x1"),
            std::string::npos);
}

TEST(RosbagIngest, MappingErrors) {
  auto err = [](const nlohmann::json& j) { return error_of([&] { RosbagMapping::from_json(j, "m.json"); }); };
  EXPECT_NE(err({{"tactile", {{{"topic", "/t"}}}}, {"grasp", {}}}).find("unknown key 'grasp' in rosbag (did you mean 'grasps'?)"),
            std::string::npos);
  EXPECT_NE(err(nlohmann::json::object()).find("rosbag.tactile must list"), std::string::npos);
  EXPECT_NE(err({{"tactile", {{{"topic", "/t"}}}}, {"grasps", {{"gap", 1}, {"topic", "/e"}}}}).find("exactly one of 'topic'"),
            std::string::npos);
  EXPECT_NE(err({{"tactile", {{{"topic", "/t"}}}}, {"align", {{"method", "linear"}}}}).find("expected one of previous, nearest"),
            std::string::npos);
  EXPECT_NE(err({{"tactile", {{{"topic", "/t"}, {"layout", "x/Y"}}}}}).find("layout is 'x/Y'"), std::string::npos);
  EXPECT_NE(err({{"tactile", {{{"topic", "/t"}}}}, {"id", "grasp"}}).find("must contain {index}"), std::string::npos);
  // names checked against the hand before reading
  auto m = mapping();
  m.joint_names["nope"] = "x";
  EXPECT_NE(error_of([&] { ingest(grasp_bag(1, {1.0}), m); }).find("unknown joint 'nope'"), std::string::npos);
  // via the ingest mapping
  EXPECT_THROW(IngestMapping::from_json({{"format", "rosbag"}, {"rosbag", {{"tactile", 3}}}}, "m.json"), DataError);
  auto im = IngestMapping::from_json({{"format", "rosbag"}, {"rosbag", {{"tactile", {{{"topic", "/t"}}}}}}}, "m.json");
  EXPECT_EQ(*im.format, InputFormat::RosBag);
  ASSERT_TRUE(im.rosbag.has_value());
  EXPECT_EQ(im.rosbag->clock, "/t");
  EXPECT_EQ(detect_format("x.bag", IngestMapping{}), InputFormat::RosBag);
}
