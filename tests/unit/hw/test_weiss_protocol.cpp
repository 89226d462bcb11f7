// Weiss framing, CRC, DSACON32m frames and WSG commands (lib/graspml/hw/
// weiss_protocol.hpp, dsa_protocol.hpp, wsg_protocol.hpp). Reference values:
// tests/fixtures/hw/weiss_crc_vectors.json, made by the independent Python
// implementation make_weiss_crc_vectors.py beside it.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "graspml/hw/dsa_protocol.hpp"
#include "graspml/hw/weiss_protocol.hpp"
#include "graspml/hw/wsg_protocol.hpp"
#include "graspml/util/error.hpp"

using namespace graspml;
using namespace graspml::hw;
using Bytes = std::vector<std::uint8_t>;

namespace {

// Loaded once and kept: range-for over a member of a temporary would dangle.
const nlohmann::json& vectors() {
  static const nlohmann::json j = [] {
    std::ifstream f(std::string(GRASPML_FIXTURES) + "/hw/weiss_crc_vectors.json");
    return nlohmann::json::parse(f);
  }();
  return j;
}

Bytes hex(const std::string& h) {
  Bytes b;
  for (std::size_t i = 0; i + 1 < h.size(); i += 2) b.push_back(static_cast<std::uint8_t>(std::stoi(h.substr(i, 2), nullptr, 16)));
  return b;
}

std::uint16_t crc_of(const Bytes& b) { return weiss_crc16(b); }

}  // namespace

TEST(WeissCrc, MatchesTheCcittTableListedByTheSdhLibraryAndWsgDrivers) {
  // The first row of the table printed in the SDH library crc.cpp and in the
  // WSG drivers (CRC_TABLE_CCITT16): table[i] = crc16(one byte i) from a zero
  // start value, because crc = table[(0 ^ i) & 0xFF] ^ 0.
  const std::uint16_t row0[16] = {0x0000, 0x1021, 0x2042, 0x3063, 0x4084, 0x50A5, 0x60C6, 0x70E7,
                                  0x8108, 0x9129, 0xA14A, 0xB16B, 0xC18C, 0xD1AD, 0xE1CE, 0xF1EF};
  for (unsigned i = 0; i < 16; ++i) {
    Bytes one = {static_cast<std::uint8_t>(i)};
    EXPECT_EQ(weiss_crc16(one, 0), row0[i]) << i;
  }
  for (auto& [k, v] : vectors()["table"].items()) {
    Bytes one = {static_cast<std::uint8_t>(std::stoi(k))};
    EXPECT_EQ(weiss_crc16(one, 0), v.get<int>()) << k;
  }
}

TEST(WeissCrc, KnownVectors) {
  for (const auto& v : vectors()["crc"]) EXPECT_EQ(crc_of(hex(v["bytes"])), v["crc"].get<int>()) << v["bytes"];
  // Continuing a CRC equals computing it at once.
  Bytes a = hex("313233"), b = hex("343536373839");
  EXPECT_EQ(weiss_crc16(b, weiss_crc16(a)), crc_of(hex("313233343536373839")));
}

TEST(WeissCrc, DocumentedWsgDriverValues) {
  // The WSG ROS driver (nalt/wsg50-ros-pkg wsg_50_driver/src/msg.c,
  // msg_receive) starts its receive checksum at 0x50F5, "checksum over
  // preamble (0xaa 0xaa 0xaa)", and accepts a message when the CRC over all of
  // it, checksum bytes included, is 0.
  EXPECT_EQ(weiss_crc16(Bytes{0xAA, 0xAA, 0xAA}), 0x50F5);
  for (const auto& v : vectors()["wsg_packets"]) EXPECT_EQ(crc_of(hex(v["packet"])), 0) << v["what"];
  for (const auto& v : vectors()["dsa_packets"]) {
    Bytes pkt = hex(v["packet"]);
    if (pkt.size() > 6) {
      EXPECT_EQ(weiss_crc16(std::span<const std::uint8_t>(pkt).subspan(3)), 0) << v["what"];
    }
  }
}

