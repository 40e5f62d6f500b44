// region::SensorObstacles: containment of every confirmed voxel, Polytope invariants, ego exclusion,
// non-finite points, confirm / keep over frame sequences, the id rule, capacity overflow, and zero heap
// allocation in update() for frames of up to max_points points.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <tuple>
#include <vector>

#include "alloc_counter.hpp"
#include "malloc_counter.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/region/sensor_obstacles.hpp"
#include "safeteleop/sim/depth_sensor.hpp"

namespace safeteleop::region {
namespace {

using Key = std::tuple<long, long, long>;

// Independent voxelisation: the voxels of `points` (edge s, anchored at the origin).
std::set<Key> voxels_of(const std::vector<Vec3>& points, double s) {
  std::set<Key> out;
  for (const Vec3& p : points) {
    out.insert({static_cast<long>(std::floor(p.x() / s)), static_cast<long>(std::floor(p.y() / s)),
                static_cast<long>(std::floor(p.z() / s))});
  }
  return out;
}

bool contains_cube(const geometry::Polytope& P, const Key& v, double s, double tol = 1e-9) {
  for (int k = 0; k < 8; ++k) {
    const Vec3 corner((std::get<0>(v) + (k & 1)) * s, (std::get<1>(v) + ((k >> 1) & 1)) * s,
                      (std::get<2>(v) + ((k >> 2) & 1)) * s);
    for (int i = 0; i < P.num_halfspaces(); ++i) {
      if (P.A().row(i).dot(corner) > P.b()(i) + tol) return false;
    }
  }
  return true;
}

// Every voxel cube lies entirely in one obstacle (the obstacle of its cluster).
void expect_all_contained(const SensorObstacles& so, const std::set<Key>& voxels, double s) {
  for (const Key& v : voxels) {
    bool inside = false;
    for (const geometry::Polytope* P : so.obstacles()) inside = inside || contains_cube(*P, v, s);
    EXPECT_TRUE(inside) << "voxel " << std::get<0>(v) << " " << std::get<1>(v) << " " << std::get<2>(v);
  }
}

// geometry::Polytope's invariants, checked against an independent vertex enumeration.
void expect_consistent(const geometry::Polytope& P) {
  ASSERT_LE(P.num_halfspaces(), 32);
  ASSERT_FALSE(P.is_flat());
  for (int i = 0; i < P.num_halfspaces(); ++i) EXPECT_NEAR(P.A().row(i).norm(), 1.0, 1e-12);
  const geometry::Polytope Q = geometry::Polytope::from_halfspaces(P.A(), P.b());
  EXPECT_EQ(Q.num_halfspaces(), P.num_halfspaces()) << "a redundant face";
  ASSERT_EQ(Q.num_vertices(), P.num_vertices()) << "the vertices are not exactly the extreme points";
  for (int j = 0; j < P.num_vertices(); ++j) {
    double best = std::numeric_limits<double>::infinity();
    for (int k = 0; k < Q.num_vertices(); ++k)
      best = std::min(best, (P.vertices().col(j) - Q.vertices().col(k)).norm());
    EXPECT_LT(best, 1e-9) << "vertex " << j;
    EXPECT_LE(P.max_violation(P.vertices().col(j)), 1e-9);
    int on = 0;
    for (int i = 0; i < P.num_halfspaces(); ++i)
      on += std::abs(P.A().row(i).dot(P.vertices().col(j)) - P.b()(i)) < 1e-9;
    EXPECT_GE(on, 3) << "vertex " << j;
  }
}

// Independent clustering: connected components of `voxels` under index differences <= link on every axis,
// within the same chunk of `chunk` voxels (0: none), by breadth-first search over std::set.
int components(const std::set<Key>& voxels, int link, long chunk) {
  const auto chunk_of = [chunk](const Key& k) {
    if (chunk == 0) return Key{0, 0, 0};
    const auto fd = [chunk](long a) { return a >= 0 ? a / chunk : -((-a + chunk - 1) / chunk); };
    return Key{fd(std::get<0>(k)), fd(std::get<1>(k)), fd(std::get<2>(k))};
  };
  std::set<Key> left = voxels;
  int count = 0;
  while (!left.empty()) {
    std::vector<Key> todo{*left.begin()};
    left.erase(left.begin());
    ++count;
    while (!todo.empty()) {
      const Key a = todo.back();
      todo.pop_back();
      for (int dx = -link; dx <= link; ++dx)
        for (int dy = -link; dy <= link; ++dy)
          for (int dz = -link; dz <= link; ++dz) {
            const Key b{std::get<0>(a) + dx, std::get<1>(a) + dy, std::get<2>(a) + dz};
            auto it = left.find(b);
            if (it == left.end() || chunk_of(b) != chunk_of(a)) continue;
            left.erase(it);
            todo.push_back(b);
          }
    }
  }
  return count;
}

std::vector<Vec3> blob(std::mt19937_64& rng, const Vec3& centre, const Vec3& half, int n) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Vec3> pts;
  for (int i = 0; i < n; ++i)
    pts.push_back(centre + Vec3(u(rng) * half.x(), u(rng) * half.y(), u(rng) * half.z()));
  return pts;
}

// A thin vertical wall along direction `yaw` from `start`, `length` long.
std::vector<Vec3> wall(std::mt19937_64& rng, const Vec3& start, double yaw, double length, double height,
                       int n) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 0.01);
  std::vector<Vec3> pts;
  const Vec3 dir(std::cos(yaw), std::sin(yaw), 0.0);
  const Vec3 nrm(-std::sin(yaw), std::cos(yaw), 0.0);
  for (int i = 0; i < n; ++i)
    pts.push_back(start + u(rng) * length * dir + g(rng) * nrm + Vec3(0, 0, u(rng) * height));
  return pts;
}

