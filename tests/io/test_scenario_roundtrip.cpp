// write_scenario -> parse_scenario round trip (random scenarios with full-precision doubles, every
// field), and a seeded fuzz of mutated files: parse or InvalidArgument, nothing else.

#include <random>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "test_scenario_support.hpp"

namespace safeteleop::io {
namespace {

using Rng = std::mt19937_64;

double uniform(Rng& rng, double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); }
Vec3 uniform3(Rng& rng, double lo, double hi) {
  return Vec3(uniform(rng, lo, hi), uniform(rng, lo, hi), uniform(rng, lo, hi));
}

template <int N>
Mat<N, N> random_psd(Rng& rng, bool diagonal) {
  if (diagonal) {
    Vec<N> d;
    for (int i = 0; i < N; ++i) d(i) = uniform(rng, 0.0, 2.0);
    return d.asDiagonal();
  }
  Mat<N, N> M;
  for (int i = 0; i < N; ++i) {
    for (int j = 0; j < N; ++j) M(i, j) = uniform(rng, -1.0, 1.0);
  }
  Mat<N, N> Q = M * M.transpose();
  for (int i = 0; i < N; ++i) {
    for (int j = i + 1; j < N; ++j) Q(j, i) = Q(i, j);  // exactly symmetric
  }
  return Q;
}

/// A valid random scenario exercising every field; obstacles live in x >= 5, the start near the origin.
Scenario random_scenario(Rng& rng, int index) {
  Scenario s;
  s.name = "random-" + std::to_string(index) + (index % 3 == 0 ? " with \"quotes\", colons: and # hash" : "");
  s.description = index % 2 ? "" : "line one\nline two\ttabbed \\ back";
  s.duration = uniform(rng, 0.1, 100.0);
  s.seed = rng();
  s.vehicle.model = static_cast<sim::VehicleModel>(rng() % 3);
  s.vehicle.radius = uniform(rng, 0.05, 0.5);
  s.vehicle.initial.p_W = uniform3(rng, -1.0, 1.0);
  s.vehicle.initial.v_W = uniform3(rng, -0.5, 0.5);
  assist::Options& o = s.assist;
  o.method = static_cast<assist::Method>(rng() % 8);
  o.rate = uniform(rng, 10.0, 100.0);
  o.horizon = uniform(rng, 0.5, 3.0);
  o.acceleration.lower = -uniform3(rng, 0.1, 5.0);
  o.acceleration.upper = uniform3(rng, 0.1, 5.0);
  o.velocity.lower = -uniform3(rng, 0.6, 3.0);
  o.velocity.upper = uniform3(rng, 0.6, 3.0);
  // the loader requires every axis to stop within the horizon less one step (assist::Options::validate)
  const double stop_time = std::max((o.velocity.upper.cwiseQuotient(-o.acceleration.lower)).maxCoeff(),
                                    (o.velocity.lower.cwiseQuotient(-o.acceleration.upper)).maxCoeff());
  o.horizon = std::min(std::max(o.horizon, stop_time + 3.0 / o.rate), 900.0 / o.rate);
  const double stop_within = o.horizon - 3.0 / o.rate;
  o.acceleration.lower = o.acceleration.lower.cwiseMin(-o.velocity.upper / stop_within);
  o.acceleration.upper = o.acceleration.upper.cwiseMax(-o.velocity.lower / stop_within);
  o.vehicle_radius = s.vehicle.radius;
  o.safety_distance = uniform(rng, 0.0, 0.2);
  o.disturbance = geometry::Ellipsoid3(uniform3(rng, -0.1, 0.1), random_psd<3>(rng, rng() % 2 == 0));
  Vec6 c6;
  for (int i = 0; i < 6; ++i) c6(i) = uniform(rng, -0.01, 0.01);
  o.state_uncertainty = geometry::Ellipsoid6(c6, random_psd<6>(rng, rng() % 2 == 0));
  o.predictor = static_cast<assist::Predictor>(rng() % 2);
  o.predictor_time_constant = uniform(rng, 0.1, 2.0);
  o.deadline_us = uniform(rng, 0.0, 10000.0);
  o.max_obstacles = 8 + static_cast<int>(rng() % 100);
  o.max_vertices_per_obstacle = 32 + static_cast<int>(rng() % 10);
  o.max_halfspaces_per_obstacle = 32 + static_cast<int>(rng() % 10);
  o.brod_box_refinement = rng() % 2 == 0;
  o.tightening = rng() % 2 == 0 ? mpc::TighteningKind::exact : mpc::TighteningKind::ellipsoidal;
  const int n_obstacles = static_cast<int>(rng() % 5);
  for (int k = 0; k < n_obstacles; ++k) {
    ObstacleSpec ob;
    ob.name = "ob" + std::to_string(k);
    const Vec3 base = Vec3(5.0 + 3.0 * k, 0.0, 0.0) + uniform3(rng, 0.0, 0.5);
    ob.kind = static_cast<GeometryKind>(rng() % 4);
    switch (ob.kind) {
      case GeometryKind::box:
        ob.box_min = base;
        ob.box_max = base + uniform3(rng, 0.2, 1.5);
        break;
      case GeometryKind::vertices:
      case GeometryKind::points: {
        // Random points on a sphere about `base` plus some inside (points) — all valid vertex sets.
        const int n = 6 + static_cast<int>(rng() % 10);
        for (int j = 0; j < n; ++j) {
          Vec3 d = uniform3(rng, -1.0, 1.0);
          d = d.normalized() * (ob.kind == GeometryKind::points && j % 3 == 0 ? 0.3 : 1.0);
          ob.points.push_back(base + d);
        }
        break;
      }
      case GeometryKind::halfspaces: {
        // A randomly scaled box written as A x <= b with non-unit rows.
        ob.A.resize(6, 3);
        ob.b.resize(6);
        const Vec3 hi = base + uniform3(rng, 0.2, 1.5);
        for (int i = 0; i < 3; ++i) {
          const double scale_hi = uniform(rng, 0.5, 3.0), scale_lo = uniform(rng, 0.5, 3.0);
          ob.A.row(i) = Vec3::Unit(i).transpose() * scale_hi;
          ob.b(i) = hi(i) * scale_hi;
          ob.A.row(3 + i) = -Vec3::Unit(i).transpose() * scale_lo;
          ob.b(3 + i) = -base(i) * scale_lo;
        }
        break;
      }
    }
    if (rng() % 2) {
      MotionSpec m;
      m.velocity = uniform3(rng, -1.0, 1.0);
      m.acceleration_bound = uniform3(rng, 0.0, 0.5);
      m.Q_state = random_psd<6>(rng, rng() % 2 == 0);
      m.Q_accel = random_psd<3>(rng, rng() % 2 == 0);
      ob.motion = m;
    }
    s.obstacles.push_back(ob);
  }
  s.disturbance.model = static_cast<DisturbanceModel>(rng() % 4);
  if (s.disturbance.model == DisturbanceModel::random ||
      s.disturbance.model == DisturbanceModel::worst_case) {
    s.disturbance.center = uniform3(rng, -0.1, 0.1);
    s.disturbance.shape = random_psd<3>(rng, rng() % 2 == 0);
  }
  if (s.disturbance.model == DisturbanceModel::random) s.disturbance.period = uniform(rng, 0.0, 0.1);
  if (s.disturbance.model == DisturbanceModel::wind) s.disturbance.acceleration = uniform3(rng, -1.0, 1.0);
  s.disturbance.seed = rng();
  s.pilot.model = static_cast<OperatorModel>(rng() % 3);
  switch (s.pilot.model) {
    case OperatorModel::constant:
      s.pilot.constant = uniform3(rng, -2.0, 2.0);
      break;
    case OperatorModel::script: {
      double t = uniform(rng, 0.0, 1.0);
      for (int k = 0; k < 1 + static_cast<int>(rng() % 5); ++k) {
        s.pilot.script.push_back({t, uniform3(rng, -2.0, 2.0)});
        t += uniform(rng, 1e-3, 2.0);
      }
      break;
    }
    case OperatorModel::pursuit: {
      for (int k = 0; k < 2 + static_cast<int>(rng() % 4); ++k)
        s.pilot.path.push_back(uniform3(rng, -5.0, 5.0));
      s.pilot.speed = uniform(rng, 0.1, 2.0);
      PursuitGains& g = s.pilot.gains;
      for (std::optional<double>* gain :
           {&g.hmi_gain, &g.near_gain, &g.near_preview, &g.far_gain, &g.far_lag, &g.far_preview,
            &g.error_gain, &g.lead_time, &g.lag_time, &g.nms_frequency, &g.nms_damping, &g.noise_std,
            &g.noise_bandwidth, &g.max_lead, &g.integral_gain, &g.integral_limit}) {
        if (rng() % 2) *gain = uniform(rng, 0.01, 10.0);
      }
      break;
    }
  }
  s.pilot.seed = rng();
  for (int i = 0; i < 6; ++i) s.sensor_noise.center(i) = uniform(rng, -0.01, 0.01);
  s.sensor_noise.shape = random_psd<6>(rng, rng() % 2 == 0) * 1e-4;
  s.sensor_noise.seed = rng();
  s.physics.rate = uniform(rng, 500.0, 5000.0);
  if (rng() % 2) s.goal = GoalSpec{uniform3(rng, -5.0, 5.0), uniform(rng, 0.01, 1.0)};
  return s;
}

TEST(ScenarioRoundTrip, RandomScenariosRoundTripExactly) {
  Rng rng(20261213);
  constexpr int kScenarios = 300;
  for (int i = 0; i < kScenarios; ++i) {
    SCOPED_TRACE("scenario " + std::to_string(i));
    const Scenario s = random_scenario(rng, i);
    const std::string text = write_scenario(s);
    Scenario back;
    ASSERT_NO_THROW(back = parse_scenario(text, "roundtrip.yaml")) << text;
    testing::expect_equal(s, back);
    EXPECT_EQ(write_scenario(back), text);
    if (::testing::Test::HasFailure()) {
      ADD_FAILURE() << text;
      return;
    }
  }
}

TEST(ScenarioRoundTrip, ExtremeDoublesSurvive) {
  Scenario s = parse_scenario(testing::join(testing::base_lines()), "test.yaml");
  s.duration = 0.1 + 0.2;  // 0.30000000000000004
  s.vehicle.initial.p_W = Vec3(-0.0, 1e-300, -123456789.123456789);
  s.vehicle.initial.v_W = Vec3(std::nextafter(1.0, 2.0), 4.9e-324, 1.0 / 3.0);
  s.assist.rate = 1.0 / 0.033;
  const Scenario back = parse_scenario(write_scenario(s), "test.yaml");
  testing::expect_equal(s, back);
  EXPECT_TRUE(std::signbit(back.vehicle.initial.p_W.x()));
}

// ---- fuzz ----

std::string mutate(const std::string& text, Rng& rng) {
  static const std::vector<std::string> kTokens = {
      "[",         "]",        "{",          "}",       ":",
      ",",         "-",        "#",          ".",       "\n",
      " ",         "  ",       "\"",         "'",       "&a",
      "*a",        "!!str",    "|",          ">",       "0",
      "1",         "-1",       "1e400",      "-1e-400", ".nan",
      ".inf",      "-.inf",    "null",       "~",       "true",
      "[[1,2,3]]", "{ a: 1 }", "name",       "box",     "min",
      "max",       "vertices", "halfspaces", "motion",  "18446744073709551616",
      "0x10",      "1_0",      "\t",         "\xff",    "%YAML 1.2\n---\n",
      "---\n",     "...\n",    "? ",         "<<: *a"};
  std::string out = text;
  const int edits = 1 + static_cast<int>(rng() % 4);
  for (int e = 0; e < edits; ++e) {
    if (out.empty()) out = " ";
    const std::size_t pos = rng() % out.size();
    switch (rng() % 7) {
      case 0:
        out.erase(pos, 1 + rng() % 8);
        break;  // delete a few chars
      case 1:
        out.insert(pos, kTokens[rng() % kTokens.size()]);
        break;  // insert a token
      case 2:
        out[pos] = static_cast<char>(32 + rng() % 95);
        break;   // replace a char
      case 3: {  // replace a number
        const std::size_t digit = out.find_first_of("0123456789", pos);
        if (digit != std::string::npos) {
          const std::size_t end = out.find_first_not_of("0123456789.e-", digit);
          out.replace(digit, (end == std::string::npos ? out.size() : end) - digit, kTokens[19 + rng() % 8]);
        }
        break;
      }
      case 4: {  // duplicate a line
        const std::size_t begin = out.rfind('\n', pos);
        const std::size_t start = begin == std::string::npos ? 0 : begin + 1;
        const std::size_t end = out.find('\n', pos);
        const std::string line = out.substr(start, (end == std::string::npos ? out.size() : end) - start);
        out.insert(start, line + "\n");
        break;
      }
      case 5:
        out.resize(pos);
        break;    // truncate
      default: {  // swap two chars
        const std::size_t other = rng() % out.size();
        std::swap(out[pos], out[other]);
        break;
      }
    }
  }
  return out;
}

TEST(ScenarioFuzz, MutatedFilesParseOrThrowInvalidArgument) {
  Rng rng(77);
  std::vector<std::string> seeds = {testing::join(testing::base_lines())};
  for (const auto& file : testing::shipped_scenarios()) {
    seeds.push_back(write_scenario(load_scenario(file.string())));
  }
  constexpr int kMutations = 3000;
  int parsed = 0, rejected = 0;
  for (int i = 0; i < kMutations; ++i) {
    const std::string text = mutate(seeds[rng() % seeds.size()], rng);
    try {
      const Scenario s = parse_scenario(text, "fuzz.yaml");
      ++parsed;
      // What parses must also write and re-parse to the same scenario.
      const Scenario again = parse_scenario(write_scenario(s), "fuzz-rewritten.yaml");
      EXPECT_EQ(again.name, s.name);
      EXPECT_EQ(again.obstacles.size(), s.obstacles.size());
    } catch (const InvalidArgument& e) {
      ++rejected;
      EXPECT_EQ(std::string(e.what()).rfind("fuzz.yaml:", 0), 0u) << e.what();
    } catch (const std::exception& e) {
      ADD_FAILURE() << "unexpected exception " << typeid(e).name() << ": " << e.what() << "\n--- input ---\n"
                    << text;
    } catch (...) {
      ADD_FAILURE() << "unexpected non-std exception\n--- input ---\n" << text;
    }
  }
  EXPECT_EQ(parsed + rejected, kMutations);
  // The mutations exercise both outcomes.
  EXPECT_GT(parsed, 100);
  EXPECT_GT(rejected, 1000);
}

}  // namespace
}  // namespace safeteleop::io
