// QP JSON format: round trip, infinite bounds, and errors that name the field, row and value.

#include <gtest/gtest.h>

#include <random>
#include <string>

#include "safeteleop/core/error.hpp"
#include "safeteleop/io/qp_json.hpp"

namespace st = safeteleop;
namespace io = safeteleop::io;
namespace qp = safeteleop::qp;

namespace {

// Expects parse_qp_json(text) to throw an InvalidArgument whose message contains every `parts`.
void expect_error(const std::string& text, std::initializer_list<std::string> parts) {
  try {
    (void)io::parse_qp_json(text);
    ADD_FAILURE() << "no exception for " << text;
  } catch (const st::InvalidArgument& e) {
    const std::string what = e.what();
    for (const auto& part : parts)
      EXPECT_NE(what.find(part), std::string::npos) << "'" << part << "' not in: " << what;
  }
}

}  // namespace

TEST(QpJson, RoundTripPreservesEveryField) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n(0.0, 1.0);
  qp::DenseProblem p;
  const int nx = 5;
  st::MatX M(nx, nx);
  for (int i = 0; i < nx * nx; ++i) M(i) = n(rng);
  p.H = M * M.transpose() + st::MatX::Identity(nx, nx);
  p.f = st::VecX::NullaryExpr(nx, [&] { return n(rng); });
  p.A = st::MatX::NullaryExpr(3, nx, [&] { return n(rng); });
  p.l = (st::VecX(3) << -1.0, -qp::kInfinity, 0.25).finished();
  p.u = (st::VecX(3) << 1.0, 2.0, qp::kInfinity).finished();
  p.A_eq = st::MatX::NullaryExpr(1, nx, [&] { return n(rng); });
  p.b_eq = st::VecX::Constant(1, 0.1);
  p.lb = st::VecX::Constant(nx, -qp::kInfinity);
  p.ub = st::VecX::Constant(nx, 3.0);
  const qp::DenseProblem q = io::parse_qp_json(io::qp_to_json(p));
  EXPECT_EQ(q.H, p.H);  // bit-exact: doubles are written with round-trip precision
  EXPECT_EQ(q.f, p.f);
  EXPECT_EQ(q.A, p.A);
  EXPECT_EQ(q.l, p.l);
  EXPECT_EQ(q.u, p.u);
  EXPECT_EQ(q.A_eq, p.A_eq);
  EXPECT_EQ(q.b_eq, p.b_eq);
  EXPECT_EQ(q.lb, p.lb);
  EXPECT_EQ(q.ub, p.ub);
}

TEST(QpJson, InfiniteBoundsAndOptionalParts) {
  const auto p = io::parse_qp_json(
      R"({"H": [[2, 0], [0, 2]], "f": [1, -1], "A": [[1, 1], [1, -1]], "l": [null, -1e30], "u": [1e31, 3],
          "lb": [null, 0], "name": "t"})");
  EXPECT_EQ(p.l(0), -qp::kInfinity);
  EXPECT_EQ(p.l(1), -qp::kInfinity);
  EXPECT_EQ(p.u(0), qp::kInfinity);
  EXPECT_EQ(p.u(1), 3.0);
  EXPECT_EQ(p.lb(0), -qp::kInfinity);
  EXPECT_EQ(p.ub(1), qp::kInfinity);  // ub missing: unbounded
  EXPECT_EQ(p.A_eq.rows(), 0);
  EXPECT_EQ(p.A_eq.cols(), 2);
  const auto only = io::parse_qp_json(R"({"H": [[1]], "f": [0], "A": [[1]], "u": [2]})");
  EXPECT_EQ(only.l(0), -qp::kInfinity);
  EXPECT_EQ(only.lb.size(), 0);
}

TEST(QpJson, ErrorsNameFieldRowAndValue) {
  expect_error(R"({"H": [[1, 0], [0, 1]], "f": [0, 0], "A": [[1, 2], [1, 2, 3]], "u": [1, 1]})",
               {"A[1]", "3 entries", "expected 2"});
  expect_error(R"({"H": [[1, 2], [0, 1]], "f": [0, 0]})", {"H(0, 1)", "not symmetric", "2"});
  expect_error(R"({"H": [[1, 0], [0, 1]], "f": [0, "x"]})", {"f[1]", "expected a number", "\"x\""});
  expect_error(R"({"H": [[1, 0], [0, 1]], "f": [0, null]})", {"f[1]", "expected a number", "null"});
  expect_error(R"({"H": [[1, 0], [0, 1]], "f": [0]})", {"f", "1 entries", "expected 2"});
  expect_error(R"({"H": [[1, 0], [0, true]], "f": [0, 0]})", {"H[1][1]", "true"});
  expect_error(R"({"H": [[1, 0], [0, 1]], "f": [0, 0], "A": [[1, 0]], "l": [2], "u": [1]})",
               {"l[0] = 2", "u[0] = 1"});
  expect_error(R"({"H": [[1, 0], [0, 1]], "f": [0, 0], "A": [[1, 0]], "u": [1, 2]})",
               {"u", "2 entries", "rows of A"});
  expect_error(R"({"H": [[1, 0], [0, 1]], "f": [0, 0], "lb": [0, "a"]})", {"lb[1]", "\"a\""});
  expect_error(R"({"H": [[1, 0], [0, 1]], "f": [0, 0], "A_eq": [[1, 0]]})", {"b_eq", "together"});
  expect_error(R"({"H": [[1, 0], [0, 1]], "f": [0, 0], "Aeq": []})", {"Aeq", "unknown field"});
  expect_error(R"({"f": [0]})", {"H", "missing"});
  expect_error(R"({"H": [[1, 0], [0, 1e400]], "f": [0, 0]})", {"JSON"});
  expect_error(R"({"H": [[1, 0], [0, 1]], "f": [0, 0)", {"JSON", "parse error"});
  expect_error(R"([1, 2])", {"JSON", "expected an object"});
}

TEST(QpJson, FileErrorsNameThePath) {
  try {
    (void)io::read_qp_json("/nonexistent/dir/problem.json");
    FAIL() << "no exception";
  } catch (const st::InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/problem.json"), std::string::npos);
  }
}

TEST(QpJson, ReportHasEveryField) {
  io::QpSolveReport r;
  r.status = "solved";
  r.x = (st::VecX(2) << 1.5, -2.0).finished();
  r.objective = -3.25;
  r.iterations = 4;
  r.kkt.primal = 1e-12;
  r.kkt.stationarity = std::nan("");
  r.repeats = 3;
  r.solve_us_median = 10.5;
  r.solve_us_p99 = 12.0;
  r.solve_us_first = 80.5;
  const std::string text = io::report_to_json(r);
  for (const char* key :
       {"\"status\": \"solved\"", "\"x\"", "1.5", "\"objective\": -3.25", "\"iterations\": 4",
        "\"primal\": 1e-12", "\"stationarity\": null", "\"complementarity\"", "\"dual\"", "\"median\": 10.5",
        "\"p99\": 12.0", "\"repeats\": 3", "\"first\": 80.5"}) {
    EXPECT_NE(text.find(key), std::string::npos) << key << " not in " << text;
  }
}