std::vector<Vec3> concat(std::vector<Vec3> a, const std::vector<Vec3>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

TEST(SensorObstaclesOptions, ValidateNamesTheFieldAndTheValue) {
  EXPECT_NO_THROW(SensorObstaclesOptions{}.validate());
  const auto expect_throw = [](auto mutate, const std::string& field, const std::string& value) {
    SensorObstaclesOptions o;
    mutate(o);
    try {
      o.validate();
      ADD_FAILURE() << field << " accepted";
    } catch (const InvalidArgument& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(field), std::string::npos) << what;
      EXPECT_NE(what.find(value), std::string::npos) << what;
    }
  };
  expect_throw([](auto& o) { o.max_points = 0; }, "sensor.max_points", "0");
  expect_throw([](auto& o) { o.max_obstacles = 0; }, "sensor.max_obstacles", "0");
  expect_throw([](auto& o) { o.max_voxels = -3; }, "sensor.max_voxels", "-3");
  expect_throw([](auto& o) { o.voxel_size = 0.0; }, "sensor.voxel_size", "0");
  expect_throw([](auto& o) { o.voxel_size = std::nan(""); }, "sensor.voxel_size", "nan");
  expect_throw([](auto& o) { o.ego_radius = -0.1; }, "sensor.ego_radius", "-0.1");
  expect_throw([](auto& o) { o.max_range = 0.4; }, "sensor.max_range", "0.4");
  expect_throw([](auto& o) { o.max_range = 1e6; }, "sensor.max_range", "1000000");
  expect_throw([](auto& o) { o.min_points_per_voxel = 0; }, "sensor.min_points_per_voxel", "0");
  expect_throw([](auto& o) { o.confirm_window = 33; }, "sensor.confirm_window", "33");
  expect_throw([](auto& o) { o.confirm_frames = 4; }, "sensor.confirm_frames", "4");
  expect_throw([](auto& o) { o.keep_frames = -1; }, "sensor.keep_frames", "-1");
  expect_throw([](auto& o) { o.link_voxels = 4; }, "sensor.link_voxels", "4");
  expect_throw([](auto& o) { o.chunk_size = 0.05; }, "sensor.chunk_size", "0.05");
  expect_throw([](auto& o) { o.min_cluster_voxels = 0; }, "sensor.min_cluster_voxels", "0");
  SensorObstaclesOptions bad;
  bad.keep_frames = 500;
  EXPECT_THROW(SensorObstacles{bad}, InvalidArgument);
}

