// flight::Flight, the steppable flight: stepping it by hand gives exactly run_scenario's log; an operator
// command from outside replaces the model; reset starts over; a method switch goes on from where the
// vehicle is; an endless flight never finishes; the assistant stops a person who pushes into a wall.
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "safeteleop/flight/flight.hpp"
#include "safeteleop/flight/runner.hpp"
#include "safeteleop/io/log.hpp"
#include "safeteleop/io/scenario.hpp"

namespace safeteleop::flight {
namespace {

// A wall across the way at x = 2; the model operator pushes at it (constant), with random disturbance
// and a moving obstacle so that every random source is exercised.
constexpr const char* kWallYaml = R"(
name: wall
duration: 3.0
seed: 3
vehicle: { model: double_integrator, radius: 0.3, initial: { position: [0, 0, 0.5], velocity: [0, 0, 0] } }
limits:
  acceleration: { lower: [-2, -0.5, -2], upper: [2, 0.5, 2] }
  velocity: { lower: [-1.5, -0.5, -1.5], upper: [1.5, 0.5, 1.5] }
assist: { method: guarded, rate: 30, horizon: 1.5, safety_distance: 0.1 }
obstacles:
  - { name: wall, box: { min: [2.0, -2.0, 0.0], max: [2.4, 2.0, 1.5] } }
  - name: drifter
    box: { min: [0.5, 2.0, 0.0], max: [0.9, 2.4, 1.0] }
    motion: { velocity: [0, 0.05, 0], acceleration_bound: [0.01, 0.01, 0], Q_state: [0.01, 0.01, 0.01, 0.01, 0.01, 0.01], Q_accel: [0.01, 0.01, 0.01] }
disturbance: { model: random, shape: [0.05, 0.05, 0.05], seed: 5 }
operator: { model: constant, constant: [1.0, 0.0, 0] }
)";

io::Scenario wall() { return io::parse_scenario(kWallYaml, "wall.yaml"); }

FlightOptions quiet() {
  FlightOptions o;
  o.record_timing = false;
  return o;
}

TEST(Flight, SteppedByHandEqualsRunScenario) {
  RunOptions ro;
  ro.record_timing = false;
  const RunOutput run = run_scenario(wall(), ro);
  Flight flight(wall(), quiet());
  std::size_t cycles = 0;
  while (!flight.finished()) {
    const io::LogRow& row = flight.step_cycle();
    EXPECT_EQ(row.t, run.log[cycles].t);
    ++cycles;
  }
  EXPECT_EQ(cycles, run.log.size());
  EXPECT_EQ(io::log_csv(flight.log()), io::log_csv(run.log));
  EXPECT_EQ(io::summary_to_json(flight.summary()).dump(), io::summary_to_json(run.summary).dump());
  EXPECT_EQ(flight.obstacle_log().size(), run.obstacle_log.size());
  EXPECT_THROW((void)flight.step_cycle(), InvalidArgument);
}

TEST(Flight, OperatorCommandFromOutsideReplacesTheModel) {
  FlightOptions o = quiet();
  o.method = assist::Method::none;
  Flight flight(wall(), o);
  for (int k = 0; k < 30; ++k) (void)flight.step_cycle(Vec3(0.0, 0.0, 1.0));  // up, not at the wall
  const State s = flight.true_state();
  EXPECT_GT(s.v_W.z(), 0.5);
  EXPECT_NEAR(s.p_W.x(), 0.0, 0.05);  // only the small random disturbance
  EXPECT_EQ(flight.log().back().a_operator, Vec3(0.0, 0.0, 1.0));
}

TEST(Flight, ResetStartsOverWithTheSameNumbers) {
  Flight flight(wall(), quiet());
  for (int k = 0; k < 20; ++k) (void)flight.step_cycle();
  const std::string first = io::log_csv(flight.log());
  flight.reset();
  EXPECT_EQ(flight.cycles(), 0u);
  EXPECT_EQ(flight.t(), 0.0);
  EXPECT_TRUE(flight.log().empty());
  for (int k = 0; k < 20; ++k) (void)flight.step_cycle();
  EXPECT_EQ(io::log_csv(flight.log()), first);
}

TEST(Flight, MethodSwitchGoesOnFromWhereTheVehicleIs) {
  FlightOptions o = quiet();
  o.method = assist::Method::none;
  Flight flight(wall(), o);
  for (int k = 0; k < 10; ++k) (void)flight.step_cycle();
  const Vec3 p_before = flight.true_state().p_W;
  ASSERT_NE(flight.diagnostics(), nullptr);  // method none is the assistant's pass-through too
  EXPECT_EQ(flight.diagnostics()->status, assist::Status::inactive);
  EXPECT_FALSE(flight.dump_last_step().empty());
  flight.set_method(assist::Method::svm);
  EXPECT_EQ(flight.diagnostics(), nullptr);  // no cycle of the new assistant yet
  EXPECT_EQ(flight.method(), assist::Method::svm);
  EXPECT_EQ(flight.true_state().p_W, p_before);
  (void)flight.step_cycle();
  ASSERT_NE(flight.diagnostics(), nullptr);
  EXPECT_EQ(flight.summary().method, "svm");
  EXPECT_EQ(flight.log().size(), 11u);
  flight.reset();  // keeps the switched method
  EXPECT_EQ(flight.method(), assist::Method::svm);
}

TEST(Flight, EndlessFlightGoesBeyondTheDurationAndIsStoppedAtTheWall) {
  FlightOptions o = quiet();
  o.endless = true;
  o.record_physics_positions = false;
  Flight flight(wall(), o);
  // A person holding the stick forward for 8 s (> the 3 s duration): the default assistant stops the
  // vehicle in front of the wall. (`reach` would guide it over the 1.5 m wall: its target rule moves the
  // targets to the reachable top facet; the default `guarded` stops, v[N] = 0.)
  bool corrected = false;
  for (int k = 0; k < 240; ++k) {
    const io::LogRow& row = flight.step_cycle(Vec3(1.5, 0.0, 0.0));
    corrected = corrected || row.status == assist::Status::correcting;
  }
  EXPECT_FALSE(flight.finished());
  EXPECT_NEAR(flight.t(), 8.0, 0.05);
  EXPECT_TRUE(corrected);
  EXPECT_GT(flight.summary().min_clearance_m, 0.0);
  EXPECT_LT(flight.true_state().p_W.x(), 2.0 - 0.3);
  EXPECT_GT(flight.true_state().p_W.x(), 1.0);
  EXPECT_TRUE(flight.physics_positions().empty());
  EXPECT_TRUE(std::isfinite(flight.clearance()));
}

}  // namespace
}  // namespace safeteleop::flight
