#include "safeteleop/region/sensor_obstacles.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <climits>
#include <cmath>
#include <numbers>
#include <vector>

#include "safeteleop/core/error.hpp"

namespace safeteleop::region {
namespace {

constexpr int kIndexBits = 21;                                // per axis, in the packed key
constexpr std::int64_t kIndexBias = 1LL << (kIndexBits - 1);  // index i is stored as i + bias
constexpr std::uint64_t kIndexMask = (1ULL << kIndexBits) - 1;
constexpr int kYawSteps = 90;  // yaw quantised to (pi / 2) / kYawSteps = 1 degree, in [0, pi / 2)
constexpr int kFaces = SensorObstacles::kFaces;

std::uint64_t pack(std::int64_t ix, std::int64_t iy, std::int64_t iz) noexcept {
  return (static_cast<std::uint64_t>(ix + kIndexBias) << (2 * kIndexBits)) |
         (static_cast<std::uint64_t>(iy + kIndexBias) << kIndexBits) |
         static_cast<std::uint64_t>(iz + kIndexBias);
}

std::uint64_t mix(std::uint64_t x) noexcept {  // splitmix64 finaliser
  x ^= x >> 30;
  x *= 0xbf58476d1ce4e5b9ULL;
  x ^= x >> 27;
  x *= 0x94d049bb133111ebULL;
  x ^= x >> 31;
  return x;
}

// Slot of a key in the hash table: the 4 x 4 x 4 block of the voxel is hashed, its 64 voxels take 64
// consecutive slots, so the lookups of nearby voxels (consecutive points of a scan) share cache lines.
std::uint64_t home_slot(std::uint64_t key, std::uint64_t mask) noexcept {
  constexpr std::uint64_t kLow = (3ULL << (2 * kIndexBits)) | (3ULL << kIndexBits) | 3ULL;
  const std::uint64_t local =
      (key & 3ULL) | ((key >> kIndexBits) & 3ULL) << 2 | ((key >> (2 * kIndexBits)) & 3ULL) << 4;
  return ((mix(key & ~kLow) << 6) | local) & mask;
}

std::int64_t floor_div(std::int64_t a, std::int64_t b) noexcept {
  const std::int64_t q = a / b;
  return (a % b != 0 && ((a < 0) != (b < 0))) ? q - 1 : q;
}

struct Voxel {
  std::uint64_t key = 0;
  std::uint64_t chunk = 0;  // packed chunk indices (0 without chunking)
  std::int32_t ix = 0, iy = 0, iz = 0;
  std::uint32_t history = 0;  // bit k: seen k frames ago (bit 0: this frame, after the sweep)
  std::int32_t slot = -1;     // its slot in the hash table
  std::uint16_t points = 0;   // points binned this frame
  std::uint8_t unseen = 0;    // frames in a row without being seen (saturating)
  std::uint8_t confirmed = 0;
};

struct Cluster {
  int begin = 0, end = 0;  // members: queue_[begin, end)
  double nearest2 = 0.0;   // squared distance from the vehicle to the nearest voxel centre [m^2]
};

// The geometry of one output obstacle before it is written: yaw step and the 10 offsets decide it.
struct Prism {
  int yaw_step = 0;
  double b[kFaces] = {};
  // local corner-cut lengths and box, to write the vertices
  double U0 = 0, U1 = 0, W0 = 0, W1 = 0, Z0 = 0, Z1 = 0;
  double c_pp = 0, c_pm = 0, c_mp = 0, c_mm = 0;
  [[nodiscard]] bool same_geometry(const Prism& o) const noexcept {
    if (yaw_step != o.yaw_step) return false;
    for (int i = 0; i < kFaces; ++i) {
      if (b[i] != o.b[i]) return false;
    }
    return true;
  }
};

struct Slot {
  geometry::Polytope shape;
  Prism prism;
  int id = -1;
  bool used = false;     // output in the last frame
  bool claimed = false;  // output in this frame (scratch)
};

// Unit normals of the 10 faces in W for yaw step k: +u, -u, +w, -w, pp, pm, mp, mm, +z, -z.
void face_normals(int yaw_step, Vec3 (&n)[kFaces]) noexcept {
  const double theta = yaw_step * (std::numbers::pi / 2.0) / kYawSteps;
  const double c = std::cos(theta);
  const double s = std::sin(theta);
  const Vec3 eu(c, s, 0.0);
  const Vec3 ew(-s, c, 0.0);
  const double r = std::numbers::sqrt2 / 2.0;
  n[0] = eu;
  n[1] = -eu;
  n[2] = ew;
  n[3] = -ew;
  n[4] = (eu + ew) * r;
  n[5] = (eu - ew) * r;
  n[6] = (ew - eu) * r;
  n[7] = -(eu + ew) * r;
  n[8] = Vec3::UnitZ();
  n[9] = -Vec3::UnitZ();
}

// Writes the prism into A (10 x 3), b (10), V (3 x 16): consistent by construction (see the header).
void write_prism(const Prism& p, geometry::HalfspaceMatrix& A, VecX& b, geometry::VertexMatrix& V) noexcept {
  Vec3 n[kFaces];
  face_normals(p.yaw_step, n);
  for (int i = 0; i < kFaces; ++i) {
    A.row(i) = n[i].transpose();
    b(i) = p.b[i];
  }
  // octagon in (u, w), counter-clockwise
  const double uw[8][2] = {{p.U1, p.W0 + p.c_pm}, {p.U1, p.W1 - p.c_pp}, {p.U1 - p.c_pp, p.W1},
                           {p.U0 + p.c_mp, p.W1}, {p.U0, p.W1 - p.c_mp}, {p.U0, p.W0 + p.c_mm},
                           {p.U0 + p.c_mm, p.W0}, {p.U1 - p.c_pm, p.W0}};
  const Vec3& eu = n[0];
  const Vec3& ew = n[2];
  for (int k = 0; k < 8; ++k) {
    const Vec3 xy = uw[k][0] * eu + uw[k][1] * ew;
    V.col(k) = Vec3(xy.x(), xy.y(), p.Z0);
    V.col(k + 8) = Vec3(xy.x(), xy.y(), p.Z1);
  }
}

}  // namespace

void SensorObstaclesOptions::validate() const {
  require(max_points >= 1, "sensor.max_points", "must be >= 1", max_points);
  require(max_obstacles >= 1 && max_obstacles <= 4096, "sensor.max_obstacles", "must be in [1, 4096]",
          max_obstacles);
  require(max_voxels >= 1 && max_voxels <= (1 << 22), "sensor.max_voxels", "must be in [1, 4194304]",
          max_voxels);
  require(std::isfinite(voxel_size) && voxel_size > 0.0, "sensor.voxel_size", "must be finite and > 0 [m]",
          voxel_size);
  require(std::isfinite(ego_radius) && ego_radius >= 0.0, "sensor.ego_radius", "must be finite and >= 0 [m]",
          ego_radius);
  require(std::isfinite(max_range) && max_range > ego_radius, "sensor.max_range",
          "must be finite and > sensor.ego_radius [m]", max_range);
  require(max_range / voxel_size <= static_cast<double>(1 << 19), "sensor.max_range",
          "must be <= 2^19 sensor.voxel_size (packed voxel indices)", max_range);
  require(min_points_per_voxel >= 1 && min_points_per_voxel <= 65535, "sensor.min_points_per_voxel",
          "must be in [1, 65535]", min_points_per_voxel);
  require(confirm_window >= 1 && confirm_window <= 32, "sensor.confirm_window", "must be in [1, 32] frames",
          confirm_window);
  require(confirm_frames >= 1 && confirm_frames <= confirm_window, "sensor.confirm_frames",
          "must be in [1, sensor.confirm_window] frames", confirm_frames);
  require(keep_frames >= 0 && keep_frames <= 200, "sensor.keep_frames", "must be in [0, 200] frames",
          keep_frames);
  require(link_voxels >= 1 && link_voxels <= 3, "sensor.link_voxels", "must be in [1, 3] voxels",
          link_voxels);
  require(std::isfinite(chunk_size) && (chunk_size == 0.0 || chunk_size >= voxel_size), "sensor.chunk_size",
          "must be 0 (no chunking) or >= sensor.voxel_size [m]", chunk_size);
  require(min_cluster_voxels >= 1, "sensor.min_cluster_voxels", "must be >= 1", min_cluster_voxels);
}

struct SensorObstacles::Impl {
  SensorObstaclesOptions opt;
  double inv_voxel = 0.0;
  std::int64_t chunk_voxels = 0;  // 0: no chunking
  std::uint32_t window_mask = 0;
  std::vector<Voxel> voxels;  // tracked voxels, [0, voxel_count)
  int voxel_count = 0;
  struct Entry {
    std::uint64_t key = 0;
    std::int32_t voxel = -1;  // -1: empty
  };
  std::vector<Entry> table;  // open addressing (linear probing); the key is kept here: one line per probe
  std::uint64_t table_mask = 0;
  std::vector<std::int32_t> queue;  // members of each cluster, contiguous
  std::vector<std::int32_t> aux;    // per sorted position: cluster size, then cluster of a root
  // clustering (step 3), per sorted position of the confirmed voxels
  std::vector<std::uint64_t> keys_sorted, keys_tmp, chunk_sorted;
  std::vector<std::int32_t> idx_sorted, idx_tmp, parent;
  std::vector<int> bucket;             // radix sort counts
  std::vector<std::uint64_t> row_key;  // rows of constant (x, y)
  std::vector<int> row_begin;
  std::vector<std::array<std::int64_t, 2>> row_offsets;  // forward rows (dx, dy)
  std::vector<int> row_pointer;
  std::vector<Cluster> clusters;
  std::vector<int> order;       // clusters selected (indices)
  std::vector<Prism> prisms;    // this frame's geometry, per selected cluster
  std::vector<int> prism_slot;  // slot of each prism
  std::vector<Slot> slots;
  std::vector<const geometry::Polytope*> out_shapes;
  std::vector<int> out_ids;
  int out_count = 0;
  int next_id = 0;
  geometry::HalfspaceMatrix A_scratch;
  VecX b_scratch;
  geometry::VertexMatrix V_scratch;
  SensorFrameReport rep;

