// The safety campaign (include/safeteleop/campaign/): generated scenarios are valid, feasible and replayable
// files; the reachability test is conservative (checked against sampled bang-bang trajectories); records
// round-trip through JSON; the table is a pure function of the record set (shards merge exactly);
// soundness sampling finds nothing outside the sets yet does reach their boundary.
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "../io/test_scenario_support.hpp"
#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/campaign/campaign.hpp"
#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/flight/runner.hpp"
#include "safeteleop/geometry/distance.hpp"
#include "safeteleop/geometry/polytope.hpp"
#include "safeteleop/io/scenario.hpp"

namespace safeteleop::campaign {
namespace {

CampaignOptions small_options(double duration = 3.0) {
  CampaignOptions o;
  o.seed = 11;
  o.duration = duration;
  o.record_timing = false;
  return o;
}

TEST(Campaign, GeneratedScenariosAreFeasibleDeterministicAndRoundTrip) {
  const CampaignOptions o = small_options();
  std::set<std::string> kinds;
  for (std::uint64_t seed : {1ull, 2ull, 77ull}) {
    for (std::int64_t i = 0; i < 3 * kCampaignFamilyCount; ++i) {
      SCOPED_TRACE("seed " + std::to_string(seed) + " run " + std::to_string(i));
      const GeneratedScenario g = generate_scenario(seed, i, o);
      EXPECT_EQ(g.family, campaign_family(i, o));
      EXPECT_EQ(g.scenario.seed, campaign_run_seed(seed, i));
      EXPECT_TRUE(g.start.feasible) << g.start.reason;
      EXPECT_GE(g.start.braking_margin, 0.0);
      // the rule re-evaluated on the scenario as a file says the same
      const io::Scenario back = io::parse_scenario(io::write_scenario(g.scenario));
      io::testing::expect_equal(g.scenario, back);
      EXPECT_TRUE(check_start(back).feasible);
      // the start is outside every obstacle inflated by R + d_s
      for (const io::ObstacleSpec& spec : g.scenario.obstacles) {
        const geometry::Polytope P = io::make_polytope(spec);
        EXPECT_GT(
            geometry::sphere_signed_distance(P, g.scenario.vehicle.initial.p_W, g.scenario.vehicle.radius)
                .distance,
            g.scenario.assist.safety_distance);
        kinds.insert(to_string(spec.kind));
      }
      // deterministic
      const GeneratedScenario again = generate_scenario(seed, i, o);
      EXPECT_EQ(io::write_scenario(again.scenario), io::write_scenario(g.scenario));
    }
  }
  EXPECT_EQ(kinds.size(), 4u) << "every geometry kind of the loader is exercised";
}

// The ground slab (CampaignOptions::ground): under every scene, the scene's obstacles stand on it, the
// start is above it by more than R + d_s, and no random draw depends on it (the rest of the scene is
// the same without it).
TEST(Campaign, GroundSlabUnderEverySceneChangesNothingElse) {
  CampaignOptions with = small_options();
  with.ground = true;
  CampaignOptions without = small_options();
  EXPECT_FALSE(without.ground);  // the default
  for (std::int64_t i = 0; i < 2 * kCampaignFamilyCount; ++i) {
    SCOPED_TRACE("run " + std::to_string(i));
    const io::Scenario a = generate_scenario(5, i, with).scenario;
    const io::Scenario b = generate_scenario(5, i, without).scenario;
    ASSERT_EQ(a.obstacles.size(), b.obstacles.size() + 1);
    const io::ObstacleSpec& ground = a.obstacles.back();
    EXPECT_EQ(ground.name, "ground");
    EXPECT_EQ(ground.box_max.z(), 0.0);
    EXPECT_GT(a.vehicle.initial.p_W.z(), a.vehicle.radius + a.assist.safety_distance);
    for (std::size_t j = 0; j < b.obstacles.size(); ++j) {
      EXPECT_EQ(a.obstacles[j].name, b.obstacles[j].name);
      EXPECT_EQ(a.obstacles[j].points, b.obstacles[j].points);
      EXPECT_EQ(a.obstacles[j].box_min, b.obstacles[j].box_min);
      const geometry::Polytope P = io::make_polytope(a.obstacles[j]);
      if (!a.obstacles[j].motion) {
        EXPECT_GE(P.vertices().row(2).minCoeff(), -1e-9);  // on or above the ground
      }
    }
    EXPECT_EQ(a.vehicle.initial.p_W, b.vehicle.initial.p_W);
    EXPECT_EQ(a.vehicle.initial.v_W, b.vehicle.initial.v_W);
    EXPECT_EQ(a.pilot.path, b.pilot.path);
  }
}

TEST(Campaign, FamiliesOptionRestrictsAndCycles) {
  CampaignOptions o = small_options();
  o.families = {CampaignFamily::gap_narrow, CampaignFamily::overhead_beam};
  for (std::int64_t i = 0; i < 6; ++i) {
    EXPECT_EQ(generate_scenario(3, i, o).family, o.families[static_cast<std::size_t>(i % 2)]);
  }
  EXPECT_THROW((void)parse_family("corridors"), InvalidArgument);
  EXPECT_EQ(parse_family("l_turn"), CampaignFamily::l_turn);
}

TEST(Campaign, StartRuleRejectsAStartThatCannotBrake) {
  CampaignOptions o = small_options();
  o.families = {CampaignFamily::wall_head_on};
  GeneratedScenario g = generate_scenario(5, 0, o);
  ASSERT_TRUE(check_start(g.scenario).feasible);
  // move the start towards the wall until the braking box touches it: infeasible
  io::Scenario s = g.scenario;
  const double v = s.vehicle.initial.v_W.x();
  ASSERT_GT(v, 0.5);
  const geometry::Polytope wall = io::make_polytope(s.obstacles[0]);
  const double gap = geometry::distance(wall, s.vehicle.initial.p_W).distance;
  s.vehicle.initial.p_W.x() += gap - s.vehicle.radius - 0.05;  // still outside the wall, cannot stop
  const StartCheck c = check_start(s);
  EXPECT_FALSE(c.feasible);
  EXPECT_NE(c.reason.find("braking"), std::string::npos) << c.reason;
  // at rest the same place is feasible iff farther than R + d_s + 0.05
  s.vehicle.initial.v_W.setZero();
  EXPECT_FALSE(check_start(s).feasible);
  s.vehicle.initial.p_W.x() -= 0.3;
  EXPECT_TRUE(check_start(s).feasible) << check_start(s).reason;
  // a velocity outside the velocity box
  s.vehicle.initial.v_W.x() = s.assist.velocity.upper.x() * 1.01;
  EXPECT_FALSE(check_start(s).feasible);
}

// The reachability test must be conservative: from a cycle flagged "not reachable", no input sequence
// inside the box (+ disturbance) can bring the vehicle within R + d_s of an obstacle within the horizon.
TEST(Campaign, UnreachableCyclesAreReallyUnreachable) {
  CampaignOptions o = small_options(4.0);
  std::mt19937_64 rng(7);
  int checked = 0, unreachable = 0;
  for (std::int64_t i = 0; i < 2 * kCampaignFamilyCount; ++i) {
    const GeneratedScenario g = generate_scenario(21, i, o);
    flight::RunOutput run;
    (void)run_campaign_case(g, assist::Method::none, o, &run);
    const CycleEvaluation ev = evaluate_cycles(run);
    ASSERT_EQ(ev.reachable.size(), run.log.size());
    const io::Scenario& s = run.scenario;
    const double Ts = 1.0 / s.assist.rate;
    const int N = static_cast<int>(std::round(s.assist.horizon * s.assist.rate));
    const double h = Ts / 8.0;
    for (std::size_t k = 0; k < run.log.size(); k += 7) {
      if (ev.reachable[k] != 0) continue;
      ++unreachable;
      // 30 bang-bang trajectories (corners of the box, switching at random), each checked at 8 points per
      // cycle
      for (int trial = 0; trial < 30; ++trial) {
        Vec3 p = run.log[k].state.p_W, v = run.log[k].state.v_W;
        Vec3 a = Vec3::Zero();
        for (int step = 0; step < N * 8; ++step) {
          if (step % 8 == 0 && (step == 0 || rng() % 4 == 0)) {
            for (int ax = 0; ax < 3; ++ax)
              a(ax) = rng() % 2 ? s.assist.acceleration.upper(ax) : s.assist.acceleration.lower(ax);
          }
          const Vec6 x = DoubleIntegrator::step((Vec6() << p, v).finished(), a, h);
          p = x.head<3>();
          v = x.tail<3>();
          for (std::size_t j = 0; j < run.obstacles.size(); ++j) {
            if (s.obstacles[j].motion) continue;  // static obstacles: exact position known
            const double d = geometry::sphere_signed_distance(run.obstacles[j], p, s.vehicle.radius).distance;
            ASSERT_GT(d, s.assist.safety_distance)
                << "run " << i << " cycle " << k << " reached obstacle " << j;
          }
          ++checked;
        }
      }
    }
  }
  EXPECT_GT(unreachable, 20) << "the test needs unreachable cycles to mean anything";
  EXPECT_GT(checked, 1000);
}

TEST(Campaign, FreeCycleNeedsNothingReachableAndCommandsInsideTheLimits) {
  CampaignOptions o = small_options(4.0);
  o.families = {CampaignFamily::open_field};
  const GeneratedScenario g = generate_scenario(4, 0, o);
  flight::RunOutput run;
  (void)run_campaign_case(g, assist::Method::none, o, &run);
  const CycleEvaluation ev = evaluate_cycles(run);
  int free = 0;
  for (std::size_t k = 0; k < run.log.size(); ++k) {
    if (ev.free[k] == 0) continue;
    ++free;
    EXPECT_EQ(ev.reachable[k], 0);
    const Vec3 ah = run.log[k].a_operator;
    EXPECT_TRUE((ah.array() >= run.scenario.assist.acceleration.lower.array()).all());
    EXPECT_TRUE((ah.array() <= run.scenario.assist.acceleration.upper.array()).all());
  }
  EXPECT_GT(free, 0);
  // the same run with an obstacle placed right in front of the vehicle: its first cycles are reachable
  io::Scenario s = g.scenario;
  const Vec3 p0 = s.vehicle.initial.p_W;
  io::ObstacleSpec near;
  near.name = "near";
  near.box_min = p0 + Vec3(1.0, -0.5, -0.5);
  near.box_max = p0 + Vec3(1.5, 0.5, 0.5);
  s.obstacles.push_back(near);
  flight::RunOptions ro;
  ro.record_timing = false;
  ro.method = assist::Method::none;
  ro.duration = 1.0;
  const flight::RunOutput run2 = flight::run_scenario(s, ro);
  EXPECT_EQ(evaluate_cycles(run2).reachable[0], 1);
}

// A free cycle is one where the assistant has no reason to act: the campaign's rule must use the set the
// assistant keeps the vehicle out of, the facet-offset undesirable set U = {A y <= b + (R + d_s)|a|} (4.5),
// not obstacle (+) ball(R + d_s), which is smaller near edges and corners. A cube diagonally off the
// reachable box's corner at a distance s in (R + d_s + 0.05, sqrt(3)(R + d_s)) is no collision risk by
// distance, but its U meets the box and `terminal` corrects (v[N] = 0): such a cycle is not free.
TEST(Campaign, FreeCyclesAreCyclesTheAssistantPassesThrough) {
  io::Scenario s;
  s.name = "corner";
  s.vehicle.radius = 0.3;
  s.assist.vehicle_radius = 0.3;
  s.assist.safety_distance = 0.1;
  s.assist.method = assist::Method::terminal;
  const double inflation = s.assist.vehicle_radius + s.assist.safety_distance;
  // flying at the velocity box's lower corner: the reachable box's upper corner is p0 for the horizon
  State x0;
  x0.p_W = Vec3(0.0, 0.0, 2.0);
  x0.v_W = s.assist.velocity.lower;
  io::LogRow row;
  row.state = x0;
  row.a_operator = Vec3::Zero();
  const Vec3 diagonal = Vec3::Ones().normalized();
  int free = 0, corrected_beyond_sphere = 0;
  for (double dist = inflation + 0.06; dist < 2.5 * inflation; dist += 0.02) {
    const Vec3 lo = x0.p_W + dist * diagonal;
    const geometry::Polytope cube = geometry::Polytope::box(lo, lo + Vec3::Constant(0.4));
    flight::RunOutput run;
    run.scenario = s;
    run.obstacles = {cube};
    run.log = {row};
    const CycleEvaluation ev = evaluate_cycles(run);
    assist::Assistant assistant(s.assist);
    const assist::Obstacle obstacle{&cube, Vec3::Zero(), Vec3::Zero(), Mat6::Zero(), Mat3::Zero(), 0};
    assistant.prepare({&obstacle, 1});
    const assist::Result r = assistant.step(0.0, x0, row.a_operator, {&obstacle, 1});
    if (ev.free[0] != 0) {
      ++free;
      EXPECT_EQ(r.status, assist::Status::inactive) << "free at " << dist << " m from the corner";
      EXPECT_EQ(r.a_assisted, row.a_operator) << "free at " << dist << " m from the corner";
    } else if (r.status != assist::Status::inactive) {
      ++corrected_beyond_sphere;  // farther than R + d_s + 0.05 m, yet U's corner region is reachable
    }
  }
  EXPECT_GT(free, 5);
  // A rule by distance to the obstacle would call these free: the first expectation would fail.
  EXPECT_GT(corrected_beyond_sphere, 5) << "the scan must cover U's corner region";
}

// Regression (campaign seed 1): runs whose free cycles the assistant used to "correct" (runs 1 l_turn,
// 94 / 913 / 1589 gap_wide, 691 pillar_forest; docs/safety.md). Every free cycle must pass through.
TEST(Campaign, NoInterventionOnFreeCyclesOfFormerlyInterveningRuns) {
  CampaignOptions o;
  o.seed = 1;
  o.duration = 6.0;
  o.record_timing = false;
  int free_cycles = 0;
  double free_sq_sum = 0.0;
  for (const std::int64_t i : {1, 94, 691, 913, 1589}) {
    const GeneratedScenario g = generate_scenario(o.seed, i, o);
    for (const assist::Method m : {assist::Method::terminal, assist::Method::tube, assist::Method::guarded}) {
      const RunRecord r = run_campaign_case(g, m, o);
      EXPECT_EQ(r.free_intervening, 0) << "run " << i << " " << assist::to_string(m);
      free_cycles += r.free_cycles;
      free_sq_sum += r.free_sq_sum;
    }
  }
  EXPECT_GT(free_cycles, 100);
  EXPECT_LT(std::sqrt(free_sq_sum / std::max(1, free_cycles)), 1e-3);
}

TEST(Campaign, HistogramQuantiles) {
  CycleHistogram h;
  EXPECT_EQ(h.quantile(0.99), 0.0);
  for (int i = 0; i < 99; ++i) h.add(10.0);
  h.add(1000.0);
  EXPECT_EQ(h.count(), 100);
  const double p99 = h.quantile(0.99), p100 = h.quantile(1.0);
  EXPECT_GE(p99, 10.0);
  EXPECT_LE(p99, 10.0 * std::exp2(1.0 / 8.0));
  EXPECT_GE(p100, 1000.0);
  EXPECT_LE(p100, 1000.0 * std::exp2(1.0 / 8.0));
  CycleHistogram g;
  g.add(0.0);
  g.merge(h);
  EXPECT_EQ(g.count(), 101);
}

std::vector<RunRecord> fly(const CampaignOptions& o, std::int64_t first, std::int64_t last,
                           const std::vector<assist::Method>& methods) {
  std::vector<RunRecord> out;
  for (std::int64_t i = first; i < last; ++i) {
    const GeneratedScenario g = generate_scenario(o.seed, i, o);
    for (const assist::Method m : methods) {
      RunRecord r = run_campaign_case(g, m, o);
      r.index = i;
      out.push_back(r);
    }
  }
  return out;
}

TEST(Campaign, RecordsRoundTripThroughJsonExactly) {
  const CampaignOptions o = small_options(2.0);
  const std::vector<RunRecord> rs = fly(o, 0, 4, {assist::Method::none, assist::Method::terminal});
  std::string jsonl;
  for (const RunRecord& r : rs) jsonl += record_to_json(r).dump() + "\n";
  const std::vector<RunRecord> back = parse_records(jsonl);
  ASSERT_EQ(back.size(), rs.size());
  for (std::size_t i = 0; i < rs.size(); ++i) EXPECT_EQ(record_to_json(back[i]), record_to_json(rs[i]));
  EXPECT_EQ(table_to_json(campaign_table(back)), table_to_json(campaign_table(rs)));
  try {
    (void)parse_records(jsonl + "{\"index\": 1}\n", "x.jsonl");
    FAIL() << "expected an error";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("x.jsonl:9"), std::string::npos) << e.what();
  }
}

TEST(Campaign, TableIsAPureFunctionOfTheRecordSetSoShardsMergeExactly) {
  const CampaignOptions o = small_options(2.0);
  const std::vector<assist::Method> methods = {assist::Method::none, assist::Method::tube};
  const std::vector<RunRecord> all = fly(o, 0, 6, methods);
  std::vector<RunRecord> shard0, shard1;
  for (const RunRecord& r : all) (r.index % 2 == 0 ? shard0 : shard1).push_back(r);
  std::vector<RunRecord> merged = shard1;
  merged.insert(merged.end(), shard0.begin(), shard0.end());
  merged.insert(merged.end(), shard0.begin(), shard0.begin() + 2);  // a shard given twice: deduplicated
  EXPECT_EQ(table_to_json(campaign_table(merged)).dump(), table_to_json(campaign_table(all)).dump());
  // a conflicting duplicate (another campaign's result under the same key) is an error
  std::vector<RunRecord> bad = all;
  bad.push_back(all.front());
  bad.back().min_clearance_m = -1.0;
  EXPECT_THROW((void)campaign_table(bad), InvalidArgument);
  // the table counts what the records say
  const CampaignTable t = campaign_table(all);
  std::int64_t runs = 0, collisions = 0;
  for (const CampaignGroup& g : t.groups) {
    if (g.family == "all") {
      runs += g.runs;
      collisions += g.collisions;
    }
  }
  EXPECT_EQ(runs, static_cast<std::int64_t>(all.size()));
  EXPECT_EQ(collisions,
            static_cast<std::int64_t>(t.guaranteed_collisions.size() + t.other_collisions.size()));
}

TEST(Campaign, PassThroughIntoAWallCollidesAndTheReplayFileReproducesIt) {
  CampaignOptions o = small_options(5.0);
  o.families = {CampaignFamily::wall_head_on};
  int collided = 0;
  for (std::int64_t i = 0; i < 6; ++i) {
    const GeneratedScenario g = generate_scenario(9, i, o);
    if (g.pilot == CampaignPilot::random_stick) continue;
    const RunRecord r = run_campaign_case(g, assist::Method::none, o);
    EXPECT_FALSE(r.guaranteed);
    if (!r.collided) continue;
    ++collided;
    const io::Scenario file =
        io::parse_scenario(io::write_scenario(replay_scenario(g, assist::Method::none, o.duration)));
    flight::RunOptions ro;
    ro.record_timing = false;
    const flight::RunOutput again = flight::run_scenario(file, ro);
    ASSERT_TRUE(r.min_clearance_m.has_value());
    EXPECT_EQ(again.summary.min_clearance_m, *r.min_clearance_m);
    EXPECT_TRUE(again.summary.collided);
  }
  EXPECT_GT(collided, 0);
}

TEST(Campaign, GuaranteeScopeFollowsTheDocumentedRule) {
  CampaignOptions o = small_options(0.5);
  for (std::int64_t i = 0; i < kCampaignFamilyCount; ++i) {
    const GeneratedScenario g = generate_scenario(2, i, o);
    const bool noise = !g.scenario.sensor_noise.shape.isZero(0.0);
    const bool dist = g.scenario.disturbance.model != io::DisturbanceModel::none;
    for (const assist::Method m : {assist::Method::svm, assist::Method::terminal, assist::Method::tube}) {
      const RunRecord r = run_campaign_case(g, m, o);
      const bool expected = m != assist::Method::svm && g.static_obstacles && !noise &&
                            (m != assist::Method::terminal || !dist);
      EXPECT_EQ(r.guaranteed, expected) << to_string(g.family) << " " << r.method;
    }
  }
}

// The speed share of the moving-obstacle groups: an obstacle moving at a constant, known velocity (no random
// acceleration) gives max_i |v_i| / v_max,i exactly; static scenes give 0; and the table puts every
// moving-obstacle run into exactly one of the two speed groups.
TEST(Campaign, ObstacleSpeedRatioIsTheLoggedSpeedOverTheVehiclesTopSpeed) {
  CampaignOptions o = small_options(1.0);
  o.families = {CampaignFamily::moving_approaching, CampaignFamily::corridor,
                CampaignFamily::moving_crossing};
  std::vector<RunRecord> records;
  int moving = 0;
  for (std::int64_t i = 0; i < 6; ++i) {
    GeneratedScenario g = generate_scenario(5, i, o);
    double expected = 0.0;
    for (io::ObstacleSpec& ob : g.scenario.obstacles) {
      if (!ob.motion) continue;
      ob.motion->acceleration_bound = Vec3::Zero();
      ob.motion->velocity = Vec3(-0.3 - 0.1 * static_cast<double>(i), 0.2, 0.0);
      const Vec3 v = ob.motion->velocity;
      for (int a = 0; a < 3; ++a) {
        const double top =
            v(a) >= 0.0 ? g.scenario.assist.velocity.upper(a) : -g.scenario.assist.velocity.lower(a);
        expected = std::max(expected, std::abs(v(a)) / top);
      }
    }
    const RunRecord r = run_campaign_case(g, assist::Method::none, o);
    EXPECT_NEAR(r.obstacle_speed_ratio, expected, 1e-9) << to_string(g.family);
    if (!g.static_obstacles) {
      ++moving;
      EXPECT_GT(r.obstacle_speed_ratio, 0.0);
    }
    records.push_back(r);
    records.back().index = i;
  }
  ASSERT_GT(moving, 0);
  const CampaignTable t = campaign_table(records);
  std::int64_t grouped = 0;
  for (const CampaignGroup& g : t.groups)
    if (g.family == kSlowMovingGroup || g.family == kFastMovingGroup) grouped += g.runs;
  EXPECT_EQ(grouped, moving);
}

TEST(Campaign, SoundnessSamplesStayInsideAndReachTheBoundary) {
  SoundnessOptions so;
  so.seed = 3;
  so.configurations = 4;
  so.trajectories = 4000;
  const SoundnessReport r = soundness_check(so);
  ASSERT_EQ(r.kinds.size(), 4u);
  EXPECT_GE(r.trajectories(), 4000);
  EXPECT_EQ(r.violations(), 0);
  for (const SoundnessKind& k : r.kinds) {
    EXPECT_GT(k.states_checked, k.trajectories) << k.kind;
    EXPECT_EQ(k.violations, 0) << k.kind;
    // not vacuous: the samples come close to the boundary of the sets
    EXPECT_GT(k.max_level, 0.3) << k.kind;
    EXPECT_LE(k.max_level, 1.0 + 1e-9) << k.kind;
  }
}

TEST(Campaign, BadOptionsThrowNamingTheField) {
  CampaignOptions o;
  o.duration = -1;
  EXPECT_THROW(o.validate(), InvalidArgument);
  o = CampaignOptions{};
  o.methods.clear();
  EXPECT_THROW(o.validate(), InvalidArgument);
  EXPECT_THROW((void)generate_scenario(1, -1, CampaignOptions{}), InvalidArgument);
}

}  // namespace
}  // namespace safeteleop::campaign
