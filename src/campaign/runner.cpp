// Campaign runs: flying one case, the independent per-cycle reachability evaluation, the JSONL records
// and the table. See include/safeteleop/campaign/campaign.hpp.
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
#include "safeteleop/campaign/campaign.hpp"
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
  ev.free.assign(rows, 0);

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
    bool reachable = false;
    for (std::size_t i = 0; i < n_obs && !reachable; ++i) {
      Vec3 offset = Vec3::Zero(), dlo = Vec3::Zero(), dhi = Vec3::Zero();
      if (moving_slot[i] >= 0) {
        const std::size_t e =
            k * static_cast<std::size_t>(n_moving) + static_cast<std::size_t>(moving_slot[i]);
        if (e >= run.obstacle_log.size() || run.obstacle_log[e].t != row.t ||
            run.obstacle_log[e].obstacle != static_cast<int>(i)) {
          reachable = true;  // cannot tell: conservatively reachable
          break;
        }
        offset = run.obstacle_log[e].offset_W;
        const io::MotionSpec& mo = *s.obstacles[i].motion;
        const Vec3 sweep = mo.velocity * T;
        Vec3 spread;
        for (int a = 0; a < 3; ++a) {
          spread(a) = mo.acceleration_bound(a) * (row.t * T + 0.5 * T * T) +
                      std::sqrt(std::max(0.0, mo.Q_state(a, a))) +
                      std::sqrt(std::max(0.0, mo.Q_state(a + 3, a + 3))) * T;
        }
        dlo = sweep.cwiseMin(Vec3::Zero()) - spread;
        dhi = sweep.cwiseMax(Vec3::Zero()) + spread;
      }
      const Vec3 blo = lo - dhi, bhi = hi - dlo;  // relative reachable box
      const Vec3 bc = 0.5 * (blo + bhi);
      const double bh = 0.5 * (bhi - blo).norm();
      if ((bc - centre[i] - offset).norm() - bh - radius[i] > required[i]) continue;
      if (detail::box_polytope_distance(blo, bhi, undesirable[i], offset) <= required[i]) reachable = true;
    }
    ev.reachable[k] = reachable ? 1 : 0;
    if (reachable) continue;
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
    ev.free[k] = inside ? 1 : 0;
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
    if (ev.free[k] == 0) {
      all_free = false;
      continue;
    }
    const double c = (row.a_assisted - row.a_operator).norm();
    ++r.free_cycles;
    if (c > 1e-9) ++r.free_intervening;
    ++r.free_status[static_cast<std::size_t>(row.status) % r.free_status.size()];
    r.free_sq_sum += c * c;
    r.free_max = std::max(r.free_max, c);
  }
  r.all_free = all_free;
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

// ---- table ----
namespace {

int method_rank(const std::string& name) {
  for (std::size_t m = 0; m < assist::kAllMethods.size(); ++m) {
    if (name == assist::to_string(assist::kAllMethods[m])) return static_cast<int>(m);
  }
  return 100;
}
int family_rank(const std::string& name) {
  const auto all = all_families();
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (name == to_string(all[i])) return static_cast<int>(i);
  }
  return 100;
}

CampaignGroup make_group(const std::string& method, const std::string& family,
                         const std::vector<const RunRecord*>& rs) {
  CampaignGroup g;
  g.method = method;
  g.family = family;
  std::vector<double> clear;
  CycleHistogram hist;
  double sq = 0.0, rms_sum = 0.0, all_free_sq = 0.0;
  for (const RunRecord* r : rs) {
    ++g.runs;
    if (!r->error.empty()) {
      ++g.errors;
      continue;
    }
    if (r->collided) ++g.collisions;
    if (r->min_clearance_m) clear.push_back(*r->min_clearance_m);
    if (r->fallback_steps > 0) ++g.runs_with_fallback;
    g.fallback_steps += r->fallback_steps;
    g.infeasible_steps += r->infeasible_steps;
    g.steps += r->steps;
    g.free_cycles += r->free_cycles;
    sq += r->free_sq_sum;
    g.free_max = std::max(g.free_max, r->free_max);
    g.free_intervening += r->free_intervening;
    for (std::size_t i = 0; i < g.free_status.size(); ++i) g.free_status[i] += r->free_status[i];
    if (r->all_free) {
      ++g.all_free_runs;
      all_free_sq += r->intervention_rms * r->intervention_rms;
    }
    hist.merge(r->cycle_histogram);
    g.cycle_max = std::max(g.cycle_max, r->cycle_us.max);
    g.over_deadline += r->over_deadline;
    g.over_deadline_fallback += r->over_deadline_fallback;
    rms_sum += r->intervention_rms;
  }
  const std::int64_t ok = g.runs - g.errors;
  if (!clear.empty()) {
    g.min_clearance = *std::min_element(clear.begin(), clear.end());
    g.clearance_p01 = io::percentile(clear, 0.01);
    g.clearance_p05 = io::percentile(clear, 0.05);
    g.clearance_p50 = io::percentile(clear, 0.5);
  }
  g.free_rms = g.free_cycles > 0 ? std::sqrt(sq / static_cast<double>(g.free_cycles)) : 0.0;
  g.all_free_rms = g.all_free_runs > 0 ? std::sqrt(all_free_sq / static_cast<double>(g.all_free_runs)) : 0.0;
  g.cycle_p99 = hist.quantile(0.99);
  g.mean_intervention_rms = ok > 0 ? rms_sum / static_cast<double>(ok) : 0.0;
  return g;
}

