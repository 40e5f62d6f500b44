// The campaign table and its renderings (table.json, table.md). See include/safeteleop/campaign/table.hpp.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "safeteleop/campaign/table.hpp"
#include "safeteleop/core/error.hpp"

namespace safeteleop::campaign {

namespace {

nlohmann::json opt_double(const std::optional<double>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json();
}

}  // namespace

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
    g.stated_only_cycles += r->stated_only_cycles;
    g.stated_only_intervening += r->stated_only_intervening;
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
    std::vector<const RunRecord*> all, scope, slow_moving, fast_moving;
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
      if (!r.static_obstacles)
        (r.obstacle_speed_ratio <= kSlowObstacleRatio ? slow_moving : fast_moving).push_back(&r);
    }
    t.groups.push_back(make_group(m, "all", all));
    if (!scope.empty()) t.groups.push_back(make_group(m, "all (in scope)", scope));
    if (!slow_moving.empty()) t.groups.push_back(make_group(m, kSlowMovingGroup, slow_moving));
    if (!fast_moving.empty()) t.groups.push_back(make_group(m, kFastMovingGroup, fast_moving));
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
                      {"stated_only_cycles", g.stated_only_cycles},
                      {"stated_only_intervening_cycles", g.stated_only_intervening},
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
            "deadline | free only against the true motion: cycles (corrected) |\n"
         << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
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
       << fmt("%.0f", g.cycle_p99) << " / " << fmt("%.0f", g.cycle_max) << " | " << g.over_deadline << " | "
       << g.stated_only_cycles << " (" << g.stated_only_intervening << ") |\n";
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
