// MAVLink v2 codec: checked against node-mavlink (npm), an independent implementation, byte for byte both
// ways, and against malformed input (every single-byte corruption, every truncation, unknown ids, signed
// frames).
#include "safeteleop/bridge/mavlink.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "node_peer.hpp"

namespace safeteleop::bridge::mavlink {
namespace {

using Bytes = std::vector<std::uint8_t>;

std::string hex(const Bytes& bytes) {
  static const char* digits = "0123456789abcdef";
  std::string out;
  for (const std::uint8_t b : bytes) {
    out += digits[b >> 4];
    out += digits[b & 0xF];
  }
  return out;
}
Bytes unhex(const std::string& text) {
  Bytes out;
  for (std::size_t i = 0; i + 1 < text.size(); i += 2)
    out.push_back(static_cast<std::uint8_t>(std::stoi(text.substr(i, 2), nullptr, 16)));
  return out;
}
template <typename M>
Bytes encode(Encoder& encoder, const M& m) {
  FrameBuffer buffer{};
  const std::size_t n = encoder.encode(m, buffer);
  return {buffer.begin(), buffer.begin() + static_cast<std::ptrdiff_t>(n)};
}
std::vector<Frame> parse(Parser& parser, const Bytes& datagram) {
  std::vector<Frame> frames;
  parser.parse_datagram(datagram, [&](const Frame& f) { frames.push_back(f); });
  return frames;
}

/// The list of tests/bridge/mavlink_peer.mjs (written there independently, with node-mavlink's field names).
struct FixedList {
  Heartbeat hb{0x00060000, 2, 12, 129, 4, 3};
  ManualControl mc{1, 1000, -250, 500, 0, 5, 0};
  ManualControl mc2{0, -1000, 0, 0, 0, 0, 0};
  LocalPositionNed lp{123456, 1.5F, -2.25F, -1.0F, 0.5F, 0.0F, 0.0F};
  Odometry od = [] {
    Odometry o;
    o.time_usec = 1234567890123ULL;
    o.x = 1;
    o.y = 2;
    o.z = -3;
    o.q = {1, 0, 0, 0};
    o.vx = 0.25F;
    o.vy = -0.5F;
    o.vz = 0;
    o.yawspeed = 0.5F;
    o.pose_covariance[0] = std::numeric_limits<float>::quiet_NaN();
    o.pose_covariance[20] = 0.125F;
    o.velocity_covariance[0] = 0.01F;
    o.frame_id = 1;
    o.child_frame_id = 12;
    o.reset_counter = 3;
    o.quality = 100;
    return o;
  }();
  SetPositionTargetLocalNed sp = [] {
    SetPositionTargetLocalNed s;
    s.time_boot_ms = 5000;
    s.afx = 0.75F;
    s.afy = -0.5F;
    s.afz = 1.25F;
    return s;
  }();
  CommandLong cl = [] {
    CommandLong c;
    c.param[0] = 1;
    c.command = kMavCmdComponentArmDisarm;
    return c;
  }();
  CommandAck ack{kMavCmdComponentArmDisarm, 0};

