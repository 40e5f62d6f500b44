#pragma once
// Step 3 of the cycle (assistant.hpp): the obstacle registry. The assistant keeps the obstacle shapes it
// has seen in one region::ObstacleField of `capacity` slots (Options::max_registered_obstacles), keyed by
// (the user's id, the shape pointer, moving or not). Each cycle sync() looks the caller's list up (O(1) per
// obstacle for a list in a stable order, O(capacity) otherwise), writes the current translations (static:
// offset; moving: [p; v] of (6.30)), and parks obstacles that disappeared 1e7 m away, where no row
// reaches them.
//
// Slots: a shape met for the first time takes a slot that was never used, else the slot of the shape
// seen least recently among those absent this cycle (it is retired: its data is overwritten in place).
// The slot's data is computed for that one shape (region::ObstacleField::replace_*, then the caller's
// RegionStage::added for that slot): the others are untouched. capacity >= max_obstacles (Options
// validates it), so a slot is always found for every obstacle of the list; kNoteRegistryFull is the
// documented answer if one still is not (e.g. a registry built by hand with a smaller capacity).
//
// Allocation: lookups, the translations and parking do not allocate; neither does the registration of a
// static shape in sync() that fits the slot's preallocated storage (region::ObstacleField::try_*_static:
// ObstacleFieldOptions::slot_rows faces); a moving or a larger shape, and register_obstacle(), allocate.
// Registration never throws out of sync(): a shape whose data cannot be computed (degenerate, indefinite
// uncertainty, out of memory) is reported in SyncResult::failed. Internal to the assist module (tests/assist
// use it directly).

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/region/obstacle_field.hpp"

namespace safeteleop::assist::detail {

/// Where registered but absent obstacles are parked [m] (every coordinate).
inline constexpr double kParkDistance = 1e7;

class ObstacleRegistry {
 public:
  /// `capacity`: slots (distinct shapes remembered at once); `max_obstacles`: obstacles read per cycle.
  ObstacleRegistry(const region::ObstacleFieldOptions& field_options, int capacity, int max_obstacles);

  /// Static obstacles leave velocity and uncertainty zero; anything else is a moving obstacle.
  [[nodiscard]] static bool is_moving(const Obstacle& o) noexcept;
  /// A shape with vertices and finite offset, velocity and uncertainty.
  [[nodiscard]] static bool is_valid(const Obstacle& o) noexcept;

  /// Called with the slot after its data was (re)computed for a new shape (the stages' per-obstacle
  /// setup, e.g. BROD's table); may throw, then the registration fails and the slot is left free.
  /// `in_cycle`: the registration is made by sync() (else by register_obstacle(), setup).
  using AddedHook = std::function<void(const region::ObstacleField&, int, bool in_cycle)>;
  void set_added_hook(AddedHook hook) { added_ = std::move(hook); }

  /// Setup: adds `o`'s shape (parked) into a never-used slot unless it is known; its slot, or -1 if every
  /// slot is taken (no retirement at setup). Throws InvalidArgument for a shape that cannot be registered.
  int register_obstacle(const Obstacle& o);

  struct SyncResult {
    int used = 0;             ///< obstacles of the list read (at most max_obstacles)
    bool any_moving = false;  ///< a present obstacle moves
    int registered = 0;       ///< new shapes registered in this call (kNoteRegistered)
    int retired = 0;          ///< of those, into the slot of a retired shape
    bool failed = false;      ///< a new shape could not be registered (kNoteObstacleInvalid; ignored)
  };
  /// This cycle's obstacles: lookup, registration of new shapes, translations, parking; adds
  /// kNoteObstacleInvalid / kNoteObstaclesDropped / kNoteRegistered / kNoteRegistryFull to `notes`.
  SyncResult sync(std::span<const Obstacle> obstacles, std::uint32_t& notes) noexcept;

  /// Retires every shape (all slots reusable, all parked); nothing is freed. noexcept, allocation-free.
  void clear() noexcept;

  [[nodiscard]] const region::ObstacleField& field() const noexcept { return field_; }
  [[nodiscard]] int capacity() const noexcept { return capacity_; }
  /// No slot holds a shape (never registered, or all retired by clear()).
  [[nodiscard]] bool empty() const noexcept { return live_ == 0; }
  /// Slots in use so far (never shrinks but by clear(): retired slots are reused in place).
  [[nodiscard]] std::size_t size() const noexcept { return entries_.size(); }
  [[nodiscard]] bool present(std::size_t index) const noexcept { return present_[index] != 0; }
  [[nodiscard]] bool moving(std::size_t index) const noexcept { return entries_[index].moving; }
  [[nodiscard]] int user_id(std::size_t index) const noexcept { return entries_[index].user_id; }
  /// The shape registered in slot `index` (nullptr: free).
  [[nodiscard]] const geometry::Polytope* shape(std::size_t index) const noexcept {
    return entries_[index].shape;
  }
  /// Registry index of entry i of the last sync()'s list (-1: invalid or dropped).
  [[nodiscard]] int index_of_input(int i) const noexcept { return cycle_index_[static_cast<std::size_t>(i)]; }

 private:
  struct Entry {
    int user_id = -1;
    const geometry::Polytope* shape = nullptr;  // nullptr: free slot (retired by clear() or failed)
    bool moving = false;
    std::uint64_t last_seen = 0;  // cycle of the last sync() that listed it
  };
  [[nodiscard]] int find(const Obstacle& o, bool moving, int hint) const noexcept;
  /// Computes slot `index` for `o` (index == size(): a new slot). Throws; on a throw the slot is free.
  void fill(int index, const Obstacle& o, bool moving, bool in_cycle);
  /// A free or the least recently seen absent slot for a registration in sync(), or -1.
  [[nodiscard]] int slot_for_new() const noexcept;

  region::ObstacleField field_;
  int capacity_ = 0;
  int live_ = 0;  // slots holding a shape
  std::uint64_t cycle_ = 0;
  AddedHook added_;
  std::vector<Entry> entries_;
  std::vector<char> present_;      // per registry index, this cycle
  std::vector<char> was_present_;  // previous cycle (to park only once)
  std::vector<int> cycle_index_;   // per input obstacle: registry index or -1
};

}  // namespace safeteleop::assist::detail
