#include "safeteleop/bridge/mavlink.hpp"

#include <algorithm>
#include <bit>
#include <cstring>

namespace safeteleop::bridge::mavlink {

std::uint16_t crc_accumulate(std::uint8_t byte, std::uint16_t crc) noexcept {
  // MAVLink's checksum.h: the X.25 / MCRF4XX update, one byte at a time.
  std::uint8_t tmp = static_cast<std::uint8_t>(byte ^ static_cast<std::uint8_t>(crc & 0xFF));
  tmp = static_cast<std::uint8_t>(tmp ^ static_cast<std::uint8_t>(tmp << 4));
  return static_cast<std::uint16_t>((crc >> 8) ^ (static_cast<std::uint16_t>(tmp) << 8) ^
                                    (static_cast<std::uint16_t>(tmp) << 3) ^ (tmp >> 4));
}

std::uint16_t crc_x25(std::span<const std::uint8_t> bytes, std::uint16_t crc) noexcept {
  for (const std::uint8_t b : bytes) crc = crc_accumulate(b, crc);
  return crc;
}

namespace {

// crc_extra and lengths as generated from common.xml (checked against node-mavlink in tests/bridge).
constexpr std::array<MessageInfo, 7> kMessages{{
    {MessageId::heartbeat, 50, 9, 9, "HEARTBEAT"},
    {MessageId::local_position_ned, 185, 28, 28, "LOCAL_POSITION_NED"},
    {MessageId::manual_control, 243, 11, 30, "MANUAL_CONTROL"},
    {MessageId::command_long, 152, 33, 33, "COMMAND_LONG"},
    {MessageId::command_ack, 143, 3, 10, "COMMAND_ACK"},
    {MessageId::set_position_target_local_ned, 143, 53, 53, "SET_POSITION_TARGET_LOCAL_NED"},
    {MessageId::odometry, 91, 230, 233, "ODOMETRY"},
}};

/// Little-endian field writer over a zeroed payload buffer.
class Writer {
 public:
  explicit Writer(std::span<std::uint8_t> buffer) noexcept : buffer_(buffer) {}
  void u8(std::uint8_t v) noexcept { buffer_[at_++] = v; }
  void i8(std::int8_t v) noexcept { u8(static_cast<std::uint8_t>(v)); }
  void u16(std::uint16_t v) noexcept {
    u8(static_cast<std::uint8_t>(v & 0xFF));
    u8(static_cast<std::uint8_t>(v >> 8));
  }
  void i16(std::int16_t v) noexcept { u16(static_cast<std::uint16_t>(v)); }
  void u32(std::uint32_t v) noexcept {
    for (int k = 0; k < 4; ++k) u8(static_cast<std::uint8_t>((v >> (8 * k)) & 0xFF));
  }
  void u64(std::uint64_t v) noexcept {
    for (int k = 0; k < 8; ++k) u8(static_cast<std::uint8_t>((v >> (8 * k)) & 0xFF));
  }
  void f32(float v) noexcept { u32(std::bit_cast<std::uint32_t>(v)); }
  template <std::size_t N>
  void f32s(const std::array<float, N>& v) noexcept {
    for (const float x : v) f32(x);
  }

 private:
  std::span<std::uint8_t> buffer_;
  std::size_t at_ = 0;
};

/// Little-endian field reader over a zero-extended payload.
class Reader {
 public:
  explicit Reader(std::span<const std::uint8_t> payload) noexcept : payload_(payload) {}
  std::uint8_t u8() noexcept { return payload_[at_++]; }
  std::int8_t i8() noexcept { return static_cast<std::int8_t>(u8()); }
  std::uint16_t u16() noexcept {
    const std::uint16_t lo = u8();
    return static_cast<std::uint16_t>(lo | (static_cast<std::uint16_t>(u8()) << 8));
  }
  std::int16_t i16() noexcept { return static_cast<std::int16_t>(u16()); }
  std::uint32_t u32() noexcept {
    std::uint32_t v = 0;
    for (int k = 0; k < 4; ++k) v |= static_cast<std::uint32_t>(u8()) << (8 * k);
    return v;
  }
  std::uint64_t u64() noexcept {
    std::uint64_t v = 0;
    for (int k = 0; k < 8; ++k) v |= static_cast<std::uint64_t>(u8()) << (8 * k);
    return v;
  }
  float f32() noexcept { return std::bit_cast<float>(u32()); }
  template <std::size_t N>
  void f32s(std::array<float, N>& v) noexcept {
    for (float& x : v) x = f32();
  }