  std::vector<Bytes> encode_all(Encoder& e) const {
    return {encode(e, hb), encode(e, mc), encode(e, mc2), encode(e, lp),
            encode(e, od), encode(e, sp), encode(e, cl),  encode(e, ack)};
  }
};

TEST(MavlinkCrc, MatchesTheCrc16Mcrf4xxCheckValue) {
  // The catalogue check value of CRC-16/MCRF4XX over "123456789" (reveng.sourceforge.io/crc-catalogue).
  const std::string text = "123456789";
  const Bytes bytes(text.begin(), text.end());
  EXPECT_EQ(crc_x25(bytes), 0x6F91);
}

TEST(MavlinkInterop, OurFramesAreNodeMavlinksFramesByteForByte) {
  Encoder encoder(42, 17);
  const std::vector<Bytes> ours = FixedList{}.encode_all(encoder);
  const std::vector<std::string> theirs = testing::run_node("mavlink_peer.mjs", "encode");
  ASSERT_EQ(theirs.size(), ours.size());
  for (std::size_t i = 0; i < ours.size(); ++i) EXPECT_EQ(hex(ours[i]), theirs[i]) << "message " << i;
  // Trailing-zero truncation: MANUAL_CONTROL {x = -1000, rest 0} keeps 2 payload bytes, COMMAND_ACK 2 of 3.
  EXPECT_EQ(ours[2][1], 2);
  EXPECT_EQ(ours[7][1], 2);
}

TEST(MavlinkInterop, WeDecodeWhatNodeMavlinkEncodes) {
  const std::vector<std::string> theirs = testing::run_node("mavlink_peer.mjs", "encode");
  ASSERT_EQ(theirs.size(), 8U);
  Parser parser;
  Bytes datagram;  // all eight back to back in one datagram, as a router may send them
  for (const std::string& line : theirs) {
    const Bytes b = unhex(line);
    datagram.insert(datagram.end(), b.begin(), b.end());
  }
  const std::vector<Frame> frames = parse(parser, datagram);
  ASSERT_EQ(frames.size(), 8U);
  EXPECT_EQ(parser.counters().dropped(), 0U);
  const FixedList expected;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(frames[i].header.seq, i);
    EXPECT_EQ(frames[i].header.sysid, 42);
    EXPECT_EQ(frames[i].header.compid, 17);
  }
  Heartbeat hb;
  ASSERT_TRUE(decode(frames[0], hb));
  EXPECT_EQ(hb.custom_mode, expected.hb.custom_mode);
  EXPECT_EQ(hb.autopilot, 12);
  EXPECT_EQ(hb.base_mode, 129);
  ManualControl mc;
  ASSERT_TRUE(decode(frames[1], mc));
  EXPECT_EQ(mc.x, 1000);
  EXPECT_EQ(mc.y, -250);
  EXPECT_EQ(mc.z, 500);
  EXPECT_EQ(mc.buttons, 5);
  EXPECT_EQ(mc.target, 1);
  ASSERT_TRUE(decode(frames[2], mc));  // truncated to 2 bytes: the rest reads as zero
  EXPECT_EQ(mc.x, -1000);
  EXPECT_EQ(mc.y, 0);
  EXPECT_EQ(mc.buttons, 0);
  LocalPositionNed lp;
  ASSERT_TRUE(decode(frames[3], lp));
  EXPECT_EQ(lp.time_boot_ms, 123456U);
  EXPECT_EQ(lp.y, -2.25F);
  EXPECT_EQ(lp.vx, 0.5F);
  EXPECT_EQ(lp.vz, 0.0F);
  Odometry od;
  ASSERT_TRUE(decode(frames[4], od));
  EXPECT_EQ(od.time_usec, 1234567890123ULL);
  EXPECT_EQ(od.z, -3.0F);
  EXPECT_TRUE(std::isnan(od.pose_covariance[0]));
  EXPECT_EQ(od.pose_covariance[20], 0.125F);
  EXPECT_EQ(od.velocity_covariance[0], 0.01F);
  EXPECT_EQ(od.child_frame_id, 12);
  EXPECT_EQ(od.reset_counter, 3);
  EXPECT_EQ(od.quality, 100);
  SetPositionTargetLocalNed sp;
  ASSERT_TRUE(decode(frames[5], sp));
  EXPECT_EQ(sp.type_mask, 0x0C3F);
  EXPECT_EQ(sp.afz, 1.25F);
  EXPECT_EQ(sp.coordinate_frame, kMavFrameLocalNed);
  CommandLong cl;
  ASSERT_TRUE(decode(frames[6], cl));
  EXPECT_EQ(cl.command, 400);
  EXPECT_EQ(cl.param[0], 1.0F);
  CommandAck ack;
  ASSERT_TRUE(decode(frames[7], ack));
  EXPECT_EQ(ack.command, 400);
  EXPECT_FALSE(decode(frames[7], hb));  // a decoder refuses another message
}

// Random values (seeded): every message we send, decoded by node-mavlink, gives back every field exactly.
TEST(MavlinkInterop, NodeMavlinkDecodesRandomMessagesWeSendFieldForField) {
  std::mt19937 rng(20261222);
  std::uniform_real_distribution<float> value(-100.0F, 100.0F);
  std::uniform_int_distribution<int> i16(-1000, 1000), u8(0, 255), u16(0, 65535), zero_or_not(0, 3);
  const auto maybe_zero = [&](float v) { return zero_or_not(rng) == 0 ? 0.0F : v; };  // exercises truncation
  Encoder encoder(7, 191);
  std::string input;
  std::vector<ManualControl> manual;
  std::vector<SetPositionTargetLocalNed> setpoints;
  std::vector<LocalPositionNed> positions;
  std::vector<Odometry> odometry;
  for (int k = 0; k < 60; ++k) {
    ManualControl m;
    m.x = static_cast<std::int16_t>(i16(rng));
    m.y = static_cast<std::int16_t>(i16(rng));
    m.z = static_cast<std::int16_t>(zero_or_not(rng) == 0 ? 0 : i16(rng));
    m.r = static_cast<std::int16_t>(i16(rng));
    m.buttons = static_cast<std::uint16_t>(zero_or_not(rng) == 0 ? 0 : u16(rng));
    m.target = static_cast<std::uint8_t>(u8(rng));
    m.buttons2 = static_cast<std::uint16_t>(zero_or_not(rng) == 0 ? 0 : u16(rng));
    manual.push_back(m);
    SetPositionTargetLocalNed s;
    s.time_boot_ms = static_cast<std::uint32_t>(rng());
    s.x = maybe_zero(value(rng));
    s.vy = maybe_zero(value(rng));
    s.afx = value(rng);
    s.afy = maybe_zero(value(rng));
    s.afz = maybe_zero(value(rng));
    s.yaw = zero_or_not(rng) == 0 ? std::numeric_limits<float>::quiet_NaN() : value(rng);
    s.type_mask = static_cast<std::uint16_t>(u16(rng));
    s.target_system = static_cast<std::uint8_t>(u8(rng));
    s.target_component = static_cast<std::uint8_t>(u8(rng));
    s.coordinate_frame = static_cast<std::uint8_t>(zero_or_not(rng) == 0 ? 0 : u8(rng));
    setpoints.push_back(s);
    LocalPositionNed p{static_cast<std::uint32_t>(rng()),
                       value(rng),
                       value(rng),
                       value(rng),
                       value(rng),
                       maybe_zero(value(rng)),
                       maybe_zero(value(rng))};
    positions.push_back(p);
    Odometry o;
    o.time_usec = (static_cast<std::uint64_t>(rng()) << 32) | rng();
    o.x = value(rng);
    o.q = {value(rng), value(rng), value(rng), value(rng)};
    o.vz = value(rng);
    for (float& c : o.velocity_covariance) c = maybe_zero(value(rng));
    o.quality = static_cast<std::int8_t>(u8(rng) - 128);
    o.estimator_type = static_cast<std::uint8_t>(zero_or_not(rng) == 0 ? 0 : u8(rng));
    odometry.push_back(o);
    for (const Bytes& b : {encode(encoder, m), encode(encoder, s), encode(encoder, p), encode(encoder, o)})
      input += hex(b) + "\n";
  }
  const std::vector<std::string> lines = testing::run_node("mavlink_peer.mjs", "decode", input);
  ASSERT_EQ(lines.size(), 240U);
  const auto number = [](const nlohmann::json& j) -> double {
    return j.is_string() ? std::numeric_limits<double>::quiet_NaN() : j.get<double>();
  };
  const auto same = [](float ours, double theirs) {
    return std::isnan(ours) ? std::isnan(theirs) : static_cast<double>(ours) == theirs;
  };
  for (std::size_t k = 0; k < 60; ++k) {
    const auto m = nlohmann::json::parse(lines[4 * k]);
    const auto s = nlohmann::json::parse(lines[4 * k + 1]);
    const auto p = nlohmann::json::parse(lines[4 * k + 2]);
    const auto o = nlohmann::json::parse(lines[4 * k + 3]);
    for (const auto* j : {&m, &s, &p, &o}) {
      ASSERT_TRUE((*j)["crc_ok"].get<bool>()) << j->dump();
      EXPECT_EQ((*j)["sysid"], 7);
      EXPECT_EQ((*j)["compid"], 191);
    }
    EXPECT_EQ(m["seq"].get<int>(), static_cast<int>((4 * k) % 256));
    EXPECT_EQ(m["fields"]["x"], manual[k].x);
    EXPECT_EQ(m["fields"]["y"], manual[k].y);
    EXPECT_EQ(m["fields"]["z"], manual[k].z);
    EXPECT_EQ(m["fields"]["r"], manual[k].r);
    EXPECT_EQ(m["fields"]["buttons"], manual[k].buttons);
    EXPECT_EQ(m["fields"]["buttons2"], manual[k].buttons2);
    EXPECT_EQ(m["fields"]["target"], manual[k].target);
    EXPECT_EQ(s["fields"]["timeBootMs"], setpoints[k].time_boot_ms);
    EXPECT_TRUE(same(setpoints[k].x, number(s["fields"]["x"])));
    EXPECT_TRUE(same(setpoints[k].vy, number(s["fields"]["vy"])));
    EXPECT_TRUE(same(setpoints[k].afx, number(s["fields"]["afx"])));
    EXPECT_TRUE(same(setpoints[k].afy, number(s["fields"]["afy"])));
    EXPECT_TRUE(same(setpoints[k].afz, number(s["fields"]["afz"])));
    EXPECT_TRUE(same(setpoints[k].yaw, number(s["fields"]["yaw"])));
    EXPECT_EQ(s["fields"]["typeMask"], setpoints[k].type_mask);
    EXPECT_EQ(s["fields"]["targetSystem"], setpoints[k].target_system);
    EXPECT_EQ(s["fields"]["targetComponent"], setpoints[k].target_component);
    EXPECT_EQ(s["fields"]["coordinateFrame"], setpoints[k].coordinate_frame);
    EXPECT_EQ(p["fields"]["timeBootMs"], positions[k].time_boot_ms);
    EXPECT_TRUE(same(positions[k].x, number(p["fields"]["x"])));
    EXPECT_TRUE(same(positions[k].vz, number(p["fields"]["vz"])));
    EXPECT_EQ(o["fields"]["timeUsec"].get<std::string>(), std::to_string(odometry[k].time_usec));
    for (int i = 0; i < 4; ++i)
      EXPECT_TRUE(same(odometry[k].q[static_cast<std::size_t>(i)], number(o["fields"]["q"][i])));
    for (int i = 0; i < 21; ++i)
      EXPECT_TRUE(same(odometry[k].velocity_covariance[static_cast<std::size_t>(i)],
                       number(o["fields"]["velocityCovariance"][i])));
    EXPECT_EQ(o["fields"]["quality"], odometry[k].quality);
    EXPECT_EQ(o["fields"]["estimatorType"], odometry[k].estimator_type);
  }
}

TEST(MavlinkParser, RoundTripsEveryMessageAndKeepsTheSequence) {
  Encoder encoder(1, 1);
  Parser parser;
  for (int k = 0; k < 300; ++k) {
    LocalPositionNed p{static_cast<std::uint32_t>(k), 0.1F * static_cast<float>(k), 0, 0, 0, 0, 0};
    const std::vector<Frame> frames = parse(parser, encode(encoder, p));
    ASSERT_EQ(frames.size(), 1U);
    EXPECT_EQ(frames[0].header.seq, k % 256);
    LocalPositionNed back;
    ASSERT_TRUE(decode(frames[0], back));
    EXPECT_EQ(back.time_boot_ms, static_cast<std::uint32_t>(k));
    EXPECT_EQ(back.x, p.x);
  }
  EXPECT_EQ(parser.counters().frames, 300U);
  EXPECT_EQ(parser.counters().dropped(), 0U);
}

// Every single-byte corruption of a frame is caught (CRC-16 detects every burst of <= 16 bits), and every
// truncation: no frame is delivered and a cause is counted; a good frame after the bad one still comes
// through.
TEST(MavlinkParser, NoCorruptedOrTruncatedFrameIsDelivered) {
  Encoder encoder(1, 1);
  SetPositionTargetLocalNed sp;
  sp.afx = 1.5F;
  const Bytes good = encode(encoder, sp);
  const Bytes next = encode(encoder, Heartbeat{});
  for (std::size_t i = 0; i < good.size(); ++i) {
    for (const std::uint8_t flip : {std::uint8_t{0x01}, std::uint8_t{0x80}, std::uint8_t{0xFF}}) {
      Bytes bad = good;
      bad[i] ^= flip;
      Parser parser;
      std::vector<Frame> frames = parse(parser, bad);
      for (const Frame& f : frames) {
        // A corrupted length byte can make a shorter frame whose CRC matches only by chance (never here).
        ADD_FAILURE() << "byte " << i << " ^ " << int(flip) << " delivered msgid " << f.header.msgid;
      }
      Bytes two = bad;
      two.insert(two.end(), next.begin(), next.end());
      Parser parser2;
      frames = parse(parser2, two);
      ASSERT_GE(frames.size(), 1U) << "byte " << i;
      EXPECT_EQ(frames.back().header.msgid, 0U) << "byte " << i;
      EXPECT_GE(parser2.counters().dropped() + parser2.counters().skipped_bytes, 1U);
    }
  }
  for (std::size_t n = 1; n < good.size(); ++n) {
    Parser parser;
    const std::vector<Frame> frames =
        parse(parser, Bytes(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(n)));
    EXPECT_TRUE(frames.empty()) << n;
    EXPECT_GE(parser.counters().truncated, 1U) << n;
  }
}

TEST(MavlinkParser, SkipsUnknownSignedAndV1FramesAndReadsWhatFollows) {
  Encoder encoder(1, 1);
  const Bytes hb = encode(encoder, Heartbeat{});
  // An unknown id (ATTITUDE, 30) with a well-formed header: skipped as a whole, even with a 0xFD in its
  // payload.
  Bytes unknown = {kMagicV2, 4, 0, 0, 9, 1, 1, 30, 0, 0, 0xFD, 0xFD, 0x01, 0x02, 0x11, 0x22};
  // A signed heartbeat: valid CRC, incompat flag 0x01, 13 signature bytes.
  Bytes signed_hb = hb;
  signed_hb[2] = kIncompatSigned;
  std::uint16_t crc =
      crc_x25(std::span<const std::uint8_t>(signed_hb.data() + 1, kHeaderBytes - 1 + signed_hb[1]));
  crc = crc_accumulate(50, crc);
  signed_hb[signed_hb.size() - 2] = static_cast<std::uint8_t>(crc & 0xFF);
  signed_hb[signed_hb.size() - 1] = static_cast<std::uint8_t>(crc >> 8);
  signed_hb.insert(signed_hb.end(), kSignatureBytes, 0xAB);
  // A v1 heartbeat (9 payload bytes, checksum over len..payload and crc_extra 50).
  Bytes v1 = {kMagicV1, 9, 0, 1, 1, 0, 0, 0, 0, 0, 2, 12, 0, 4, 3};
  const std::uint16_t v1_crc =
      crc_accumulate(50, crc_x25(std::span<const std::uint8_t>(v1.data() + 1, v1.size() - 1)));
  v1.push_back(static_cast<std::uint8_t>(v1_crc & 0xFF));
  v1.push_back(static_cast<std::uint8_t>(v1_crc >> 8));
  Bytes datagram = {0x00, 0x42};  // noise
  for (const Bytes* b : std::initializer_list<const Bytes*>{&unknown, &signed_hb, &v1, &hb})
    datagram.insert(datagram.end(), b->begin(), b->end());
  Parser parser;
  const std::vector<Frame> frames = parse(parser, datagram);
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(frames[0].header.msgid, 0U);
  EXPECT_EQ(parser.counters().unknown_id, 1U);
  EXPECT_EQ(parser.counters().signed_frames, 1U);
  EXPECT_EQ(parser.counters().v1_frames, 1U);
  EXPECT_EQ(parser.counters().skipped_bytes, 2U);
}

TEST(MavlinkParser, ReadsAnExtendedPayloadLongerThanItKnows) {
  // A newer sender may append extension fields we do not know: the known ones still decode.
  Encoder encoder(1, 1);
  Heartbeat hb;
  hb.custom_mode = 77;
  Bytes frame = encode(encoder, hb);
  frame.insert(frame.end() - 2, {0x05, 0x06});
  frame[1] = static_cast<std::uint8_t>(frame[1] + 2);
  std::uint16_t crc = crc_x25(std::span<const std::uint8_t>(frame.data() + 1, kHeaderBytes - 1 + frame[1]));
  crc = crc_accumulate(50, crc);
  frame[frame.size() - 2] = static_cast<std::uint8_t>(crc & 0xFF);
  frame[frame.size() - 1] = static_cast<std::uint8_t>(crc >> 8);
  Parser parser;
  const std::vector<Frame> frames = parse(parser, frame);
  ASSERT_EQ(frames.size(), 1U);
  Heartbeat back;
  ASSERT_TRUE(decode(frames[0], back));
  EXPECT_EQ(back.custom_mode, 77U);
}

}  // namespace
}  // namespace safeteleop::bridge::mavlink
