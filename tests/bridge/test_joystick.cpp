// The game-controller pilot against SDL2's own virtual controller (SDL_JoystickAttachVirtualEx, headless):
// axes reach the assistant as the mapped acceleration, the hold button brakes, unplugging stops the samples
// and plugging back reconnects, and the rumble callback sees the cue while the assistant corrects and not
// otherwise.
#include "safeteleop/bridge/joystick.hpp"

#include <gtest/gtest.h>

#include <SDL.h>

#include <memory>
#include <vector>

namespace safeteleop::bridge {
namespace {

struct RumbleLog {
  std::vector<std::pair<Uint16, Uint16>> calls;
};
int SDLCALL rumble(void* userdata, Uint16 low, Uint16 high) {
  static_cast<RumbleLog*>(userdata)->calls.emplace_back(low, high);
  return 0;
}

/// A virtual game controller (the SDL_JOYSTICK_TYPE_GAMECONTROLLER layout: SDL maps it as a standard
/// controller).
class VirtualController {
 public:
  explicit VirtualController(RumbleLog* log) {
    SDL_SetHint(SDL_HINT_JOYSTICK_ALLOW_BACKGROUND_EVENTS, "1");
    EXPECT_EQ(SDL_InitSubSystem(SDL_INIT_GAMECONTROLLER), 0) << SDL_GetError();
    SDL_VirtualJoystickDesc desc{};
    desc.version = SDL_VIRTUAL_JOYSTICK_DESC_VERSION;
    desc.type = SDL_JOYSTICK_TYPE_GAMECONTROLLER;
    desc.naxes = SDL_CONTROLLER_AXIS_MAX;
    desc.nbuttons = SDL_CONTROLLER_BUTTON_MAX;
    desc.name = "safeteleop test controller";
    desc.userdata = log;
    desc.Rumble = rumble;
    device_ = SDL_JoystickAttachVirtualEx(&desc);
    EXPECT_GE(device_, 0) << SDL_GetError();
    joystick_ = SDL_JoystickOpen(device_);
    EXPECT_NE(joystick_, nullptr) << SDL_GetError();
  }
  ~VirtualController() {
    detach();
    SDL_QuitSubSystem(SDL_INIT_GAMECONTROLLER);
  }
  void axis(SDL_GameControllerAxis a, Sint16 value) { SDL_JoystickSetVirtualAxis(joystick_, a, value); }
  void button(SDL_GameControllerButton b, bool down) {
    SDL_JoystickSetVirtualButton(joystick_, b, down ? 1 : 0);
  }
  void detach() {
    if (joystick_ != nullptr) SDL_JoystickClose(joystick_);
    joystick_ = nullptr;
    if (device_ >= 0) {
      // The device index may have moved: find the virtual one.
      for (int i = 0; i < SDL_NumJoysticks(); ++i) {
        if (SDL_JoystickIsVirtual(i) == SDL_TRUE) SDL_JoystickDetachVirtual(i);
      }
    }
    device_ = -1;
  }

