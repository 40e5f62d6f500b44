// region::SensorObstacles (issue 19, "sensor obstacles live"): one depth frame of 10^5 points (a simulated
// camera: 400 x 250 rays, 1 cm range noise, 5 % dropouts, 0.1 % speckle; a wall, three pillars and, for
// the second argument 1, the floor, which gives most of the voxels) to obstacles; and the whole cycle at 30
// Hz in one thread: SensorObstacles::update + the assistant's step (default method) with the obstacles of
// that frame, the pilot pushing full throttle. The frames are generated before the timing along a straight
// flight toward the wall (flight() below: far, or near with the assistant correcting; replayed).
// Per-iteration p50 / p99 / max counters (bench/support/iteration_percentiles.hpp); run with
// --benchmark_repetitions for spreads.
#include <benchmark/benchmark.h>

#include <time.h>

#include <algorithm>
#include <random>
#include <vector>

#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/region/sensor_obstacles.hpp"
#include "safeteleop/sim/depth_sensor.hpp"
#include "support/iteration_percentiles.hpp"
#include "support/smoke.hpp"

namespace {

using namespace safeteleop;

// Per-iteration CPU time of this thread (CLOCK_THREAD_CPUTIME_ID): what the call costs on one core, without
// the time the thread was preempted (the 2-core machines of the project are often oversubscribed, which
// puts the wall-clock p99 in the milliseconds). Counters cpu_p50_ns, cpu_p99_ns.
class CpuPercentiles {
 public:
  CpuPercentiles() { samples_.reserve(std::size_t{1} << 20); }
  template <typename F>
  void time(F&& f) {
    const double t0 = now();
    f();
    const double t1 = now();
    if (samples_.size() < samples_.capacity()) samples_.push_back(t1 - t0);
  }
  void report(benchmark::State& state) {
    if (samples_.empty()) return;
    std::sort(samples_.begin(), samples_.end());
    state.counters["cpu_p50_ns"] = samples_[samples_.size() / 2];
    state.counters["cpu_p99_ns"] = samples_[std::min(samples_.size() - 1, samples_.size() * 99 / 100)];
  }

 private:
  static double now() {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return 1e9 * static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec);
  }
  std::vector<double> samples_;
};

struct Flight {
  std::vector<std::vector<Vec3>> frames;
  std::vector<State> states;
};

// near = false: from 7 m to 5.2 m before the wall at 0.9 m/s (the floor, when in view, gives most voxels);
// near = true: at 1.5 m/s from 2.5 m to 0.7 m before it (the wall fills the view; the assistant corrects).
const Flight& flight(int rays, bool floor, bool near) {
  static std::vector<std::pair<int, Flight>> cache;
  const int tag = 4 * rays + (floor ? 1 : 0) + (near ? 2 : 0);
  for (auto& [n, f] : cache) {
    if (n == tag) return f;
  }
  sim::DepthSensorOptions cam;
  cam.width = rays >= 100000 ? 400 : 100;
  cam.height = rays / cam.width;
  cam.seed = 2019;
  std::vector<geometry::Polytope> world = {
      geometry::Polytope::box(Vec3(7.0, -4.0, 0.0), Vec3(7.3, 4.0, 3.0)),  // wall
      geometry::Polytope::box(Vec3(3.0, 1.0, 0.0), Vec3(3.4, 1.4, 3.0)),   // pillars
      geometry::Polytope::box(Vec3(4.0, -1.6, 0.0), Vec3(4.3, -1.3, 3.0)),
      geometry::Polytope::box(Vec3(5.5, 2.0, 0.0), Vec3(5.8, 2.3, 3.0)),
  };
  if (floor) world.push_back(geometry::Polytope::box(Vec3(-5.0, -6.0, -0.2), Vec3(12.0, 6.0, 0.0)));
  sim::DepthSensor camera(cam);
  Flight f;
  const int count = bench::workload(60, 4);
  for (int k = 0; k < count; ++k) {
    State s;
    s.p_W = near ? Vec3(4.5 + 0.03 * k, 0.0, 1.2) : Vec3(0.03 * k, 0.0, 1.2);
    s.v_W = Vec3(near ? 1.5 : 0.9, 0.0, 0.0);
    f.states.push_back(s);
    const std::span<const Vec3> frame = camera.frame(s.p_W, world);
    f.frames.emplace_back(frame.begin(), frame.end());
  }
  cache.emplace_back(tag, std::move(f));
  return cache.back().second;
}

void BM_SensorObstaclesFrame(benchmark::State& state) {
  const int rays = static_cast<int>(state.range(0));
  const Flight& f = flight(bench::smoke_run() ? 10000 : rays, state.range(1) != 0, state.range(2) != 0);
  region::SensorObstaclesOptions o;
  o.max_points = rays;
  region::SensorObstacles so(o);
  bench::IterationPercentiles timer;
  CpuPercentiles cpu;
  std::size_t i = 0;
  double points = 0, obstacles = 0, confirmed = 0, news = 0, n = 0;
  for (auto _ : state) {
    const std::size_t k = i++ % f.frames.size();
    cpu.time(
        [&] { timer.time([&] { benchmark::DoNotOptimize(&so.update(f.frames[k], f.states[k].p_W)); }); });
    points += so.report().points_in;
    obstacles += so.report().obstacles;
    confirmed += so.report().voxels_confirmed;
    news += so.report().obstacles_new;
    n += 1;
  }
  timer.report(state);
  cpu.report(state);
  state.counters["points"] = points / n;
  state.counters["voxels_confirmed"] = confirmed / n;
  state.counters["obstacles"] = obstacles / n;
  state.counters["new_ids"] = news / n;
}
// args: rays, floor in view (0 / 1), near the wall (0 / 1)
BENCHMARK(BM_SensorObstaclesFrame)
    ->Args({10000, 1, 0})
    ->Args({100000, 0, 0})
    ->Args({100000, 1, 0})
    ->Args({100000, 1, 1})
    ->Unit(benchmark::kMicrosecond);

// The 30 Hz cycle in one thread: update + Assistant::step. budget_share = p99 / (1 / 30 s).
void BM_SensorAssistCycle(benchmark::State& state) {
  const int rays = static_cast<int>(state.range(0));
  const Flight& f = flight(bench::smoke_run() ? 10000 : rays, state.range(1) != 0, state.range(2) != 0);
  region::SensorObstaclesOptions o;
  o.max_points = rays;
  region::SensorObstacles so(o);
  assist::Options opt;
  assist::Assistant assistant(opt);
  std::vector<assist::Obstacle> list;
  list.reserve(static_cast<std::size_t>(o.max_obstacles));
  bench::IterationPercentiles timer;
  CpuPercentiles cpu;
  std::size_t i = 0;
  const double Ts = 1.0 / opt.rate;
  double obstacle_cycles = 0.0, cycles = 0.0;
  for (auto _ : state) {
    const std::size_t k = i % f.frames.size();
    const double t = static_cast<double>(i++) * Ts;
    cpu.time([&] {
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
    });
    cycles += 1.0;
  }
  timer.report(state);
  cpu.report(state);
  state.counters["obstacle_share"] = obstacle_cycles / cycles;  // cycles an obstacle decided the command
  state.counters["period_us"] = 1e6 * Ts;
}
BENCHMARK(BM_SensorAssistCycle)->Args({100000, 1, 0})->Args({100000, 1, 1})->Unit(benchmark::kMicrosecond);

}  // namespace
