// The DDS path's added latency (issue target: beyond Assistant::step on loopback, median <= 500 us, p99 <= 2
// ms), in two parts whose sum bounds it from above:
//
// BM_DdsBridgeCycle/<transport>/<case>: the bridge's own work on DDS. One process, two participants (the
//   bridge's links; the "vehicle" and "pilot" peers): each iteration the peers write a state
//   (nav_msgs/Odometry or px4 VehicleOdometry) and a sensor_msgs/Joy, the bridge runs one cycle (take both,
//   step, write the AccelStamped or OffboardControlMode + TrajectorySetpoint), the vehicle peer takes the
//   setpoint. Cyclone delivers between participants of one process without the network (in the writer's
//   thread), so the interval is serialisation, delivery and deserialisation both ways plus the links and the
//   cycle. The manual iteration time is that interval minus the assistant's step (Result::times.total_us);
//   counters added_p50_us / added_p99_us / added_max_us, step_p50_us.
//     transport 0 = ROS 2 (Odometry in, AccelStamped out), 1 = PX4 (VehicleOdometry in, two writes out);
//     case 0 "far" (nothing in reach), 1 "near" (the assistant corrects: its QP runs).
// BM_DdsLoopbackHop: one DDS hop over UDP on 127.0.0.1 between two processes: a forked reflector (its own
//   Cyclone participant, loopback-only configuration) writes back every AccelStamped it takes; the iteration
//   time is half the round trip. The bridge's path over the network is the cycle above with its two local
//   deliveries replaced by two such hops: added <= BM_DdsBridgeCycle + 2 x BM_DdsLoopbackHop.
#include <benchmark/benchmark.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <thread>
#include <vector>

#include "dds_entities.hpp"
#include "safeteleop/bridge/bridge.hpp"
#include "safeteleop/bridge/px4_links.hpp"
#include "safeteleop/bridge/ros2_links.hpp"
#include "support/smoke.hpp"