bool same_record(const RunRecord& a, const RunRecord& b) { return record_to_json(a) == record_to_json(b); }

}  // namespace

CampaignTable campaign_table(std::vector<RunRecord> records) {
  std::sort(records.begin(), records.end(), [](const RunRecord& a, const RunRecord& b) {
    return std::make_tuple(a.index, method_rank(a.method), a.method) <
           std::make_tuple(b.index, method_rank(b.method), b.method);
  });
  std::vector<RunRecord> unique;
  for (RunRecord& r : records) {
    if (!unique.empty() && unique.back().index == r.index && unique.back().method == r.method) {
      if (!same_record(unique.back(), r)) {
        throw InvalidArgument("campaign merge: two different results for run " + std::to_string(r.index) +
                              " method " + r.method + " (shards of different campaigns?)");
      }
      continue;
    }
    unique.push_back(std::move(r));
  }
  CampaignTable t;
  t.records = static_cast<std::int64_t>(unique.size());
  std::vector<std::string> methods, families;
  for (const RunRecord& r : unique) {
    if (std::find(methods.begin(), methods.end(), r.method) == methods.end()) methods.push_back(r.method);
    if (std::find(families.begin(), families.end(), r.family) == families.end()) families.push_back(r.family);
    if (r.collided) (r.guaranteed ? t.guaranteed_collisions : t.other_collisions).push_back(r);
  }
  std::sort(methods.begin(), methods.end(), [](const std::string& a, const std::string& b) {
    return std::make_pair(method_rank(a), a) < std::make_pair(method_rank(b), b);
  });
  std::sort(families.begin(), families.end(), [](const std::string& a, const std::string& b) {
    return std::make_pair(family_rank(a), a) < std::make_pair(family_rank(b), b);
  });
  for (const std::string& m : methods) {
    std::vector<const RunRecord*> all, scope;
    for (const std::string& f : families) {
      std::vector<const RunRecord*> rs;
      for (const RunRecord& r : unique) {
        if (r.method == m && r.family == f) rs.push_back(&r);
      }
      if (!rs.empty()) t.groups.push_back(make_group(m, f, rs));
    }
    for (const RunRecord& r : unique) {
      if (r.method != m) continue;
      all.push_back(&r);
      if (r.guaranteed) scope.push_back(&r);
    }
    t.groups.push_back(make_group(m, "all", all));
    if (!scope.empty()) t.groups.push_back(make_group(m, "all (in scope)", scope));
  }
  return t;
}