// Random blobs and oblique walls: every voxel of the (twice seen, so confirmed) points is inside an
// obstacle, every obstacle is an exact 10-face / 16-vertex polytope, and the prisms are not loose.
TEST(SensorObstacles, ObstaclesContainEveryConfirmedVoxelAndAreExactPolytopes) {
  std::mt19937_64 rng(19);
  std::uniform_real_distribution<double> pos(-8.0, 8.0), yaw(-3.2, 3.2), size(0.05, 0.8);
  for (int trial = 0; trial < 30; ++trial) {
    SensorObstaclesOptions o;
    o.voxel_size = trial % 3 == 0 ? 0.2 : 0.1;
    o.chunk_size = trial % 2 == 0 ? 0.0 : 1.5;
    o.link_voxels = 1 + trial % 3;
    o.max_obstacles = 256;
    SensorObstacles so(o);
    std::vector<Vec3> pts;
    for (int k = 0; k < 4; ++k) {
      pts = concat(pts, blob(rng, Vec3(pos(rng), pos(rng), 1.0), Vec3(size(rng), size(rng), size(rng)), 200));
    }
    pts = concat(pts, wall(rng, Vec3(pos(rng), pos(rng), 0.0), yaw(rng), 3.0, 2.0, 2000));
    const Vec3 p_vehicle(0.0, 0.0, 1.0);
    std::vector<Vec3> used;
    for (const Vec3& p : pts) {
      const double d = (p - p_vehicle).norm();
      if (d >= o.ego_radius && d <= o.max_range) used.push_back(p);
    }
    (void)so.update(pts, p_vehicle);
    EXPECT_EQ(so.obstacles().size(), 0u) << "seen once: nothing is confirmed";
    const SensorFrameReport& r = so.update(pts, p_vehicle);
    EXPECT_EQ(r.points_used, static_cast<int>(used.size()));
    const std::set<Key> vox = voxels_of(used, o.voxel_size);
    EXPECT_EQ(r.voxels_confirmed, static_cast<int>(vox.size()));
    EXPECT_EQ(r.clusters, components(vox, o.link_voxels, std::lround(o.chunk_size / o.voxel_size)))
        << "trial " << trial;
    EXPECT_FALSE(r.overflow);
    ASSERT_GT(so.obstacles().size(), 0u);
    expect_all_contained(so, vox, o.voxel_size);
    for (const geometry::Polytope* P : so.obstacles()) {
      ASSERT_EQ(P->num_halfspaces(), SensorObstacles::kFaces);
      ASSERT_EQ(P->num_vertices(), SensorObstacles::kVertices);
      expect_consistent(*P);
    }
  }
}

// An oblique thin wall gives a thin obstacle: the yaw follows the wall.
TEST(SensorObstacles, ObliqueWallGivesAThinObstacle) {
  std::mt19937_64 rng(7);
  for (const double yaw : {0.3, 0.7854, 1.2, 2.5}) {
    SensorObstaclesOptions o;
    o.chunk_size = 0.0;
    SensorObstacles so(o);
    const std::vector<Vec3> pts = wall(rng, Vec3(2.0, -1.0, 0.0), yaw, 4.0, 2.0, 20000);
    (void)so.update(pts, Vec3(0, 0, 1));
    (void)so.update(pts, Vec3(0, 0, 1));
    ASSERT_EQ(so.obstacles().size(), 1u);
    const geometry::Polytope& P = *so.obstacles()[0];
    const Vec3 nrm(-std::sin(yaw), std::cos(yaw), 0.0);
    double lo = INFINITY, hi = -INFINITY;
    for (int j = 0; j < P.num_vertices(); ++j) {
      lo = std::min(lo, nrm.dot(P.vertices().col(j)));
      hi = std::max(hi, nrm.dot(P.vertices().col(j)));
    }
    // a staircase of voxels one or two thick, plus the 1° yaw quantum over 4 m (7 cm)
    EXPECT_LT(hi - lo, 0.45) << "yaw " << yaw;
  }
}

