#include "obstacle_registry.hpp"

#include <algorithm>
#include <limits>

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

void ObstacleRegistry::fill(int index, const Obstacle& o, bool moving, bool in_cycle) {
  const bool fresh = index == static_cast<int>(entries_.size());
  if (!fresh) {  // retire the slot's shape first: if what follows throws, the slot stays free
    Entry& old = entries_[static_cast<std::size_t>(index)];
    if (old.shape != nullptr) --live_;
    old = Entry{};
  }
  region::MovingObstacleModel model;
  if (moving) {
    // (6.50)-(6.51) with exactly the stated shapes: zero means known exactly (the regularisation keeps the
    // ellipsoids non-degenerate, 1e-6 m). Until issue 13 a zero shape silently became the thesis's example
    // model (region::MovingObstacleModel's defaults), so the assistant avoided an uncertainty nobody stated.
    model.Q_c0 = o.Q_state + 1e-12 * Mat6::Identity();
    model.Q_uc = o.Q_accel + 1e-12 * Mat3::Identity();
  }
  // a static shape in the cycle goes into the slot's preallocated storage (no allocation) when it fits
  // (ObstacleFieldOptions::slot_rows); anything else takes the allocating setup path
  if (fresh) {
    if (moving)
      field_.add_moving(index, *o.shape, model);
    else if (!(in_cycle && field_.try_add_static(index, *o.shape)))
      field_.add_static(index, *o.shape);
    entries_.push_back(Entry{});  // reserved: no reallocation; free until the hook succeeded
  } else if (moving) {
    field_.replace_moving(index, *o.shape, model);
  } else if (!(in_cycle && field_.try_replace_static(index, *o.shape))) {
    field_.replace_static(index, *o.shape);
  }
  field_.set_translation(index, Vec3::Constant(kParkDistance));
  if (added_) added_(field_, index, in_cycle);
  entries_[static_cast<std::size_t>(index)] = {o.id, o.shape, moving, cycle_};
  ++live_;
}

int ObstacleRegistry::register_obstacle(const Obstacle& o) {
  const bool moving = is_moving(o);
  const int found = find(o, moving, -1);
  if (found >= 0) {
    if (added_) added_(field_, found, false);  // the setup work a registration in the cycle left out
    return found;
  }
  int index = -1;
  for (std::size_t i = 0; i < entries_.size() && index < 0; ++i) {
    if (entries_[i].shape == nullptr) index = static_cast<int>(i);  // retired by clear()
  }
  if (index < 0) {
    if (static_cast<int>(entries_.size()) >= capacity_) return -1;
    index = static_cast<int>(entries_.size());
  }
  fill(index, o, moving, false);
  return index;
}

int ObstacleRegistry::slot_for_new() const noexcept {
  int best = -1;
  std::uint64_t oldest = std::numeric_limits<std::uint64_t>::max();
  for (std::size_t i = 0; i < entries_.size(); ++i) {
    const Entry& e = entries_[i];
    if (e.shape == nullptr) return static_cast<int>(i);  // free
    if (!present_[i] && e.last_seen < oldest) {
      oldest = e.last_seen;
      best = static_cast<int>(i);
    }
  }
  if (static_cast<int>(entries_.size()) < capacity_) return static_cast<int>(entries_.size());  // never used
  return best;  // the least recently seen absent shape is retired
}

ObstacleRegistry::SyncResult ObstacleRegistry::sync(std::span<const Obstacle> obstacles,
                                                    std::uint32_t& notes) noexcept {
  SyncResult out;
  ++cycle_;
  std::fill(present_.begin(), present_.end(), 0);
  const int max_obstacles = static_cast<int>(cycle_index_.size());
  out.used = std::min<int>(static_cast<int>(obstacles.size()), max_obstacles);
  if (static_cast<int>(obstacles.size()) > max_obstacles) notes |= kNoteObstaclesDropped;
  // pass 1: known shapes (so that no shape listed this cycle is retired for a new one)
  bool any_new = false;
  for (int i = 0; i < out.used; ++i) {
    const Obstacle& o = obstacles[static_cast<std::size_t>(i)];
    int idx = -1;
    if (!is_valid(o)) {
      notes |= kNoteObstacleInvalid;
      idx = -2;  // not registered, not to be
    } else {
      idx = find(o, is_moving(o), cycle_index_[static_cast<std::size_t>(i)]);
      if (idx >= 0) {
        present_[static_cast<std::size_t>(idx)] = 1;
        entries_[static_cast<std::size_t>(idx)].last_seen = cycle_;
      } else {
        any_new = true;
      }
    }
    cycle_index_[static_cast<std::size_t>(i)] = idx;
  }
  // pass 2: new shapes, each into a free, never used or retired slot (the work of that one shape)
  for (int i = 0; any_new && i < out.used; ++i) {
    if (cycle_index_[static_cast<std::size_t>(i)] != -1) continue;
    const Obstacle& o = obstacles[static_cast<std::size_t>(i)];
    const bool moving = is_moving(o);
    int idx = find(o, moving, -1);  // the same shape listed twice in this cycle
    if (idx < 0) {
      idx = slot_for_new();
      if (idx < 0) {
        notes |= kNoteRegistryFull | kNoteObstaclesDropped;
      } else {
        const bool reused = static_cast<std::size_t>(idx) < entries_.size() &&
                            entries_[static_cast<std::size_t>(idx)].shape != nullptr;
        try {
          fill(idx, o, moving, true);
          notes |= kNoteRegistered;
          ++out.registered;
          out.retired += reused ? 1 : 0;
        } catch (...) {  // degenerate shape or model, or out of memory: the slot stays free
          notes |= kNoteObstacleInvalid;
          out.failed = true;
          idx = -1;
        }
      }
    }
    cycle_index_[static_cast<std::size_t>(i)] = idx;
    if (idx >= 0) {
      present_[static_cast<std::size_t>(idx)] = 1;
      entries_[static_cast<std::size_t>(idx)].last_seen = cycle_;
    }
  }
  // translations
  for (int i = 0; i < out.used; ++i) {
    int& idx = cycle_index_[static_cast<std::size_t>(i)];
    if (idx < 0) {
      idx = -1;
      continue;
    }
    const Obstacle& o = obstacles[static_cast<std::size_t>(i)];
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

void ObstacleRegistry::clear() noexcept {
  for (std::size_t idx = 0; idx < entries_.size(); ++idx) {
    if (present_[idx] || was_present_[idx])
      field_.set_translation(static_cast<int>(idx), Vec3::Constant(kParkDistance));
    entries_[idx] = Entry{};
  }
  std::fill(present_.begin(), present_.end(), 0);
  std::fill(was_present_.begin(), was_present_.end(), 0);
  std::fill(cycle_index_.begin(), cycle_index_.end(), -1);
  live_ = 0;
}

}  // namespace safeteleop::assist::detail
