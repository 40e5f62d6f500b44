#pragma once
// QP exchange format of issue 3 (dense arrays, one JSON object):
//
//   {"H": [[...], ...], "f": [...],              required; H n×n symmetric, f n
//    "A": [[...], ...], "l": [...], "u": [...],  optional; A m×n, l/u m (missing l or u: unbounded side)
//    "A_eq": [[...], ...], "b_eq": [...],        optional (together); A_eq m_eq×n, b_eq m_eq
//    "lb": [...], "ub": [...]}                   optional variable bounds, n each
//
// Bounds: null, or |value| ≥ 1e30 (qp::kInfinity), mean infinite (null in l/lb is −∞, in u/ub +∞).
// Matrix and vector entries must be finite numbers. Extra keys "name", "description", "meta" are
// ignored; any other key is an error. Every error is an InvalidArgument whose message names the
// field, the row/column and the bad value, e.g. "A[2]: row has 4 entries, expected 5 (columns of H)",
// "H(0, 1): not symmetric (H(0, 1) = 1, H(1, 0) = 2)", "f[3]: expected a number (got \"x\")".
// Not real-time: these functions allocate.

#include <string>
#include <string_view>

#include "safeteleop/core/types.hpp"
#include "safeteleop/qp/problem.hpp"
#include "safeteleop/qp/settings.hpp"

namespace safeteleop::io {

/// Parses and validates a QP from JSON text. Throws InvalidArgument.
[[nodiscard]] qp::DenseProblem parse_qp_json(std::string_view text);
/// Reads a QP file; errors are prefixed by the path. Throws InvalidArgument.
[[nodiscard]] qp::DenseProblem read_qp_json(const std::string& path);
/// JSON text of a problem (infinite bounds written as ±1e30; empty optional parts omitted).
[[nodiscard]] std::string qp_to_json(const qp::DenseProblem& problem);
/// Writes qp_to_json(problem) to `path`. Throws InvalidArgument if the file cannot be written.
void write_qp_json(const std::string& path, const qp::DenseProblem& problem);

/// Result of `safeteleop qp solve`: the answer, its KKT residuals and timing over repeated cold solves.
struct QpSolveReport {
  std::string status;  ///< qp::to_string(Status)
  VecX x;
  double objective = 0.0;  ///< ½xᵀHx + fᵀx
  int iterations = 0;
  int active_constraints = 0;
  qp::KktResiduals kkt;
  int repeats = 0;
  double solve_us_median = 0.0;
  double solve_us_p99 = 0.0;
  double solve_us_first = 0.0;  ///< the first solve (reads, validates and copies the matrices)
};

/// {"status", "x", "objective", "iterations", "active_constraints",
///  "kkt": {"primal", "dual", "complementarity", "stationarity"},
///  "solve_us": {"median", "p99", "repeats", "first"}}; non-finite numbers are written as null.
[[nodiscard]] std::string report_to_json(const QpSolveReport& report);

}  // namespace safeteleop::io
