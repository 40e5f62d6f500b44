// `safeteleop qp solve` and `safeteleop qp mpc`.

#include <algorithm>
#include <cstdint>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "safeteleop/core/clock.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/io/qp_json.hpp"
#include "safeteleop/mpc/benchmark_problem.hpp"
#include "safeteleop/qp/solver.hpp"

namespace safeteleop::cli {

namespace {

struct SolveArgs {
  std::string problem;
  int repeat = 1;
  bool reread = false;  // every repeat reads the matrices (DenseChanges::all), not only the first
};

struct MpcArgs {
  std::string preset;  // "", "easy" or "hard"
  int horizon = 50;
  int halfspaces = 4;
  bool terminal = false;
  bool falling_weights = false;
  std::uint64_t seed = 1;
  int cycle = 0;
  std::string out;
};

int run_solve(const SolveArgs& args) {
  const qp::DenseProblem problem = io::read_qp_json(args.problem);
  const auto n = static_cast<int>(problem.H.rows());
  qp::DenseSolver solver(n, static_cast<int>(problem.A_eq.rows()), static_cast<int>(problem.A.rows()));
  std::vector<double> times_us;
  times_us.reserve(static_cast<std::size_t>(args.repeat));
  // K cold solves (empty working set each time). The problem does not change between them, so after the
  // first (which reads, validates and copies the matrices) the solver is told so (DenseChanges::vectors)
  // unless --reread; every solve still validates the vectors and runs the method from scratch.
  for (int r = 0; r < args.repeat; ++r) {
    const auto changes = r == 0 || args.reread ? qp::DenseChanges::all : qp::DenseChanges::vectors;
    const std::int64_t t0 = monotonic_ns();
    (void)solver.solve(problem, qp::WarmStart::cold, changes);
    const std::int64_t t1 = monotonic_ns();
    times_us.push_back(static_cast<double>(t1 - t0) * 1e-3);
  }
  const qp::Info& info = solver.info();
  if (info.status == qp::Status::invalid_input) {
    throw InvalidArgument(args.problem +
                          ": the solver rejected the problem (invalid_input: H not positive definite or "
                          "inconsistent data)");
  }
  io::QpSolveReport report;
  report.status = qp::to_string(info.status);
  report.x = solver.x();
  report.objective = qp::objective(problem, report.x);
  report.iterations = info.iterations;
  report.active_constraints = info.active_constraints;
  report.kkt =
      qp::kkt_residuals(problem, report.x, VecX(solver.y_eq()), VecX(solver.y()),
                        problem.lb.size() > 0 || problem.ub.size() > 0 ? VecX(solver.y_bounds()) : VecX());
  report.solve_us_first = times_us.front();
  std::sort(times_us.begin(), times_us.end());
  report.repeats = args.repeat;
  report.solve_us_median = times_us[times_us.size() / 2];
  report.solve_us_p99 = times_us[std::min(times_us.size() - 1, (times_us.size() * 99) / 100)];
  std::cout << io::report_to_json(report) << '\n';
  return kExitOk;
}

int run_mpc(const MpcArgs& args) {
  mpc::BenchmarkProblemOptions o;
  if (args.preset == "easy") o = mpc::BenchmarkProblemOptions::easy();
  if (args.preset == "hard") o = mpc::BenchmarkProblemOptions::hard();
  o.horizon = args.horizon;
  if (args.preset.empty()) {
    o.halfspaces_per_step = args.halfspaces;
    o.terminal_zero_velocity = args.terminal;
    o.falling_weights = args.falling_weights;
  }
  o.seed = args.seed;
  o.cycles = args.cycle + 1;
  mpc::BenchmarkSequence sequence(o);
  if (args.preset.empty()) {
    // No solver in the loop: the state is advanced with the clipped operator command (see
    // benchmark_problem.hpp), so the file does not depend on any solver.
    for (int c = 0; c < args.cycle; ++c) sequence.advance();
  } else {
    // The benchmark's closed loop (bench_qp_mpc): each cycle solved by the LTI-chain solver, its plan
    // applied (and, for the hard case, the next planes placed along it). Cycle K is the benchmark's.
    qp::LtiChainSolver solver(o.horizon, 3, 6, static_cast<int>(sequence.chain().C.rows()));
    for (int c = 0; c < args.cycle; ++c) {
      if (solver.solve(sequence.chain()) == qp::Status::solved) {
        sequence.advance_with_plan(solver.x());
      } else {
        sequence.advance();
      }
    }
  }
  qp::DenseProblem dense;
  sequence.qp().to_dense(dense);
  io::write_qp_json(args.out, dense);
  nlohmann::json summary = {{"out", args.out},
                            {"cycle", args.cycle},
                            {"variables", dense.H.rows()},
                            {"rows", dense.A.rows()},
                            {"case", args.preset.empty() ? "custom" : args.preset},
                            {"horizon", o.horizon},
                            {"halfspaces", o.halfspaces_per_step},
                            {"terminal", o.terminal_zero_velocity},
                            {"falling_weights", o.falling_weights},
                            {"seed", args.seed}};
  std::cout << summary.dump() << '\n';
  return kExitOk;
}

}  // namespace

void add_qp_command(CLI::App& app, int& exit_code) {
  CLI::App* qp_app =
      app.add_subcommand("qp", "QP solver tools: solve a JSON problem, write benchmark MPC QPs");
  qp_app->require_subcommand(1);

  auto solve_args = std::make_shared<SolveArgs>();
  CLI::App* solve =
      qp_app->add_subcommand("solve", "Solve a QP given in JSON (format: io/qp_json.hpp); prints JSON");
  solve->add_option("problem", solve_args->problem, "QP file (JSON)")->required();
  solve->add_option("--repeat", solve_args->repeat, "number of cold solves timed (median, p99)")
      ->check(CLI::Range(1, 1000000));
  solve->add_flag("--reread", solve_args->reread,
                  "every repeat reads and validates the matrices (DenseChanges::all), not only the first");
  solve->callback([solve_args, &exit_code] { exit_code = run_solve(*solve_args); });

  auto mpc_args = std::make_shared<MpcArgs>();
  CLI::App* mpc_app = qp_app->add_subcommand(
      "mpc", "Write one cycle of the benchmark MPC QP (mpc/benchmark_problem.hpp) as JSON");
  CLI::Option* preset =
      mpc_app
          ->add_option("--case", mpc_args->preset,
                       "benchmark case of bench_qp_mpc (easy: 4 half-spaces; hard: 10, v[N] = 0, weights "
                       "1000 -> 1, pushing operator), in its closed loop with the LTI-chain solver")
          ->check(CLI::IsMember({"easy", "hard"}));
  mpc_app->add_option("--horizon", mpc_args->horizon, "horizon N (Ts = 1/30 s)")->check(CLI::Range(1, 10000));
  mpc_app->add_option("--halfspaces", mpc_args->halfspaces, "position half-spaces per step")
      ->check(CLI::Range(0, 100))
      ->excludes(preset);
  mpc_app->add_flag("--terminal", mpc_args->terminal, "terminal constraint v[N] = 0 (7.3c)")
      ->excludes(preset);
  mpc_app->add_flag("--falling-weights", mpc_args->falling_weights, "weights falling 1000 -> 1 (7.4)")
      ->excludes(preset);
  mpc_app->add_option("--seed", mpc_args->seed, "seed of the world and the operator");
  mpc_app->add_option("--cycle", mpc_args->cycle, "cycle of the sequence to write (0-based)")
      ->check(CLI::Range(0, 1000000));
  mpc_app->add_option("--out", mpc_args->out, "output file (JSON)")->required();
  mpc_app->callback([mpc_args, &exit_code] { exit_code = run_mpc(*mpc_args); });
}

}  // namespace safeteleop::cli
