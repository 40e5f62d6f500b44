// Ellipsoidal vs exact support-function constraint tightening (issue 4, "beyond the thesis"): the
// ratio of the margins each subtracts, for `robust` (open-loop deviation at step N) and `tube` (mRPI,
// position / velocity / input), with the disturbance of the Ch. 6-7 experiments; and the cost of one
// row margin (the per-cycle work). Counters: ratio_* = ellipsoidal / exact (> 1: exact is less
// conservative by that factor).
#include <benchmark/benchmark.h>

#include <string>
#include <utility>

#include "safeteleop/mpc/tightening_exact.hpp"
#include "safeteleop/mpc/tube.hpp"
#include "safeteleop/reach/deviation.hpp"

namespace {

using namespace safeteleop;

const geometry::Ellipsoid3 kW(Vec3::Zero(), Vec3(0.75, 0.19, 1.47).asDiagonal());  // Ch. 6 shape

void BM_RobustRowMargin(benchmark::State& bs) {
  const bool exact = bs.range(0) != 0;
  const double Ts = 1.0 / 30.0;
  const int N = 45;
  reach::ForwardReachOptions fo;
  fo.Ts = Ts;
  fo.N = N;
  const reach::DeviationSets dev(fo, kW, geometry::Ellipsoid6());
  const mpc::Tightening ell = mpc::deviation_tightening(dev);
  mpc::Tightening ex = ell;
  mpc::make_exact_deviation(ex, Ts, kW, geometry::Ellipsoid6());
  const mpc::Tightening& t = exact ? ex : ell;
  Vec3 a = Vec3(0.6, 0.0, 0.8);
  int k = 1;
  for (auto _ : bs) {
    benchmark::DoNotOptimize(t.row_margin(a, k));
    k = k % N + 1;
  }
  const std::pair<const char*, Vec3> dirs[] = {
      {"x", Vec3::UnitX()}, {"y", Vec3::UnitY()}, {"xz", Vec3(0.6, 0.0, 0.8)}};
  for (const auto& [name, dir] : dirs) {
    bs.counters[std::string("ratio_N_") + name] = ell.row_margin(dir, N) / ex.row_margin(dir, N);
    bs.counters[std::string("ratio_N/2_") + name] = ell.row_margin(dir, N / 2) / ex.row_margin(dir, N / 2);
  }
  bs.counters["ratio_velocity_x"] = ell.velocity_margin.x() / ex.velocity_margin.x();
  bs.SetLabel(exact ? "robust exact" : "robust ellipsoidal");
}
BENCHMARK(BM_RobustRowMargin)->Arg(0)->Arg(1);

void BM_TubeRowMargin(benchmark::State& bs) {
  const bool exact = bs.range(0) != 0;
  const double Ts = 1.0 / 30.0;
  const int N = 45;
  const geometry::Ellipsoid3 W(Vec3::Zero(), Vec3(0.3, 0.3, 0.3).cwiseAbs2().asDiagonal());  // Ch. 7
  const mpc::Tube tube = mpc::make_tube(mpc::thesis_tube_gain(), W, Ts, N, 3000);
  mpc::Tightening ex = tube.tightening;
  mpc::make_exact_tube(ex, mpc::thesis_tube_gain(), Ts, W);
  const mpc::Tightening& t = exact ? ex : tube.tightening;
  const Vec3 a(0.6, 0.0, 0.8);
  for (auto _ : bs) benchmark::DoNotOptimize(t.row_margin(a, 3));
  bs.counters["ratio_position_x"] =
      tube.tightening.row_margin(Vec3::UnitX(), 1) / ex.row_margin(Vec3::UnitX(), 1);
  bs.counters["ratio_position_xz"] = tube.tightening.row_margin(a, 1) / ex.row_margin(a, 1);
  bs.counters["ratio_velocity_x"] = tube.tightening.velocity_margin.x() / ex.velocity_margin.x();
  bs.counters["ratio_input_x"] = tube.tightening.input_margin.x() / ex.input_margin.x();
  bs.SetLabel(exact ? "tube exact" : "tube ellipsoidal");
}
BENCHMARK(BM_TubeRowMargin)->Arg(0)->Arg(1);

}  // namespace