 private:
  int device_ = -1;
  SDL_Joystick* joystick_ = nullptr;
};

struct StillVehicle final : VehicleLink {
  State state{};
  LinkCounters c;
  void poll(double now, VehicleSample& newest) noexcept override {
    newest.state = state;
    newest.t_received = now;
    ++newest.samples;
  }
  void send(double, const Setpoint&) noexcept override {}
  const LinkCounters& counters() const noexcept override { return c; }
  const char* name() const noexcept override { return "still"; }
};

TEST(Joystick, AxesReachTheAssistantAndTheRumbleFollowsTheCorrection) {
  RumbleLog log;
  VirtualController pad(&log);
  auto link = std::make_unique<JoystickPilotLink>(JoystickOptions{});
  JoystickPilotLink* joystick = link.get();
  auto vehicle = std::make_unique<StillVehicle>();
  StillVehicle* v = vehicle.get();
  assist::Options o;
  o.deadline_us = 1e6;
  BridgeOptions b;
  b.stick.dead_zone = 0.0;
  Bridge bridge(o, {geometry::Polytope::box(Vec3(3.0, -2, 0), Vec3(3.2, 2, 2.5))}, b, std::move(link),
                std::move(vehicle));
  const double Ts = bridge.period();

  // Far from the wall: right stick half up (SDL: negative y is up) = forward 0.5 → a_x = 0.5 · 2 m/s².
  v->state.p_W = Vec3(0, 0, 1);
  pad.axis(SDL_CONTROLLER_AXIS_RIGHTY, -16384);
  pad.axis(SDL_CONTROLLER_AXIS_RIGHTX, 32767);  // full right: −y_W
  pad.axis(SDL_CONTROLLER_AXIS_LEFTY, 0);
  const CycleReport& free = bridge.cycle(0.0);
  ASSERT_TRUE(joystick->connected());
  EXPECT_EQ(free.mode, Mode::assisting);
  EXPECT_NEAR(free.a_operator.x(), 2.0 * 16384.0 / 32767.0, 1e-9);
  EXPECT_NEAR(free.a_operator.y(), -0.5, 1e-9);
  EXPECT_NEAR(free.a_operator.z(), 0.0, 1e-9);
  EXPECT_FALSE(assist::is_obstacle_status(free.result.status));
  for (int k = 1; k < 5; ++k) (void)bridge.cycle(k * Ts);
  EXPECT_TRUE(log.calls.empty()) << "no rumble while nothing is corrected";

  // Flying at the wall, full forward: the assistant corrects and the controller rumbles.
  v->state.p_W = Vec3(2.4, 0, 1);
  v->state.v_W = Vec3(1.2, 0, 0);
  pad.axis(SDL_CONTROLLER_AXIS_RIGHTY, -32768);
  pad.axis(SDL_CONTROLLER_AXIS_RIGHTX, 0);
  const CycleReport& near = bridge.cycle(5 * Ts);
  ASSERT_TRUE(assist::is_obstacle_status(near.result.status)) << assist::to_string(near.result.status);
  ASSERT_FALSE(log.calls.empty());
  EXPECT_GT(log.calls.back().first, 0);
  const double expected = std::min(1.0, near.result.a_corrective.norm() / Vec3(2, 0.5, 2).norm());
  EXPECT_NEAR(log.calls.back().first / 65535.0, expected, 1.0 / 65535.0);

  // Back in free space: the rumble is stopped once (a zero call), then no more calls.
  v->state.p_W = Vec3(0, 0, 1);
  v->state.v_W = Vec3::Zero();
  pad.axis(SDL_CONTROLLER_AXIS_RIGHTY, 0);
  (void)bridge.cycle(6 * Ts);
  ASSERT_FALSE(log.calls.empty());
  EXPECT_EQ(log.calls.back().first, 0);
  const std::size_t calls = log.calls.size();
  for (int k = 7; k < 10; ++k) (void)bridge.cycle(k * Ts);
  EXPECT_EQ(log.calls.size(), calls);

  // The hold button brakes.
  v->state.v_W = Vec3(0.5, 0, 0);
  pad.button(SDL_CONTROLLER_BUTTON_A, true);
  const CycleReport& hold = bridge.cycle(10 * Ts);
  EXPECT_EQ(hold.mode, Mode::hold);
  EXPECT_NEAR(hold.a_operator.x(), -1.0, 1e-12);
  pad.button(SDL_CONTROLLER_BUTTON_A, false);

  // Unplugged: the samples stop and the bridge brakes after pilot_timeout; plugged back: it reconnects.
  pad.detach();
  double t = 11 * Ts;
  while (bridge.cycle(t).mode != Mode::pilot_lost) {
    t += Ts;
    ASSERT_LT(t, 2.0) << "the lost controller was never noticed";
  }
  EXPECT_FALSE(joystick->connected());
  RumbleLog log2;
  VirtualController again(&log2);
  again.axis(SDL_CONTROLLER_AXIS_RIGHTY, -32767);
  const CycleReport& back = bridge.cycle(t + Ts);
  EXPECT_TRUE(joystick->connected());
  EXPECT_EQ(back.mode, Mode::assisting);
  EXPECT_EQ(joystick->connects(), 2U);
}

}  // namespace
}  // namespace safeteleop::bridge