  explicit Impl(const SensorObstaclesOptions& o) : opt(o) {
    opt.validate();
    inv_voxel = 1.0 / opt.voxel_size;
    chunk_voxels =
        opt.chunk_size > 0.0 ? std::max<std::int64_t>(1, std::llround(opt.chunk_size / opt.voxel_size)) : 0;
    window_mask = opt.confirm_window >= 32 ? 0xffffffffU : ((1U << opt.confirm_window) - 1U);
    voxels.resize(static_cast<std::size_t>(opt.max_voxels));
    std::size_t table_size = 64;
    while (table_size < 2 * static_cast<std::size_t>(opt.max_voxels)) table_size *= 2;
    table.assign(table_size, Entry{});
    table_mask = table_size - 1;
    queue.resize(static_cast<std::size_t>(opt.max_voxels));
    aux.resize(static_cast<std::size_t>(opt.max_voxels));
    for (auto* v : {&keys_sorted, &keys_tmp, &chunk_sorted, &row_key})
      v->resize(static_cast<std::size_t>(opt.max_voxels));
    for (auto* v : {&idx_sorted, &idx_tmp, &parent}) v->resize(static_cast<std::size_t>(opt.max_voxels));
    row_begin.resize(static_cast<std::size_t>(opt.max_voxels) + 1);
    bucket.resize(std::size_t{1} << 11);
    const int L = opt.link_voxels;
    for (int dy = 1; dy <= L; ++dy) row_offsets.push_back({0, dy});
    for (int dx = 1; dx <= L; ++dx) {
      for (int dy = -L; dy <= L; ++dy) row_offsets.push_back({dx, dy});
    }
    row_pointer.resize(row_offsets.size());
    clusters.resize(static_cast<std::size_t>(opt.max_voxels));
    order.resize(static_cast<std::size_t>(opt.max_voxels));
    prisms.resize(static_cast<std::size_t>(opt.max_obstacles));
    prism_slot.resize(static_cast<std::size_t>(opt.max_obstacles));
    out_shapes.resize(static_cast<std::size_t>(opt.max_obstacles), nullptr);
    out_ids.resize(static_cast<std::size_t>(opt.max_obstacles), -1);
    A_scratch.resize(kFaces, 3);
    b_scratch.resize(kFaces);
    V_scratch.resize(3, kVertices);
    // every slot starts as a valid prism (a voxel at the origin) so its storage has the final sizes
    Voxel seed;
    seed.ix = seed.iy = seed.iz = 0;
    voxels[0] = seed;
    queue[0] = 0;
    const Prism p = build_prism(Cluster{0, 1, 0.0});
    write_prism(p, A_scratch, b_scratch, V_scratch);
    slots.reserve(static_cast<std::size_t>(opt.max_obstacles));
    for (int i = 0; i < opt.max_obstacles; ++i) {
      slots.push_back(Slot{geometry::Polytope::from_consistent(A_scratch, b_scratch, V_scratch, false), p, -1,
                           false, false});
    }
    voxels[0] = Voxel{};
  }