TEST(SensorObstacles, EgoPointsAreExcludedAndCounted) {
  std::mt19937_64 rng(3);
  SensorObstaclesOptions o;
  o.ego_radius = 0.6;
  o.chunk_size = 0.0;  // one pillar, one obstacle
  SensorObstacles so(o);
  const Vec3 p_vehicle(1.0, 2.0, 1.5);
  // the vehicle's own returns: a shell of points inside the ego radius
  std::vector<Vec3> ego = blob(rng, p_vehicle, Vec3::Constant(0.33), 500);  // |offset| <= 0.58 m
  const std::vector<Vec3> pillar = blob(rng, p_vehicle + Vec3(3.0, 0.0, 0.0), Vec3(0.2, 0.2, 1.0), 800);
  const std::vector<Vec3> pts = concat(ego, pillar);
  for (int f = 0; f < 3; ++f) {
    const SensorFrameReport& r = so.update(pts, p_vehicle);
    EXPECT_EQ(r.points_ego, 500);
    EXPECT_EQ(r.points_used, 800);
  }
  ASSERT_EQ(so.obstacles().size(), 1u);
  EXPECT_FALSE(so.obstacles()[0]->contains(p_vehicle, 0.5)) << "the vehicle became its own obstacle";
  expect_all_contained(so, voxels_of(pillar, o.voxel_size), o.voxel_size);
  // range: the same pillar beyond max_range is excluded
  SensorObstacles far(o);
  std::vector<Vec3> distant = blob(rng, p_vehicle + Vec3(25.0, 0.0, 0.0), Vec3(0.2, 0.2, 0.5), 100);
  for (int f = 0; f < 3; ++f) EXPECT_EQ(far.update(distant, p_vehicle).points_out_of_range, 100);
  EXPECT_EQ(far.obstacles().size(), 0u);
  // beyond the packable voxel indices (2^20 voxels from the origin): out of range, never UB
  SensorObstacles remote(o);
  const Vec3 p_remote(2e5, 0.0, 1.0);
  const std::vector<Vec3> there = blob(rng, p_remote + Vec3(3.0, 0.0, 0.0), Vec3(0.2, 0.2, 0.5), 50);
  const std::vector<Vec3> huge = {Vec3(1e300, 0.0, 0.0), Vec3(-1e300, 1e300, 0.0)};
  for (int f = 0; f < 3; ++f) EXPECT_EQ(remote.update(there, p_remote).points_out_of_range, 50);
  EXPECT_EQ(remote.update(huge, Vec3::Zero()).points_out_of_range, 2);
  EXPECT_EQ(remote.obstacles().size(), 0u);
}

TEST(SensorObstacles, NonFinitePointsAreCountedAndSkipped) {
  std::mt19937_64 rng(5);
  const std::vector<Vec3> clean = blob(rng, Vec3(3.0, 0.0, 1.0), Vec3(0.5, 0.3, 0.6), 1000);
  std::vector<Vec3> dirty;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  int bad = 0;
  for (std::size_t i = 0; i < clean.size(); ++i) {
    dirty.push_back(clean[i]);
    if (i % 7 == 0) {
      dirty.push_back(i % 2 == 0 ? Vec3(nan, 0.0, 0.0) : Vec3(1.0, inf, -inf));
      ++bad;
    }
  }
  SensorObstacles a{SensorObstaclesOptions{}}, b{SensorObstaclesOptions{}};
  for (int f = 0; f < 3; ++f) {
    (void)a.update(clean, Vec3::Zero());
    const SensorFrameReport& r = b.update(dirty, Vec3::Zero());
    EXPECT_EQ(r.points_invalid, bad);
    EXPECT_EQ(r.points_used, static_cast<int>(clean.size()));
  }
  ASSERT_EQ(a.obstacles().size(), b.obstacles().size());
  for (std::size_t i = 0; i < a.obstacles().size(); ++i) {
    EXPECT_EQ(a.obstacles()[i]->b(), b.obstacles()[i]->b());
    EXPECT_EQ(a.obstacles()[i]->vertices(), b.obstacles()[i]->vertices());
  }
  // a NaN vehicle position: nothing is binned, reported
  const SensorFrameReport& r = b.update(clean, Vec3(nan, 0.0, 0.0));
  EXPECT_TRUE(r.vehicle_invalid);
  EXPECT_EQ(r.points_used, 0);
}

