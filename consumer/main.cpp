// Uses the installed safeteleop package; CI builds and runs it: core and geometry, a scenario parsed by
// io, and one cycle of the assistant built from it.
#include <cstdio>

#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/core/version.hpp"
#include "safeteleop/geometry/ellipsoid.hpp"
#include "safeteleop/io/scenario.hpp"

namespace {

constexpr const char* kScenario = R"(name: consumer
duration: 2
vehicle: { radius: 0.3, initial: { position: [0, 0, 0], velocity: [1, 0, 0] } }
assist: { method: guarded }
obstacles:
  - { name: wall, box: { min: [2, -2, -1], max: [2.5, 2, 1] } }
operator: { model: constant, constant: [2, 0, 0] }
)";

}  // namespace

int main() {
  using namespace safeteleop;
  const Vec6 x1 = DoubleIntegrator::step(Vec6::Zero(), Vec3(1, 0, 0), 0.1);
  const auto ball = geometry::Ellipsoid3::ball(Vec3::Zero(), 2.0);

  const io::Scenario scenario = io::parse_scenario(kScenario, "consumer.yaml");
  const geometry::Polytope wall = io::make_polytope(scenario.obstacles.at(0));
  assist::Assistant assistant(scenario.assist);
  assist::Obstacle obstacle;
  obstacle.shape = &wall;
  obstacle.id = 0;
  assistant.prepare({&obstacle, 1});
  const assist::Result r =
      assistant.step(0.0, scenario.vehicle.initial, scenario.pilot.constant, {&obstacle, 1});

  std::printf(
      "consumer of safeteleop %s: x1 = %.4f, support = %.1f, scenario '%s' (%s), first cycle %s, a_x %.3f\n",
      version(), x1(0), ball.support(Vec3::UnitZ()), scenario.name.c_str(),
      assist::to_string(scenario.assist.method), assist::to_string(r.status), r.a_assisted.x());
  const bool ok = x1(0) > 0.0 && ball.support(Vec3::UnitZ()) == 2.0 && scenario.obstacles.size() == 1 &&
                  r.a_assisted.allFinite() && r.a_assisted.x() <= scenario.assist.acceleration.upper.x();
  return ok ? 0 : 1;
}
