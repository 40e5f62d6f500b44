#pragma once
// A game controller as the pilot's stick (SDL2's GameController API; docs/bridges.md): any controller SDL
// knows (Xbox, PlayStation, Switch Pro, most USB gamepads, and virtual ones), hot-plugged: when the
// controller is unplugged the samples stop (the bridge brakes after pilot_timeout) and the first controller
// that appears is opened. Mode-2 layout by default: right stick = forward / left, left stick vertical = up.
// While the assistant corrects, the controller rumbles with a strength proportional to the correction (the
// thesis's haptic cue, Sec. 3.3 / Ch. 8: the pilot feels that the assistant acts); rumble stops when the
// correction ends. poll() and cue() never block or throw; they allocate only when a controller is plugged in
// (SDL opens it).

#include <memory>
#include <string>

#include "safeteleop/bridge/bridge.hpp"

namespace safeteleop::bridge {

/// One world axis from one controller axis: "leftx", "lefty", "rightx", "righty", "lefttrigger",
/// "righttrigger" (SDL's names), optionally negated (SDL's y axes are positive down).
struct JoystickAxis {
  std::string axis;
  bool negate = false;
};

struct JoystickOptions {
  JoystickAxis forward{"righty", true};
  JoystickAxis left{"rightx", true};
  JoystickAxis up{"lefty", true};
  std::string hold_button = "a";  ///< SDL button name ("a", "b", "x", "y", "leftshoulder", ...); "" = none
  bool rumble = true;
  double rumble_threshold = 0.02;  ///< cues below this do not rumble, in [0, 1]
  void validate() const;           ///< throws InvalidArgument naming "pilot.<field>"
};

class JoystickPilotLink final : public PilotLink {
 public:
  /// Initialises SDL's game-controller subsystem (headless: no window, events of background devices allowed).
  explicit JoystickPilotLink(const JoystickOptions& options);
  ~JoystickPilotLink() override;
  void poll(double now, PilotSample& newest) noexcept override;
  void cue(double strength) noexcept override;
  [[nodiscard]] const LinkCounters& counters() const noexcept override { return counters_; }
  [[nodiscard]] const char* name() const noexcept override { return "joystick"; }
  [[nodiscard]] bool connected() const noexcept;
  [[nodiscard]] std::string controller_name() const;
  [[nodiscard]] std::uint64_t connects() const noexcept { return connects_; }
  [[nodiscard]] std::uint64_t rumble_commands() const noexcept { return rumble_commands_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  JoystickOptions options_;
  LinkCounters counters_;
  std::uint64_t connects_ = 0;
  std::uint64_t rumble_commands_ = 0;
  double last_rumble_ = 0.0;
};

}  // namespace safeteleop::bridge
