// Run output files and tables: see include/safeteleop/report/report.hpp.
#include "safeteleop/report/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

#include "safeteleop/core/error.hpp"
#include "safeteleop/io/files.hpp"
#include "safeteleop/report/svg.hpp"

namespace safeteleop::report {

namespace {

std::string fmt(double v, const char* f = "%.4g") {
  if (!std::isfinite(v)) return v > 0 ? "inf" : (v < 0 ? "-inf" : "nan");
  char buf[40];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::vector<std::string> cells(const io::Summary& s) {
  return {s.scenario,
          s.method,
          std::to_string(s.seed),
          fmt(s.duration_s),
          std::to_string(s.steps),
          s.collided ? "true" : "false",
          fmt(s.min_clearance_m),
          fmt(s.intervention_rms),
          fmt(s.max_corrective),
          std::to_string(s.correcting_steps),
          std::to_string(s.fallback_steps),
          std::to_string(s.infeasible_steps),
          s.reached_goal ? "true" : "false",
          s.time_to_goal_s ? fmt(*s.time_to_goal_s) : "",
          fmt(s.cycle_us.median),
          fmt(s.cycle_us.p99),
          fmt(s.cycle_us.max)};
}

}  // namespace

std::vector<std::string> write_run(const flight::RunOutput& run, const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw InvalidArgument(dir + ": cannot create directory (" + ec.message() + ")");
  std::vector<std::string> written;
  auto emit = [&](const std::string& name, const std::string& text) {
    const std::string path = (std::filesystem::path(dir) / name).string();
    io::write_text_file(path, text);
    written.push_back(path);
  };
  emit("log.csv", io::log_csv(run.log));
  if (run.obstacles_move) emit("obstacles.csv", io::obstacles_csv(run.obstacle_log, run.obstacle_names));
  nlohmann::json summary = io::summary_to_json(run.summary);
  const std::vector<std::string> notes = run_notes(run);
  if (!notes.empty()) summary["notes"] = notes;
  // Strings are valid UTF-8 (the loader checks); replace keeps a bad byte from losing the run.
  emit("summary.json", summary.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n");
  if (!run.steps_jsonl.empty()) {
    std::string text;
    for (const std::string& line : run.steps_jsonl) text += line + "\n";
    emit("steps.jsonl", text);
  }
  emit("top_view.svg", top_view_svg(run));
  emit("commands.svg", commands_svg(run));
  emit("clearance.svg", clearance_svg(run));
  emit("cycle_time.svg", cycle_histogram_svg(run));
  return written;
}

std::vector<std::string> run_notes(const flight::RunOutput& run) {
  std::vector<std::string> notes;
  if (run.log.empty()) return notes;
  const Vec3 p0 = run.log.front().state.p_W;
  double travelled = 0.0, commanded = 0.0;
  int no_plan = 0;
  for (const io::LogRow& r : run.log) {
    travelled = std::max(travelled, (r.state.p_W - p0).norm());
    commanded = std::max(commanded, r.a_operator.norm());
    if (r.status == assist::Status::braking || r.status == assist::Status::invalid_input ||
        r.status == assist::Status::fallback_previous_plan ||
        r.status == assist::Status::fallback_previous_region)
      ++no_plan;
  }
  const auto n = static_cast<int>(run.log.size());
  const bool stuck = travelled < 0.3 && commanded > 0.05;
  if (!stuck && 2 * no_plan < n) return notes;
  std::string why;
  if (stuck) {
    why = "the vehicle never moved (at most " + fmt(travelled, "%.2g") +
          " m from its start) although the operator commanded up to " + fmt(commanded, "%.3g") + " m/s^2";
  } else {
    why = "the assistant (" + run.summary.method + ") found no feasible plan in most cycles";
  }
  why += ": in " + std::to_string(no_plan) + " of " + std::to_string(n) + " cycles the " +
         run.summary.method + " QP had no feasible plan and the assistant fell back or braked";
  if (run.scenario.assist.method == assist::Method::robust) {
    why +=
        ". `robust` (Ch. 6) tightens each horizon step by the open-loop deviation set of the disturbance "
        "assist.disturbance, which grows with the step (about 1 m after 1.5 s for the thesis's W): no "
        "plan fits the free space. This is the conservatism that motivates Ch. 7; fly the file with "
        "--method tube or guarded (docs/experiments.md)";
  }
  notes.push_back(why);
  return notes;
}

std::string summary_table(const io::Summary& s, bool has_goal) {
  std::ostringstream o;
  auto row = [&](const char* key, const std::string& value) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "  %-22s ", key);
    o << buf << value << '\n';
  };
  row("scenario", s.scenario);
  row("method", s.method);
  row("seed", std::to_string(s.seed));
  row("duration [s]", fmt(s.duration_s));
  row("assistant cycles", std::to_string(s.steps));
  row("collided", s.collided ? "YES" : "no");
  row("min clearance [m]", fmt(s.min_clearance_m));
  row("intervention rms", fmt(s.intervention_rms) + " m/s^2");
  row("max corrective", fmt(s.max_corrective) + " m/s^2");
  row("correcting cycles", std::to_string(s.correcting_steps) + " (an obstacle changed the command)");
  row("limit clips", std::to_string(s.limited_steps) + " (only the input/velocity limits changed it)");
  row("monitoring cycles", std::to_string(s.monitoring_steps) + " (obstacle near, command passed)");
  if (s.tightening_empty_steps > 0) {
    row("tightening empty",
        std::to_string(s.tightening_empty_steps) +
            " cycles: the robust margins empty the velocity box within the horizon, so no plan "
            "exists and the assistant brakes (docs/experiments.md, Ch. 6)");
  }
  row("fallback cycles", std::to_string(s.fallback_steps));
  row("infeasible cycles", std::to_string(s.infeasible_steps));
  row("reached goal", !has_goal        ? std::string("- (the scenario has no goal)")
                      : s.reached_goal ? "yes at t = " + fmt(*s.time_to_goal_s) + " s"
                                       : std::string("no"));
  row("cycle time [us]",
      "median " + fmt(s.cycle_us.median) + ", p99 " + fmt(s.cycle_us.p99) + ", max " + fmt(s.cycle_us.max));
  return o.str();
}

std::vector<std::string> compare_columns() {
  return {"scenario",
          "method",
          "seed",
          "duration_s",
          "steps",
          "collided",
          "min_clearance_m",
          "intervention_rms",
          "max_corrective",
          "correcting_steps",
          "fallback_steps",
          "infeasible_steps",
          "reached_goal",
          "time_to_goal_s",
          "cycle_us_median",
          "cycle_us_p99",
          "cycle_us_max"};
}

std::string compare_csv(const std::vector<io::Summary>& runs) {
  std::string out;
  const auto cols = compare_columns();
  for (std::size_t i = 0; i < cols.size(); ++i) out += (i ? "," : "") + cols[i];
  out += '\n';
  for (const io::Summary& s : runs) {
    const auto c = cells(s);
    for (std::size_t i = 0; i < c.size(); ++i) out += (i ? "," : "") + c[i];
    out += '\n';
  }
  return out;
}

std::string compare_markdown(const std::vector<io::Summary>& runs, bool has_goal) {
  // Not recorded (--no-timing writes cycle_us = 0): a dash, not "0 / 0".
  auto cycle = [](double median, double p99) {
    return median == 0.0 && p99 == 0.0 ? std::string("–") : fmt(median) + " / " + fmt(p99);
  };
  std::string out =
      "| method | seed | collided | min clearance [m] | intervention rms [m/s²] | max corrective [m/s²] "
      "| correcting | fallback | infeasible | reached goal | time to goal [s] | cycle median/p99 [µs] |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  std::map<std::string, std::vector<const io::Summary*>> by_method;
  std::vector<std::string> order;
  for (const io::Summary& s : runs) {
    if (!by_method.count(s.method)) order.push_back(s.method);
    by_method[s.method].push_back(&s);
    out += "| " + s.method + " | " + std::to_string(s.seed) + " | " + (s.collided ? "**yes**" : "no") +
           " | " + fmt(s.min_clearance_m) + " | " + fmt(s.intervention_rms) + " | " + fmt(s.max_corrective) +
           " | " + std::to_string(s.correcting_steps) + " | " + std::to_string(s.fallback_steps) + " | " +
           std::to_string(s.infeasible_steps) + " | " +
           (!has_goal        ? "– (no goal)"
            : s.reached_goal ? "yes"
                             : "no") +
           " | " + (s.time_to_goal_s ? fmt(*s.time_to_goal_s) : "–") + " | " +
           cycle(s.cycle_us.median, s.cycle_us.p99) + " |\n";
  }
  for (const std::string& m : order) {
    const auto& list = by_method[m];
    if (list.size() < 2) continue;
    double min_c = 0, rms = 0, maxc = 0, med = 0, p99 = 0;
    int collided = 0, reached = 0, corr = 0, fb = 0, inf = 0;
    for (const io::Summary* s : list) {
      min_c += s->min_clearance_m;
      rms += s->intervention_rms;
      maxc += s->max_corrective;
      med += s->cycle_us.median;
      p99 += s->cycle_us.p99;
      collided += s->collided;
      reached += s->reached_goal;
      corr += s->correcting_steps;
      fb += s->fallback_steps;
      inf += s->infeasible_steps;
    }
    const double n = static_cast<double>(list.size());
    const std::string k = std::to_string(list.size());
    out += "| " + m + " | mean of " + k + " | " + std::to_string(collided) + "/" + k + " | " +
           fmt(min_c / n) + " | " + fmt(rms / n) + " | " + fmt(maxc / n) + " | " + fmt(corr / n) + " | " +
           fmt(fb / n) + " | " + fmt(inf / n) + " | " + (has_goal ? std::to_string(reached) + "/" + k : "–") +
           " | – | " + cycle(med / n, p99 / n) + " |\n";
  }
  return out;
}

}  // namespace safeteleop::report
