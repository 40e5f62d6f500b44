#pragma once
// The `sensor:` keys of region::SensorObstaclesOptions in every file that has them (the bridge's point-cloud
// input; the key names are the option names). Not a stable API (io/detail).

#include "safeteleop/io/detail/yaml_field.hpp"
#include "safeteleop/region/sensor_obstacles.hpp"

namespace safeteleop::io::yaml {

/// Reads the keys present into `o` and validates it (errors name the key and its file position).
inline void parse_sensor_obstacles(const Field& field, region::SensorObstaclesOptions& o) {
  const MapField m(field, {"max_points", "max_obstacles", "max_voxels", "voxel_size", "ego_radius",
                           "max_range", "min_points_per_voxel", "confirm_window", "confirm_frames",
                           "keep_frames", "link_voxels", "chunk_size", "min_cluster_voxels"});
  constexpr int kMaxInt = std::numeric_limits<int>::max();
  if (auto f = m.optional("max_points")) o.max_points = f->as_int(1, kMaxInt);
  if (auto f = m.optional("max_obstacles")) o.max_obstacles = f->as_int(1, 4096);
  if (auto f = m.optional("max_voxels")) o.max_voxels = f->as_int(1, 1 << 22);
  if (auto f = m.optional("voxel_size")) o.voxel_size = f->as_positive();
  if (auto f = m.optional("ego_radius")) o.ego_radius = f->as_nonnegative();
  if (auto f = m.optional("max_range")) o.max_range = f->as_positive();
  if (auto f = m.optional("min_points_per_voxel")) o.min_points_per_voxel = f->as_int(1, 65535);
  if (auto f = m.optional("confirm_window")) o.confirm_window = f->as_int(1, 32);
  if (auto f = m.optional("confirm_frames")) o.confirm_frames = f->as_int(1, 32);
  if (auto f = m.optional("keep_frames")) o.keep_frames = f->as_int(0, 200);
  if (auto f = m.optional("link_voxels")) o.link_voxels = f->as_int(1, 3);
  if (auto f = m.optional("chunk_size")) o.chunk_size = f->as_nonnegative();
  if (auto f = m.optional("min_cluster_voxels")) o.min_cluster_voxels = f->as_int(1, kMaxInt);
  try {
    o.validate();
  } catch (const InvalidArgument& e) {
    fail_text(*field.ctx, field.node.Mark(), e.what());
  }
}

}  // namespace safeteleop::io::yaml
