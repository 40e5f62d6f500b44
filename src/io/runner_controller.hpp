#pragma once
// Internal: what the runner (io::Flight, session.cpp) calls once per assistant cycle. `none` is handled by
// the runner itself (pass-through clipped to the acceleration box); every other method by assist::Assistant
// (runner_assistant.cpp).

#include <memory>
#include <span>
#include <string>

#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/assist/diagnostics.hpp"

namespace safeteleop::io {
struct SnapshotSets;
}

namespace safeteleop::io::detail {

class Controller {
 public:
  virtual ~Controller() = default;
  [[nodiscard]] virtual assist::Result step(double t, const State& observed, const Vec3& a_operator,
                                            std::span<const assist::Obstacle> obstacles) noexcept = 0;
  /// Setup: register the obstacle shapes (allocating) so that step() does not allocate.
  virtual void prepare(std::span<const assist::Obstacle> /*obstacles*/) {}
  /// Copies the separating planes and reach ellipses of the last step into `snapshot`.
  virtual void fill_snapshot(SnapshotSets& /*sets*/) const {}
  /// Diagnostics of the last step (nullptr for the pass-through).
  [[nodiscard]] virtual const assist::Diagnostics* diagnostics() const noexcept { return nullptr; }
  /// One JSON object (no newline) describing the last step for steps.jsonl ("" if unavailable).
  [[nodiscard]] virtual std::string dump_last_step(double t) const = 0;
};

/// The real assistant for `options.method` (throws InvalidArgument if it cannot be built).
[[nodiscard]] std::unique_ptr<Controller> make_assistant_controller(const assist::Options& options);

}  // namespace safeteleop::io::detail
