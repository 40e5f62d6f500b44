#include "safeteleop/io/qp_json.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "safeteleop/core/error.hpp"

namespace safeteleop::io {

namespace {

using nlohmann::json;

std::string show(const json& value) {
  std::string text = value.dump();
  if (text.size() > 40) text = text.substr(0, 37) + "...";
  return text;
}

[[noreturn]] void fail(const std::string& where, const std::string& message) {
  throw InvalidArgument(where + ": " + message);
}

std::string index_name(const std::string& field, std::size_t i) {
  return field + "[" + std::to_string(i) + "]";
}

// A finite number (matrices, f, b_eq).
double finite_number(const json& value, const std::string& where) {
  if (!value.is_number()) fail(where, "expected a number (got " + show(value) + ")");
  const double x = value.get<double>();
  if (!std::isfinite(x)) fail(where, "must be finite (got " + show(value) + ")");
  return x;
}

// A bound: number, ±inf beyond kInfinity, or null (= `infinite_sign` · ∞).
double bound_number(const json& value, const std::string& where, double infinite_sign) {
  if (value.is_null()) return infinite_sign * qp::kInfinity;
  if (!value.is_number()) fail(where, "expected a number or null (got " + show(value) + ")");
  const double x = value.get<double>();
  if (std::isnan(x)) fail(where, "must not be NaN");
  if (x >= qp::kInfinity) return qp::kInfinity;
  if (x <= -qp::kInfinity) return -qp::kInfinity;
  return x;
}

MatX matrix(const json& value, const std::string& field, Eigen::Index cols, const std::string& cols_name) {
  if (!value.is_array()) fail(field, "expected an array of rows (got " + show(value) + ")");
  MatX M(static_cast<Eigen::Index>(value.size()), cols < 0 ? 0 : cols);
  for (std::size_t i = 0; i < value.size(); ++i) {
    const json& row = value[i];
    const std::string where = index_name(field, i);
    if (!row.is_array()) fail(where, "expected an array of numbers (got " + show(row) + ")");
    if (cols >= 0 && static_cast<Eigen::Index>(row.size()) != cols) {
      fail(where, "row has " + std::to_string(row.size()) + " entries, expected " + std::to_string(cols) +
                      " (" + cols_name + ")");
    }
    for (std::size_t j = 0; j < row.size(); ++j) {
      M(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) =
          finite_number(row[j], where + "[" + std::to_string(j) + "]");
    }
  }
  return M;
}

VecX vector(const json& value, const std::string& field, Eigen::Index size, const std::string& size_name,
            bool is_bound, double infinite_sign) {
  if (!value.is_array()) fail(field, "expected an array (got " + show(value) + ")");
  if (static_cast<Eigen::Index>(value.size()) != size) {
    fail(field, "has " + std::to_string(value.size()) + " entries, expected " + std::to_string(size) + " (" +
                    size_name + ")");
  }
  VecX v(size);
  for (std::size_t i = 0; i < value.size(); ++i) {
    const std::string where = index_name(field, i);
    v(static_cast<Eigen::Index>(i)) =
        is_bound ? bound_number(value[i], where, infinite_sign) : finite_number(value[i], where);
  }
  return v;
}

void check_ordered(const VecX& lo, const VecX& hi, const std::string& lo_name, const std::string& hi_name) {
  for (Eigen::Index i = 0; i < lo.size(); ++i) {
    if (lo(i) > hi(i)) {
      std::ostringstream os;
      os.precision(17);
      os << lo_name << "[" << i << "] = " << lo(i) << " is greater than " << hi_name << "[" << i
         << "] = " << hi(i);
      throw InvalidArgument(os.str());
    }
  }
}

json finite_or_null(double x) { return std::isfinite(x) ? json(x) : json(nullptr); }

json bound_json(double x) {
  if (x >= qp::kInfinity) return json(qp::kInfinity);
  if (x <= -qp::kInfinity) return json(-qp::kInfinity);
  return json(x);
}

json matrix_json(const MatX& M) {
  json rows = json::array();
  for (Eigen::Index i = 0; i < M.rows(); ++i) {
    json row = json::array();
    for (Eigen::Index j = 0; j < M.cols(); ++j) row.push_back(M(i, j));
    rows.push_back(std::move(row));
  }
  return rows;
}

json vector_json(const VecX& v, bool is_bound) {
  json out = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) out.push_back(is_bound ? bound_json(v(i)) : json(v(i)));
  return out;
}

}  // namespace

