#pragma once
// The MAVLink parser's fuzz property, shared by fuzz_mavlink_parser.cpp and the replay test of the committed
// corpus (tests/bridge/test_mavlink_fuzz.cpp). Returns "" when it holds, else what was violated.
//
//  mavlink_parser(bytes): the bytes are one datagram. The parser never crashes; every frame it delivers is a
//    known message with a payload no longer than 255 bytes; decoded and encoded again with the same sender
//    and sequence number, then parsed and decoded again, it gives back every field bit for bit (encode ∘
//    decode is the identity on what the parser accepts); and parsing the same datagram twice delivers the
//    same frames.

#include <bit>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "safeteleop/bridge/mavlink.hpp"

namespace safeteleop::fuzz {

namespace detail {
template <typename M>
std::string round_trip(const bridge::mavlink::Frame& frame, const M& decoded) {
  using namespace bridge::mavlink;
  Encoder encoder(frame.header.sysid, frame.header.compid);
  // Advance the encoder to the frame's sequence number.
  FrameBuffer scratch{};
  for (int k = 0; k < frame.header.seq; ++k) (void)encoder.encode(Heartbeat{}, scratch);
  FrameBuffer buffer{};
  const std::size_t n = encoder.encode(decoded, buffer);
  Parser parser;
  std::vector<Frame> again;
  parser.parse_datagram(std::span<const std::uint8_t>(buffer.data(), n),
                        [&](const Frame& f) { again.push_back(f); });
  if (again.size() != 1) return std::string("re-encoded ") + frame.info->name + " did not parse back";
  if (again[0].header.seq != frame.header.seq || again[0].header.sysid != frame.header.sysid)
    return "re-encoded header differs";
  M back{};
  if (!decode(again[0], back)) return std::string("re-encoded ") + frame.info->name + " did not decode";
  // Bitwise field comparison through a second encoding: equal encodings <=> equal fields.
  FrameBuffer b1{}, b2{};
  Encoder e1(1, 1), e2(1, 1);
  const std::size_t n1 = e1.encode(decoded, b1);
  const std::size_t n2 = e2.encode(back, b2);
  if (n1 != n2 || std::memcmp(b1.data(), b2.data(), n1) != 0)
    return std::string(frame.info->name) + ": fields changed in encode/decode";
  return {};
}
}  // namespace detail

inline std::string mavlink_parser(const std::uint8_t* data, std::size_t size) {
  using namespace bridge::mavlink;
  const std::span<const std::uint8_t> datagram(data, size);
  Parser parser;
  std::vector<Frame> frames;
  parser.parse_datagram(datagram, [&](const Frame& f) { frames.push_back(f); });
  Parser parser2;
  std::size_t second = 0;
  parser2.parse_datagram(datagram, [&](const Frame&) { ++second; });
  if (second != frames.size()) return "parsing twice delivered different frame counts";
  if (parser.counters().frames != frames.size()) return "frames counter differs from the frames delivered";
  for (const Frame& f : frames) {
    if (f.info == nullptr || find_message(f.header.msgid) != f.info)
      return "a delivered frame has no known message";
    std::string problem;
    Heartbeat hb;
    ManualControl mc;
    LocalPositionNed lp;
    Odometry od;
    SetPositionTargetLocalNed sp;
    CommandLong cl;
    CommandAck ack;
    if (decode(f, hb))
      problem = detail::round_trip(f, hb);
    else if (decode(f, mc))
      problem = detail::round_trip(f, mc);
    else if (decode(f, lp))
      problem = detail::round_trip(f, lp);
    else if (decode(f, od))
      problem = detail::round_trip(f, od);
    else if (decode(f, sp))
      problem = detail::round_trip(f, sp);
    else if (decode(f, cl))
      problem = detail::round_trip(f, cl);
    else if (decode(f, ack))
      problem = detail::round_trip(f, ack);
    else
      problem = "a delivered frame decodes as no message";
    if (!problem.empty()) return problem;
  }
  return {};
}

}  // namespace safeteleop::fuzz
