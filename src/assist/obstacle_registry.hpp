#pragma once
// Step 3 of the cycle (assistant.hpp): the obstacle registry. The assistant keeps every obstacle shape it
// has seen in one region::ObstacleField (capacity Options::max_registered_obstacles), keyed by (the user's
// id, the shape pointer, moving or not). Each cycle sync() looks the caller's list up (O(1) per obstacle
// for a list in a stable order), writes the current translations (static: offset; moving: [p; v] of
// (6.30)), and parks obstacles that disappeared 1e7 m away, where no row reaches them.
//
// Allocation: register_obstacle() (setup: Assistant::prepare) allocates; sync() allocates only when it
// meets a shape it has not registered yet, which it reports (SyncResult::registered, kNoteRegistered) so
// that the caller can rebuild what depends on the field's content. Never throws except from that
// registration (std::bad_alloc, or an InvalidArgument of the field for a degenerate shape).
// Internal to the assist module (tests/assist use it directly).

#include <cstdint>
#include <span>
#include <vector>

#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/region/obstacle_field.hpp"

namespace safeteleop::assist::detail {

/// Where registered but absent obstacles are parked [m] (every coordinate).
inline constexpr double kParkDistance = 1e7;

class ObstacleRegistry {
 public:
  /// `capacity`: distinct shapes remembered; `max_obstacles`: obstacles read per cycle (Options).
  ObstacleRegistry(const region::ObstacleFieldOptions& field_options, int capacity, int max_obstacles);

  /// Static obstacles leave velocity and uncertainty zero; anything else is a moving obstacle.
  [[nodiscard]] static bool is_moving(const Obstacle& o) noexcept;
  /// A shape with vertices and finite offset, velocity and uncertainty.
  [[nodiscard]] static bool is_valid(const Obstacle& o) noexcept;

  /// Allocating: adds `o`'s shape (parked) unless it is known; its registry index, or -1 if full.
  int register_obstacle(const Obstacle& o);

  struct SyncResult {
    int used = 0;             ///< obstacles of the list read (at most max_obstacles)
    bool any_moving = false;  ///< a present obstacle moves
    bool registered = false;  ///< a new shape was registered (this call allocated)
  };
  /// This cycle's obstacles: lookup, translations, parking; adds kNoteObstacleInvalid /
  /// kNoteObstaclesDropped / kNoteRegistered to `notes`.
  SyncResult sync(std::span<const Obstacle> obstacles, std::uint32_t& notes);

  [[nodiscard]] const region::ObstacleField& field() const noexcept { return field_; }
  [[nodiscard]] bool empty() const noexcept { return entries_.empty(); }
  [[nodiscard]] std::size_t size() const noexcept { return entries_.size(); }
  [[nodiscard]] bool present(std::size_t index) const noexcept { return present_[index] != 0; }
  [[nodiscard]] bool moving(std::size_t index) const noexcept { return entries_[index].moving; }
  [[nodiscard]] int user_id(std::size_t index) const noexcept { return entries_[index].user_id; }
  /// Registry index of entry i of the last sync()'s list (-1: invalid or dropped).
  [[nodiscard]] int index_of_input(int i) const noexcept { return cycle_index_[static_cast<std::size_t>(i)]; }

 private:
  struct Entry {
    int user_id = -1;
    const geometry::Polytope* shape = nullptr;
    bool moving = false;
  };
  [[nodiscard]] int find(const Obstacle& o, bool moving, int hint) const noexcept;

  region::ObstacleField field_;
  int capacity_ = 0;
  std::vector<Entry> entries_;
  std::vector<char> present_;      // per registry index, this cycle
  std::vector<char> was_present_;  // previous cycle (to park only once)
  std::vector<int> cycle_index_;   // per input obstacle: registry index or -1
};

}  // namespace safeteleop::assist::detail
