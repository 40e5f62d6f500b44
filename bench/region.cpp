// region/ benchmarks: SVM region for 10/100/1000 box obstacles; reach region (Ch. 5) for N = 45 and
// 10/100 obstacles. Per-iteration times are recorded and reported as median / p99 counters (us).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <random>
#include <vector>

#include "safeteleop/reach/forward.hpp"
#include "safeteleop/region/region.hpp"

namespace {

using namespace safeteleop;

region::ObstacleField make_field(int count, int horizon) {
  region::ObstacleFieldOptions o;
  o.capacity = count;
  o.horizon = horizon;
  o.Ts = 1.5 / horizon;
  o.lowner_john = false;
  region::ObstacleField f(o);
  std::mt19937_64 rng(1000 + static_cast<unsigned>(count));
  std::uniform_real_distribution<double> x(0.5, 6.0), y(-3.0, 3.0), e(0.1, 0.4);
  for (int i = 0; i < count; ++i) {
    const Vec3 h(e(rng), e(rng), 0.5);
    (void)f.add_static(i, geometry::Polytope::box(-h, h));
    (void)f.set_translation(i, Vec3(x(rng), y(rng), 0.5));
  }
  return f;
}

void report(benchmark::State& state, std::vector<double>& us) {
  if (us.empty()) return;
  std::sort(us.begin(), us.end());
  state.counters["median_us"] = us[us.size() / 2];
  state.counters["p99_us"] = us[std::min(us.size() - 1, static_cast<std::size_t>(0.99 * us.size()))];
}

void BM_SvmRegion(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  region::ObstacleField f = make_field(n, 45);
  region::HalfspaceSet set(n);
  std::vector<double> us;
  us.reserve(1 << 16);
  double px = 0.0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const region::RegionInfo info = region::svm_region(f, Vec3(px, 0.0, 0.5), set);
    const auto t1 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(info);
    if (us.size() < us.capacity()) us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    px = px > 0.3 ? 0.0 : px + 0.01;
  }
  report(state, us);
}
BENCHMARK(BM_SvmRegion)->Arg(10)->Arg(100)->Arg(1000)->Unit(benchmark::kMicrosecond);

void BM_ReachRegion(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  constexpr int N = 45;
  region::ObstacleField f = make_field(n, N);
  reach::ForwardReachOptions ro;
  ro.N = N;
  ro.Ts = 1.5 / N;
  const reach::ForwardReach fr(ro, Vec3(2.0, 0.5, 2.0).cwiseAbs2().asDiagonal() * 3.0);
  reach::ForwardReachSets sets = fr.make_sets();
  region::ReachRegion reg(f, N);
  region::StepRegions out(N, n);
  std::vector<double> us;
  us.reserve(1 << 16);
  double px = 0.0;
  for (auto _ : state) {
    Vec6 x0;
    x0 << px, 0.0, 0.5, 1.0, 0.0, 0.0;
    (void)fr.update(x0, Vec3(0.5, 0.0, 0.0), sets);
    const auto t0 = std::chrono::steady_clock::now();
    const region::RegionInfo info = reg.update(f, fr, sets, out);
    const auto t1 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(info);
    if (us.size() < us.capacity()) us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    state.counters["rows"] = info.rows;
    px = px > 0.3 ? 0.0 : px + 0.01;
  }
  report(state, us);
}
BENCHMARK(BM_ReachRegion)->Arg(10)->Arg(100)->Unit(benchmark::kMicrosecond);

}  // namespace