TEST(WeissFraming, DsaPacketsByteForByte) {
  for (const auto& v : vectors()["dsa_packets"]) {
    Bytes pkt = encode_packet(Framing::Dsa, static_cast<std::uint8_t>(v["id"].get<int>()), hex(v["payload"]));
    EXPECT_EQ(pkt, hex(v["packet"])) << v["what"];
  }
  // No payload, no CRC (SDH library WriteCommandWithPayload).
  EXPECT_EQ(encode_packet(Framing::Dsa, 0x01, {}).size(), 6u);
}

TEST(WeissFraming, WsgPacketsByteForByte) {
  for (const auto& v : vectors()["wsg_packets"]) {
    Bytes pkt = encode_packet(Framing::Wsg, static_cast<std::uint8_t>(v["id"].get<int>()), hex(v["payload"]));
    EXPECT_EQ(pkt, hex(v["packet"])) << v["what"];
  }
  EXPECT_EQ(encode_packet(Framing::Wsg, wsg::kFastStop, {}).size(), 8u);  // always a CRC
  EXPECT_EQ(encode_packet(Framing::Wsg, wsg::kHoming, wsg::homing_payload()), hex(vectors()["wsg_packets"][0]["packet"]));
  EXPECT_EQ(encode_packet(Framing::Wsg, wsg::kGrasp, wsg::grasp_payload(40, 50)), hex(vectors()["wsg_packets"][1]["packet"]));
  EXPECT_EQ(encode_packet(Framing::Wsg, wsg::kAckFastStop, wsg::ack_fast_stop_payload()),
            hex(vectors()["wsg_packets"][2]["packet"]));
}

TEST(PacketParser, FindsPacketsAcrossGarbageAndSplitReads) {
  Bytes a = encode_packet(Framing::Dsa, 0x03, Bytes{0x81, 0x1E, 0x00});
  Bytes b = encode_packet(Framing::Dsa, 0x01, {});
  Bytes stream = {0x1B, 0x5B, 0x35, 0x6E, 0xAA};  // "detect terminal presence" + a stray preamble byte
  stream.insert(stream.end(), a.begin(), a.end());
  stream.insert(stream.end(), b.begin(), b.end());
  PacketParser p(Framing::Dsa);
  std::vector<Packet> got;
  for (std::uint8_t byte : stream) {  // one byte at a time, as a slow serial line delivers them
    p.feed(Bytes{byte});
    while (auto pk = p.next()) got.push_back(*pk);
  }
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].id, 0x03);
  EXPECT_EQ(got[0].payload, (Bytes{0x81, 0x1E, 0x00}));
  EXPECT_EQ(got[1].id, 0x01);
  EXPECT_TRUE(got[1].payload.empty());
  EXPECT_EQ(p.crc_errors, 0u);
  EXPECT_EQ(p.skipped_bytes, 5u);
}

TEST(PacketParser, CountsBadCrcAndResynchronises) {
  dsa::Frame f;
  f.timestamp = 1234;
  f.texels.assign(12, 7);
  Bytes good = encode_packet(Framing::Dsa, 0x00, dsa::encode_frame(f, false));
  Bytes bad = good;
  bad.back() ^= 0xFF;           // CRC error
  Bytes dropped = good;
  dropped.erase(dropped.begin() + 8, dropped.begin() + 11);  // three bytes lost on the line
  Bytes stream;
  for (const Bytes* x : {&good, &bad, &good, &dropped, &good}) stream.insert(stream.end(), x->begin(), x->end());
  PacketParser p(Framing::Dsa);
  p.feed(stream);
  int n = 0;
  while (auto pk = p.next()) {
    EXPECT_EQ(dsa::decode_frame(pk->payload, 12).timestamp, 1234u);
    ++n;
  }
  EXPECT_EQ(n, 3);  // every intact frame survives its corrupted neighbours
  EXPECT_GE(p.crc_errors, 2u);
}

