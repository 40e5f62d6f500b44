#pragma once
// MAVLink v2 on the wire: the frames the bridge sends and reads, encoded and decoded by hand (no MAVLink
// library is packaged for Debian; tests/bridge checks every message byte for byte against the npm package
// node-mavlink, an independent implementation).
//
// Frame (https://mavlink.io/en/guide/serialization.html):
//   0xFD | len | incompat_flags | compat_flags | seq | sysid | compid | msgid (3 bytes LE) | payload[len]
//   | checksum (2 bytes LE) [| signature (13 bytes) when incompat_flags & 0x01]
// The payload holds the base fields sorted by size (largest first, stable), then the extension fields in
// declaration order; trailing zero bytes are truncated on send (at least one byte is kept) and restored as
// zeros on receive. Checksum: CRC-16/MCRF4XX (X.25) over everything after the magic byte, then over the
// message's crc_extra.
//
// Only the messages of the bridge are known (kMessages); a frame with another id is counted and dropped.
// Signed frames are dropped (no key is configured: a signature cannot be verified), as are v1 frames
// (0xFE) and frames with unknown incompatibility flags. Everything here is noexcept and allocation-free.
// Units on the wire are MAVLink's (NED, m, m/s, m/s²); frames.hpp converts at the edge.

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace safeteleop::bridge::mavlink {

inline constexpr std::uint8_t kMagicV2 = 0xFD;
inline constexpr std::uint8_t kMagicV1 = 0xFE;
inline constexpr std::size_t kHeaderBytes = 10;  ///< magic .. msgid
inline constexpr std::size_t kChecksumBytes = 2;
inline constexpr std::size_t kSignatureBytes = 13;
inline constexpr std::size_t kMaxPayloadBytes = 255;
inline constexpr std::size_t kMaxFrameBytes =
    kHeaderBytes + kMaxPayloadBytes + kChecksumBytes + kSignatureBytes;
inline constexpr std::uint8_t kIncompatSigned = 0x01;
using FrameBuffer = std::array<std::uint8_t, kMaxFrameBytes>;

/// CRC-16/MCRF4XX (the X.25 CRC of MAVLink): init 0xFFFF, reflected polynomial 0x1021, no final xor.
[[nodiscard]] std::uint16_t crc_accumulate(std::uint8_t byte, std::uint16_t crc) noexcept;
[[nodiscard]] std::uint16_t crc_x25(std::span<const std::uint8_t> bytes, std::uint16_t crc = 0xFFFF) noexcept;

/// Message ids (common.xml / minimal.xml).
enum class MessageId : std::uint32_t {
  heartbeat = 0,
  local_position_ned = 32,
  manual_control = 69,
  command_long = 76,
  command_ack = 77,
  set_position_target_local_ned = 84,
  odometry = 331,
};

struct MessageInfo {
  MessageId id;
  std::uint8_t crc_extra;
  std::uint8_t base_length;  ///< payload bytes of the base fields (the crc_extra covers only these)
  std::uint8_t length;       ///< with every extension field this codec knows
  const char* name;
};
/// The messages this codec knows; nullptr for any other id.
[[nodiscard]] const MessageInfo* find_message(std::uint32_t id) noexcept;

// ---- enum values used by the bridge (common.xml) ----
inline constexpr std::uint8_t kMavTypeQuadrotor = 2;
inline constexpr std::uint8_t kMavTypeGcs = 6;
inline constexpr std::uint8_t kMavTypeOnboardController = 18;
inline constexpr std::uint8_t kMavAutopilotGeneric = 0;
inline constexpr std::uint8_t kMavAutopilotInvalid = 8;
inline constexpr std::uint8_t kMavStateActive = 4;
inline constexpr std::uint8_t kMavModeFlagSafetyArmed = 0x80;
inline constexpr std::uint8_t kMavModeFlagCustomModeEnabled = 0x01;
inline constexpr std::uint8_t kMavFrameLocalNed = 1;
inline constexpr std::uint8_t kMavFrameBodyFrd = 12;
inline constexpr std::uint8_t kMavFrameLocalFrd = 20;
inline constexpr std::uint16_t kMavCmdComponentArmDisarm = 400;
inline constexpr std::uint16_t kMavCmdDoSetMode = 176;
/// SET_POSITION_TARGET_LOCAL_NED.type_mask bits: 1 = ignore that field.
inline constexpr std::uint16_t kIgnorePosition = 0x0007;
inline constexpr std::uint16_t kIgnoreVelocity = 0x0038;
inline constexpr std::uint16_t kIgnoreAcceleration = 0x01C0;
inline constexpr std::uint16_t kForceSetpoint = 0x0200;
inline constexpr std::uint16_t kIgnoreYaw = 0x0400;
inline constexpr std::uint16_t kIgnoreYawRate = 0x0800;
/// Acceleration only (position, velocity, yaw and yaw rate ignored): 0x0C3F (interfaces.md).
inline constexpr std::uint16_t kTypeMaskAccelerationOnly =
    kIgnorePosition | kIgnoreVelocity | kIgnoreYaw | kIgnoreYawRate;
inline constexpr std::uint16_t kTypeMaskVelocityOnly =
    kIgnorePosition | kIgnoreAcceleration | kIgnoreYaw | kIgnoreYawRate;
inline constexpr std::uint16_t kTypeMaskPositionOnly =
    kIgnoreVelocity | kIgnoreAcceleration | kIgnoreYaw | kIgnoreYawRate;
/// MANUAL_CONTROL: INT16_MAX marks an axis as invalid (not sent).
inline constexpr std::int16_t kManualAxisInvalid = 32767;

// ---- messages (field names and order as in common.xml) ----
struct Heartbeat {
  std::uint32_t custom_mode = 0;
  std::uint8_t type = kMavTypeOnboardController;
  std::uint8_t autopilot = kMavAutopilotInvalid;
  std::uint8_t base_mode = 0;
  std::uint8_t system_status = kMavStateActive;
  std::uint8_t mavlink_version = 3;
};
struct ManualControl {
  std::uint8_t target = 0;
  std::int16_t x = 0;  ///< pitch stick, forward positive, [-1000, 1000]
  std::int16_t y = 0;  ///< roll stick, right positive
  std::int16_t z = 0;  ///< thrust / vertical (QGroundControl: 0 .. 1000, centre 500)
  std::int16_t r = 0;  ///< yaw stick, clockwise positive
  std::uint16_t buttons = 0;
  std::uint16_t buttons2 = 0;  ///< extension
};
struct LocalPositionNed {
  std::uint32_t time_boot_ms = 0;
  float x = 0, y = 0, z = 0;     ///< m, NED
  float vx = 0, vy = 0, vz = 0;  ///< m/s, NED
};
struct Odometry {
  std::uint64_t time_usec = 0;
  float x = 0, y = 0, z = 0;              ///< m, in frame_id
  std::array<float, 4> q{1.0F, 0, 0, 0};  ///< w, x, y, z: body (child_frame_id) to frame_id
  float vx = 0, vy = 0, vz = 0;           ///< m/s, in child_frame_id
  float rollspeed = 0, pitchspeed = 0, yawspeed = 0;
  std::array<float, 21> pose_covariance{};  ///< NaN in [0]: unknown
  std::array<float, 21> velocity_covariance{};
  std::uint8_t frame_id = kMavFrameLocalNed;
  std::uint8_t child_frame_id = kMavFrameBodyFrd;
  std::uint8_t reset_counter = 0;   ///< extension
  std::uint8_t estimator_type = 0;  ///< extension
  std::int8_t quality = 0;          ///< extension
};
struct SetPositionTargetLocalNed {
  std::uint32_t time_boot_ms = 0;
  float x = 0, y = 0, z = 0;
  float vx = 0, vy = 0, vz = 0;
  float afx = 0, afy = 0, afz = 0;
  float yaw = 0, yaw_rate = 0;
  std::uint16_t type_mask = kTypeMaskAccelerationOnly;
  std::uint8_t target_system = 1;
  std::uint8_t target_component = 1;
  std::uint8_t coordinate_frame = kMavFrameLocalNed;
};
struct CommandLong {
  std::array<float, 7> param{};
  std::uint16_t command = 0;
  std::uint8_t target_system = 1;
  std::uint8_t target_component = 1;
  std::uint8_t confirmation = 0;
};
struct CommandAck {
  std::uint16_t command = 0;
  std::uint8_t result = 0;
};

/// Who sent a frame and its sequence number.
struct Header {
  std::uint8_t payload_length = 0;
  std::uint8_t incompat_flags = 0;
  std::uint8_t compat_flags = 0;
  std::uint8_t seq = 0;
  std::uint8_t sysid = 0;
  std::uint8_t compid = 0;
  std::uint32_t msgid = 0;
};

/// A checked frame: its header and the payload zero-extended to the message's known length.
struct Frame {
  Header header;
  const MessageInfo* info = nullptr;
  std::array<std::uint8_t, kMaxPayloadBytes> payload{};
};

/// Encodes frames from one (sysid, compid), numbering them with its own sequence counter.
class Encoder {
 public:
  Encoder(std::uint8_t sysid, std::uint8_t compid) noexcept : sysid_(sysid), compid_(compid) {}
  /// Each writes one frame into `out` and returns its size in bytes.
  std::size_t encode(const Heartbeat& m, FrameBuffer& out) noexcept;
  std::size_t encode(const ManualControl& m, FrameBuffer& out) noexcept;
  std::size_t encode(const LocalPositionNed& m, FrameBuffer& out) noexcept;
  std::size_t encode(const Odometry& m, FrameBuffer& out) noexcept;
  std::size_t encode(const SetPositionTargetLocalNed& m, FrameBuffer& out) noexcept;
  std::size_t encode(const CommandLong& m, FrameBuffer& out) noexcept;
  std::size_t encode(const CommandAck& m, FrameBuffer& out) noexcept;
  [[nodiscard]] std::uint8_t sysid() const noexcept { return sysid_; }
  [[nodiscard]] std::uint8_t compid() const noexcept { return compid_; }
  [[nodiscard]] std::uint8_t next_seq() const noexcept { return seq_; }

 private:
  std::size_t finish(MessageId id, std::span<std::uint8_t> payload, FrameBuffer& out) noexcept;
  std::uint8_t sysid_;
  std::uint8_t compid_;
  std::uint8_t seq_ = 0;
};

/// What the parser dropped, by cause (every byte of a datagram is accounted for by a frame or a cause).
struct ParserCounters {
  std::uint64_t frames = 0;         ///< valid frames of known messages delivered
  std::uint64_t bad_crc = 0;        ///< checksum mismatch (a frame start was found; its bytes are skipped)
  std::uint64_t truncated = 0;      ///< a datagram ended inside a frame
  std::uint64_t unknown_id = 0;     ///< checksum unverifiable (crc_extra unknown): the frame is skipped
  std::uint64_t signed_frames = 0;  ///< signed (cannot be verified without a key): dropped
  std::uint64_t bad_flags = 0;      ///< unknown incompatibility flags: dropped
  std::uint64_t v1_frames = 0;      ///< MAVLink 1 frames (checksum verified): dropped
  std::uint64_t skipped_bytes = 0;  ///< bytes before a magic byte (noise)
  [[nodiscard]] std::uint64_t dropped() const noexcept {
    return bad_crc + truncated + unknown_id + signed_frames + bad_flags + v1_frames;
  }
};

/// Splits one UDP datagram into frames. A datagram may hold several frames back to back (as MAVLink
/// routers send them); bytes outside frames are skipped to the next magic byte.
class Parser {
 public:
  /// Calls on_frame(const Frame&) for every valid frame of a known message, in order.
  template <typename OnFrame>
  void parse_datagram(std::span<const std::uint8_t> datagram, OnFrame&& on_frame) noexcept {
    std::size_t i = 0;
    while (i < datagram.size()) {
      const std::size_t used = next(datagram.subspan(i));
      if (used == 0) break;
      i += used;
      if (ready_) {
        ready_ = false;
        on_frame(static_cast<const Frame&>(frame_));
      }
    }
  }
  [[nodiscard]] const ParserCounters& counters() const noexcept { return counters_; }

 private:
  /// Consumes bytes from the start of `rest`; sets ready_ when frame_ holds a frame. Returns bytes used.
  std::size_t next(std::span<const std::uint8_t> rest) noexcept;
  Frame frame_;
  bool ready_ = false;
  ParserCounters counters_;
};

/// Decoders: true when `frame` is that message (missing extension bytes read as zero).
bool decode(const Frame& frame, Heartbeat& out) noexcept;
bool decode(const Frame& frame, ManualControl& out) noexcept;
bool decode(const Frame& frame, LocalPositionNed& out) noexcept;
bool decode(const Frame& frame, Odometry& out) noexcept;
bool decode(const Frame& frame, SetPositionTargetLocalNed& out) noexcept;
bool decode(const Frame& frame, CommandLong& out) noexcept;
bool decode(const Frame& frame, CommandAck& out) noexcept;

}  // namespace safeteleop::bridge::mavlink
