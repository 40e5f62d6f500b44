// region::SensorObstacles (issue 19, "sensor obstacles live"): one depth frame of 10^5 points (a simulated
// camera: 400 x 250 rays, 1 cm range noise, 5 % dropouts, 0.1 % speckle; a wall, three pillars and, for
// the second argument 1, the floor, which gives most of the voxels) to obstacles; and the whole cycle at 30
// Hz in one thread: SensorObstacles::update + the assistant's step (default method) with the obstacles of
// that frame. The frames are generated before the timing, along a straight flight at 1.5 m/s toward the wall,
// from 2.5 m to 0.7 m before it, the pilot pushing full throttle (the sequence is replayed). Per-iteration
// p50 / p99 / max counters (bench/support/iteration_percentiles.hpp); run with --benchmark_repetitions for
// spreads.
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "../tests/support/depth_sensor.hpp"
#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/region/sensor_obstacles.hpp"
#include "support/iteration_percentiles.hpp"
#include "support/smoke.hpp"

namespace {

using namespace safeteleop;

struct Flight {
  std::vector<std::vector<Vec3>> frames;
  std::vector<State> states;
};

const Flight& flight(int rays, bool floor) {
  static std::vector<std::pair<int, Flight>> cache;
  const int tag = 2 * rays + (floor ? 1 : 0);
  for (auto& [n, f] : cache) {
    if (n == tag) return f;
  }
  testing::DepthSensorModel cam;
  cam.width = rays >= 100000 ? 400 : 100;
  cam.height = rays / cam.width;
  std::vector<testing::SensorBox> world = {
      {Vec3(7.0, -4.0, 0.0), Vec3(7.3, 4.0, 3.0)},  // wall
      {Vec3(3.0, 1.0, 0.0), Vec3(3.4, 1.4, 3.0)},   // pillars
      {Vec3(4.0, -1.6, 0.0), Vec3(4.3, -1.3, 3.0)},
      {Vec3(5.5, 2.0, 0.0), Vec3(5.8, 2.3, 3.0)},
  };
  if (floor) world.push_back({Vec3(-5.0, -6.0, -0.2), Vec3(12.0, 6.0, 0.0)});
  Flight f;
  std::mt19937_64 rng(2019);
  const int count = bench::workload(60, 4);
  for (int k = 0; k < count; ++k) {  // 1.5 m/s toward the wall, from 2.5 m to 0.7 m before it
    State s;
    s.p_W = Vec3(4.5 + 0.03 * k, 0.0, 1.2);
    s.v_W = Vec3(1.5, 0.0, 0.0);
    f.states.push_back(s);
    f.frames.emplace_back();
    f.frames.back().reserve(static_cast<std::size_t>(cam.width * cam.height));
    testing::depth_frame(cam, world, s.p_W, 0.0, rng, f.frames.back());
  }
  cache.emplace_back(tag, std::move(f));
  return cache.back().second;
}

void BM_SensorObstaclesFrame(benchmark::State& state) {
  const int rays = static_cast<int>(state.range(0));
  const Flight& f = flight(bench::smoke_run() ? 10000 : rays, state.range(1) != 0);
  region::SensorObstaclesOptions o;
  o.max_points = rays;
  region::SensorObstacles so(o);
  bench::IterationPercentiles timer;
  std::size_t i = 0;
  double points = 0, obstacles = 0, confirmed = 0, news = 0, n = 0;
  for (auto _ : state) {
    const std::size_t k = i++ % f.frames.size();
    timer.time([&] { benchmark::DoNotOptimize(&so.update(f.frames[k], f.states[k].p_W)); });
    points += so.report().points_in;
    obstacles += so.report().obstacles;
    confirmed += so.report().voxels_confirmed;
    news += so.report().obstacles_new;
    n += 1;
  }
  timer.report(state);
  state.counters["points"] = points / n;
  state.counters["voxels_confirmed"] = confirmed / n;
  state.counters["obstacles"] = obstacles / n;
  state.counters["new_ids"] = news / n;
}
// args: rays, floor in view (0 / 1)
BENCHMARK(BM_SensorObstaclesFrame)
    ->Args({10000, 1})
    ->Args({100000, 0})
    ->Args({100000, 1})
    ->Unit(benchmark::kMicrosecond);

// The 30 Hz cycle in one thread: update + Assistant::step. budget_share = p99 / (1 / 30 s).
void BM_SensorAssistCycle(benchmark::State& state) {
  const int rays = static_cast<int>(state.range(0));
  const Flight& f = flight(bench::smoke_run() ? 10000 : rays, state.range(1) != 0);
  region::SensorObstaclesOptions o;
  o.max_points = rays;
  region::SensorObstacles so(o);
  assist::Options opt;
  assist::Assistant assistant(opt);
  std::vector<assist::Obstacle> list;
  list.reserve(static_cast<std::size_t>(o.max_obstacles));
  bench::IterationPercentiles timer;
  std::size_t i = 0;
  const double Ts = 1.0 / opt.rate;
  double obstacle_cycles = 0.0, cycles = 0.0;
  for (auto _ : state) {
    const std::size_t k = i % f.frames.size();
    const double t = static_cast<double>(i++) * Ts;
    timer.time([&] {
      (void)so.update(f.frames[k], f.states[k].p_W);
      list.clear();
      for (std::size_t j = 0; j < so.obstacles().size(); ++j) {
        assist::Obstacle ob;
        ob.shape = so.obstacles()[j];
        ob.id = so.ids()[j];
        list.push_back(ob);
      }
      const assist::Result r =
          assistant.step(t, f.states[k], Vec3(opt.acceleration.upper.x(), 0.0, 0.0), list);
      obstacle_cycles += assist::is_obstacle_status(r.status) ? 1.0 : 0.0;
      benchmark::DoNotOptimize(r);
    });
    cycles += 1.0;
  }
  timer.report(state);
  state.counters["obstacle_share"] = obstacle_cycles / cycles;  // cycles an obstacle decided the command
  state.counters["period_us"] = 1e6 * Ts;
}
BENCHMARK(BM_SensorAssistCycle)->Args({100000, 0})->Args({100000, 1})->Unit(benchmark::kMicrosecond);

}  // namespace
