// The steps.jsonl line and the snapshot sets of an assistant cycle, from its Diagnostics: see
// include/safeteleop/flight/flight.hpp.
#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>

#include "safeteleop/assist/diagnostics.hpp"
#include "safeteleop/flight/flight.hpp"

namespace safeteleop::flight {

namespace {

nlohmann::json vec(const Vec3& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }
nlohmann::json mat(const Mat3& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (int i = 0; i < 3; ++i) rows.push_back(nlohmann::json::array({m(i, 0), m(i, 1), m(i, 2)}));
  return rows;
}

}  // namespace

void fill_snapshot_sets(const assist::Diagnostics& d, SnapshotSets& sets) {
  if (d.horizon >= 1 && !d.halfspace_count.empty()) {
    for (const auto& h : d.step_halfspaces(1)) sets.planes.push_back({h.a, h.b - h.margin, 1});
  }
  if (d.reach_valid) {
    const int N = d.horizon;
    for (int k : {N / 4, N / 2, (3 * N) / 4, N}) {
      if (k < 1 || k >= static_cast<int>(d.reach_center.size())) continue;
      sets.ellipsoids.push_back(
          {d.reach_center[static_cast<std::size_t>(k)], d.reach_shape[static_cast<std::size_t>(k)], k});
    }
  }
  if (d.plan_valid) sets.planned_p_W = d.planned_p;
}

std::string step_json(const assist::Diagnostics& d, double t) {
  nlohmann::json j;
  j["t"] = t;
  j["status"] = assist::to_string(d.status);
  j["notes"] = d.notes;
  j["horizon"] = d.horizon;
  j["Ts"] = d.Ts;
  nlohmann::json active = nlohmann::json::array();
  for (int i = 0; i < d.active_count; ++i)
    active.push_back(d.active_obstacle_ids[static_cast<std::size_t>(i)]);
  j["active_obstacles"] = active;
  nlohmann::json steps = nlohmann::json::array();
  for (int k = 1; k <= d.horizon && k <= static_cast<int>(d.halfspace_count.size()); ++k) {
    nlohmann::json rows = nlohmann::json::array();
    for (const auto& h : d.step_halfspaces(k)) {
      rows.push_back({{"a", vec(h.a)}, {"b", h.b}, {"margin", h.margin}, {"obstacle", h.obstacle_id}});
    }
    steps.push_back({{"k", k}, {"halfspaces", rows}});
  }
  j["halfspaces"] = steps;  // a^T p[k] <= b - margin
  nlohmann::json plan = nlohmann::json::array();
  if (d.plan_valid) {
    for (const Vec3& p : d.planned_p) plan.push_back(vec(p));
  }
  j["planned_p"] = plan;
  auto ellipsoids = [](bool valid, const std::vector<Vec3>& c, const std::vector<Mat3>& Q) {
    nlohmann::json list = nlohmann::json::array();
    if (!valid) return list;
    for (std::size_t k = 0; k < c.size() && k < Q.size(); ++k) {
      list.push_back({{"k", k}, {"center", vec(c[k])}, {"shape", mat(Q[k])}});
    }
    return list;
  };
  j["reach"] = ellipsoids(d.reach_valid, d.reach_center, d.reach_shape);
  j["rpi"] = ellipsoids(d.rpi_valid, d.rpi_center, d.rpi_shape);
  j["qp"] = {{"iterations", d.qp_iterations}, {"rows", d.qp_rows}, {"objective", d.qp_objective}};
  return j.dump();
}

}  // namespace safeteleop::flight