namespace safeteleop::bench {
namespace {

using namespace bridge;
using Clock = std::chrono::steady_clock;
using AccelMsg = geometry_msgs_msg_dds__AccelStamped_;

/// From the pid of the benchmark process (the forked reflector inherits it): isolated from parallel runs.
int domain_id() {
  static const int id = 150 + static_cast<int>(getpid() % 80);
  return id;
}
DdsOptions loopback() {
  DdsOptions o;
  o.domain_id = domain_id();
  o.loopback_only = true;
  return o;
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

/// Waits (a DDS waitset, no spinning) until `reader` has data or `timeout_us` passes.
template <typename T>
bool wait_for(dds_entity_t participant, dds::Reader<T>& reader, std::int64_t timeout_us) {
  const dds_entity_t ws = dds_create_waitset(participant);
  const dds_entity_t cond = dds_create_readcondition(reader.handle(), DDS_ANY_STATE);
  dds_waitset_attach(ws, cond, 0);
  const dds_return_t n = dds_waitset_wait(ws, nullptr, 0, DDS_USECS(timeout_us));
  dds_delete(cond);
  dds_delete(ws);
  return n > 0;
}

// ---- the reflector child of BM_DdsLoopbackHop (forked before this process starts any DDS) ----
pid_t g_reflector = -1;
[[noreturn]] void reflector_main(pid_t parent) {
  DdsParticipant p(loopback());
  dds::Reader<AccelMsg> ping(p, "rt/bench_ping", DdsQos::reliable, "r");
  dds::Writer<AccelMsg> pong(p, "rt/bench_pong", DdsQos::reliable, "r");
  const dds_entity_t ws = dds_create_waitset(p.handle());
  const dds_entity_t cond = dds_create_readcondition(ping.handle(), DDS_ANY_STATE);
  dds_waitset_attach(ws, cond, 0);
  while (getppid() == parent) {
    (void)dds_waitset_wait(ws, nullptr, 0, DDS_MSECS(200));
    while (const AccelMsg* m = ping.take()) (void)pong.write(*m);
  }
  _exit(0);
}
void stop_reflector() {
  if (g_reflector > 0) {
    kill(g_reflector, SIGTERM);
    waitpid(g_reflector, nullptr, 0);
    g_reflector = -1;
  }
}

void BM_DdsLoopbackHop(benchmark::State& state) {
  if (g_reflector < 0) {
    const pid_t parent = getpid();
    (void)domain_id();  // fixed before the fork
    g_reflector = fork();
    if (g_reflector == 0) reflector_main(parent);
    std::atexit(stop_reflector);
  }
  DdsParticipant p(loopback());
  dds::Writer<AccelMsg> ping(p, "rt/bench_ping", DdsQos::reliable, "b");
  dds::Reader<AccelMsg> pong(p, "rt/bench_pong", DdsQos::reliable, "b");
  const auto until = Clock::now() + std::chrono::seconds(10);
  while ((ping.matched() == 0 || pong.matched() == 0) && Clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  if (ping.matched() == 0 || pong.matched() == 0) {
    state.SkipWithError("the reflector process never matched");
    return;
  }
  AccelMsg m{};
  char frame[] = "odom";
  m.header.frame_id = frame;
  std::vector<double> hops;
  hops.reserve(1 << 16);
  std::int32_t seq = 0;
  for (auto _ : state) {
    m.header.stamp.sec = ++seq;
    const auto t0 = Clock::now();
    (void)ping.write(m);
    bool back = false;
    while (!back) {
      if (!wait_for(p.handle(), pong, 1000000)) break;
      while (const AccelMsg* r = pong.take()) back = back || r->header.stamp.sec == seq;
    }
    if (!back) {
      state.SkipWithError("no reflection within 1 s");
      break;
    }
    const double hop = 0.5 * std::chrono::duration<double>(Clock::now() - t0).count();
    state.SetIterationTime(hop);
    if (hops.size() < hops.capacity()) hops.push_back(1e6 * hop);
  }
  state.counters["hop_p50_us"] = percentile(hops, 0.5);
  state.counters["hop_p99_us"] = percentile(hops, 0.99);
}
BENCHMARK(BM_DdsLoopbackHop)->UseManualTime()->Unit(benchmark::kMicrosecond);

void BM_DdsBridgeCycle(benchmark::State& state) {
  const bool px4 = state.range(0) == 1;
  const bool near = state.range(1) == 1;
  auto links_side = std::make_shared<DdsParticipant>(loopback());
  DdsParticipant peers(loopback());
  Ros2PilotOptions po;
  po.topic = "bench_joy";
  BridgeLinks links;
  links.pilot = std::make_unique<Ros2PilotLink>(links_side, po);
  Ros2VehicleOptions ro;
  ro.odom_topic = "bench_odom";
  ro.accel_topic = "bench_accel";
  Px4Options xo;
  if (px4) {
    links.vehicle = std::make_unique<Px4VehicleLink>(links_side, xo);
  } else {
    links.vehicle = std::make_unique<Ros2VehicleLink>(links_side, ro);
  }
  assist::Options options;
  options.deadline_us = 1e6;
  Bridge b(options, {geometry::Polytope::box(Vec3(3.0, -2, 0), Vec3(3.2, 2, 2.5))}, {}, std::move(links));

  dds::Writer<sensor_msgs_msg_dds__Joy_> joy(peers, "rt/bench_joy", DdsQos::reliable, "p");
  dds::Writer<nav_msgs_msg_dds__Odometry_> odom(peers, "rt/bench_odom", DdsQos::reliable, "p");
  dds::Writer<px4_msgs_msg_dds__VehicleOdometry_> vodom(peers, "rt/fmu/out/vehicle_odometry", DdsQos::sensor,
                                                        "p");
  dds::Reader<AccelMsg> accel(peers, "rt/bench_accel", DdsQos::reliable, "p");
  dds::Reader<px4_msgs_msg_dds__TrajectorySetpoint_> setpoint(peers, "rt/fmu/in/trajectory_setpoint",
                                                              DdsQos::reliable, "p");
  const auto until = Clock::now() + std::chrono::seconds(5);
  const auto ready = [&] {
    return joy.matched() > 0 &&
           (px4 ? vodom.matched() > 0 && setpoint.matched() > 0 : odom.matched() > 0 && accel.matched() > 0);
  };
  while (!ready() && Clock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  if (!ready()) {
    state.SkipWithError("the links never matched");
    return;
  }
  const double x_W = near ? 2.3 : 0.5, v_W = near ? 1.2 : 0.0;
  float axes[4] = {0.0F, 0.0F, 0.0F, 1.0F};  // full forward
  std::int32_t buttons[1] = {0};
  sensor_msgs_msg_dds__Joy_ jm{};
  char empty[] = "", frame[] = "odom", child[] = "base_link";
  jm.header.frame_id = empty;
  jm.axes = {4, 4, axes, false};
  jm.buttons = {1, 1, buttons, false};
  nav_msgs_msg_dds__Odometry_ om{};
  om.header.frame_id = frame;
  om.child_frame_id = child;
  om.pose.pose.position = {x_W, 0.0, 1.0};
  om.pose.pose.orientation.w = 1.0;
  om.twist.twist.linear = {v_W, 0.0, 0.0};
  px4_msgs_msg_dds__VehicleOdometry_ vm{};
  vm.pose_frame = vm.velocity_frame = kPx4FrameNed;
  vm.position[1] = static_cast<float>(x_W);
  vm.position[2] = -1.0F;
  vm.velocity[1] = static_cast<float>(v_W);
  vm.q[0] = 1.0F;
  std::vector<double> added, step;
  added.reserve(1 << 16);
  step.reserve(1 << 16);
  std::uint64_t t_us = 0;
  const auto t0 = Clock::now();
  for (auto _ : state) {
    t_us += 10000;
    const auto in = Clock::now();
    om.header.stamp = {static_cast<std::int32_t>(t_us / 1000000),
                       static_cast<std::uint32_t>(t_us % 1000000) * 1000};
    jm.header.stamp = om.header.stamp;
    vm.timestamp = vm.timestamp_sample = t_us;
    (void)(px4 ? vodom.write(vm) : odom.write(om));
    (void)joy.write(jm);
    const bridge::CycleReport& r = b.cycle(std::chrono::duration<double>(in - t0).count());
    const bool got = px4 ? setpoint.take() != nullptr : accel.take() != nullptr;
    const auto out = Clock::now();
    if (!got || r.mode != Mode::assisting) {
      state.SkipWithError("no setpoint came back, or the bridge did not assist");
      break;
    }
    const double whole = std::chrono::duration<double>(out - in).count();
    const double step_s = 1e-6 * r.result.times.total_us;
    state.SetIterationTime(std::max(whole - step_s, 0.0));
    if (added.size() < added.capacity()) {
      added.push_back(1e6 * (whole - step_s));
      step.push_back(1e6 * step_s);
    }
  }
  state.counters["added_p50_us"] = percentile(added, 0.5);
  state.counters["added_p99_us"] = percentile(added, 0.99);
  state.counters["added_max_us"] = percentile(added, 1.0);
  state.counters["step_p50_us"] = percentile(step, 0.5);
  state.counters["corrected"] = assist::is_obstacle_status(b.last().result.status) ? 1 : 0;
}
BENCHMARK(BM_DdsBridgeCycle)
    ->Args({0, 0})
    ->Args({0, 1})
    ->Args({1, 0})
    ->Args({1, 1})
    ->UseManualTime()
    ->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace safeteleop::bench
