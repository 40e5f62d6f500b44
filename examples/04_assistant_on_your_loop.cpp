// 04: the main API on your own vehicle loop. Your code owns the vehicle, the pilot and the obstacles;
// once per control cycle it calls assist::Assistant::step and flies the command it returns.
//   vehicle:   a double integrator (core/double_integrator.hpp) simulated at 1 kHz, the command held
//              over each 1/30 s cycle (zero-order hold)
//   obstacle:  one box wall 1 m thick, 5 m ahead
//   pilot:     full forward acceleration, straight at the wall, for 8 s
// The assistant (default method) passes the command through while nothing can be hit (only the
// velocity limit is kept: status limited), then corrects it so that the vehicle stops short of the wall,
// R + d_s from it. Prints the status once per second and
// returns 1 if the exact clearance (geometry/distance.hpp, vehicle sphere of radius R) ever drops to 0.
#include <cstdio>
#include <limits>
#include <vector>

#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/geometry/distance.hpp"
#include "safeteleop/geometry/polytope.hpp"

int main() {
  using namespace safeteleop;
  // ---- setup (allocates): options, the assistant, the obstacle shapes ----
  assist::Options options;  // 30 Hz, 1.5 s horizon, the default limits and method
  options.vehicle_radius = 0.3;
  options.safety_distance = 0.1;
  assist::Assistant assistant(options);
  const geometry::Polytope wall = geometry::Polytope::box(Vec3(5.0, -3.0, -3.0), Vec3(6.0, 3.0, 3.0));
  std::vector<assist::Obstacle> obstacles(1);
  obstacles[0].shape = &wall;  // a view: the shape outlives every step()
  obstacles[0].id = 0;
  assistant.prepare(obstacles);  // registers the shape now, so that step() never allocates

  // ---- the loop: yours ----
  const double Ts = 1.0 / options.rate, h = 1e-3;
  const Vec3 a_pilot(options.acceleration.upper.x(), 0.0, 0.0);  // full stick forward
  Vec6 x = Vec6::Zero();                                         // [p; v] in the world frame
  double min_clearance = std::numeric_limits<double>::infinity();
  long step = 0;
  for (int k = 0; k < static_cast<int>(8.0 / Ts); ++k) {
    const double t = k * Ts;
    const assist::Result r = assistant.step(t, State::from_stacked(x), a_pilot, obstacles);
    if (k % 30 == 0) {
      std::printf("t = %4.1f s  x = %5.2f m  v = %4.2f m/s  a = %+5.2f m/s^2  %s\n", t, x(0), x(3),
                  r.a_assisted.x(), assist::to_string(r.status));
    }
    // physics: hold the assisted command until the next cycle
    for (; step * h < (k + 1) * Ts - 1e-9; ++step) {
      x = DoubleIntegrator::step(x, r.a_assisted, h);
      const double d = geometry::sphere_signed_distance(wall, x.head<3>(), options.vehicle_radius).distance;
      if (d < min_clearance) min_clearance = d;
    }
  }
  std::printf("minimum clearance %.3f m (the vehicle stopped %.2f m before the wall)\n", min_clearance,
              5.0 - x(0));
  if (!(min_clearance > 0.0)) {
    std::printf("COLLISION\n");
    return 1;
  }
  return 0;
}
