// Assistant::step() latency (issue 4): closed loop (double integrator) through a seeded field of
// box obstacles, operator pushing forward. Arguments: horizon steps N (at 30 Hz; the default limits need
// N >= 31 to stop within the horizon: 0.5 m/s at 0.5 m/s^2 on y takes 30 steps), obstacle count, method.
// Counters: p50_ns / p99_ns / max_ns per step (support/iteration_percentiles.hpp) and the mean time per stage
// (StageTimes) in µs.
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/assist/diagnostics.hpp"
#include "safeteleop/core/double_integrator.hpp"
#include "support/iteration_percentiles.hpp"

namespace {

using safeteleop::State;
using safeteleop::Vec3;
using namespace safeteleop::assist;

void BM_AssistStep(benchmark::State& bs) {
  const int N = static_cast<int>(bs.range(0));
  const int count = static_cast<int>(bs.range(1));
  const auto method = static_cast<Method>(bs.range(2));
  Options o;
  o.method = method;
  o.rate = 30.0;
  o.horizon = N / 30.0;
  o.max_obstacles = count;
  if (method == Method::robust || method == Method::tube || method == Method::guarded) {
    o.disturbance = safeteleop::geometry::Ellipsoid3(Vec3::Zero(), 0.01 * safeteleop::Mat3::Identity());
  }
  // Obstacles: 0.5 m boxes, the first ones near the corridor the vehicle flies through, the rest
  // spread over a 40 m x 40 m area (seeded).
  std::mt19937_64 rng(1234);
  std::uniform_real_distribution<double> ux(2.0, 40.0), uy(-20.0, 20.0), uz(-2.0, 2.0), near_y(0.9, 2.0);
  std::vector<safeteleop::geometry::Polytope> shapes;
  shapes.reserve(static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i) {
    const double side = (i % 2 == 0) ? 1.0 : -1.0;
    const Vec3 c = i < 10 ? Vec3(1.5 + 1.0 * i, side * near_y(rng), 0.0) : Vec3(ux(rng), uy(rng), uz(rng));
    shapes.push_back(safeteleop::geometry::Polytope::box(c - Vec3::Constant(0.25), c + Vec3::Constant(0.25)));
  }
  std::vector<Obstacle> obstacles(static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i) {
    obstacles[static_cast<std::size_t>(i)].shape = &shapes[static_cast<std::size_t>(i)];
    obstacles[static_cast<std::size_t>(i)].id = i;
  }
  Assistant assistant(o);
  assistant.prepare(obstacles);
  const double Ts = 1.0 / 30.0;
  State s;
  int cycle = 0;
  double stage[5] = {0, 0, 0, 0, 0};
  int active = 0;
  safeteleop::bench::IterationPercentiles timer;
  for (auto _ : bs) {
    Result r;
    timer.time([&] { r = assistant.step(cycle * Ts, s, Vec3(1.0, 0.0, 0.0), obstacles); });
    benchmark::DoNotOptimize(r);
    stage[0] += r.times.predict_us;
    stage[1] += r.times.reach_us;
    stage[2] += r.times.region_us;
    stage[3] += r.times.build_us;
    stage[4] += r.times.qp_us;
    active += r.status == Status::inactive ? 0 : 1;
    s = State::from_stacked(safeteleop::DoubleIntegrator::step(s.stacked(), r.a_assisted, Ts));
    if (++cycle % 240 == 0) {  // restart the 8 s flight
      s = State{};
      assistant.reset();
    }
  }
  timer.report(bs);
  const double n = static_cast<double>(bs.iterations());
  bs.counters["predict_us"] = stage[0] / n;
  bs.counters["reach_us"] = stage[1] / n;
  bs.counters["region_us"] = stage[2] / n;
  bs.counters["build_us"] = stage[3] / n;
  bs.counters["qp_us"] = stage[4] / n;
  bs.counters["active_frac"] = active / n;
  bs.SetLabel(to_string(method));
}

constexpr long kReach = static_cast<long>(Method::reach);
constexpr long kGuarded = static_cast<long>(Method::guarded);
constexpr long kSvm = static_cast<long>(Method::svm);

}  // namespace

BENCHMARK(BM_AssistStep)
    ->ArgNames({"N", "obstacles", "method"})
    ->Args({45, 10, kReach})
    ->Args({45, 100, kReach})
    ->Args({45, 1000, kReach})
    ->Args({31, 10, kReach})  // N < 31 cannot stop from 0.5 m/s at 0.5 m/s^2 on y (Options::validate)
    ->Args({60, 10, kReach})
    ->Args({90, 10, kReach})
    ->Args({45, 10, kGuarded})
    ->Args({45, 100, kGuarded})
    ->Args({45, 10, kSvm})
    ->Unit(benchmark::kMicrosecond);
