// Run logs and summary: see include/safeteleop/io/log.hpp.
#include "safeteleop/io/log.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <utility>

#include "safeteleop/core/error.hpp"

namespace safeteleop::io {

namespace {

constexpr const char* kLogHeader =
    "t,px,py,pz,vx,vy,vz,ahx,ahy,ahz,ax,ay,az,status,cycle_us,clearance,clearance_min,active";

void put(std::string& out, double value) {
  char buf[32];
  const int n = std::snprintf(buf, sizeof buf, "%.17g", value);
  out.append(buf, static_cast<std::size_t>(n));
}

void put3(std::string& out, const Vec3& v) {
  for (int i = 0; i < 3; ++i) {
    put(out, v(i));
    out += ',';
  }
}

bool is_fallback(assist::Status s) {
  return s == assist::Status::fallback_previous_plan || s == assist::Status::fallback_previous_region ||
         s == assist::Status::braking || s == assist::Status::tightening_empty;
}

}  // namespace

double percentile(std::vector<double> values, double q) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const auto n = values.size();
  auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(n)));
  rank = std::clamp<std::size_t>(rank, 1, n);
  return values[rank - 1];
}

Summary summarize(const std::vector<LogRow>& rows, std::string scenario, std::string method,
                  std::uint64_t seed, double duration_s, const std::optional<SummaryGoal>& goal) {
  Summary s;
  s.scenario = std::move(scenario);
  s.method = std::move(method);
  s.seed = seed;
  s.duration_s = duration_s;
  s.steps = static_cast<int>(rows.size());
  s.min_clearance_m = std::numeric_limits<double>::infinity();
  double sum_sq = 0.0;
  std::vector<double> times;
  times.reserve(rows.size());
  for (const LogRow& r : rows) {
    s.min_clearance_m = std::min({s.min_clearance_m, r.clearance_min, r.clearance});
    const double corrective = (r.a_assisted - r.a_operator).norm();
    sum_sq += corrective * corrective;
    s.max_corrective = std::max(s.max_corrective, corrective);
    if (is_fallback(r.status)) ++s.fallback_steps;
    if (r.status == assist::Status::braking || r.status == assist::Status::invalid_input ||
        r.status == assist::Status::tightening_empty)
      ++s.infeasible_steps;
    const bool changed = !(r.a_assisted == r.a_operator);
    if (changed && assist::is_obstacle_status(r.status)) ++s.correcting_steps;
    if (changed && !assist::is_obstacle_status(r.status)) ++s.limited_steps;
    if (r.status == assist::Status::monitoring) ++s.monitoring_steps;
    if (r.status == assist::Status::tightening_empty) ++s.tightening_empty_steps;
    if (goal && !s.reached_goal && (r.state.p_W - goal->position_W).norm() <= goal->tolerance) {
      s.reached_goal = true;
      s.time_to_goal_s = r.t;
    }
    times.push_back(r.cycle_us);
  }
  s.collided = s.min_clearance_m < 0.0;
  s.intervention_rms = rows.empty() ? 0.0 : std::sqrt(sum_sq / static_cast<double>(rows.size()));
  s.cycle_us.median = percentile(times, 0.5);
  s.cycle_us.p99 = percentile(times, 0.99);
  s.cycle_us.max = times.empty() ? 0.0 : *std::max_element(times.begin(), times.end());
  return s;
}

std::string log_csv(const std::vector<LogRow>& rows) {
  std::string out = kLogHeader;
  out += '\n';
  out.reserve(rows.size() * 300 + out.size());
  for (const LogRow& r : rows) {
    put(out, r.t);
    out += ',';
    put3(out, r.state.p_W);
    put3(out, r.state.v_W);
    put3(out, r.a_operator);
    put3(out, r.a_assisted);
    out += assist::to_string(r.status);
    out += ',';
    put(out, r.cycle_us);
    out += ',';
    put(out, r.clearance);
    out += ',';
    put(out, r.clearance_min);
    out += ',';
    out += std::to_string(r.active_obstacles);
    out += '\n';
  }
  return out;
}

