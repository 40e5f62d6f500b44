// The bridge with your own transport: implement bridge::PilotLink and bridge::VehicleLink (here in memory: a
// pilot holding the stick full forward and a double-integrator "vehicle"), give them to bridge::Bridge, and
// call cycle() at the assistant's rate. The MAVLink links of `safeteleop bridge` are two such classes
// (bridge/mavlink_links.hpp); docs/bridges.md has the rest.
#include <cstdio>
#include <memory>

#include "safeteleop/bridge/bridge.hpp"
#include "safeteleop/core/double_integrator.hpp"

namespace {

using namespace safeteleop;

struct FullForward final : bridge::PilotLink {
  bridge::LinkCounters c;
  void poll(double now, bridge::PilotSample& newest) noexcept override {
    newest.stick = Vec3(1.0, 0.0, 0.0);  // normalised deflection, world axes
    newest.t_received = now;
    ++newest.samples;
  }
  void cue(double strength) noexcept override { last_cue = strength; }  // drive your haptic device here
  const bridge::LinkCounters& counters() const noexcept override { return c; }
  const char* name() const noexcept override { return "full-forward"; }
  double last_cue = 0.0;
};

struct PointMass final : bridge::VehicleLink {
  Vec6 x = (Vec6() << 0, 0, 1, 0, 0, 0).finished();  // [p; v] in W (ENU)
  Vec3 a = Vec3::Zero();
  bridge::LinkCounters c;
  void poll(double now, bridge::VehicleSample& newest) noexcept override {
    newest.state.p_W = x.head<3>();
    newest.state.v_W = x.tail<3>();
    newest.t_received = now;
    ++newest.samples;
  }
  void send(double, const bridge::Setpoint& s) noexcept override {
    if (s.kind == bridge::Setpoint::Kind::acceleration) a = s.a_W;
  }
  const bridge::LinkCounters& counters() const noexcept override { return c; }
  const char* name() const noexcept override { return "point-mass"; }
};

}  // namespace

int main() {
  assist::Options options;  // the guarded method, 30 Hz, the default limits
  auto pilot = std::make_unique<FullForward>();
  auto vehicle = std::make_unique<PointMass>();
  PointMass* v = vehicle.get();
  bridge::Bridge b(options, {geometry::Polytope::box(Vec3(3.0, -2, 0), Vec3(3.2, 2, 2.5))}, {},
                   std::move(pilot), std::move(vehicle));
  const double Ts = b.period();
  double min_clearance = 1e9;
  for (int k = 0; k < 180; ++k) {  // 6 s
    const bridge::CycleReport& r = b.cycle(k * Ts);
    v->x = DoubleIntegrator::step(v->x, v->a, Ts);  // your vehicle flies the setpoint until the next cycle
    min_clearance = std::min(min_clearance, r.clearance);
    if (k % 30 == 0)
      std::printf("t %.1f s  x %.2f m  v %.2f m/s  %s  a_corr %.2f m/s^2\n", k * Ts, v->x(0), v->x(3),
                  assist::to_string(r.result.status), r.result.a_corrective.norm());
  }
  std::printf("stopped at x = %.3f m, min clearance %.3f m\n", v->x(0), min_clearance);
  return min_clearance > 0.0 && v->x(0) < 3.0 ? 0 : 1;
}