nlohmann::json table_to_json(const CampaignTable& t) {
  nlohmann::json j;
  j["records"] = t.records;
  nlohmann::json groups = nlohmann::json::array();
  for (const CampaignGroup& g : t.groups) {
    groups.push_back({{"method", g.method},
                      {"family", g.family},
                      {"runs", g.runs},
                      {"errors", g.errors},
                      {"collisions", g.collisions},
                      {"min_clearance_m", opt_double(g.min_clearance)},
                      {"clearance_p01_m", opt_double(g.clearance_p01)},
                      {"clearance_p05_m", opt_double(g.clearance_p05)},
                      {"clearance_p50_m", opt_double(g.clearance_p50)},
                      {"runs_with_fallback", g.runs_with_fallback},
                      {"fallback_steps", g.fallback_steps},
                      {"infeasible_steps", g.infeasible_steps},
                      {"steps", g.steps},
                      {"free_cycles", g.free_cycles},
                      {"free_intervention_rms", g.free_rms},
                      {"free_intervention_max", g.free_max},
                      {"free_intervening_cycles", g.free_intervening},
                      {"free_cycles_by_status",
                       [&] {
                         nlohmann::json by = nlohmann::json::object();
                         for (std::size_t i = 0; i < assist::kAllStatuses.size(); ++i)
                           by[assist::to_string(assist::kAllStatuses[i])] = g.free_status[i];
                         return by;
                       }()},
                      {"all_free_runs", g.all_free_runs},
                      {"all_free_intervention_rms", g.all_free_rms},
                      {"mean_intervention_rms", g.mean_intervention_rms},
                      {"cycle_us_p99", g.cycle_p99},
                      {"cycle_us_max", g.cycle_max},
                      {"over_deadline", g.over_deadline},
                      {"over_deadline_fallback", g.over_deadline_fallback}});
  }
  j["groups"] = groups;
  auto list = [](const std::vector<RunRecord>& rs) {
    nlohmann::json a = nlohmann::json::array();
    for (const RunRecord& r : rs) {
      a.push_back({{"index", r.index},
                   {"scenario", r.scenario},
                   {"family", r.family},
                   {"pilot", r.pilot},
                   {"method", r.method},
                   {"seed", r.seed},
                   {"min_clearance_m", opt_double(r.min_clearance_m)},
                   {"replay", r.replay},
                   {"replay_reproduces",
                    r.replay_reproduces ? nlohmann::json(*r.replay_reproduces) : nlohmann::json()}});
    }
    return a;
  };
  j["guaranteed_collisions"] = list(t.guaranteed_collisions);
  j["other_collisions"] = list(t.other_collisions);
  return j;
}

namespace {
std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}
std::string fmt_opt(const std::optional<double>& v) { return v ? fmt("%.3f", *v) : "-"; }
}  // namespace

std::string table_markdown(const CampaignTable& t) {
  std::ostringstream md;
  std::string method;
  for (const CampaignGroup& g : t.groups) {
    if (g.method != method) {
      method = g.method;
      md << "\n### " << method << "\n\n"
         << "| family | runs | collisions | min clearance [m] | p1 / p50 [m] | runs w/ fallback | fallback / "
            "infeasible cycles | free cycles | needless interventions (share) | needless RMS [m/s²] | "
            "needless max "
            "[m/s²] | p99 / max "
            "cycle [µs] | "
            "over "
            "deadline |\n"
         << "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    }
    md << "| " << g.family << " | " << g.runs
       << (g.errors ? " (" + std::to_string(g.errors) + " errors)" : "") << " | " << g.collisions << " | "
       << fmt_opt(g.min_clearance) << " | " << fmt_opt(g.clearance_p01) << " / " << fmt_opt(g.clearance_p50)
       << " | " << g.runs_with_fallback << " | " << g.fallback_steps << " / " << g.infeasible_steps << " | "
       << g.free_cycles << " | " << g.free_intervening << " ("
       << fmt("%.2f %%", g.free_cycles > 0 ? 100.0 * static_cast<double>(g.free_intervening) /
                                                 static_cast<double>(g.free_cycles)
                                           : 0.0)
       << ") | " << fmt("%.2e", g.free_rms) << " | " << fmt("%.2e", g.free_max) << " | "
       << fmt("%.0f", g.cycle_p99) << " / " << fmt("%.0f", g.cycle_max) << " | " << g.over_deadline << " |\n";
  }
  auto list = [&](const char* title, const std::vector<RunRecord>& rs) {
    md << "\n### " << title << ": " << rs.size() << "\n\n";
    if (rs.empty()) return;
    md << "| run | family | pilot | method | seed | min clearance [m] | replay | reproduces |\n"
       << "|---|---|---|---|---|---|---|---|\n";
    std::size_t shown = 0;
    for (const RunRecord& r : rs) {
      if (++shown > 50) {
        md << "\n... and " << rs.size() - 50 << " more (table.json, runs.jsonl)\n";
        break;
      }
      md << "| " << r.index << " | " << r.family << " | " << r.pilot << " | " << r.method << " | " << r.seed
         << " | " << fmt_opt(r.min_clearance_m) << " | " << (r.replay.empty() ? "-" : r.replay) << " | "
         << (r.replay_reproduces ? (*r.replay_reproduces ? "yes" : "NO") : "-") << " |\n";
    }
  };
  list("Collisions of guaranteed methods in scope", t.guaranteed_collisions);
  list("Other collisions (methods or runs outside the guarantee)", t.other_collisions);
  return md.str();
}

}  // namespace safeteleop::campaign