std::vector<LogRow> parse_log_csv(std::string_view text) {
  std::vector<LogRow> rows;
  std::istringstream in{std::string(text)};
  std::string line;
  if (!std::getline(in, line) || line != kLogHeader) {
    throw InvalidArgument("log.csv:1: unexpected header (got " + line + ")");
  }
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty()) continue;
    std::vector<std::string> cells;
    std::stringstream ls(line);
    std::string cell;
    while (std::getline(ls, cell, ',')) cells.push_back(cell);
    if (cells.size() != 18) {
      throw InvalidArgument("log.csv:" + std::to_string(line_no) + ": expected 18 columns (got " +
                            std::to_string(cells.size()) + ")");
    }
    auto num = [&](std::size_t i) {
      try {
        return std::stod(cells[i]);
      } catch (const std::exception&) {
        throw InvalidArgument("log.csv:" + std::to_string(line_no) + ": column " + std::to_string(i + 1) +
                              " is not a number (got " + cells[i] + ")");
      }
    };
    LogRow r;
    r.t = num(0);
    r.state.p_W = Vec3(num(1), num(2), num(3));
    r.state.v_W = Vec3(num(4), num(5), num(6));
    r.a_operator = Vec3(num(7), num(8), num(9));
    r.a_assisted = Vec3(num(10), num(11), num(12));
    r.status = assist::parse_status(cells[13], "log.csv:" + std::to_string(line_no) + ": status");
    r.cycle_us = num(14);
    r.clearance = num(15);
    r.clearance_min = num(16);
    r.active_obstacles = static_cast<int>(num(17));
    rows.push_back(r);
  }
  return rows;
}

std::string obstacles_csv(const std::vector<ObstacleRow>& rows, const std::vector<std::string>& names) {
  std::string out = "t,name,dx,dy,dz\n";
  for (const ObstacleRow& r : rows) {
    put(out, r.t);
    out += ',';
    out += names.at(static_cast<std::size_t>(r.obstacle));
    out += ',';
    put3(out, r.offset_W);
    out.back() = '\n';
  }
  return out;
}

nlohmann::json summary_to_json(const Summary& s) {
  nlohmann::json j;
  j["scenario"] = s.scenario;
  j["method"] = s.method;
  j["seed"] = s.seed;
  j["duration_s"] = s.duration_s;
  j["steps"] = s.steps;
  j["collided"] = s.collided;
  // No obstacle: +inf, written as null.
  j["min_clearance_m"] =
      std::isfinite(s.min_clearance_m) ? nlohmann::json(s.min_clearance_m) : nlohmann::json(nullptr);
  j["intervention_rms"] = s.intervention_rms;
  j["max_corrective"] = s.max_corrective;
  j["infeasible_steps"] = s.infeasible_steps;
  j["fallback_steps"] = s.fallback_steps;
  j["correcting_steps"] = s.correcting_steps;
  j["limited_steps"] = s.limited_steps;
  j["monitoring_steps"] = s.monitoring_steps;
  j["tightening_empty_steps"] = s.tightening_empty_steps;
  j["reached_goal"] = s.reached_goal;
  j["time_to_goal_s"] = s.time_to_goal_s ? nlohmann::json(*s.time_to_goal_s) : nlohmann::json(nullptr);
  j["cycle_us"] = {{"median", s.cycle_us.median}, {"p99", s.cycle_us.p99}, {"max", s.cycle_us.max}};
  return j;
}

Summary summary_from_json(const nlohmann::json& j) {
  auto get = [&](const char* key) -> const nlohmann::json& {
    if (!j.contains(key)) throw InvalidArgument(std::string("summary.json: ") + key + ": missing");
    return j.at(key);
  };
  try {
    Summary s;
    s.scenario = get("scenario").get<std::string>();
    s.method = get("method").get<std::string>();
    s.seed = get("seed").get<std::uint64_t>();
    s.duration_s = get("duration_s").get<double>();
    s.steps = get("steps").get<int>();
    s.collided = get("collided").get<bool>();
    s.min_clearance_m = get("min_clearance_m").is_null() ? std::numeric_limits<double>::infinity()
                                                         : get("min_clearance_m").get<double>();
    s.intervention_rms = get("intervention_rms").get<double>();
    s.max_corrective = get("max_corrective").get<double>();
    s.infeasible_steps = get("infeasible_steps").get<int>();
    s.fallback_steps = get("fallback_steps").get<int>();
    if (j.contains("correcting_steps")) s.correcting_steps = j.at("correcting_steps").get<int>();
    if (j.contains("limited_steps")) s.limited_steps = j.at("limited_steps").get<int>();
    if (j.contains("monitoring_steps")) s.monitoring_steps = j.at("monitoring_steps").get<int>();
    if (j.contains("tightening_empty_steps"))
      s.tightening_empty_steps = j.at("tightening_empty_steps").get<int>();
    s.reached_goal = get("reached_goal").get<bool>();
    if (!get("time_to_goal_s").is_null()) s.time_to_goal_s = get("time_to_goal_s").get<double>();
    const auto& c = get("cycle_us");
    s.cycle_us = {c.at("median").get<double>(), c.at("p99").get<double>(), c.at("max").get<double>()};
    return s;
  } catch (const nlohmann::json::exception& e) {
    throw InvalidArgument(std::string("summary.json: ") + e.what());
  }
}

}  // namespace safeteleop::io
