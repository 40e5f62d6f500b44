#pragma once
// The WebSocket protocol of `safeteleop serve` (docs/serve.md): what a page may send, validated
// strictly, and the limits that go with it. Every message is one JSON object, text frame, at most
// kMaxClientMessageBytes; unknown types, unknown keys, wrong types, non-finite numbers and values out
// of range are rejected with a one-line reason (the server logs it and answers {"type":"error"}).
//
//   {"type":"input","h":[hx,hy,hz],"seq":N,"source":"keyboard"|"gamepad","stop":false}
//        virtual stick deflection h in [-1, 1]^3 (x forward, y left, z up); seq increasing;
//        stop = true re-anchors the handle at the current velocity (rate mapping)
//   {"type":"method","method":"svm"}          switch the assistance method live
//   {"type":"pause","paused":true}            pause / resume the simulation
//   {"type":"reset"}                          back to the scenario's initial state
//   {"type":"load","scenario":"ch4-..."}      another shipped scenario, by name (not a path)
//   {"type":"mapping","mapping":"velocity"|"rate"|"position"}   the HMI mapping (live_sim.hpp)
//   {"type":"save"}                           write log.csv, summary.json, figures into --out

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/core/types.hpp"

namespace safeteleop::serve {

inline constexpr std::size_t kMaxClientMessageBytes = 4096;

enum class InputSource : std::uint8_t { keyboard, gamepad };
/// How the stick deflection h becomes the operator's acceleration command (live_sim.hpp).
enum class Mapping : std::uint8_t {
  velocity,  ///< default: h sets the velocity reference v_ref = k_v h, a_h = (v_ref − v) / tau (clipped)
  rate,      ///< thesis (3.14) exactly: a_h = k_m dh/dt, k_m = the velocity limit per axis
  position,  ///< a_h = a_max h (spring-centred joystick)
};
[[nodiscard]] const char* to_string(InputSource source) noexcept;
[[nodiscard]] const char* to_string(Mapping mapping) noexcept;

struct ClientMessage {
  enum class Type : std::uint8_t { input, method, pause, reset, load, mapping, save };
  Type type = Type::input;
  // input
  Vec3 h = Vec3::Zero();
  std::uint64_t seq = 0;
  InputSource source = InputSource::keyboard;
  bool stop = false;
  // method / pause / load / mapping
  assist::Method method = assist::kDefaultMethod;
  bool paused = false;
  std::string scenario;
  Mapping mapping = Mapping::velocity;
};

/// Parses and validates one client message. Returns false with `error` set (one line) when the
/// message is rejected.
[[nodiscard]] bool parse_client_message(std::string_view text, ClientMessage& out, std::string& error);

/// A scenario name as the page may send it: 1-64 characters of [A-Za-z0-9._-], not starting with '.'.
[[nodiscard]] bool valid_scenario_name(std::string_view name) noexcept;

}  // namespace safeteleop::serve