TEST(PacketParser, RejectsOversizedHeaders) {
  Bytes junk = {0xAA, 0xAA, 0xAA, 0x00, 0xFF, 0xFF};
  Bytes good = encode_packet(Framing::Wsg, 0x43, Bytes{0, 0, 0, 0, 0x80, 0x3F});
  junk.insert(junk.end(), good.begin(), good.end());
  PacketParser p(Framing::Wsg, 1024);
  p.feed(junk);
  auto pk = p.next();
  ASSERT_TRUE(pk);
  EXPECT_EQ(pk->id, 0x43);
  EXPECT_EQ(p.oversized, 1u);
}

TEST(DsaFrame, RawAndRleRoundTrip) {
  dsa::Frame f;
  f.timestamp = 0xDEADBEEF;
  f.flags = 0;
  for (int i = 0; i < 168; ++i) f.texels.push_back(static_cast<std::uint16_t>(i < 100 ? 0 : (i * 37) % 4096));
  for (bool rle : {false, true}) {
    Bytes payload = dsa::encode_frame(f, rle);
    dsa::Frame g = dsa::decode_frame(payload, 168);
    EXPECT_EQ(g.texels, f.texels);
    EXPECT_EQ(g.timestamp, f.timestamp);
    EXPECT_EQ(bool(g.flags & dsa::kFlagRle), rle);
  }
  EXPECT_LT(dsa::encode_frame(f, true).size(), dsa::encode_frame(f, false).size());
}

TEST(DsaFrame, RleByHand) {
  // value in the low 12 bits, count in the high 4 (SDH library ParseFrame).
  dsa::Frame f;
  f.texels = {5, 5, 5, 0x0ABC};
  Bytes p = dsa::encode_frame(f, true);
  EXPECT_EQ(p, (Bytes{0, 0, 0, 0, 0x01, 0x05, 0x30, 0xBC, 0x1A}));
  // Runs longer than 15 are split.
  f.texels.assign(20, 1);
  p = dsa::encode_frame(f, true);
  EXPECT_EQ(p, (Bytes{0, 0, 0, 0, 0x01, 0x01, 0xF0, 0x01, 0x50}));
  // A count of 0 contributes nothing.
  Bytes z = {0, 0, 0, 0, 0x01, 0x07, 0x00, 0x02, 0x20};
  EXPECT_EQ(dsa::decode_frame(z, 2).texels, (std::vector<std::uint16_t>{2, 2}));
}

TEST(DsaFrame, DecodeErrors) {
  dsa::Frame f;
  f.texels.assign(6, 1);
  Bytes raw = dsa::encode_frame(f, false), rle = dsa::encode_frame(f, true);
  EXPECT_THROW(dsa::decode_frame(raw, 7), DataError);
  EXPECT_THROW(dsa::decode_frame(rle, 5), DataError);
  EXPECT_THROW(dsa::decode_frame(rle, 7), DataError);
  EXPECT_THROW(dsa::decode_frame(Bytes{1, 2, 3}, 0), DataError);
  Bytes big = raw;
  big[6] = 0x10;  // texel 0 = 0x1001 > 12 bits
  EXPECT_THROW(dsa::decode_frame(big, 6), DataError);
  Bytes odd = rle;
  odd.push_back(0);
  EXPECT_THROW(dsa::decode_frame(odd, 6), DataError);
}

