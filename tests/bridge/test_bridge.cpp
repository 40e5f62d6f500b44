// The bridge's loop and its MAVLink links: faults (stale state, lost pilot, out-of-order, duplicate,
// restarted, NaN, other targets), frames (NED at the edge, ODOMETRY body velocity), the stick mapping, and
// the real-time contract (no allocation in a cycle with datagrams waiting on real sockets).
#include "safeteleop/bridge/bridge.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <vector>

#include "alloc_counter.hpp"
#include "safeteleop/bridge/frames.hpp"
#include "safeteleop/bridge/mavlink_links.hpp"
#include "safeteleop/operator/hmi.hpp"

namespace safeteleop::bridge {
namespace {

/// In-memory links: the test decides what the newest sample is.
struct FakePilot final : PilotLink {
  PilotSample next{};
  bool deliver = true;
  double last_cue = -1.0;
  LinkCounters c;
  void poll(double now, PilotSample& newest) noexcept override {
    if (!deliver) return;
    newest.stick = next.stick;
    newest.hold = next.hold;
    newest.t_received = now;
    ++newest.samples;
  }
  void cue(double strength) noexcept override { last_cue = strength; }
  const LinkCounters& counters() const noexcept override { return c; }
  const char* name() const noexcept override { return "fake"; }
};
struct FakeVehicle final : VehicleLink {
  State state{};
  bool deliver = true;
  std::vector<Setpoint> sent;
  LinkCounters c;
  FakeVehicle() { sent.reserve(1000); }
  void poll(double now, VehicleSample& newest) noexcept override {
    if (!deliver) return;
    newest.state = state;
    newest.t_received = now;
    ++newest.samples;
  }
  void send(double, const Setpoint& s) noexcept override {
    if (sent.size() < sent.capacity()) sent.push_back(s);
  }
  const LinkCounters& counters() const noexcept override { return c; }
  const char* name() const noexcept override { return "fake"; }
};

assist::Options options() {
  assist::Options o;
  o.deadline_us = 1e6;  // sanitizer builds: no deadline fallback
  return o;
}
std::vector<geometry::Polytope> wall() {
  return {geometry::Polytope::box(Vec3(3.0, -2, 0), Vec3(3.2, 2, 2.5))};
}

struct Rig {
  FakePilot* pilot;
  FakeVehicle* vehicle;
  std::unique_ptr<Bridge> bridge;
  explicit Rig(const BridgeOptions& b = {}, std::vector<geometry::Polytope> map = wall()) {
    auto p = std::make_unique<FakePilot>();
    auto v = std::make_unique<FakeVehicle>();
    pilot = p.get();
    vehicle = v.get();
    vehicle->state.p_W = Vec3(0, 0, 1);
    bridge = std::make_unique<Bridge>(options(), std::move(map), b, std::move(p), std::move(v));
  }
};

TEST(Bridge, NothingIsSentBeforeTheFirstStateAndNothingActsOnStaleState) {
  Rig rig;
  const double Ts = rig.bridge->period();
  rig.vehicle->deliver = false;
  EXPECT_EQ(rig.bridge->cycle(0.0).mode, Mode::waiting_for_state);
  EXPECT_EQ(rig.bridge->last().setpoint.kind, Setpoint::Kind::none);
  rig.vehicle->deliver = true;
  rig.pilot->next.stick = Vec3(1, 0, 0);
  EXPECT_EQ(rig.bridge->cycle(Ts).mode, Mode::assisting);
  EXPECT_TRUE(rig.bridge->last().events & kEventFirstState);
  EXPECT_EQ(rig.bridge->last().setpoint.kind, Setpoint::Kind::acceleration);
  // The vehicle goes silent at cycle 1: within 3 cycles the bridge is in state_stale and sends zero velocity.
  rig.vehicle->deliver = false;
  int detected_at = -1;
  for (int k = 2; k < 10; ++k) {
    const CycleReport& r = rig.bridge->cycle(k * Ts);
    if (r.mode == Mode::state_stale && detected_at < 0) {
      detected_at = k;
      EXPECT_TRUE(r.events & kEventStateLost);
    }
    if (r.mode == Mode::state_stale) {
      EXPECT_EQ(r.setpoint.kind, Setpoint::Kind::velocity);
      EXPECT_EQ(r.setpoint.v_W, Vec3::Zero());
      EXPECT_FALSE(r.assistant_ran);
    }
  }
  ASSERT_GT(detected_at, 0);
  EXPECT_LE(detected_at - 1, 3) << "cycles from the last state to the detection";
  rig.vehicle->deliver = true;
  const CycleReport& back = rig.bridge->cycle(10 * Ts);
  EXPECT_EQ(back.mode, Mode::assisting);
  EXPECT_TRUE(back.events & kEventStateRecovered);
  EXPECT_EQ(rig.bridge->counters().state_lost, 1U);
}

TEST(Bridge, HoldsThePositionWhenConfigured) {
  BridgeOptions b;
  b.on_stale_state = StaleAction::hold;
  Rig rig(b);
  rig.vehicle->state.p_W = Vec3(1, 0.5, 1.2);
  (void)rig.bridge->cycle(0.0);
  rig.vehicle->deliver = false;
  const CycleReport& r = rig.bridge->cycle(1.0);
  EXPECT_EQ(r.mode, Mode::state_stale);
  EXPECT_EQ(r.setpoint.kind, Setpoint::Kind::position);
  EXPECT_EQ(r.setpoint.p_W, Vec3(1, 0.5, 1.2));
}

TEST(Bridge, ALostPilotAndTheHoldButtonBrakeThroughTheAssistant) {
  Rig rig;
  const double Ts = rig.bridge->period();
  rig.vehicle->state.v_W = Vec3(1.0, -0.2, 0.4);
  rig.pilot->next.stick = Vec3(1, 0, 0);
  (void)rig.bridge->cycle(0.0);
  rig.pilot->deliver = false;
  double t = Ts;
  while (rig.bridge->cycle(t).mode != Mode::pilot_lost) {
    t += Ts;
    ASSERT_LT(t, 1.0);
  }
  EXPECT_GT(t, rig.bridge->options().pilot_timeout - 1e-9);
  const CycleReport& r = rig.bridge->last();
  EXPECT_TRUE(r.events & kEventPilotLost);
  // a_operator = −v / τ clipped to the box: (−2, 0.4, −0.8) → x clipped at −2.
  EXPECT_NEAR(r.a_operator.x(), -2.0, 1e-12);
  EXPECT_NEAR(r.a_operator.y(), 0.4, 1e-12);
  EXPECT_NEAR(r.a_operator.z(), -0.8, 1e-12);
  EXPECT_TRUE(r.assistant_ran);
  EXPECT_EQ(r.setpoint.kind, Setpoint::Kind::acceleration);
  rig.pilot->deliver = true;
  rig.pilot->next.hold = true;
  const CycleReport& h = rig.bridge->cycle(t + Ts);
  EXPECT_EQ(h.mode, Mode::hold);
  EXPECT_TRUE(h.events & kEventPilotRecovered);
  EXPECT_NEAR(h.a_operator.x(), -2.0, 1e-12);
}

TEST(Bridge, TheStickReachesTheAssistantAsTheShapedAndScaledCommand) {
  BridgeOptions b;
  b.stick.dead_zone = 0.1;
  b.stick.expo = 0.5;
  Rig rig(b, {});  // no obstacle: the command passes (within the limits)
  rig.vehicle->state.p_W = Vec3(0, 0, 1);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const assist::Box3 box = options().acceleration;
  for (int k = 0; k < 200; ++k) {
    const Vec3 h(u(rng), u(rng), u(rng));
    rig.pilot->next.stick = h;
    const CycleReport& r = rig.bridge->cycle(k * rig.bridge->period());
    for (int i = 0; i < 3; ++i) {
      // Independent: dead zone then expo, scaled by the box edge on the larger side.
      const double m = std::max(std::abs(h(i)) - 0.1, 0.0) / 0.9;
      const double shaped = std::copysign(0.5 * m + 0.5 * m * m * m, h(i));
      const double scale = std::max(std::abs(box.lower(i)), std::abs(box.upper(i)));
      EXPECT_NEAR(r.a_operator(i), shaped * scale, 1e-12);
    }
    EXPECT_EQ(r.mode, Mode::assisting);
    EXPECT_FALSE(assist::is_obstacle_status(r.result.status));
    EXPECT_EQ(rig.pilot->last_cue, 0.0);
  }
}

TEST(Bridge, TheCueFollowsTheCorrection) {
  Rig rig;
  rig.vehicle->state.p_W = Vec3(2.4, 0, 1);  // 0.3 m from the inflated wall, flying at it
  rig.vehicle->state.v_W = Vec3(1.2, 0, 0);
  rig.pilot->next.stick = Vec3(1, 0, 0);
  const CycleReport& r = rig.bridge->cycle(0.0);
  ASSERT_TRUE(assist::is_obstacle_status(r.result.status)) << assist::to_string(r.result.status);
  EXPECT_GT(rig.pilot->last_cue, 0.0);
  EXPECT_LE(rig.pilot->last_cue, 1.0);
  EXPECT_LT(r.setpoint.a_W.x(), 0.0);  // braking, not the pilot's +2
}

TEST(StickShaping, IsOddMonotoneBoundedAndZeroInTheDeadZone) {
  for (const double d : {0.0, 0.05, 0.3, 0.5}) {
    for (const double e : {0.0, 0.3, 1.0}) {
      operators::StickShaping s{d, e};
      double previous = -2.0;
      for (int i = -2000; i <= 2000; ++i) {
        const double h = i / 1000.0;
        const double y = s.apply(h);
        EXPECT_GE(y, previous - 1e-15);
        EXPECT_LE(std::abs(y), 1.0);
        EXPECT_EQ(y, -s.apply(-h));
        if (std::abs(h) <= d) {
          EXPECT_EQ(y, 0.0);
        }
        previous = y;
      }
      EXPECT_EQ(s.apply(1.0), 1.0);
      EXPECT_EQ(s.apply(std::nan("")), 0.0);
    }
  }
  EXPECT_THROW(operators::StickShaping({0.6, 0.0}).validate(), InvalidArgument);
  EXPECT_THROW(operators::StickShaping({0.0, -0.1}).validate(), InvalidArgument);
}

TEST(MavlinkPilot, MapsManualControlAxesToWorldAxes) {
  MavlinkPilotOptions o;
  mavlink::ManualControl m;
  m.x = 1000;
  m.y = 1000;  // roll right
  m.z = 500;   // throttle centre
  EXPECT_EQ(MavlinkPilotLink::stick_of(m, o), Vec3(1, -1, 0));
  m.x = -500;
  m.y = -250;
  m.z = 1000;
  EXPECT_EQ(MavlinkPilotLink::stick_of(m, o), Vec3(-0.5, 0.25, 1));
  m.z = 0;
  EXPECT_EQ(MavlinkPilotLink::stick_of(m, o).z(), -1.0);
  m.x = mavlink::kManualAxisInvalid;
  EXPECT_EQ(MavlinkPilotLink::stick_of(m, o).x(), 0.0);
  m.z = 250;
  EXPECT_EQ(MavlinkPilotLink::stick_of(m, o).z(), -0.5);
  o.throttle_centre = 0;  // a sender of -1000..1000
  o.throttle_min = -1000;
  m.z = -1000;
  EXPECT_EQ(MavlinkPilotLink::stick_of(m, o).z(), -1.0);
  m.z = 300;
  EXPECT_EQ(MavlinkPilotLink::stick_of(m, o).z(), 0.3);
  EXPECT_THROW(MavlinkPilotOptions({.throttle_centre = -1000.0}).validate(), InvalidArgument);
}

// ---- the real links on loopback sockets ----

struct Peer {
  UdpSocket socket{Endpoint{kLoopback, 0}, "peer"};
  mavlink::Encoder encoder;
  mavlink::FrameBuffer buffer{};
  explicit Peer(std::uint8_t sysid, std::uint8_t compid) : encoder(sysid, compid) {}
  template <typename M>
  void send(const M& m, const Endpoint& to) {
    const std::size_t n = encoder.encode(m, buffer);
    ASSERT_TRUE(socket.send(std::span<const std::uint8_t>(buffer.data(), n), to));
  }
  void send_raw(const std::vector<std::uint8_t>& bytes, const Endpoint& to) {
    ASSERT_TRUE(socket.send(bytes, to));
  }
  /// Frames received within `timeout_us`.
  std::vector<mavlink::Frame> receive(std::int64_t timeout_us = 200000) {
    std::vector<mavlink::Frame> frames;
    mavlink::Parser parser;
    std::array<std::uint8_t, 2048> in{};
    Endpoint from;
    while (socket.wait_readable(timeout_us)) {
      const std::size_t n = socket.receive(in, from);
      if (n == 0) break;
      parser.parse_datagram(std::span<const std::uint8_t>(in.data(), n),
                            [&](const mavlink::Frame& f) { frames.push_back(f); });
      timeout_us = 20000;
    }
    return frames;
  }
};

void settle() {
  // Loopback delivery is immediate in practice; a short wait keeps the test independent of scheduling.
  ::usleep(20000);
}

TEST(MavlinkVehicle, ReadsNedStateAndDropsOutOfOrderDuplicateNanAndOtherSystems) {
  MavlinkVehicleOptions o;
  o.listen = Endpoint{kLoopback, 0};
  MavlinkVehicleLink link(o);
  Peer autopilot(1, 1), stranger(7, 1);
  VehicleSample s;
  autopilot.send(mavlink::LocalPositionNed{1000, 1.0F, 2.0F, -3.0F, 0.5F, -0.25F, 0.125F}, link.local());
  settle();
  link.poll(1.0, s);
  ASSERT_EQ(s.samples, 1U);
  EXPECT_EQ(s.state.p_W, Vec3(2.0, 1.0, 3.0));  // NED (n, e, d) → ENU (e, n, −d)
  EXPECT_EQ(s.state.v_W, Vec3(-0.25, 0.5, -0.125));
  autopilot.send(mavlink::LocalPositionNed{900, 9, 9, 9, 0, 0, 0}, link.local());   // older
  autopilot.send(mavlink::LocalPositionNed{1000, 9, 9, 9, 0, 0, 0}, link.local());  // same time
  const float nan = std::nanf("");
  autopilot.send(mavlink::LocalPositionNed{1100, nan, 0, 0, 0, 0, 0}, link.local());  // NaN
  stranger.send(mavlink::LocalPositionNed{1200, 9, 9, 9, 0, 0, 0}, link.local());     // another system
  autopilot.send_raw({0xFD, 0x05, 0x00, 0x00, 0x07, 0x01, 0x01, 0x20, 0x00, 0x00, 0x01, 0x02}, link.local());
  settle();
  link.poll(1.1, s);
  EXPECT_EQ(s.samples, 1U);
  EXPECT_EQ(s.state.p_W, Vec3(2.0, 1.0, 3.0));
  EXPECT_EQ(link.counters().out_of_order, 1U);
  EXPECT_EQ(link.counters().duplicates, 1U);
  EXPECT_EQ(link.counters().invalid_values, 1U);
  EXPECT_EQ(link.counters().wrong_target, 1U);
  EXPECT_EQ(link.counters().malformed, 1U);
  // The autopilot restarts: its clock starts again near zero after a silence; accepted and counted.
  autopilot.send(mavlink::LocalPositionNed{20, 0, 0, -1, 0, 0, 0}, link.local());
  settle();
  link.poll(2.0, s);
  EXPECT_EQ(s.samples, 2U);
  EXPECT_EQ(link.counters().restarts, 1U);
  EXPECT_EQ(s.state.p_W, Vec3(0, 0, 1));
}

TEST(MavlinkVehicle, RotatesTheOdometryBodyVelocityIntoTheWorld) {
  MavlinkVehicleOptions o;
  o.listen = Endpoint{kLoopback, 0};
  o.state = StateMessage::odometry;
  MavlinkVehicleLink link(o);
  Peer autopilot(1, 1);
  mavlink::Odometry od;
  od.time_usec = 5000000;
  od.x = 1;
  od.y = 0;
  od.z = -2;
  const double yaw = M_PI / 2;  // heading east: body forward = NED east
  od.q = {static_cast<float>(std::cos(yaw / 2)), 0, 0, static_cast<float>(std::sin(yaw / 2))};
  od.vx = 1.0F;  // forward in FRD
  od.child_frame_id = mavlink::kMavFrameBodyFrd;
  autopilot.send(od, link.local());
  settle();
  VehicleSample s;
  link.poll(1.0, s);
  ASSERT_EQ(s.samples, 1U);
  EXPECT_TRUE(s.state.p_W.isApprox(Vec3(0, 1, 2)));
  EXPECT_NEAR(s.state.v_W.x(), 1.0, 1e-6);  // east = +x_W
  EXPECT_NEAR(s.state.v_W.y(), 0.0, 1e-6);
  od.time_usec += 1000;
  od.frame_id = mavlink::kMavFrameBodyFrd;  // a pose in a body frame: not a world state
  autopilot.send(od, link.local());
  settle();
  link.poll(1.1, s);
  EXPECT_EQ(s.samples, 1U);
  EXPECT_EQ(link.counters().invalid_values, 1U);
}

TEST(MavlinkVehicle, SendsAccelerationOnlySetpointsInNedAndHeartbeats) {
  Peer autopilot(1, 1);
  MavlinkVehicleOptions o;
  o.listen = Endpoint{kLoopback, 0};
  o.remote = autopilot.socket.local();
  MavlinkVehicleLink link(o);
  Setpoint sp;
  sp.kind = Setpoint::Kind::acceleration;
  sp.a_W = Vec3(0.5, -1.0, 0.25);
  link.send(0.0, sp);
  sp.kind = Setpoint::Kind::velocity;
  link.send(0.1, sp);
  const std::vector<mavlink::Frame> frames = autopilot.receive();
  ASSERT_EQ(frames.size(), 3U);  // heartbeat, acceleration, velocity
  mavlink::Heartbeat hb;
  EXPECT_TRUE(mavlink::decode(frames[0], hb));
  mavlink::SetPositionTargetLocalNed a, v;
  ASSERT_TRUE(mavlink::decode(frames[1], a));
  EXPECT_EQ(a.type_mask, 0x0C3F);
  EXPECT_EQ(a.afx, -1.0F);  // north = +y_W
  EXPECT_EQ(a.afy, 0.5F);   // east = +x_W
  EXPECT_EQ(a.afz, -0.25F);
  EXPECT_EQ(a.coordinate_frame, mavlink::kMavFrameLocalNed);
  ASSERT_TRUE(mavlink::decode(frames[2], v));
  EXPECT_EQ(v.type_mask, mavlink::kTypeMaskVelocityOnly);
  EXPECT_EQ(v.vx, 0.0F);
}

TEST(MavlinkVehicle, RequestsAModeAndArmingOnlyWhenConfiguredAndReportsTheAck) {
  for (const bool configured : {false, true}) {
    Peer autopilot(1, 1);
    MavlinkVehicleOptions o;
    o.listen = Endpoint{kLoopback, 0};
    o.remote = autopilot.socket.local();
    o.command_delay = 0.0;
    if (configured) {
      o.mode = ModeRequest::px4_offboard;
      o.arm = true;
    }
    MavlinkVehicleLink link(o);
    Setpoint sp;
    sp.kind = Setpoint::Kind::acceleration;
    VehicleSample s;
    std::vector<mavlink::CommandLong> commands;
    for (int k = 0; k < 4; ++k) {
      link.send(1.5 * k, sp);
      for (const mavlink::Frame& f : autopilot.receive(50000)) {
        mavlink::CommandLong c;
        if (!mavlink::decode(f, c)) continue;
        commands.push_back(c);
        autopilot.send(mavlink::CommandAck{c.command, 0}, link.local());
      }
      settle();
      link.poll(1.5 * k + 0.1, s);
    }
    if (!configured) {
      EXPECT_TRUE(commands.empty());
      continue;
    }
    ASSERT_EQ(commands.size(), 2U);  // the mode first, then arming; each once (acknowledged)
    EXPECT_EQ(commands[0].command, mavlink::kMavCmdDoSetMode);
    EXPECT_EQ(commands[0].param[1], 6.0F);
    EXPECT_EQ(commands[1].command, mavlink::kMavCmdComponentArmDisarm);
    EXPECT_EQ(commands[1].param[0], 1.0F);
    EXPECT_EQ(link.status().last_ack_result, 0);
  }
}

// The real-time contract with the real links: a cycle with datagrams waiting (pilot and vehicle) allocates
// nothing.
TEST(Bridge, ACycleOnRealSocketsAllocatesNothing) {
  Peer gcs(255, 190), autopilot(1, 1);
  MavlinkPilotOptions po;
  po.listen = Endpoint{kLoopback, 0};
  po.remote = gcs.socket.local();
  MavlinkVehicleOptions vo;
  vo.listen = Endpoint{kLoopback, 0};
  vo.remote = autopilot.socket.local();
  auto pilot = std::make_unique<MavlinkPilotLink>(po);
  auto vehicle = std::make_unique<MavlinkVehicleLink>(vo);
  const Endpoint pilot_at = pilot->local(), vehicle_at = vehicle->local();
  Bridge b(options(), wall(), {}, std::move(pilot), std::move(vehicle));
  const double Ts = b.period();
  std::size_t allocations = 0;
  int assisted = 0;
  for (int k = 0; k < 120; ++k) {
    mavlink::ManualControl mc;
    mc.target = 1;
    mc.x = 1000;
    mc.z = 500;
    gcs.send(mc, pilot_at);
    const double x = std::min(0.02 * k, 2.4);
    autopilot.send(mavlink::LocalPositionNed{static_cast<std::uint32_t>(10 * k + 10), 0.0F,
                                             static_cast<float>(x), -1.0F, 0.0F, 1.0F, 0.0F},
                   vehicle_at);
    if (k % 10 == 0) settle();
    testing::AllocationScope scope;
    const CycleReport& r = b.cycle(k * Ts + 1.0);
    allocations += scope.allocations();
    assisted += r.mode == Mode::assisting ? 1 : 0;
  }
  EXPECT_EQ(allocations, 0U);
  EXPECT_GT(assisted, 100);
  EXPECT_GT(b.pilot().counters().accepted, 100U);
}

}  // namespace
}  // namespace safeteleop::bridge