// Speckle: every point at a new place each frame (never in a voxel seen in the last confirm_window frames,
// by independent bookkeeping) never becomes an obstacle.
TEST(SensorObstacles, APointSeenOnceNeverBecomesAnObstacle) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-10.0, 10.0);
  const SensorObstaclesOptions o;
  SensorObstacles so(o);
  std::vector<std::set<Key>> recent;
  for (int f = 0; f < 200; ++f) {
    std::vector<Vec3> speckle;
    std::set<Key> now;
    while (speckle.size() < 300) {
      const Vec3 p(u(rng), u(rng), u(rng) * 0.2 + 1.0);
      const Key k = *voxels_of({p}, o.voxel_size).begin();
      bool fresh = !now.contains(k);
      for (const auto& r : recent) fresh = fresh && !r.contains(k);
      if (!fresh) continue;
      now.insert(k);
      speckle.push_back(p);
    }
    recent.push_back(now);
    if (static_cast<int>(recent.size()) >= o.confirm_window) recent.erase(recent.begin());
    const SensorFrameReport& r = so.update(speckle, Vec3(0.0, 0.0, 5.0));
    ASSERT_EQ(r.points_used, 300);
    ASSERT_EQ(r.obstacles, 0) << "frame " << f;
    ASSERT_EQ(r.voxels_confirmed, 0) << "frame " << f;
  }
  // the same speckle twice in a row is confirmed (the test above can fail)
  std::vector<Vec3> twice = {Vec3(3.0, 3.0, 1.0)};
  (void)so.update(twice, Vec3(0.0, 0.0, 5.0));
  EXPECT_EQ(so.update(twice, Vec3(0.0, 0.0, 5.0)).obstacles, 1);
}

// confirm_frames of confirm_window: seen in frames 0 and 2 (2 of the last 3) confirms; 0 and 3 does not.
TEST(SensorObstacles, ConfirmationNeedsConfirmFramesOfTheWindow) {
  std::mt19937_64 rng(13);
  const std::vector<Vec3> pillar = blob(rng, Vec3(2.0, 0.0, 1.0), Vec3(0.15, 0.15, 0.5), 300);
  const std::vector<Vec3> none;
  SensorObstaclesOptions o;
  o.chunk_size = 0.0;  // one pillar, one obstacle
  {
    SensorObstacles so(o);
    EXPECT_EQ(so.update(pillar, Vec3::Zero()).obstacles, 0);
    EXPECT_EQ(so.update(none, Vec3::Zero()).obstacles, 0);
    EXPECT_EQ(so.update(pillar, Vec3::Zero()).obstacles, 1);
  }
  {
    SensorObstacles so(o);
    EXPECT_EQ(so.update(pillar, Vec3::Zero()).obstacles, 0);
    EXPECT_EQ(so.update(none, Vec3::Zero()).obstacles, 0);
    EXPECT_EQ(so.update(none, Vec3::Zero()).obstacles, 0);
    EXPECT_EQ(so.update(pillar, Vec3::Zero()).obstacles, 0)
        << "2 sightings 3 frames apart: outside the window";
  }
}