 private:
  std::span<const std::uint8_t> payload_;
  std::size_t at_ = 0;
};

const MessageInfo& info_of(MessageId id) noexcept {
  return *find_message(static_cast<std::uint32_t>(id));  // every MessageId is in kMessages
}

bool is(const Frame& frame, MessageId id) noexcept { return frame.info != nullptr && frame.info->id == id; }

}  // namespace

const MessageInfo* find_message(std::uint32_t id) noexcept {
  for (const MessageInfo& m : kMessages) {
    if (static_cast<std::uint32_t>(m.id) == id) return &m;
  }
  return nullptr;
}

std::size_t Encoder::finish(MessageId id, std::span<std::uint8_t> payload, FrameBuffer& out) noexcept {
  const MessageInfo& info = info_of(id);
  std::size_t length = info.length;
  while (length > 1 && payload[length - 1] == 0) --length;  // trailing-zero truncation (v2)
  const auto msgid = static_cast<std::uint32_t>(id);
  out[0] = kMagicV2;
  out[1] = static_cast<std::uint8_t>(length);
  out[2] = 0;  // incompat_flags: unsigned
  out[3] = 0;  // compat_flags
  out[4] = seq_++;
  out[5] = sysid_;
  out[6] = compid_;
  out[7] = static_cast<std::uint8_t>(msgid & 0xFF);
  out[8] = static_cast<std::uint8_t>((msgid >> 8) & 0xFF);
  out[9] = static_cast<std::uint8_t>((msgid >> 16) & 0xFF);
  std::memcpy(out.data() + kHeaderBytes, payload.data(), length);
  std::uint16_t crc = crc_x25(std::span<const std::uint8_t>(out.data() + 1, kHeaderBytes - 1 + length));
  crc = crc_accumulate(info.crc_extra, crc);
  out[kHeaderBytes + length] = static_cast<std::uint8_t>(crc & 0xFF);
  out[kHeaderBytes + length + 1] = static_cast<std::uint8_t>(crc >> 8);
  return kHeaderBytes + length + kChecksumBytes;
}

std::size_t Encoder::encode(const Heartbeat& m, FrameBuffer& out) noexcept {
  std::array<std::uint8_t, kMaxPayloadBytes> p{};
  Writer w(p);
  w.u32(m.custom_mode);
  w.u8(m.type);
  w.u8(m.autopilot);
  w.u8(m.base_mode);
  w.u8(m.system_status);
  w.u8(m.mavlink_version);
  return finish(MessageId::heartbeat, p, out);
}

std::size_t Encoder::encode(const ManualControl& m, FrameBuffer& out) noexcept {
  std::array<std::uint8_t, kMaxPayloadBytes> p{};
  Writer w(p);
  w.i16(m.x);
  w.i16(m.y);
  w.i16(m.z);
  w.i16(m.r);
  w.u16(m.buttons);
  w.u8(m.target);
  w.u16(m.buttons2);  // extensions: buttons2; enabled_extensions, s, t, aux1..6 stay zero
  return finish(MessageId::manual_control, p, out);
}

std::size_t Encoder::encode(const LocalPositionNed& m, FrameBuffer& out) noexcept {
  std::array<std::uint8_t, kMaxPayloadBytes> p{};
  Writer w(p);
  w.u32(m.time_boot_ms);
  for (const float v : {m.x, m.y, m.z, m.vx, m.vy, m.vz}) w.f32(v);
  return finish(MessageId::local_position_ned, p, out);
}

std::size_t Encoder::encode(const Odometry& m, FrameBuffer& out) noexcept {
  std::array<std::uint8_t, kMaxPayloadBytes> p{};
  Writer w(p);
  w.u64(m.time_usec);
  for (const float v : {m.x, m.y, m.z}) w.f32(v);
  w.f32s(m.q);
  for (const float v : {m.vx, m.vy, m.vz, m.rollspeed, m.pitchspeed, m.yawspeed}) w.f32(v);
  w.f32s(m.pose_covariance);
  w.f32s(m.velocity_covariance);
  w.u8(m.frame_id);
  w.u8(m.child_frame_id);
  w.u8(m.reset_counter);
  w.u8(m.estimator_type);
  w.i8(m.quality);
  return finish(MessageId::odometry, p, out);
}

std::size_t Encoder::encode(const SetPositionTargetLocalNed& m, FrameBuffer& out) noexcept {
  std::array<std::uint8_t, kMaxPayloadBytes> p{};
  Writer w(p);
  w.u32(m.time_boot_ms);
  for (const float v : {m.x, m.y, m.z, m.vx, m.vy, m.vz, m.afx, m.afy, m.afz, m.yaw, m.yaw_rate}) w.f32(v);
  w.u16(m.type_mask);
  w.u8(m.target_system);
  w.u8(m.target_component);
  w.u8(m.coordinate_frame);
  return finish(MessageId::set_position_target_local_ned, p, out);
}

std::size_t Encoder::encode(const CommandLong& m, FrameBuffer& out) noexcept {
  std::array<std::uint8_t, kMaxPayloadBytes> p{};
  Writer w(p);
  w.f32s(m.param);
  w.u16(m.command);
  w.u8(m.target_system);
  w.u8(m.target_component);
  w.u8(m.confirmation);
  return finish(MessageId::command_long, p, out);
}

std::size_t Encoder::encode(const CommandAck& m, FrameBuffer& out) noexcept {
  std::array<std::uint8_t, kMaxPayloadBytes> p{};
  Writer w(p);
  w.u16(m.command);
  w.u8(m.result);
  return finish(MessageId::command_ack, p, out);
}

std::size_t Parser::next(std::span<const std::uint8_t> rest) noexcept {
  const std::uint8_t first = rest[0];
  if (first != kMagicV2 && first != kMagicV1) {
    std::size_t n = 1;
    while (n < rest.size() && rest[n] != kMagicV2 && rest[n] != kMagicV1) ++n;
    counters_.skipped_bytes += n;
    return n;
  }
  if (first == kMagicV1) {
    // v1: 0xFE len seq sys comp msgid payload crc (8 + len bytes). Counted (and skipped whole) only when its
    // checksum verifies; otherwise the 0xFE was noise (or a v1 frame of an id we do not know).
    const std::size_t v1_total = rest.size() >= 2 ? 8 + static_cast<std::size_t>(rest[1]) : 0;
    const MessageInfo* v1_info = rest.size() >= 6 ? find_message(rest[5]) : nullptr;
    if (v1_total == 0 || rest.size() < v1_total || v1_info == nullptr) {
      ++counters_.skipped_bytes;
      return 1;
    }
    const std::uint16_t crc = crc_accumulate(v1_info->crc_extra, crc_x25(rest.subspan(1, v1_total - 3)));
    if (crc != static_cast<std::uint16_t>(rest[v1_total - 2] | (rest[v1_total - 1] << 8))) {
      ++counters_.skipped_bytes;
      return 1;
    }
    ++counters_.v1_frames;
    return v1_total;
  }
  if (rest.size() < kHeaderBytes + kChecksumBytes) {
    ++counters_.truncated;
    return rest.size();
  }
  const std::size_t length = rest[1];
  const std::uint8_t incompat = rest[2];
  const bool is_signed = (incompat & kIncompatSigned) != 0;
  if ((incompat & ~kIncompatSigned) != 0) {
    ++counters_.bad_flags;
    return 1;  // not a frame we can read: resynchronise at the next magic byte
  }
  const std::size_t total = kHeaderBytes + length + kChecksumBytes + (is_signed ? kSignatureBytes : 0);
  if (rest.size() < total) {
    ++counters_.truncated;
    return 1;
  }
  const std::uint32_t msgid = static_cast<std::uint32_t>(rest[7]) |
                              (static_cast<std::uint32_t>(rest[8]) << 8) |
                              (static_cast<std::uint32_t>(rest[9]) << 16);
  const MessageInfo* info = find_message(msgid);
  if (info == nullptr) {
    ++counters_.unknown_id;  // its checksum cannot be checked; skip what its header says it spans
    return total;
  }
  std::uint16_t crc = crc_x25(rest.subspan(1, kHeaderBytes - 1 + length));
  crc = crc_accumulate(info->crc_extra, crc);
  const std::uint16_t sent =
      static_cast<std::uint16_t>(rest[kHeaderBytes + length] | (rest[kHeaderBytes + length + 1] << 8));
  if (crc != sent) {
    ++counters_.bad_crc;
    return 1;
  }
  if (is_signed) {
    ++counters_.signed_frames;
    return total;
  }
  frame_.header = {static_cast<std::uint8_t>(length), incompat, rest[3], rest[4], rest[5], rest[6], msgid};
  frame_.info = info;
  std::fill(frame_.payload.begin(), frame_.payload.end(), std::uint8_t{0});
  std::copy_n(rest.begin() + kHeaderBytes, length, frame_.payload.begin());
  ++counters_.frames;
  ready_ = true;
  return total;
}

bool decode(const Frame& frame, Heartbeat& out) noexcept {
  if (!is(frame, MessageId::heartbeat)) return false;
  Reader r(frame.payload);
  out.custom_mode = r.u32();
  out.type = r.u8();
  out.autopilot = r.u8();
  out.base_mode = r.u8();
  out.system_status = r.u8();
  out.mavlink_version = r.u8();
  return true;
}

bool decode(const Frame& frame, ManualControl& out) noexcept {
  if (!is(frame, MessageId::manual_control)) return false;
  Reader r(frame.payload);
  out.x = r.i16();
  out.y = r.i16();
  out.z = r.i16();
  out.r = r.i16();
  out.buttons = r.u16();
  out.target = r.u8();
  out.buttons2 = r.u16();
  return true;
}

bool decode(const Frame& frame, LocalPositionNed& out) noexcept {
  if (!is(frame, MessageId::local_position_ned)) return false;
  Reader r(frame.payload);
  out.time_boot_ms = r.u32();
  out.x = r.f32();
  out.y = r.f32();
  out.z = r.f32();
  out.vx = r.f32();
  out.vy = r.f32();
  out.vz = r.f32();
  return true;
}

bool decode(const Frame& frame, Odometry& out) noexcept {
  if (!is(frame, MessageId::odometry)) return false;
  Reader r(frame.payload);
  out.time_usec = r.u64();
  out.x = r.f32();
  out.y = r.f32();
  out.z = r.f32();
  r.f32s(out.q);
  out.vx = r.f32();
  out.vy = r.f32();
  out.vz = r.f32();
  out.rollspeed = r.f32();
  out.pitchspeed = r.f32();
  out.yawspeed = r.f32();
  r.f32s(out.pose_covariance);
  r.f32s(out.velocity_covariance);
  out.frame_id = r.u8();
  out.child_frame_id = r.u8();
  out.reset_counter = r.u8();
  out.estimator_type = r.u8();
  out.quality = r.i8();
  return true;
}

bool decode(const Frame& frame, SetPositionTargetLocalNed& out) noexcept {
  if (!is(frame, MessageId::set_position_target_local_ned)) return false;
  Reader r(frame.payload);
  out.time_boot_ms = r.u32();
  for (float* v : {&out.x, &out.y, &out.z, &out.vx, &out.vy, &out.vz, &out.afx, &out.afy, &out.afz, &out.yaw,
                   &out.yaw_rate})
    *v = r.f32();
  out.type_mask = r.u16();
  out.target_system = r.u8();
  out.target_component = r.u8();
  out.coordinate_frame = r.u8();
  return true;
}

bool decode(const Frame& frame, CommandLong& out) noexcept {
  if (!is(frame, MessageId::command_long)) return false;
  Reader r(frame.payload);
  r.f32s(out.param);
  out.command = r.u16();
  out.target_system = r.u8();
  out.target_component = r.u8();
  out.confirmation = r.u8();
  return true;
}

bool decode(const Frame& frame, CommandAck& out) noexcept {
  if (!is(frame, MessageId::command_ack)) return false;
  Reader r(frame.payload);
  out.command = r.u16();
  out.result = r.u8();
  return true;
}

}  // namespace safeteleop::bridge::mavlink
