#include "safeteleop/bridge/joystick.hpp"

#include <SDL.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "safeteleop/core/error.hpp"

namespace safeteleop::bridge {

namespace {
SDL_GameControllerAxis axis_of(const std::string& name) noexcept {
  return SDL_GameControllerGetAxisFromString(name.c_str());
}
}  // namespace

void JoystickOptions::validate() const {
  for (const auto& [field, a] : {std::pair{"pilot.axes.forward", &forward},
                                 std::pair{"pilot.axes.left", &left}, std::pair{"pilot.axes.up", &up}}) {
    require(axis_of(a->axis) != SDL_CONTROLLER_AXIS_INVALID, field,
            "must be a game-controller axis: leftx, lefty, rightx, righty, lefttrigger, righttrigger",
            a->axis);
  }
  require(hold_button.empty() ||
              SDL_GameControllerGetButtonFromString(hold_button.c_str()) != SDL_CONTROLLER_BUTTON_INVALID,
          "pilot.hold_button",
          "must be a game-controller button (a, b, x, y, back, start, leftshoulder, ...) or \"\"",
          hold_button);
  require(std::isfinite(rumble_threshold) && rumble_threshold >= 0.0 && rumble_threshold <= 1.0,
          "pilot.rumble_threshold", "must be in [0, 1]", rumble_threshold);
}

struct JoystickPilotLink::Impl {
  SDL_GameController* controller = nullptr;
  SDL_GameControllerAxis forward = SDL_CONTROLLER_AXIS_INVALID, left = SDL_CONTROLLER_AXIS_INVALID,
                         up = SDL_CONTROLLER_AXIS_INVALID;
  SDL_GameControllerButton hold = SDL_CONTROLLER_BUTTON_INVALID;
  void close() noexcept {
    if (controller != nullptr) SDL_GameControllerClose(controller);
    controller = nullptr;
  }
};

JoystickPilotLink::JoystickPilotLink(const JoystickOptions& options)
    : impl_(std::make_unique<Impl>()), options_(options) {
  options_.validate();
  SDL_SetHint(SDL_HINT_JOYSTICK_ALLOW_BACKGROUND_EVENTS,
              "1");  // no window: every device is "in the background"
  if (SDL_InitSubSystem(SDL_INIT_GAMECONTROLLER) != 0)
    throw std::runtime_error(std::string("pilot: cannot initialise SDL's game controllers: ") +
                             SDL_GetError());
  // No event queue: the state is read directly each poll (SDL_GameControllerUpdate also detects
  // hot-plugging).
  SDL_GameControllerEventState(SDL_IGNORE);
  SDL_JoystickEventState(SDL_IGNORE);
  impl_->forward = axis_of(options_.forward.axis);
  impl_->left = axis_of(options_.left.axis);
  impl_->up = axis_of(options_.up.axis);
  if (!options_.hold_button.empty())
    impl_->hold = SDL_GameControllerGetButtonFromString(options_.hold_button.c_str());
}

JoystickPilotLink::~JoystickPilotLink() {
  impl_->close();
  SDL_QuitSubSystem(SDL_INIT_GAMECONTROLLER);
}

bool JoystickPilotLink::connected() const noexcept {
  return impl_->controller != nullptr && SDL_GameControllerGetAttached(impl_->controller) == SDL_TRUE;
}

std::string JoystickPilotLink::controller_name() const {
  if (!connected()) return {};
  const char* name = SDL_GameControllerName(impl_->controller);
  return name != nullptr ? name : "game controller";
}

void JoystickPilotLink::poll(double now, PilotSample& newest) noexcept {
  SDL_GameControllerUpdate();
  if (impl_->controller != nullptr && SDL_GameControllerGetAttached(impl_->controller) != SDL_TRUE) {
    impl_->close();  // unplugged: the samples stop, the bridge brakes after pilot_timeout
    last_rumble_ = 0.0;
  }
  if (impl_->controller == nullptr) {
    for (int i = 0; i < SDL_NumJoysticks(); ++i) {
      if (SDL_IsGameController(i) != SDL_TRUE) continue;
      impl_->controller = SDL_GameControllerOpen(i);
      if (impl_->controller != nullptr) {
        ++connects_;
        break;
      }
    }
    if (impl_->controller == nullptr) return;
  }
  const auto read = [&](SDL_GameControllerAxis axis, bool negate) {
    const double h = std::clamp(SDL_GameControllerGetAxis(impl_->controller, axis) / 32767.0, -1.0, 1.0);
    return negate ? -h : h;
  };
  newest.stick = Vec3(read(impl_->forward, options_.forward.negate), read(impl_->left, options_.left.negate),
                      read(impl_->up, options_.up.negate));
  newest.hold = impl_->hold != SDL_CONTROLLER_BUTTON_INVALID &&
                SDL_GameControllerGetButton(impl_->controller, impl_->hold) == 1;
  newest.t_received = now;
  ++newest.samples;
  ++counters_.accepted;
}

void JoystickPilotLink::cue(double strength) noexcept {
  if (!options_.rumble || impl_->controller == nullptr) return;
  const double s =
      std::isfinite(strength) && strength >= options_.rumble_threshold ? std::min(strength, 1.0) : 0.0;
  if (s == 0.0 && last_rumble_ == 0.0) return;
  // Refreshed every cycle while correcting (a 200 ms effect outlives a missed cycle), stopped once when it
  // ends.
  const auto level = static_cast<Uint16>(std::lround(s * 65535.0));
  if (SDL_GameControllerRumble(impl_->controller, level, level, s > 0.0 ? 200 : 0) == 0) ++rumble_commands_;
  last_rumble_ = s;
}

}  // namespace safeteleop::bridge