// A confirmed obstacle missing for <= keep_frames frames stays (same pointer, same id); after
// keep_frames + 1 frames without a return it is gone.
TEST(SensorObstacles, AnObstacleMissingForUpToKeepFramesStays) {
  std::mt19937_64 rng(17);
  const std::vector<Vec3> pillar = blob(rng, Vec3(2.0, 1.0, 1.0), Vec3(0.2, 0.2, 0.5), 400);
  const std::vector<Vec3> none;
  for (const int keep : {0, 1, 3, 6}) {
    SensorObstaclesOptions o;
    o.keep_frames = keep;
    o.chunk_size = 0.0;  // one pillar, one obstacle
    SensorObstacles so(o);
    (void)so.update(pillar, Vec3::Zero());
    (void)so.update(pillar, Vec3::Zero());
    ASSERT_EQ(so.obstacles().size(), 1u);
    const geometry::Polytope* shape = so.obstacles()[0];
    const int id = so.ids()[0];
    for (int miss = 1; miss <= keep; ++miss) {
      (void)so.update(none, Vec3::Zero());
      ASSERT_EQ(so.obstacles().size(), 1u) << "keep " << keep << " missing " << miss;
      EXPECT_EQ(so.obstacles()[0], shape);
      EXPECT_EQ(so.ids()[0], id);
    }
    (void)so.update(none, Vec3::Zero());
    EXPECT_EQ(so.obstacles().size(), 0u) << "keep " << keep;
    // it comes back: a new confirmation, and (same geometry, but forgotten) a new id
    (void)so.update(pillar, Vec3::Zero());
    (void)so.update(pillar, Vec3::Zero());
    ASSERT_EQ(so.obstacles().size(), 1u);
    EXPECT_NE(so.ids()[0], id) << "ids are never reused";
  }
}

// The id rule over a random sequence: blobs appear, grow, drop out and vanish with noise; (1) an id always
// means the same geometry (bit for bit) at the same pointer, (2) an id is never given to two obstacles of a
// frame, (3) an obstacle whose geometry did not change from one frame to the next keeps its id.
TEST(SensorObstacles, IdsFollowTheGeometry) {
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  SensorObstaclesOptions o;
  o.max_obstacles = 64;
  SensorObstacles so(o);
  struct Seen {
    const geometry::Polytope* shape;
    VecX b;
    geometry::VertexMatrix V;
  };
  std::map<int, Seen> by_id;
  std::vector<std::pair<VecX, int>> previous;  // geometry -> id of the previous frame
  std::vector<std::vector<Vec3>> objects;
  for (int k = 0; k < 6; ++k)
    objects.push_back(blob(rng, Vec3(-6.0 + 2.5 * k, 3.0, 1.0), Vec3(0.3, 0.3, 0.5), 300));
  int kept = 0, changed = 0;
  for (int f = 0; f < 150; ++f) {
    std::vector<Vec3> frame;
    for (std::size_t k = 0; k < objects.size(); ++k) {
      if (u(rng) < 0.15) continue;  // drop-out of the whole object
      if (f % 40 == 39)
        objects[k] = blob(rng, objects[k][0], Vec3(0.3 + 0.2 * u(rng), 0.3, 0.5), 300);  // change
      for (const Vec3& p : objects[k]) {
        if (u(rng) < 0.9) frame.push_back(p);  // per-point dropout
      }
    }
    (void)so.update(frame, Vec3(0.0, 0.0, 1.0));
    std::set<int> ids_now;
    std::vector<std::pair<VecX, int>> now;
    for (std::size_t i = 0; i < so.obstacles().size(); ++i) {
      const int id = so.ids()[i];
      const geometry::Polytope* P = so.obstacles()[i];
      EXPECT_TRUE(ids_now.insert(id).second) << "id " << id << " twice in frame " << f;
      auto it = by_id.find(id);
      if (it == by_id.end()) {
        by_id.emplace(id, Seen{P, P->b(), P->vertices()});
      } else {
        EXPECT_EQ(it->second.shape, P) << "id " << id << " moved";
        EXPECT_EQ(it->second.b, P->b()) << "id " << id << " reused for other geometry, frame " << f;
        EXPECT_EQ(it->second.V, P->vertices());
      }
      for (const auto& [b, pid] : previous) {
        if (b.size() == P->b().size() && b == P->b()) {
          EXPECT_EQ(pid, id) << "unchanged geometry got a new id, frame " << f;
          ++kept;
        }
      }
      now.emplace_back(P->b(), id);
    }
    changed += so.report().obstacles_new;
    previous = now;
  }
  EXPECT_GT(kept, 100) << "the sequence must exercise kept ids";
  EXPECT_GT(changed, 6) << "and changed geometry";
}

