// The bridge's added latency (issue target: pilot packet in -> setpoint packet out on loopback, beyond
// Assistant::step: median <= 200 us, p99 <= 1 ms) and the MAVLink codec.
//
// BM_BridgePilotToSetpoint/<case>: real sockets on loopback. Each iteration: the "autopilot" peer sends a
// LOCAL_POSITION_NED, the "ground station" peer takes the time and sends a MANUAL_CONTROL, the bridge runs
// one cycle (poll both links, step, send), the autopilot peer receives the SET_POSITION_TARGET_LOCAL_NED and
// takes the time. added = (out - in) - the assistant's own step time (Result::times.total_us). The manual
// iteration time is `added`; counters: added_p50_us / added_p99_us / added_max_us, step_p50_us, whole_p50_us
// / whole_p99_us. The peers' own send and receive (node-free, our codec) are inside the interval: an upper
// bound of what the bridge adds.
//   case 0 "far": the vehicle 2.5 m before the wall at rest (nothing in reach: the command passes);
//   case 1 "near": 0.4 m before it at 1.2 m/s (the assistant corrects: its QP runs).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <memory>
#include <vector>

#include "safeteleop/bridge/bridge.hpp"
#include "safeteleop/bridge/mavlink_links.hpp"
#include "support/smoke.hpp"

namespace safeteleop::bench {
namespace {

using bridge::Endpoint;
using Clock = std::chrono::steady_clock;

struct Peer {
  bridge::UdpSocket socket{Endpoint{bridge::kLoopback, 0}, "peer"};
  bridge::mavlink::Encoder encoder;
  bridge::mavlink::FrameBuffer out{};
  std::array<std::uint8_t, 2048> in{};
  bridge::mavlink::Parser parser;
  explicit Peer(std::uint8_t sys, std::uint8_t comp) : encoder(sys, comp) {}
  template <typename M>
  void send(const M& m, const Endpoint& to) {
    const std::size_t n = encoder.encode(m, out);
    (void)socket.send(std::span<const std::uint8_t>(out.data(), n), to);
  }
  /// Waits for the next SET_POSITION_TARGET_LOCAL_NED (heartbeats are skipped).
  bool receive_setpoint() {
    for (int attempts = 0; attempts < 8; ++attempts) {
      if (!socket.wait_readable(100000)) return false;
      Endpoint from;
      const std::size_t n = socket.receive(in, from);
      bool found = false;
      parser.parse_datagram(std::span<const std::uint8_t>(in.data(), n),
                            [&](const bridge::mavlink::Frame& f) { found = found || f.header.msgid == 84; });
      if (found) return true;
    }
    return false;
  }
};

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

void BM_BridgePilotToSetpoint(benchmark::State& state) {
  const bool near = state.range(0) == 1;
  Peer gcs(255, 190), autopilot(1, 1);
  bridge::MavlinkPilotOptions po;
  po.listen = Endpoint{bridge::kLoopback, 0};
  po.remote = gcs.socket.local();
  po.heartbeat_period = 1e9;  // one heartbeat, at the start: the measured datagrams are the setpoints
  bridge::MavlinkVehicleOptions vo;
  vo.listen = Endpoint{bridge::kLoopback, 0};
  vo.remote = autopilot.socket.local();
  vo.heartbeat_period = 1e9;
  auto pilot = std::make_unique<bridge::MavlinkPilotLink>(po);
  auto vehicle = std::make_unique<bridge::MavlinkVehicleLink>(vo);
  const Endpoint pilot_at = pilot->local(), vehicle_at = vehicle->local();
  assist::Options options;
  options.deadline_us = 1e6;
  bridge::Bridge b(options, {geometry::Polytope::box(Vec3(3.0, -2, 0), Vec3(3.2, 2, 2.5))}, {},
                   std::move(pilot), std::move(vehicle));
  // NED: x north = y_W, y east = x_W, z down = -z_W.
  const float x_W = near ? 2.3F : 0.5F, v_W = near ? 1.2F : 0.0F;
  bridge::mavlink::ManualControl mc;
  mc.target = 1;
  mc.x = 1000;
  mc.z = 500;
  std::vector<double> added, step, whole;
  const std::size_t keep = 1 << 16;
  added.reserve(keep);
  step.reserve(keep);
  whole.reserve(keep);
  std::uint32_t t_ms = 0;
  const auto t0 = Clock::now();
  for (auto _ : state) {
    t_ms += 10;
    autopilot.send(bridge::mavlink::LocalPositionNed{t_ms, 0.0F, x_W, -1.0F, 0.0F, v_W, 0.0F}, vehicle_at);
    const auto in = Clock::now();
    gcs.send(mc, pilot_at);
    const double now = std::chrono::duration<double>(in - t0).count();
    const bridge::CycleReport& r = b.cycle(now);
    if (!autopilot.receive_setpoint()) {
      state.SkipWithError("no setpoint came back");
      break;
    }
    const auto out = Clock::now();
    const double whole_s = std::chrono::duration<double>(out - in).count();
    const double step_s = 1e-6 * r.result.times.total_us;
    state.SetIterationTime(std::max(whole_s - step_s, 0.0));
    if (added.size() < keep) {
      added.push_back(1e6 * (whole_s - step_s));
      step.push_back(1e6 * step_s);
      whole.push_back(1e6 * whole_s);
    }
    if (r.mode != bridge::Mode::assisting) {
      state.SkipWithError("the bridge did not assist (state or pilot not fresh)");
      break;
    }
  }
  state.counters["added_p50_us"] = percentile(added, 0.5);
  state.counters["added_p99_us"] = percentile(added, 0.99);
  state.counters["added_max_us"] = percentile(added, 1.0);
  state.counters["step_p50_us"] = percentile(step, 0.5);
  state.counters["whole_p50_us"] = percentile(whole, 0.5);
  state.counters["whole_p99_us"] = percentile(whole, 0.99);
  state.counters["corrected"] = assist::is_obstacle_status(b.last().result.status) ? 1 : 0;
}
BENCHMARK(BM_BridgePilotToSetpoint)->Arg(0)->Arg(1)->UseManualTime()->Unit(benchmark::kMicrosecond);

void BM_MavlinkEncodeSetpoint(benchmark::State& state) {
  bridge::mavlink::Encoder e(1, 191);
  bridge::mavlink::FrameBuffer out{};
  bridge::mavlink::SetPositionTargetLocalNed sp;
  sp.afx = 0.5F;
  for (auto _ : state) {
    sp.afy += 1e-3F;
    benchmark::DoNotOptimize(e.encode(sp, out));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_MavlinkEncodeSetpoint);

void BM_MavlinkParseOdometry(benchmark::State& state) {
  bridge::mavlink::Encoder e(1, 1);
  bridge::mavlink::FrameBuffer frame{};
  bridge::mavlink::Odometry od;
  od.quality = 100;
  const std::size_t n = e.encode(od, frame);
  bridge::mavlink::Parser parser;
  for (auto _ : state) {
    int frames = 0;
    parser.parse_datagram(std::span<const std::uint8_t>(frame.data(), n),
                          [&](const bridge::mavlink::Frame& f) {
                            bridge::mavlink::Odometry back;
                            frames += bridge::mavlink::decode(f, back) ? 1 : 0;
                            benchmark::DoNotOptimize(back);
                          });
    benchmark::DoNotOptimize(frames);
  }
}
BENCHMARK(BM_MavlinkParseOdometry);

}  // namespace
}  // namespace safeteleop::bench
