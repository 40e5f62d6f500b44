// Campaign runs: flying one case, the independent per-cycle reachability evaluation, the JSONL records.
// See include/safeteleop/campaign/runner.hpp.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "internal.hpp"
#include "safeteleop/campaign/runner.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/geometry/inflation.hpp"

namespace safeteleop::campaign {

// ---- cycle-time histogram ----
void CycleHistogram::add(double us) {
  int bin = 0;
  if (us >= 1.0) bin = static_cast<int>(std::floor(8.0 * std::log2(us))) + 1;
  bin = std::clamp(bin, 0, 400);
  ++bins[bin];
}

void CycleHistogram::merge(const CycleHistogram& other) {
  for (const auto& [b, n] : other.bins) bins[b] += n;
}

std::int64_t CycleHistogram::count() const {
  std::int64_t n = 0;
  for (const auto& [b, c] : bins) n += c;
  return n;
}

double CycleHistogram::quantile(double q) const {
  const std::int64_t n = count();
  if (n == 0) return 0.0;
  const auto rank = static_cast<std::int64_t>(std::ceil(q * static_cast<double>(n)));
  std::int64_t seen = 0;
  for (const auto& [b, c] : bins) {
    seen += c;
    if (seen >= std::max<std::int64_t>(1, rank)) return b == 0 ? 1.0 : std::exp2(b / 8.0);
  }
  return std::exp2(bins.rbegin()->first / 8.0);
}

// ---- reachability ----
namespace {

/// max / min over t in [0, T] of v t + a t² / 2.
double max_disp(double v, double a, double T) {
  double best = std::max(0.0, v * T + 0.5 * a * T * T);
  if (a < 0.0) {
    const double ts = -v / a;
    if (ts > 0.0 && ts < T) best = std::max(best, v * ts + 0.5 * a * ts * ts);
  }
  return best;
}
double min_disp(double v, double a, double T) { return -max_disp(-v, -a, T); }

bool is_fallback(assist::Status s) {
  return s == assist::Status::fallback_previous_plan || s == assist::Status::fallback_previous_region ||
         s == assist::Status::braking;
}

}  // namespace

CycleEvaluation evaluate_cycles(const flight::RunOutput& run) {
  const io::Scenario& s = run.scenario;
  const detail::Margins m = detail::margins_of(s);
  const assist::Options& o = s.assist;
  const double T = m.T;
  // "Hit" = entering the undesirable set U_i = {y : A_i y <= b_i + (R + d_s) |a_i|} (4.5), the set the
  // assistant keeps the vehicle out of. It contains obstacle (+) ball(R + d_s) and is larger near edges
  // and corners (by up to (R + d_s)(sqrt(3) - 1) at a vertex). Reachable = the box comes within 0.05 m of
  // U_i.
  const double inflation = s.vehicle.radius + o.safety_distance;
  constexpr double kReachSlack = 0.05;  // [m]
  CycleEvaluation ev;
  const std::size_t rows = run.log.size();
  ev.reachable.assign(rows, 1);
  ev.reachable_true.assign(rows, 1);
  ev.free.assign(rows, 0);
  ev.free_true.assign(rows, 0);

  // undesirable sets (4.5) and their bounding spheres (at offset 0) for a quick rejection
  const std::size_t n_obs = run.obstacles.size();
  std::vector<geometry::Polytope> undesirable;
  std::vector<double> required(n_obs, kReachSlack);
  undesirable.reserve(n_obs);
  for (std::size_t i = 0; i < n_obs; ++i) {
    try {
      undesirable.push_back(geometry::inflate(run.obstacles[i], inflation));
    } catch (const InvalidArgument&) {  // degenerate shape: the sphere inflation, by distance
      undesirable.push_back(run.obstacles[i]);
      required[i] = inflation + kReachSlack;
    }
  }
  std::vector<Vec3> centre(n_obs);
  std::vector<double> radius(n_obs, 0.0);
  std::vector<int> moving_slot(n_obs, -1);
  int n_moving = 0;
  for (std::size_t i = 0; i < n_obs; ++i) {
    const geometry::VertexMatrix& V = undesirable[i].vertices();
    centre[i] = V.rowwise().mean();
    for (Eigen::Index j = 0; j < V.cols(); ++j)
      radius[i] = std::max(radius[i], (V.col(j) - centre[i]).norm());
    if (i < s.obstacles.size() && s.obstacles[i].motion) moving_slot[i] = n_moving++;
  }
  for (std::size_t k = 0; k < rows; ++k) {
    const io::LogRow& row = run.log[k];
    const Vec3 p = row.state.p_W;
    const Vec3 v = row.state.v_W;
    Vec3 lo, hi;
    for (int i = 0; i < 3; ++i) {
      lo(i) = p(i) + min_disp(v(i) - m.noise_v(i), o.acceleration.lower(i) - m.w(i), T) - m.noise_p(i);
      hi(i) = p(i) + max_disp(v(i) + m.noise_v(i), o.acceleration.upper(i) + m.w(i), T) + m.noise_p(i);
    }
    // Moving obstacle i over [0, T] from its logged offset and the velocity the assistant was told:
    // displaced by [min(0, v T), max(0, v T)] +- spread. `stated`: the spread of what the assistant was
    // told, the per-axis extents of the state uncertainty E(0, Q_state) and of (T²/2) E(0, Q_accel) (the
    // exact set of the stated acceleration model, projected), at least the true bound; otherwise the true
    // bound of the simulated motion, (T²/2) acceleration_bound (its state is exact).
    auto obstacle_reachable = [&](std::size_t i, bool stated) {
      Vec3 offset = Vec3::Zero(), dlo = Vec3::Zero(), dhi = Vec3::Zero();
      if (moving_slot[i] >= 0) {
        const std::size_t e =
            k * static_cast<std::size_t>(n_moving) + static_cast<std::size_t>(moving_slot[i]);
        if (e >= run.obstacle_log.size() || run.obstacle_log[e].t != row.t ||
            run.obstacle_log[e].obstacle != static_cast<int>(i)) {
          return true;  // cannot tell: conservatively reachable
        }
        offset = run.obstacle_log[e].offset_W;
        const io::MotionSpec& mo = *s.obstacles[i].motion;
        const Vec3 sweep = run.obstacle_log[e].velocity_W * T;
        Vec3 spread;
        for (int a = 0; a < 3; ++a) {
          const double true_spread = 0.5 * T * T * mo.acceleration_bound(a);
          const double stated_spread = 0.5 * T * T * std::sqrt(std::max(0.0, mo.Q_accel(a, a))) +
                                       std::sqrt(std::max(0.0, mo.Q_state(a, a))) +
                                       std::sqrt(std::max(0.0, mo.Q_state(a + 3, a + 3))) * T;
          spread(a) = stated ? std::max(true_spread, stated_spread) : true_spread;
        }
        dlo = sweep.cwiseMin(Vec3::Zero()) - spread;
        dhi = sweep.cwiseMax(Vec3::Zero()) + spread;
      }
      const Vec3 blo = lo - dhi, bhi = hi - dlo;  // relative reachable box
      const Vec3 bc = 0.5 * (blo + bhi);
      const double bh = 0.5 * (bhi - blo).norm();
      if ((bc - centre[i] - offset).norm() - bh - radius[i] > required[i]) return false;
      return detail::box_polytope_distance(blo, bhi, undesirable[i], offset) <= required[i];
    };
    bool reachable = false, reachable_true = false;
    for (std::size_t i = 0; i < n_obs && !reachable; ++i) reachable = obstacle_reachable(i, true);
    if (reachable) {
      for (std::size_t i = 0; i < n_obs && !reachable_true; ++i)
        reachable_true = obstacle_reachable(i, false);
    }
    ev.reachable[k] = reachable ? 1 : 0;
    ev.reachable_true[k] = reachable_true ? 1 : 0;
    if (reachable && reachable_true) continue;
    bool inside = true;
    const Vec3 ah = row.a_operator;
    for (int i = 0; i < 3 && inside; ++i) {
      if (!(ah(i) >= o.acceleration.lower(i) && ah(i) <= o.acceleration.upper(i))) inside = false;
      const double vlo = o.velocity.lower(i) + m.tube_v(i), vhi = o.velocity.upper(i) - m.tube_v(i);
      for (const double vv : {v(i) - m.noise_v(i), v(i) + m.noise_v(i)}) {
        for (const double vend : {vv, vv + ah(i) * m.Ts}) {  // now and at the next sample
          if (!(vend >= vlo && vend <= vhi)) inside = false;
        }
      }
    }
    ev.free[k] = inside && !reachable ? 1 : 0;
    ev.free_true[k] = inside && !reachable_true ? 1 : 0;
  }
  return ev;
}

// ---- one case ----
io::Scenario replay_scenario(const GeneratedScenario& generated, assist::Method method, double duration) {
  io::Scenario s = generated.scenario;
  s.assist.method = method;
  s.duration = duration;
  s.warnings.clear();
  return s;
}

double obstacle_speed_ratio(const io::Scenario& s, const std::vector<io::ObstacleRow>& obstacle_log) {
  double ratio = 0.0;
  for (const io::ObstacleRow& row : obstacle_log) {
    for (int i = 0; i < 3; ++i) {
      const double v = row.velocity_W(i);
      const double top = v >= 0.0 ? s.assist.velocity.upper(i) : -s.assist.velocity.lower(i);
      if (top > 0.0) ratio = std::max(ratio, std::abs(v) / top);
    }
  }
  return ratio;
}

RunRecord run_campaign_case(const GeneratedScenario& g, assist::Method method, const CampaignOptions& options,
                            flight::RunOutput* output) {
  RunRecord r;
  r.scenario = g.scenario.name;
  r.family = to_string(g.family);
  r.pilot = to_string(g.pilot);
  r.method = assist::to_string(method);
  r.seed = g.scenario.seed;
  r.static_obstacles = g.static_obstacles;
  r.disturbed = g.disturbed;
  r.attempts = g.attempts;
  const bool noise = !g.scenario.sensor_noise.shape.isZero(0.0);
  const bool disturbance = g.scenario.disturbance.model != io::DisturbanceModel::none;
  r.guaranteed = is_guaranteed_method(method) && g.static_obstacles && !noise &&
                 (method != assist::Method::terminal || !disturbance);
  r.deadline_us =
      g.scenario.assist.deadline_us > 0.0 ? g.scenario.assist.deadline_us : 0.5e6 / g.scenario.assist.rate;
  flight::RunOptions ro;
  ro.method = method;
  ro.seed = g.scenario.seed;
  ro.duration = options.duration;
  ro.record_timing = options.record_timing;
  ro.snapshots = 0;
  flight::RunOutput run = flight::run_scenario(g.scenario, ro);
  const io::Summary& su = run.summary;
  r.collided = su.collided;
  if (std::isfinite(su.min_clearance_m)) r.min_clearance_m = su.min_clearance_m;
  r.intervention_rms = su.intervention_rms;
  r.max_corrective = su.max_corrective;
  r.steps = su.steps;
  r.correcting_steps = su.correcting_steps;
  r.fallback_steps = su.fallback_steps;
  r.infeasible_steps = su.infeasible_steps;
  r.vehicle_failures = run.vehicle_failures;
  r.cycle_us = su.cycle_us;
  r.reached_goal = su.reached_goal;
  const CycleEvaluation ev = evaluate_cycles(run);
  bool all_free = !run.log.empty();
  for (std::size_t k = 0; k < run.log.size(); ++k) {
    const io::LogRow& row = run.log[k];
    r.cycle_histogram.add(row.cycle_us);
    if (row.cycle_us > r.deadline_us) {
      ++r.over_deadline;
      if (is_fallback(row.status)) ++r.over_deadline_fallback;
    }
    const double c = (row.a_assisted - row.a_operator).norm();
    if (ev.free_true[k] != 0 && ev.free[k] == 0) {
      ++r.stated_only_cycles;
      if (c > 1e-9) ++r.stated_only_intervening;
    }
    if (ev.free[k] == 0) {
      all_free = false;
      continue;
    }
    ++r.free_cycles;
    if (c > 1e-9) ++r.free_intervening;
    ++r.free_status[static_cast<std::size_t>(row.status) % r.free_status.size()];
    r.free_sq_sum += c * c;
    r.free_max = std::max(r.free_max, c);
  }
  r.all_free = all_free;
  r.obstacle_speed_ratio = obstacle_speed_ratio(g.scenario, run.obstacle_log);
  if (output != nullptr) *output = std::move(run);
  return r;
}

// ---- JSON ----
namespace {

nlohmann::json opt_double(const std::optional<double>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json();
}

template <typename T>
T get(const nlohmann::json& j, const char* key) {
  if (!j.contains(key)) throw InvalidArgument(std::string("campaign record: missing key '") + key + "'");
  try {
    return j.at(key).get<T>();
  } catch (const nlohmann::json::exception& e) {
    throw InvalidArgument(std::string("campaign record: key '") + key + "': " + e.what());
  }
}

std::optional<double> get_opt(const nlohmann::json& j, const char* key) {
  if (!j.contains(key)) throw InvalidArgument(std::string("campaign record: missing key '") + key + "'");
  if (j.at(key).is_null()) return std::nullopt;
  return get<double>(j, key);
}

}  // namespace

nlohmann::json record_to_json(const RunRecord& r) {
  nlohmann::json j;
  j["index"] = r.index;
  j["scenario"] = r.scenario;
  j["family"] = r.family;
  j["pilot"] = r.pilot;
  j["method"] = r.method;
  j["seed"] = r.seed;
  j["guaranteed"] = r.guaranteed;
  j["static_obstacles"] = r.static_obstacles;
  j["disturbed"] = r.disturbed;
  j["obstacle_speed_ratio"] = r.obstacle_speed_ratio;
  j["attempts"] = r.attempts;
  j["error"] = r.error;
  j["collided"] = r.collided;
  j["min_clearance_m"] = opt_double(r.min_clearance_m);
  j["intervention_rms"] = r.intervention_rms;
  j["max_corrective"] = r.max_corrective;
  j["steps"] = r.steps;
  j["correcting_steps"] = r.correcting_steps;
  j["fallback_steps"] = r.fallback_steps;
  j["infeasible_steps"] = r.infeasible_steps;
  j["vehicle_failures"] = r.vehicle_failures;
  j["free_cycles"] = r.free_cycles;
  j["free_sq_sum"] = r.free_sq_sum;
  j["free_max"] = r.free_max;
  j["free_intervening"] = r.free_intervening;
  j["stated_only_cycles"] = r.stated_only_cycles;
  j["stated_only_intervening"] = r.stated_only_intervening;
  j["free_status"] = r.free_status;
  j["all_free"] = r.all_free;
  j["deadline_us"] = r.deadline_us;
  j["over_deadline"] = r.over_deadline;
  j["over_deadline_fallback"] = r.over_deadline_fallback;
  j["cycle_us"] = {{"median", r.cycle_us.median}, {"p99", r.cycle_us.p99}, {"max", r.cycle_us.max}};
  nlohmann::json hist = nlohmann::json::object();
  for (const auto& [b, n] : r.cycle_histogram.bins) hist[std::to_string(b)] = n;
  j["cycle_histogram"] = hist;
  j["reached_goal"] = r.reached_goal;
  j["replay"] = r.replay;
  j["replay_reproduces"] = r.replay_reproduces ? nlohmann::json(*r.replay_reproduces) : nlohmann::json();
  return j;
}

RunRecord record_from_json(const nlohmann::json& j) {
  if (!j.is_object()) throw InvalidArgument("campaign record: not a JSON object");
  RunRecord r;
  r.index = get<std::int64_t>(j, "index");
  r.scenario = get<std::string>(j, "scenario");
  r.family = get<std::string>(j, "family");
  r.pilot = get<std::string>(j, "pilot");
  r.method = get<std::string>(j, "method");
  r.seed = get<std::uint64_t>(j, "seed");
  r.guaranteed = get<bool>(j, "guaranteed");
  r.static_obstacles = get<bool>(j, "static_obstacles");
  r.disturbed = get<bool>(j, "disturbed");
  r.obstacle_speed_ratio = get<double>(j, "obstacle_speed_ratio");
  r.attempts = get<int>(j, "attempts");
  r.error = get<std::string>(j, "error");
  r.collided = get<bool>(j, "collided");
  r.min_clearance_m = get_opt(j, "min_clearance_m");
  r.intervention_rms = get<double>(j, "intervention_rms");
  r.max_corrective = get<double>(j, "max_corrective");
  r.steps = get<int>(j, "steps");
  r.correcting_steps = get<int>(j, "correcting_steps");
  r.fallback_steps = get<int>(j, "fallback_steps");
  r.infeasible_steps = get<int>(j, "infeasible_steps");
  r.vehicle_failures = get<int>(j, "vehicle_failures");
  r.free_cycles = get<int>(j, "free_cycles");
  r.free_sq_sum = get<double>(j, "free_sq_sum");
  r.free_max = get<double>(j, "free_max");
  r.free_intervening = get<int>(j, "free_intervening");
  r.stated_only_cycles = get<int>(j, "stated_only_cycles");
  r.stated_only_intervening = get<int>(j, "stated_only_intervening");
  {
    // records written before the statuses limited / monitoring / tightening_empty have 6 entries
    const auto list = get<std::vector<int>>(j, "free_status");
    r.free_status.fill(0);
    for (std::size_t i = 0; i < list.size() && i < r.free_status.size(); ++i) r.free_status[i] = list[i];
  }
  r.all_free = get<bool>(j, "all_free");
  r.deadline_us = get<double>(j, "deadline_us");
  r.over_deadline = get<int>(j, "over_deadline");
  r.over_deadline_fallback = get<int>(j, "over_deadline_fallback");
  const auto cyc = get<nlohmann::json>(j, "cycle_us");
  r.cycle_us.median = get<double>(cyc, "median");
  r.cycle_us.p99 = get<double>(cyc, "p99");
  r.cycle_us.max = get<double>(cyc, "max");
  const auto hist = get<nlohmann::json>(j, "cycle_histogram");
  for (auto it = hist.begin(); it != hist.end(); ++it) {
    try {
      r.cycle_histogram.bins[std::stoi(it.key())] = it.value().get<std::int64_t>();
    } catch (const std::exception&) {
      throw InvalidArgument("campaign record: cycle_histogram: bad bin '" + it.key() + "'");
    }
  }
  r.reached_goal = get<bool>(j, "reached_goal");
  r.replay = get<std::string>(j, "replay");
  if (!j.contains("replay_reproduces"))
    throw InvalidArgument("campaign record: missing key 'replay_reproduces'");
  if (!j.at("replay_reproduces").is_null()) r.replay_reproduces = get<bool>(j, "replay_reproduces");
  return r;
}

std::vector<RunRecord> parse_records(std::string_view jsonl, std::string_view source) {
  std::vector<RunRecord> out;
  std::size_t line_no = 0, pos = 0;
  while (pos < jsonl.size()) {
    std::size_t end = jsonl.find('\n', pos);
    if (end == std::string_view::npos) end = jsonl.size();
    ++line_no;
    const std::string_view line = jsonl.substr(pos, end - pos);
    pos = end + 1;
    if (line.find_first_not_of(" \t\r") == std::string_view::npos) continue;
    try {
      out.push_back(record_from_json(nlohmann::json::parse(line)));
    } catch (const nlohmann::json::exception& e) {
      throw InvalidArgument(std::string(source) + ":" + std::to_string(line_no) + ": " + e.what());
    } catch (const InvalidArgument& e) {
      throw InvalidArgument(std::string(source) + ":" + std::to_string(line_no) + ": " + e.what());
    }
  }
  return out;
}

}  // namespace safeteleop::campaign