TEST(SensorObstacles, CapacityOverflowIsReportedAndTheNearestAreKept) {
  std::mt19937_64 rng(29);
  SensorObstaclesOptions o;
  o.max_obstacles = 3;
  o.chunk_size = 0.0;
  SensorObstacles so(o);
  std::vector<std::vector<Vec3>> pillars;
  std::vector<Vec3> pts;
  for (int k = 0; k < 6; ++k) {  // at 2, 4, ..., 12 m, listed farthest first
    pillars.push_back(blob(rng, Vec3(12.0 - 2.0 * k, 0.0, 1.0), Vec3(0.1, 0.1, 0.4), 100));
    pts = concat(pts, pillars.back());
  }
  (void)so.update(pts, Vec3(0.0, 0.0, 1.0));
  const SensorFrameReport& r = so.update(pts, Vec3(0.0, 0.0, 1.0));
  EXPECT_TRUE(r.overflow);
  EXPECT_EQ(r.clusters, 6);
  EXPECT_EQ(r.obstacles, 3);
  EXPECT_EQ(r.obstacles_dropped, 3);
  for (int k = 3; k < 6; ++k) {  // the three nearest: 6, 4, 2 m
    expect_all_contained(so, voxels_of(pillars[static_cast<std::size_t>(k)], o.voxel_size), o.voxel_size);
  }
  // points beyond max_points and voxels beyond max_voxels
  SensorObstaclesOptions small;
  small.max_points = 150;
  small.max_voxels = 20;
  SensorObstacles s2(small);
  const SensorFrameReport& r2 = s2.update(pts, Vec3(0.0, 0.0, 1.0));
  EXPECT_TRUE(r2.overflow);
  EXPECT_EQ(r2.points_in, 600);
  EXPECT_LE(r2.voxels_tracked, 20);
  EXPECT_GT(r2.voxels_dropped, 0);
  EXPECT_EQ(r2.points_used + r2.points_dropped, 600);
}

// After construction, update() makes no heap allocation (operator new and malloc both counted) for frames
// of up to max_points points: a simulated depth camera (10^5 rays, noise, dropouts as NaN, speckle) flying
// past a wall and pillars, obstacles changing every frame, overflow of the obstacle capacity included.
TEST(SensorObstacles, UpdateAllocatesNothing) {
  sim::DepthSensorOptions cam;
  cam.nan_dropouts = true;
  cam.seed = 31;
  const std::vector<geometry::Polytope> world = {
      geometry::Polytope::box(Vec3(6.0, -4.0, 0.0), Vec3(6.3, 4.0, 3.0)),  // wall
      geometry::Polytope::box(Vec3(3.0, 1.0, 0.0), Vec3(3.4, 1.4, 3.0)),   // pillars
      geometry::Polytope::box(Vec3(3.5, -1.6, 0.0), Vec3(3.8, -1.3, 3.0)),
      geometry::Polytope::box(Vec3(-5.0, -5.0, -0.2), Vec3(10.0, 5.0, 0.0)),  // floor
  };
  sim::DepthSensor camera(cam);
  SensorObstaclesOptions o;
  o.max_obstacles = 8;  // the floor and the wall give more chunks: overflow is exercised
  SensorObstacles so(o);
  std::size_t news = 0, mallocs = 0, allocations = 0;
  bool overflowed = false;
  for (int f = 0; f < 20; ++f) {
    const Vec3 p(0.1 * f, 0.05 * f, 1.2);
    camera.set_yaw(0.02 * f);
    const testing::MallocScope m;
    const testing::AllocationScope a;
    const std::span<const Vec3> frame = camera.frame(p, world);
    ASSERT_LE(frame.size(), static_cast<std::size_t>(o.max_points));
    const SensorFrameReport& r = so.update(frame, p);
    allocations += a.allocations();
    mallocs += m.mallocs();
    news += static_cast<std::size_t>(r.obstacles_new);
    overflowed = overflowed || r.overflow;
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(mallocs, 0u);
  EXPECT_GT(news, 8u) << "obstacles must change over the sequence";
  EXPECT_TRUE(overflowed);
  // the counter itself works (else the test could not fail)
  const testing::MallocScope m;
  geometry::Polytope box = geometry::Polytope::box(Vec3::Zero(), Vec3::Ones());
  EXPECT_GT(m.mallocs(), 0u);
  (void)box;
}

}  // namespace
}  // namespace safeteleop::region
