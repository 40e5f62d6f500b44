#include "obstacle_registry.hpp"

#include <algorithm>

#include "safeteleop/assist/diagnostics.hpp"

namespace safeteleop::assist::detail {

ObstacleRegistry::ObstacleRegistry(const region::ObstacleFieldOptions& field_options, int capacity,
                                   int max_obstacles)
    : field_(field_options), capacity_(capacity) {
  entries_.reserve(static_cast<std::size_t>(capacity));
  present_.assign(static_cast<std::size_t>(capacity), 0);
  was_present_.assign(static_cast<std::size_t>(capacity), 0);
  cycle_index_.assign(static_cast<std::size_t>(max_obstacles), -1);
}

bool ObstacleRegistry::is_moving(const Obstacle& o) noexcept {
  return !o.velocity_W.isZero(0.0) || !o.Q_state.isZero(0.0) || !o.Q_accel.isZero(0.0);
}

bool ObstacleRegistry::is_valid(const Obstacle& o) noexcept {
  return o.shape != nullptr && o.offset_W.allFinite() && o.velocity_W.allFinite() && o.Q_state.allFinite() &&
         o.Q_accel.allFinite() && o.shape->num_vertices() >= 1;
}

int ObstacleRegistry::find(const Obstacle& o, bool moving, int hint) const noexcept {
  if (hint >= 0 && static_cast<std::size_t>(hint) < entries_.size()) {
    const Entry& e = entries_[static_cast<std::size_t>(hint)];
    if (e.shape == o.shape && e.user_id == o.id && e.moving == moving) return hint;
  }
  for (std::size_t i = 0; i < entries_.size(); ++i) {
    const Entry& e = entries_[i];
    if (e.shape == o.shape && e.user_id == o.id && e.moving == moving) return static_cast<int>(i);
  }
  return -1;
}

int ObstacleRegistry::register_obstacle(const Obstacle& o) {
  const bool moving = is_moving(o);
  const int found = find(o, moving, -1);
  if (found >= 0) return found;
  if (static_cast<int>(entries_.size()) >= capacity_) return -1;
  const int index = static_cast<int>(entries_.size());
  if (moving) {
    // (6.50)-(6.51) with exactly the stated shapes: zero means known exactly (the regularisation keeps the
    // ellipsoids non-degenerate, 1e-6 m). Until issue 13 a zero shape silently became the thesis's example
    // model (region::MovingObstacleModel's defaults), so the assistant avoided an uncertainty nobody stated.
    region::MovingObstacleModel model;
    model.Q_c0 = o.Q_state + 1e-12 * Mat6::Identity();
    model.Q_uc = o.Q_accel + 1e-12 * Mat3::Identity();
    field_.add_moving(index, *o.shape, model);
  } else {
    field_.add_static(index, *o.shape);
  }
  entries_.push_back({o.id, o.shape, moving});
  field_.set_translation(index, Vec3::Constant(kParkDistance));
  return index;
}

ObstacleRegistry::SyncResult ObstacleRegistry::sync(std::span<const Obstacle> obstacles,
                                                    std::uint32_t& notes) {
  SyncResult out;
  std::fill(present_.begin(), present_.end(), 0);
  const int max_obstacles = static_cast<int>(cycle_index_.size());
  out.used = std::min<int>(static_cast<int>(obstacles.size()), max_obstacles);
  if (static_cast<int>(obstacles.size()) > max_obstacles) notes |= kNoteObstaclesDropped;
  for (int i = 0; i < out.used; ++i) {
    const Obstacle& o = obstacles[static_cast<std::size_t>(i)];
    int idx = -1;
    if (!is_valid(o)) {
      notes |= kNoteObstacleInvalid;
    } else {
      idx = find(o, is_moving(o), cycle_index_[static_cast<std::size_t>(i)]);
      if (idx < 0) {
        idx = register_obstacle(o);  // setup work met in the cycle: allocates once per shape
        if (idx < 0) {
          notes |= kNoteObstaclesDropped;
        } else {
          notes |= kNoteRegistered;
          out.registered = true;
        }
      }
    }
    cycle_index_[static_cast<std::size_t>(i)] = idx;
    if (idx < 0) continue;
    present_[static_cast<std::size_t>(idx)] = 1;
    if (entries_[static_cast<std::size_t>(idx)].moving) {
      out.any_moving = true;
      field_.set_state(idx, (Vec6() << o.offset_W, o.velocity_W).finished());  // (6.30)
    } else {
      field_.set_translation(idx, o.offset_W);
    }
  }
  for (std::size_t idx = 0; idx < entries_.size(); ++idx) {
    if (!present_[idx] && was_present_[idx])
      field_.set_translation(static_cast<int>(idx), Vec3::Constant(kParkDistance));
  }
  was_present_ = present_;  // same size: no allocation
  return out;
}

}  // namespace safeteleop::assist::detail