  // Index of the voxel of `key`, inserted if new; -1 when the table is full.
  std::int32_t find_or_insert(std::uint64_t key, std::int64_t ix, std::int64_t iy, std::int64_t iz) noexcept {
    std::uint64_t h = home_slot(key, table_mask);
    for (;; h = (h + 1) & table_mask) {
      const Entry& e = table[h];
      if (e.voxel < 0) break;
      if (e.key == key) return e.voxel;
    }
    if (voxel_count >= opt.max_voxels) return -1;
    const std::int32_t v = voxel_count++;
    Voxel& vx = voxels[static_cast<std::size_t>(v)];
    vx = Voxel{};
    vx.key = key;
    vx.ix = static_cast<std::int32_t>(ix);
    vx.iy = static_cast<std::int32_t>(iy);
    vx.iz = static_cast<std::int32_t>(iz);
    if (chunk_voxels > 0)
      vx.chunk = pack(floor_div(ix, chunk_voxels), floor_div(iy, chunk_voxels), floor_div(iz, chunk_voxels));
    vx.slot = static_cast<std::int32_t>(h);
    table[h] = Entry{key, v};
    return v;
  }
  void insert_existing(std::int32_t v) noexcept {  // the key is known absent
    const std::uint64_t key = voxels[static_cast<std::size_t>(v)].key;
    std::uint64_t h = home_slot(key, table_mask);
    while (table[h].voxel >= 0) h = (h + 1) & table_mask;
    table[h] = Entry{key, v};
    voxels[static_cast<std::size_t>(v)].slot = static_cast<std::int32_t>(h);
  }