qp::DenseProblem parse_qp_json(std::string_view text) {
  json root;
  try {
    root = json::parse(text.begin(), text.end());
  } catch (const json::parse_error& e) {
    throw InvalidArgument(std::string("JSON: parse error at byte ") + std::to_string(e.byte) + ": " +
                          e.what());
  } catch (const json::exception& e) {
    throw InvalidArgument(std::string("JSON: ") + e.what());
  }
  if (!root.is_object()) fail("JSON", "expected an object with fields H, f, ... (got " + show(root) + ")");
  for (const auto& [key, value] : root.items()) {
    static const char* const known[] = {"H",    "f",  "A",  "l",    "u",           "A_eq",
                                        "b_eq", "lb", "ub", "name", "description", "meta"};
    bool ok = false;
    for (const char* k : known) ok = ok || key == k;
    if (!ok) fail(key, "unknown field (expected H, f, A, l, u, A_eq, b_eq, lb, ub)");
  }
  if (!root.contains("H")) fail("H", "missing (required)");
  if (!root.contains("f")) fail("f", "missing (required)");
  qp::DenseProblem p;
  const json& H = root["H"];
  if (!H.is_array() || H.empty()) fail("H", "expected a non-empty array of rows (got " + show(H) + ")");
  const auto n = static_cast<Eigen::Index>(H.size());
  p.H = matrix(H, "H", n, "H must be square: rows of H");
  const double scale = std::max(1.0, p.H.cwiseAbs().maxCoeff());
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = i + 1; j < n; ++j) {
      if (std::abs(p.H(i, j) - p.H(j, i)) > 1e-9 * scale) {
        std::ostringstream os;
        os.precision(17);
        os << "H(" << i << ", " << j << "): not symmetric (H(" << i << ", " << j << ") = " << p.H(i, j)
           << ", H(" << j << ", " << i << ") = " << p.H(j, i) << ")";
        throw InvalidArgument(os.str());
      }
    }
  }
  p.f = vector(root["f"], "f", n, "columns of H", false, 0.0);

  if (root.contains("A")) {
    p.A = matrix(root["A"], "A", n, "columns of H");
    const Eigen::Index m = p.A.rows();
    p.l = root.contains("l") ? vector(root["l"], "l", m, "rows of A", true, -1.0)
                             : VecX::Constant(m, -qp::kInfinity);
    p.u = root.contains("u") ? vector(root["u"], "u", m, "rows of A", true, 1.0)
                             : VecX::Constant(m, qp::kInfinity);
    check_ordered(p.l, p.u, "l", "u");
  } else {
    if (root.contains("l")) fail("l", "given without A");
    if (root.contains("u")) fail("u", "given without A");
    p.A.resize(0, n);
    p.l.resize(0);
    p.u.resize(0);
  }
  if (root.contains("A_eq") != root.contains("b_eq")) {
    fail(root.contains("A_eq") ? "b_eq" : "A_eq", "A_eq and b_eq must be given together");
  }
  if (root.contains("A_eq")) {
    p.A_eq = matrix(root["A_eq"], "A_eq", n, "columns of H");
    p.b_eq = vector(root["b_eq"], "b_eq", p.A_eq.rows(), "rows of A_eq", false, 0.0);
  } else {
    p.A_eq.resize(0, n);
    p.b_eq.resize(0);
  }
  if (root.contains("lb") || root.contains("ub")) {
    p.lb = root.contains("lb") ? vector(root["lb"], "lb", n, "columns of H", true, -1.0)
                               : VecX::Constant(n, -qp::kInfinity);
    p.ub = root.contains("ub") ? vector(root["ub"], "ub", n, "columns of H", true, 1.0)
                               : VecX::Constant(n, qp::kInfinity);
    check_ordered(p.lb, p.ub, "lb", "ub");
  }
  return p;
}

qp::DenseProblem read_qp_json(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InvalidArgument(path + ": cannot open file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  try {
    return parse_qp_json(buffer.str());
  } catch (const InvalidArgument& e) {
    throw InvalidArgument(path + ": " + e.what());
  }
}

std::string qp_to_json(const qp::DenseProblem& problem) {
  json root;
  root["H"] = matrix_json(problem.H);
  root["f"] = vector_json(problem.f, false);
  if (problem.A.rows() > 0) {
    root["A"] = matrix_json(problem.A);
    root["l"] = vector_json(problem.l, true);
    root["u"] = vector_json(problem.u, true);
  }
  if (problem.A_eq.rows() > 0) {
    root["A_eq"] = matrix_json(problem.A_eq);
    root["b_eq"] = vector_json(problem.b_eq, false);
  }
  if (problem.lb.size() > 0) root["lb"] = vector_json(problem.lb, true);
  if (problem.ub.size() > 0) root["ub"] = vector_json(problem.ub, true);
  return root.dump();
}

void write_qp_json(const std::string& path, const qp::DenseProblem& problem) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw InvalidArgument(path + ": cannot open file for writing");
  out << qp_to_json(problem) << '\n';
  if (!out) throw InvalidArgument(path + ": write failed");
}

std::string report_to_json(const QpSolveReport& report) {
  json root;
  root["status"] = report.status;
  json x = json::array();
  for (Eigen::Index i = 0; i < report.x.size(); ++i) x.push_back(finite_or_null(report.x(i)));
  root["x"] = std::move(x);
  root["objective"] = finite_or_null(report.objective);
  root["iterations"] = report.iterations;
  root["active_constraints"] = report.active_constraints;
  root["kkt"] = {{"primal", finite_or_null(report.kkt.primal)},
                 {"dual", finite_or_null(report.kkt.dual)},
                 {"complementarity", finite_or_null(report.kkt.complementarity)},
                 {"stationarity", finite_or_null(report.kkt.stationarity)}};
  root["solve_us"] = {{"median", finite_or_null(report.solve_us_median)},
                      {"p99", finite_or_null(report.solve_us_p99)},
                      {"repeats", report.repeats},
                      {"first", finite_or_null(report.solve_us_first)}};
  return root.dump(2);
}

}  // namespace safeteleop::io
