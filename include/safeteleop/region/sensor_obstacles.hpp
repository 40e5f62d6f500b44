#pragma once
// Sensor obstacles, live: one depth-camera / lidar frame (up to max_points points in W) per call turned
// into at most max_obstacles convex obstacles, in bounded time and without heap allocation (the setup-time,
// allocating counterpart is region/point_cloud.hpp). One update():
//   1. points: non-finite ones are counted and skipped; those within ego_radius of the vehicle (its own
//      frame / propellers) and those beyond max_range are excluded; the rest are binned into the voxel
//      grid of edge voxel_size anchored at the origin of W (voxel (i, j, k) = [i s, (i+1) s) x ...), whose
//      indices are packed in 21 bits: points beyond ±2^20 voxel_size of the origin (±105 km at 0.1 m) count
//      as out of range;
//   2. time filter per voxel (a sparse, fixed-capacity table of the voxels seen recently): a voxel is
//      seen in a frame when >= min_points_per_voxel points fall in it; it becomes CONFIRMED at a sighting
//      that makes >= confirm_frames sightings in the last confirm_window frames (this one included: a point
//      seen once never makes an obstacle),
//      and a confirmed voxel stays confirmed until it has gone keep_frames + 1 frames in a row unseen
//      (an obstacle dropping out for <= keep_frames frames does not vanish);
//   3. clusters: confirmed voxels linked when their indices differ by <= link_voxels on every axis
//      (link_voxels = 1: the 26-neighbourhood) and they lie in the same cell of the chunk grid of edge
//      chunk_size (so a long wall or a room corner becomes several local convex pieces, not one convex
//      hull over the free space); clusters of fewer than min_cluster_voxels voxels are dropped. The
//      confirmed voxels are radix-sorted by key and rows of constant (x, y) merged with their forward
//      rows (pointers that only move forward): O(n), no hash lookup; union-find over the sorted voxels;
//   4. obstacles: the max_obstacles clusters nearest the vehicle (nearest voxel centre); the others are
//      dropped and reported (SensorFrameReport::obstacles_dropped, overflow). Each obstacle is a yaw-oriented
//      octagonal prism: the (u, w) axes are the principal axes of the cluster's voxel centres in the xy
//      plane (integer moments: independent of the order the voxels were met), the yaw quantised to 1°;
//      the faces are ±u, ±w, the four diagonals (u ± w)/√2 and ±z (10 faces, 16 vertices, always the
//      same structure). It CONTAINS every voxel cube of its cluster (conservative): the ±u, ±w faces are
//      the cubes' support grown by voxel_size / 16, the diagonal faces cut the corners by as much as
//      containment allows, at least voxel_size / 8 and leaving >= voxel_size / 8 of every side, so no
//      face is redundant and the 16 vertices are exactly the extreme points (geometry::Polytope's
//      invariants hold exactly, no vertex enumeration needed); z is the cubes' exact extent.
//   5. identity: an obstacle whose geometry (yaw step and the 10 offsets, bit for bit) equals one of the
//      previous frame keeps that one's storage (the same Polytope pointer) and id; any other obstacle is
//      written into storage not used by a kept one and gets a NEW id (ids are never reused: a counter,
//      wrapping at INT_MAX after ~2·10^9 new shapes). assist::Assistant's registry keys a shape on
//      (pointer, id): an unchanged obstacle is not re-registered, a changed one is never mistaken for
//      the old shape.
// Real-time contract: the constructor validates (throws InvalidArgument naming "sensor.<field>") and
// allocates every buffer (about 150 B per voxel of max_voxels, hash table and sort buffers included:
// 10 MB for the default, and 1 kB per obstacle); update(), obstacles(), ids() and report() are noexcept and
// never allocate; update() is O(points + V · (2 link_voxels + 1)^3 + O · max_obstacles) for V tracked voxels
// and O obstacles (the selection of the nearest max_obstacles clusters is linear: std::nth_element).
// Capacities exceeded (points beyond max_points, voxels beyond max_voxels, clusters beyond max_obstacles) are
// reported in SensorFrameReport, never UB. A voxel the table had no room for is NOT an obstacle: overflow
// must be treated as "unsafe to trust". Units: SI; frame: world W, z up.

#include <cstdint>
#include <memory>
#include <span>

#include "safeteleop/core/types.hpp"
#include "safeteleop/geometry/polytope.hpp"