  void bin_points(std::span<const Vec3> points, const Vec3& p_vehicle) noexcept {
    const double ego2 = opt.ego_radius * opt.ego_radius;
    const double range2 = opt.max_range * opt.max_range;
    const std::size_t n = std::min<std::size_t>(points.size(), static_cast<std::size_t>(opt.max_points));
    rep.points_dropped += static_cast<int>(points.size() - n);
    std::uint64_t last_key = ~0ULL;
    std::int32_t last_voxel = -1;
    for (std::size_t i = 0; i < n; ++i) {
      const Vec3& p = points[i];
      if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z())) {
        ++rep.points_invalid;
        continue;
      }
      const double d2 = (p - p_vehicle).squaredNorm();
      if (d2 < ego2) {
        ++rep.points_ego;
        continue;
      }
      if (d2 > range2) {
        ++rep.points_out_of_range;
        continue;
      }
      // floor of the scaled coordinates (by truncation: std::floor is a libm call without SSE4.1)
      const double sx = p.x() * inv_voxel;
      const double sy = p.y() * inv_voxel;
      const double sz = p.z() * inv_voxel;
      constexpr double kLimit = static_cast<double>(kIndexBias) - 1.0;
      if (!(std::abs(sx) < kLimit && std::abs(sy) < kLimit && std::abs(sz) < kLimit)) {
        ++rep.points_out_of_range;
        continue;
      }
      auto ix = static_cast<std::int64_t>(sx);
      auto iy = static_cast<std::int64_t>(sy);
      auto iz = static_cast<std::int64_t>(sz);
      ix -= static_cast<double>(ix) > sx ? 1 : 0;
      iy -= static_cast<double>(iy) > sy ? 1 : 0;
      iz -= static_cast<double>(iz) > sz ? 1 : 0;
      const std::uint64_t key = pack(ix, iy, iz);
      std::int32_t v = last_voxel;
      if (key != last_key) {
        v = find_or_insert(key, ix, iy, iz);
        if (v < 0) {
          ++rep.voxels_dropped;  // counted per point that found no room (a voxel may count several)
          ++rep.points_dropped;
          continue;
        }
        last_key = key;
        last_voxel = v;
      }
      Voxel& vx = voxels[static_cast<std::size_t>(v)];
      if (vx.points < 65535) ++vx.points;
      ++rep.points_used;
    }
  }

  // Step 2: history, confirmation, retirement of voxels neither recent nor confirmed; rebuilds the table.
  void sweep() noexcept {
    int w = 0;
    for (int r = 0; r < voxel_count; ++r) {
      Voxel vx = voxels[static_cast<std::size_t>(r)];
      table[static_cast<std::size_t>(vx.slot)].voxel = -1;
      const bool seen = vx.points >= opt.min_points_per_voxel;
      vx.history = (vx.history << 1) | (seen ? 1U : 0U);
      vx.points = 0;
      if (seen) {
        vx.unseen = 0;
        ++rep.voxels_occupied;
      } else if (vx.unseen < 255) {
        ++vx.unseen;
      }
      const int recent = std::popcount(vx.history & window_mask);
      // confirmed at a sighting that completes confirm_frames of the window; held while unseen <= keep_frames
      vx.confirmed =
          ((seen && recent >= opt.confirm_frames) || (vx.confirmed != 0 && vx.unseen <= opt.keep_frames)) ? 1
                                                                                                          : 0;
      if (vx.confirmed == 0 && (vx.history & window_mask) == 0) continue;  // retired
      rep.voxels_confirmed += vx.confirmed;
      voxels[static_cast<std::size_t>(w++)] = vx;
    }
    voxel_count = w;
    for (int v = 0; v < voxel_count; ++v) insert_existing(v);
    rep.voxels_tracked = voxel_count;
  }

  [[nodiscard]] std::int32_t root(std::int32_t k) noexcept {  // union-find with path halving
    while (parent[static_cast<std::size_t>(k)] != k) {
      std::int32_t& p = parent[static_cast<std::size_t>(k)];
      p = parent[static_cast<std::size_t>(p)];
      k = p;
    }
    return k;
  }
  void unite(std::int32_t a, std::int32_t b) noexcept {
    if (chunk_sorted[static_cast<std::size_t>(a)] != chunk_sorted[static_cast<std::size_t>(b)]) return;
    const std::int32_t ra = root(a);
    const std::int32_t rb = root(b);
    if (ra != rb) parent[static_cast<std::size_t>(std::max(ra, rb))] = std::min(ra, rb);
  }
  // Links the voxels of rows [a0, a1) and [b0, b1) (each sorted by z) whose z differ by <= link_voxels.
  void link_rows(int a0, int a1, int b0, int b1) noexcept {
    const std::int64_t L = opt.link_voxels;
    int j0 = b0;
    for (int i = a0; i < a1; ++i) {
      const auto z = static_cast<std::int64_t>(keys_sorted[static_cast<std::size_t>(i)] & kIndexMask);
      while (j0 < b1 &&
             static_cast<std::int64_t>(keys_sorted[static_cast<std::size_t>(j0)] & kIndexMask) < z - L)
        ++j0;
      for (int j = j0; j < b1 && static_cast<std::int64_t>(keys_sorted[static_cast<std::size_t>(j)] &
                                                           kIndexMask) <= z + L;
           ++j) {
        unite(i, j);
      }
    }
  }

  // Step 3: the confirmed voxels sorted by key (LSD radix sort: x, then y, then z), so that a row of
  // constant (x, y) is contiguous and sorted by z; every row is merged with its own later voxels and with
  // the forward rows (x, y + dy) and (x + dx, y + dy), found by pointers that only move forward: O(n)
  // without a hash lookup. Union-find over the sorted positions; then the members of each cluster are
  // written contiguously into queue, clusters ordered by their smallest key. Returns the clusters kept.
  int cluster(const Vec3& p_vehicle) noexcept {
    int m = 0;
    for (int v = 0; v < voxel_count; ++v) {
      const Voxel& a = voxels[static_cast<std::size_t>(v)];
      if (a.confirmed == 0) continue;
      keys_sorted[static_cast<std::size_t>(m)] = a.key;
      idx_sorted[static_cast<std::size_t>(m)] = v;
      ++m;
    }
    radix_sort(m);
    for (int k = 0; k < m; ++k) {
      parent[static_cast<std::size_t>(k)] = k;
      chunk_sorted[static_cast<std::size_t>(k)] =
          voxels[static_cast<std::size_t>(idx_sorted[static_cast<std::size_t>(k)])].chunk;
    }
    // rows
    int rows = 0;
    for (int k = 0; k < m; ++k) {
      const std::uint64_t row = keys_sorted[static_cast<std::size_t>(k)] >> kIndexBits;
      if (rows == 0 || row_key[static_cast<std::size_t>(rows - 1)] != row) {
        row_key[static_cast<std::size_t>(rows)] = row;
        row_begin[static_cast<std::size_t>(rows)] = k;
        ++rows;
      }
    }
    row_begin[static_cast<std::size_t>(rows)] = m;
    std::fill(row_pointer.begin(), row_pointer.end(), 0);
    for (int r = 0; r < rows; ++r) {
      const int a0 = row_begin[static_cast<std::size_t>(r)];
      const int a1 = row_begin[static_cast<std::size_t>(r) + 1];
      link_rows(a0, a1, a0, a1);  // within the row (a voxel with itself and with the lower z: harmless)
      const std::uint64_t row = row_key[static_cast<std::size_t>(r)];
      const auto ux = static_cast<std::int64_t>(row >> kIndexBits);
      const auto uy = static_cast<std::int64_t>(row & kIndexMask);
      for (std::size_t o = 0; o < row_offsets.size(); ++o) {
        const std::int64_t tx = ux + row_offsets[o][0];
        const std::int64_t ty = uy + row_offsets[o][1];
        if (tx < 0 || ty < 0 || tx > static_cast<std::int64_t>(kIndexMask) ||
            ty > static_cast<std::int64_t>(kIndexMask))
          continue;
        const std::uint64_t target =
            (static_cast<std::uint64_t>(tx) << kIndexBits) | static_cast<std::uint64_t>(ty);
        int& q = row_pointer[o];
        while (q < rows && row_key[static_cast<std::size_t>(q)] < target) ++q;
        if (q < rows && row_key[static_cast<std::size_t>(q)] == target)
          link_rows(a0, a1, row_begin[static_cast<std::size_t>(q)],
                    row_begin[static_cast<std::size_t>(q) + 1]);
      }
    }
    // sizes per root, then clusters (>= min_cluster_voxels) and their ranges in queue
    for (int k = 0; k < m; ++k) aux[static_cast<std::size_t>(k)] = 0;
    for (int k = 0; k < m; ++k) ++aux[static_cast<std::size_t>(root(k))];
    int count = 0;
    int running = 0;
    for (int k = 0; k < m; ++k) {
      if (parent[static_cast<std::size_t>(k)] != k) continue;  // roots only: a cluster's smallest key
      const std::int32_t size = aux[static_cast<std::size_t>(k)];
      if (size < opt.min_cluster_voxels) {
        aux[static_cast<std::size_t>(k)] = -1;
        continue;
      }
      clusters[static_cast<std::size_t>(count)] = Cluster{running, running, INFINITY};
      running += size;
      aux[static_cast<std::size_t>(k)] = count++;
    }
    for (int k = 0; k < m; ++k) {
      const std::int32_t c = aux[static_cast<std::size_t>(root(k))];
      if (c < 0) continue;
      Cluster& cl = clusters[static_cast<std::size_t>(c)];
      const std::uint64_t key = keys_sorted[static_cast<std::size_t>(k)];
      queue[static_cast<std::size_t>(cl.end++)] = idx_sorted[static_cast<std::size_t>(k)];
      const Vec3 index(
          static_cast<double>(static_cast<std::int64_t>(key >> (2 * kIndexBits)) - kIndexBias),
          static_cast<double>(static_cast<std::int64_t>((key >> kIndexBits) & kIndexMask) - kIndexBias),
          static_cast<double>(static_cast<std::int64_t>(key & kIndexMask) - kIndexBias));
      const Vec3 centre = (index + Vec3::Constant(0.5)) * opt.voxel_size;
      cl.nearest2 = std::min(cl.nearest2, (centre - p_vehicle).squaredNorm());
    }
    return count;
  }

  // LSD radix sort of keys_sorted / idx_sorted [0, m) by key, 11-bit digits; passes whose digit is the same
  // for all keys are skipped (the high bits of a scene are mostly equal).
  void radix_sort(int m) noexcept {
    constexpr int kDigitBits = 11;
    constexpr std::size_t kBuckets = std::size_t{1} << kDigitBits;
    std::uint64_t* keys = keys_sorted.data();
    std::int32_t* idx = idx_sorted.data();
    std::uint64_t* keys_out = keys_tmp.data();
    std::int32_t* idx_out = idx_tmp.data();
    for (int shift = 0; shift < 3 * kIndexBits; shift += kDigitBits) {
      std::fill(bucket.begin(), bucket.end(), 0);
      for (int k = 0; k < m; ++k) ++bucket[(keys[k] >> shift) & (kBuckets - 1)];
      if (m == 0 || bucket[(keys[0] >> shift) & (kBuckets - 1)] == m) continue;  // one digit value: skip
      int sum = 0;
      for (std::size_t b = 0; b < kBuckets; ++b) {
        const int c = bucket[b];
        bucket[b] = sum;
        sum += c;
      }
      for (int k = 0; k < m; ++k) {
        const int pos = bucket[(keys[k] >> shift) & (kBuckets - 1)]++;
        keys_out[pos] = keys[k];
        idx_out[pos] = idx[k];
      }
      std::swap(keys, keys_out);
      std::swap(idx, idx_out);
    }
    if (keys != keys_sorted.data()) {  // an odd number of passes: the result is in the scratch
      std::copy(keys, keys + m, keys_sorted.data());
      std::copy(idx, idx + m, idx_sorted.data());
    }
  }

  // Step 4: the prism of one cluster.
  [[nodiscard]] Prism build_prism(const Cluster& cl) const noexcept {
    // yaw from the xy second moments of the voxel indices, relative to the cluster's smallest index (exact
    // integer sums: the same set gives the same bits, whatever the order its voxels were met)
    std::int64_t ix0 = INT64_MAX, iy0 = INT64_MAX;
    for (int q = cl.begin; q < cl.end; ++q) {
      const Voxel& a = voxels[static_cast<std::size_t>(queue[static_cast<std::size_t>(q)])];
      ix0 = std::min<std::int64_t>(ix0, a.ix);
      iy0 = std::min<std::int64_t>(iy0, a.iy);
    }
    std::int64_t sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
    for (int q = cl.begin; q < cl.end; ++q) {
      const Voxel& a = voxels[static_cast<std::size_t>(queue[static_cast<std::size_t>(q)])];
      const std::int64_t dx = a.ix - ix0;
      const std::int64_t dy = a.iy - iy0;
      sx += dx;
      sy += dy;
      sxx += dx * dx;
      syy += dy * dy;
      sxy += dx * dy;
    }
    const auto n = static_cast<double>(cl.end - cl.begin);
    const double cxx = n * static_cast<double>(sxx) - static_cast<double>(sx) * static_cast<double>(sx);
    const double cyy = n * static_cast<double>(syy) - static_cast<double>(sy) * static_cast<double>(sy);
    const double cxy = n * static_cast<double>(sxy) - static_cast<double>(sx) * static_cast<double>(sy);
    double theta = 0.5 * std::atan2(2.0 * cxy, cxx - cyy);  // major axis, in (-pi/2, pi/2]
    const double quarter = std::numbers::pi / 2.0;
    theta = std::fmod(theta + 2.0 * quarter, quarter);  // the prism has 90° symmetry: [0, pi/2)
    Prism p;
    p.yaw_step = static_cast<int>(std::lround(theta / quarter * kYawSteps)) % kYawSteps;
    Vec3 n_face[kFaces];
    face_normals(p.yaw_step, n_face);
    const Vec3& eu = n_face[0];
    const Vec3& ew = n_face[2];
    // support of the voxel cubes: centre projections plus the half-edge times the normal's 1-norm
    double umax = -INFINITY, umin = INFINITY, wmax = -INFINITY, wmin = INFINITY;
    double spp = -INFINITY, smm = INFINITY, spm = -INFINITY, smp = INFINITY;  // max/min of u + w, u - w
    std::int64_t izmin = INT64_MAX, izmax = INT64_MIN;
    for (int q = cl.begin; q < cl.end; ++q) {
      const Voxel& a = voxels[static_cast<std::size_t>(queue[static_cast<std::size_t>(q)])];
      const double cx = (a.ix + 0.5) * opt.voxel_size;
      const double cy = (a.iy + 0.5) * opt.voxel_size;
      const double u = eu.x() * cx + eu.y() * cy;
      const double w = ew.x() * cx + ew.y() * cy;
      umax = std::max(umax, u);
      umin = std::min(umin, u);
      wmax = std::max(wmax, w);
      wmin = std::min(wmin, w);
      spp = std::max(spp, u + w);
      smm = std::min(smm, u + w);
      spm = std::max(spm, u - w);
      smp = std::min(smp, u - w);
      izmin = std::min<std::int64_t>(izmin, a.iz);
      izmax = std::max<std::int64_t>(izmax, a.iz);
    }
    const double h = 0.5 * opt.voxel_size;
    const double grow = opt.voxel_size / 16.0;
    // a relative guard against rounding in the projections (|coordinates| <= ~1e5 m: ~1e-11 m)
    const double eps =
        1e-12 * (1.0 + std::max({std::abs(umax), std::abs(umin), std::abs(wmax), std::abs(wmin)}));
    const double r_axis = h * (std::abs(eu.x()) + std::abs(eu.y())) + eps;  // e_u and e_w alike
    const double r_pp = h * (std::abs(n_face[4].x()) + std::abs(n_face[4].y())) * std::numbers::sqrt2 + eps;
    const double r_pm = h * (std::abs(n_face[5].x()) + std::abs(n_face[5].y())) * std::numbers::sqrt2 + eps;
    p.U1 = umax + r_axis + grow;
    p.U0 = umin - r_axis - grow;
    p.W1 = wmax + r_axis + grow;
    p.W0 = wmin - r_axis - grow;
    const double cut_max = 0.5 * std::min(p.U1 - p.U0, p.W1 - p.W0) - grow;  // >= voxel_size / 2 - grow
    // cut of a corner: as deep as containment allows (the cubes' support along the diagonal, scaled by
    // sqrt2 as u + w is), at most cut_max; >= 2 grow since the box was grown by `grow`
    p.c_pp = std::min(p.U1 + p.W1 - (spp + r_pp), cut_max);
    p.c_mm = std::min(-p.U0 - p.W0 - (-smm + r_pp), cut_max);
    p.c_pm = std::min(p.U1 - p.W0 - (spm + r_pm), cut_max);
    p.c_mp = std::min(-p.U0 + p.W1 - (-smp + r_pm), cut_max);
    const double r = std::numbers::sqrt2 / 2.0;
    p.Z0 = static_cast<double>(izmin) * opt.voxel_size;
    p.Z1 = static_cast<double>(izmax + 1) * opt.voxel_size;
    p.b[0] = p.U1;
    p.b[1] = -p.U0;
    p.b[2] = p.W1;
    p.b[3] = -p.W0;
    p.b[4] = (p.U1 + p.W1 - p.c_pp) * r;
    p.b[5] = (p.U1 - p.W0 - p.c_pm) * r;
    p.b[6] = (-p.U0 + p.W1 - p.c_mp) * r;
    p.b[7] = (-p.U0 - p.W0 - p.c_mm) * r;
    p.b[8] = p.Z1;
    p.b[9] = -p.Z0;
    return p;
  }

  // Step 5: identity and storage.
  void output(int cluster_count) noexcept {
    int selected = cluster_count;
    for (int c = 0; c < cluster_count; ++c) order[static_cast<std::size_t>(c)] = c;
    if (cluster_count > opt.max_obstacles) {
      selected = opt.max_obstacles;
      const auto nearer = [this](int a, int b) {
        const Cluster& ca = clusters[static_cast<std::size_t>(a)];
        const Cluster& cb = clusters[static_cast<std::size_t>(b)];
        return ca.nearest2 < cb.nearest2 || (ca.nearest2 == cb.nearest2 && a < b);
      };
      std::nth_element(order.begin(), order.begin() + selected, order.begin() + cluster_count, nearer);
      rep.obstacles_dropped = cluster_count - selected;
      rep.overflow = true;
    }
    for (Slot& s : slots) s.claimed = false;
    for (int k = 0; k < selected; ++k) {
      prisms[static_cast<std::size_t>(k)] =
          build_prism(clusters[static_cast<std::size_t>(order[static_cast<std::size_t>(k)])]);
      prism_slot[static_cast<std::size_t>(k)] = -1;
      for (std::size_t s = 0; s < slots.size(); ++s) {  // an unchanged obstacle keeps its storage and id
        Slot& slot = slots[s];
        if (slot.used && !slot.claimed && slot.prism.same_geometry(prisms[static_cast<std::size_t>(k)])) {
          slot.claimed = true;
          prism_slot[static_cast<std::size_t>(k)] = static_cast<int>(s);
          break;
        }
      }
    }
    std::size_t free_slot = 0;
    for (int k = 0; k < selected; ++k) {
      if (prism_slot[static_cast<std::size_t>(k)] >= 0) continue;
      // a slot neither kept nor taken this frame: at most max_obstacles are output, so one exists
      while (slots[free_slot].claimed) ++free_slot;
      Slot& slot = slots[free_slot];
      slot.claimed = true;
      slot.prism = prisms[static_cast<std::size_t>(k)];
      write_prism(slot.prism, A_scratch, b_scratch, V_scratch);
      (void)slot.shape.assign_consistent(A_scratch, b_scratch, V_scratch, false);  // sizes are fixed
      slot.id = next_id;
      next_id = next_id == INT_MAX ? 0 : next_id + 1;
      ++rep.obstacles_new;
    }
    out_count = 0;
    for (Slot& slot : slots) {
      slot.used = slot.claimed;
      if (!slot.used) continue;
      out_shapes[static_cast<std::size_t>(out_count)] = &slot.shape;
      out_ids[static_cast<std::size_t>(out_count)] = slot.id;
      ++out_count;
    }
    rep.obstacles = out_count;
  }

  void update(std::span<const Vec3> points, const Vec3& p_vehicle) noexcept {
    rep = SensorFrameReport{};
    rep.points_in = static_cast<int>(std::min<std::size_t>(points.size(), INT_MAX));
    rep.vehicle_invalid = !p_vehicle.allFinite();
    if (!rep.vehicle_invalid) {
      bin_points(points, p_vehicle);
    } else {
      rep.points_dropped = rep.points_in;
    }
    sweep();
    const int count = cluster(rep.vehicle_invalid ? Vec3::Zero() : p_vehicle);
    rep.clusters = count;
    output(count);
    rep.overflow =
        rep.overflow || rep.voxels_dropped > 0 || points.size() > static_cast<std::size_t>(opt.max_points);
  }

  void reset() noexcept {
    for (int v = 0; v < voxel_count; ++v)
      table[static_cast<std::size_t>(voxels[static_cast<std::size_t>(v)].slot)].voxel = -1;
    voxel_count = 0;
    for (Slot& s : slots) s.used = s.claimed = false;
    out_count = 0;
    rep = SensorFrameReport{};
  }
};

SensorObstacles::SensorObstacles(const SensorObstaclesOptions& options)
    : impl_(std::make_unique<Impl>(options)) {}
SensorObstacles::~SensorObstacles() = default;
SensorObstacles::SensorObstacles(SensorObstacles&&) noexcept = default;
SensorObstacles& SensorObstacles::operator=(SensorObstacles&&) noexcept = default;

const SensorFrameReport& SensorObstacles::update(std::span<const Vec3> points_W,
                                                 const Vec3& p_vehicle_W) noexcept {
  impl_->update(points_W, p_vehicle_W);
  return impl_->rep;
}
std::span<const geometry::Polytope* const> SensorObstacles::obstacles() const noexcept {
  return {impl_->out_shapes.data(), static_cast<std::size_t>(impl_->out_count)};
}
std::span<const int> SensorObstacles::ids() const noexcept {
  return {impl_->out_ids.data(), static_cast<std::size_t>(impl_->out_count)};
}
const SensorFrameReport& SensorObstacles::report() const noexcept { return impl_->rep; }
const SensorObstaclesOptions& SensorObstacles::options() const noexcept { return impl_->opt; }
void SensorObstacles::reset() noexcept { impl_->reset(); }

}  // namespace safeteleop::region
