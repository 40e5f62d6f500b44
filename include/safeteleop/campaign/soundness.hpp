#pragma once
// Soundness at scale: sampled trajectories must stay inside the sets the assistant relies on (forward
// reach, deviation and mRPI ellipsoids), for the configurations of the campaign generator.
// Deterministic for a seed (the work is split over threads by configuration, not by time).
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace safeteleop::campaign {

struct SoundnessOptions {
  std::uint64_t seed = 1;
  std::int64_t trajectories = 1000000;  ///< total over all configurations and set kinds
  int configurations = 100;             ///< configurations drawn by generate_scenario(seed, i)
  int threads = 1;
};
struct SoundnessKind {
  std::string kind;  ///< "forward_reach", "forward_reach_robust", "deviation", "mrpi"
  std::int64_t trajectories = 0;
  std::int64_t states_checked = 0;
  std::int64_t violations = 0;  ///< states outside their ellipsoid by more than 1e-9 relative
  double max_level = 0.0;       ///< max (x − q)ᵀ Q⁻¹ (x − q) seen (1 = boundary)
};
struct SoundnessReport {
  std::vector<SoundnessKind> kinds;
  int configurations = 0;
  [[nodiscard]] std::int64_t trajectories() const;
  [[nodiscard]] std::int64_t violations() const;
};
/// Samples trajectories inside the sets the assistant uses: forward reach ellipsoids (Ch. 5, inputs
/// around the operator command inside the input box), deviation ellipsoids (Ch. 6, disturbance in W)
/// and the tube's mRPI ellipsoid (Ch. 7, e[k+1] = A_K e[k] + B_d w from e[0] in S), for the configurations
/// (rate, horizon, limits, W) of the campaign generator.
[[nodiscard]] SoundnessReport soundness_check(const SoundnessOptions& options);
[[nodiscard]] nlohmann::json soundness_to_json(const SoundnessReport& report);

}  // namespace safeteleop::campaign
