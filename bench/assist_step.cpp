// Assistant::step() latency (issue 4): closed loop (double integrator) through a seeded field of
// box obstacles, operator pushing forward. Arguments: horizon steps N (at 30 Hz; the default limits need
// N >= 31 to stop within the horizon: 0.5 m/s at 0.5 m/s^2 on y takes 30 steps), obstacle count, method.
// Counters: p50_ns / p99_ns / max_ns per step (support/iteration_percentiles.hpp) and the mean time per stage
// (StageTimes) in µs.
#include <benchmark/benchmark.h>

#include <random>
#include <string>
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

// A world that changes every frame (issue 19): the same 10 boxes near the corridor as BM_AssistStep, the
// pilot flying through them. mode 0: the 10 shapes prepared and listed every cycle (the reference, "a
// prepared cycle"); mode 1: every cycle lists 10 NEW shape objects of the same geometry (a sensor that
// re-detects its obstacles each frame; the 10 originals were prepared once, so brod shares their tables);
// mode 2: every cycle 10 new shapes of new sizes, nothing prepared (brod: pending obstacles). In modes 1-2
// each cycle registers 10 shapes (Options::max_registered_obstacles = 20 slots: retiring those of the
// cycle before last). Counters as BM_AssistStep, plus registered_per_cycle.
void BM_AssistNewShapes(benchmark::State& bs) {
  const auto method = static_cast<Method>(bs.range(0));
  const int mode = static_cast<int>(bs.range(1));
  constexpr int kCount = 10, kRing = 64;
  Options o;
  o.method = method;
  o.rate = 30.0;
  o.horizon = 45 / 30.0;
  o.max_obstacles = kCount;
  if (method == Method::robust || method == Method::tube || method == Method::guarded) {
    o.disturbance = safeteleop::geometry::Ellipsoid3(Vec3::Zero(), 0.01 * safeteleop::Mat3::Identity());
  }
  std::mt19937_64 rng(1234);
  std::uniform_real_distribution<double> near_y(0.9, 2.0);
  Vec3 centre[kCount];
  for (int i = 0; i < kCount; ++i)
    centre[i] = Vec3(1.5 + 1.0 * i, ((i % 2 == 0) ? 1.0 : -1.0) * near_y(rng), 0.0);
  auto box = [&](int i, double half) {
    return safeteleop::geometry::Polytope::box(centre[i] - Vec3::Constant(half),
                                               centre[i] + Vec3::Constant(half));
  };
  std::vector<safeteleop::geometry::Polytope> originals;
  for (int i = 0; i < kCount; ++i) originals.push_back(box(i, 0.25));
  std::vector<safeteleop::geometry::Polytope> ring;  // built before the loop: the sensor's work, not step()'s
  ring.reserve(kRing * kCount);
  for (int c = 0; c < kRing; ++c) {
    for (int i = 0; i < kCount; ++i)
      ring.push_back(box(i, mode == 2 ? 0.2 + 0.002 * ((c * 7 + i) % 50) : 0.25));
  }
  std::vector<Obstacle> prepared(kCount), listed(kCount);
  for (int i = 0; i < kCount; ++i) {
    prepared[static_cast<std::size_t>(i)].shape = &originals[static_cast<std::size_t>(i)];
    prepared[static_cast<std::size_t>(i)].id = i;
  }
  Assistant assistant(o);
  if (mode != 2) assistant.prepare(prepared);
  const double Ts = 1.0 / 30.0;
  State s;
  int cycle = 0;
  double registered = 0.0;
  int active = 0;
  safeteleop::bench::IterationPercentiles timer;
  for (auto _ : bs) {
    if (mode != 0) {
      const int c = cycle % kRing;
      for (int i = 0; i < kCount; ++i) {
        listed[static_cast<std::size_t>(i)].shape = &ring[static_cast<std::size_t>(c * kCount + i)];
        listed[static_cast<std::size_t>(i)].id = 1000 + c * kCount + i;
      }
    }
    const std::vector<Obstacle>& list = mode == 0 ? prepared : listed;
    Result r;
    timer.time([&] { r = assistant.step(cycle * Ts, s, Vec3(1.0, 0.0, 0.0), list); });
    benchmark::DoNotOptimize(r);
    registered += (r.notes & kNoteRegistered) != 0 ? 1.0 : 0.0;
    active += r.status == Status::inactive ? 0 : 1;
    s = State::from_stacked(safeteleop::DoubleIntegrator::step(s.stacked(), r.a_assisted, Ts));
    if (++cycle % 240 == 0) {  // restart the 8 s flight
      s = State{};
      assistant.reset();
    }
  }
  timer.report(bs);
  const double n = static_cast<double>(bs.iterations());
  bs.counters["registering_frac"] = registered / n;
  bs.counters["active_frac"] = active / n;
  bs.SetLabel(std::string(to_string(method)) + (mode == 0   ? " prepared"
                                                : mode == 1 ? " new objects"
                                                            : " new sizes"));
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

BENCHMARK(BM_AssistNewShapes)
    ->ArgNames({"method", "mode"})
    ->ArgsProduct({{static_cast<long>(Method::svm), static_cast<long>(Method::brod), kReach,
                    static_cast<long>(Method::robust), static_cast<long>(Method::terminal),
                    static_cast<long>(Method::tube), kGuarded},
                   {0, 1, 2}})
    ->Unit(benchmark::kMicrosecond);