namespace safeteleop::region {

/// Options of SensorObstacles (the scenario file's `sensor:` section has the same keys). validate() throws
/// InvalidArgument naming "sensor.<field>" and the value.
struct SensorObstaclesOptions {
  int max_points = 100000;   ///< capacity of one frame [points], >= 1; extra points are ignored, reported
  int max_obstacles = 32;    ///< capacity of the output [obstacles], in [1, 4096]
  int max_voxels = 1 << 16;  ///< voxels tracked at once (seen recently or confirmed), in [1, 2^22]
  double voxel_size = 0.1;   ///< edge of a voxel [m], > 0
  double ego_radius = 0.5;   ///< [m] points closer than this to the vehicle are the vehicle: excluded; >= 0
  double max_range = 20.0;   ///< [m] points farther than this from the vehicle are excluded; > ego_radius,
                             ///< max_range / voxel_size <= 2^19 (the voxel indices are packed in 21 bits)
  int min_points_per_voxel = 1;  ///< points in a voxel for it to count as seen in a frame, in [1, 65535]
  int confirm_window = 3;        ///< frames looked back for confirmation, in [1, 32]
  int confirm_frames = 2;        ///< seen in >= this many of the last confirm_window frames: confirmed; in
                                 ///< [1, confirm_window] (1 = no temporal filter: a single return confirms)
  int keep_frames = 3;           ///< a confirmed voxel survives this many frames in a row without a return;
                                 ///< in [0, 200]
  int link_voxels = 1;           ///< cluster linkage [voxels], Chebyshev distance of indices; in [1, 3]
  double chunk_size = 2.0;       ///< [m] edge of the chunk grid clusters may not cross (0 = no chunking);
                                 ///< 0 or >= voxel_size
  int min_cluster_voxels = 1;    ///< smaller clusters are dropped (not counted as obstacles), >= 1
  void validate() const;
};

/// What one update() did. Counts are of this frame unless said otherwise.
struct SensorFrameReport {
  int points_in = 0;             ///< points given
  int points_used = 0;           ///< binned into a voxel
  int points_invalid = 0;        ///< NaN / Inf coordinates, skipped
  int points_ego = 0;            ///< within ego_radius of the vehicle
  int points_out_of_range = 0;   ///< beyond max_range (or beyond the packable index range)
  int points_dropped = 0;        ///< beyond max_points, or in a new voxel the full table had no room for
  int voxels_tracked = 0;        ///< voxels in the table after the frame
  int voxels_occupied = 0;       ///< voxels seen in this frame
  int voxels_confirmed = 0;      ///< confirmed voxels (step 2 of the header)
  int voxels_dropped = 0;        ///< new voxels the full table had no room for (max_voxels)
  int clusters = 0;              ///< clusters of >= min_cluster_voxels confirmed voxels
  int obstacles = 0;             ///< obstacles output (min(clusters, max_obstacles))
  int obstacles_new = 0;         ///< of those, with a new id (new or changed geometry)
  int obstacles_dropped = 0;     ///< clusters beyond max_obstacles (the farthest), not output
  bool vehicle_invalid = false;  ///< p_vehicle_W not finite: no point was used this frame
  bool overflow = false;         ///< a capacity was exceeded (points, voxels or obstacles)
};

class SensorObstacles {
 public:
  /// Validates `options` (throws InvalidArgument naming "sensor.<field>") and allocates all storage.
  explicit SensorObstacles(const SensorObstaclesOptions& options);
  ~SensorObstacles();
  SensorObstacles(SensorObstacles&&) noexcept;
  SensorObstacles& operator=(SensorObstacles&&) noexcept;
  SensorObstacles(const SensorObstacles&) = delete;
  SensorObstacles& operator=(const SensorObstacles&) = delete;

  /// One sensor frame: `points_W` in W [m] (at most max_points read), `p_vehicle_W` the vehicle position
  /// [m] when the frame was taken. noexcept, allocation-free, bounded as the header says.
  const SensorFrameReport& update(std::span<const Vec3> points_W, const Vec3& p_vehicle_W) noexcept;

  /// The current obstacles: convex polytopes in W (offset 0), owned by this object, valid (and unchanged)
  /// until the next update(). Ordered by storage slot (stable for kept obstacles).
  [[nodiscard]] std::span<const geometry::Polytope* const> obstacles() const noexcept;
  /// One id per obstacle (same order): equal ids mean equal geometry and the same pointer.
  [[nodiscard]] std::span<const int> ids() const noexcept;
  /// The last update()'s report.
  [[nodiscard]] const SensorFrameReport& report() const noexcept;
  [[nodiscard]] const SensorObstaclesOptions& options() const noexcept;

  /// Forgets every voxel and obstacle (ids keep counting: none is ever reused). noexcept, allocation-free.
  void reset() noexcept;

  /// Faces and vertices of every output polytope (the fixed structure of step 4).
  static constexpr int kFaces = 10;
  static constexpr int kVertices = 16;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace safeteleop::region