TEST(DsaConfig, InfoStructuresRoundTripWithDocumentedSizes) {
  dsa::MatrixInfo m;
  m.texel_width = 3.4f;
  m.texel_height = 3.5f;
  m.cells_x = 6;
  m.cells_y = 14;
  m.uid[0] = 9;
  m.hw_revision = 2;
  m.center[2] = -1.5f;
  m.theta[1] = 0.25f;
  m.fullscale = 250.f;
  m.feature_flags = 3;
  Bytes b = dsa::encode_matrix_info(m);
  ASSERT_EQ(b.size(), dsa::kMatrixInfoSize);
  EXPECT_EQ(b[10], 6);   // cells_x at offset 10
  EXPECT_EQ(b[12], 14);  // cells_y at offset 12
  auto m2 = dsa::decode_matrix_info(b);
  EXPECT_EQ(m2.cells_x, 6);
  EXPECT_EQ(m2.cells_y, 14);
  EXPECT_FLOAT_EQ(m2.fullscale, 250.f);
  EXPECT_FLOAT_EQ(m2.theta[1], 0.25f);
  EXPECT_EQ(m2.feature_flags, 3);

  dsa::SensorInfo s;
  s.nb_matrices = 6;
  s.serial_no = 77;
  Bytes sb = dsa::encode_sensor_info(s);
  ASSERT_EQ(sb.size(), dsa::kSensorInfoSize);
  EXPECT_EQ(dsa::decode_sensor_info(sb).nb_matrices, 6);

  dsa::ControllerInfo c;
  c.sw_version = 288;
  c.can_id = 0x42;
  Bytes cb = dsa::encode_controller_info(c);
  ASSERT_EQ(cb.size(), dsa::kControllerInfoWireSize);
  EXPECT_EQ(dsa::decode_controller_info(cb).sw_version, 288);

  // A non-zero error code is an error naming the query.
  m.error_code = kE_NO_SENSOR;
  try {
    dsa::decode_matrix_info(dsa::encode_matrix_info(m));
    FAIL();
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("E_NO_SENSOR"), std::string::npos);
  }
  EXPECT_THROW(dsa::decode_sensor_info(Bytes(11, 0)), DataError);
}

TEST(DsaConfig, AcquisitionFlags) {
  EXPECT_EQ(dsa::encode_acquisition(true, true, 30), (Bytes{0x81, 30, 0}));
  EXPECT_EQ(dsa::encode_acquisition(false, false, 0), (Bytes{0, 0, 0}));
  auto a = dsa::decode_acquisition(Bytes{0x80, 0x2C, 0x01});
  EXPECT_TRUE(a.run);
  EXPECT_FALSE(a.rle);
  EXPECT_EQ(a.framerate, 300);
}

TEST(WsgProtocol, RepliesAndRequests) {
  auto v = vectors()["wsg_packets"][4];
  PacketParser p(Framing::Wsg);
  p.feed(hex(v["packet"]));
  auto pk = p.next();
  ASSERT_TRUE(pk);
  wsg::Reply r = wsg::decode_reply(*pk);
  EXPECT_EQ(r.id, wsg::kGetWidth);
  EXPECT_EQ(r.status, kE_SUCCESS);
  EXPECT_FLOAT_EQ(wsg::reply_float(r), 52.5f);
  EXPECT_EQ(wsg::encode_reply(wsg::kGetWidth, kE_SUCCESS, r.params), hex(v["packet"]));

  EXPECT_THROW(wsg::decode_reply(Packet{0x25, {0x01}}), DataError);
  EXPECT_THROW(wsg::reply_float(wsg::Reply{0x43, 0, {1, 2}}), DataError);

  auto q = wsg::decode_request(Packet{wsg::kGrasp, wsg::grasp_payload(33.5f, 20.f)});
  EXPECT_FLOAT_EQ(q.width, 33.5f);
  EXPECT_FLOAT_EQ(q.speed, 20.f);
  EXPECT_TRUE(wsg::decode_request(Packet{wsg::kAckFastStop, wsg::ack_fast_stop_payload()}).ack_ok);
  EXPECT_FALSE(wsg::decode_request(Packet{wsg::kAckFastStop, {'a', 'c', 'x'}}).ack_ok);
  EXPECT_THROW(wsg::decode_request(Packet{wsg::kPrePosition, {0, 1, 2}}), DataError);
  EXPECT_EQ(wsg::preposition_payload(false, true, 10.f, 5.f)[0], 0x02);
  EXPECT_EQ(wsg::value_query_payload(), (Bytes{0, 0, 0}));
  EXPECT_EQ(weiss_status_name(kE_ACCESS_DENIED), "E_ACCESS_DENIED");
  EXPECT_EQ(weiss_status_name(26), "E_CMD_PENDING");
  EXPECT_EQ(weiss_status_name(999), "status 999");
  EXPECT_TRUE(wsg::is_motion(wsg::kGrasp));
  EXPECT_FALSE(wsg::is_motion(wsg::kGetWidth));
}
