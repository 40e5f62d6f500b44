#pragma once
// Disturbances applied to the simulated vehicle, sensor noise on the state the assistant sees, and the
// motion model of moving obstacles. All random sources use their own seeded std::mt19937_64, so a run
// is a deterministic function of its seeds. Sampling calls are noexcept and allocation-free.
//
//   * Disturbance (acceleration w [m/s^2], the w of (6.1), w in E(q_w, Q_w)):
//       none        w = 0
//       random      w ~ uniform in the ellipsoid E(q_w, Q_w) (fresh sample per call)
//       wind        w = constant wind acceleration (force / mass) in W
//       worst_case  w = support point of E(q_w, Q_w) in the direction d(t, x) supplied by the caller
//                   (e.g. towards the nearest obstacle): w = q_w + Q_w d / sqrt(d^T Q_w d); q_w if d = 0.
//   * SensorNoise: observed [p; v] = true [p; v] + n, n ~ uniform in E(q_n, Q_n) in R^6 (bounded, as the
//     robust methods of Ch. 6 assume the initial state in an ellipsoid).
//   * ObstacleMotion: translation d(t) of a rigid obstacle with velocity v and acceleration a held over
//     each step, a ~ uniform in the box [-a_max, a_max] (independent per axis, resampled per step):
//     d += v dt + a dt^2 / 2, v += a dt (exact for the held acceleration).

#include <cstdint>
#include <functional>
#include <random>
#include <string_view>

#include "safeteleop/core/types.hpp"
#include "safeteleop/geometry/ellipsoid.hpp"

namespace safeteleop::sim {

/// Uniform sample in E(q, Q) given L with L L^T = Q: q + L r^(1/N) u, u uniform on the unit sphere
/// (normalised Gaussian), r ~ U(0, 1). noexcept, allocation-free.
template <int N>
[[nodiscard]] Vec<N> sample_uniform_in_ellipsoid(const Vec<N>& q, const Mat<N, N>& L,
                                                 std::mt19937_64& rng) noexcept {
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  Vec<N> u;
  double n2 = 0.0;
  do {
    for (int i = 0; i < N; ++i) u(i) = normal(rng);
    n2 = u.squaredNorm();
  } while (n2 < 1e-24);
  const double r = std::pow(uniform(rng), 1.0 / N);
  return q + L * (u * (r / std::sqrt(n2)));
}

enum class DisturbanceModel { kNone, kRandom, kWind, kWorstCase };

/// Parses "none" | "random" | "wind" | "worst_case"; throws InvalidArgument naming `field`.
[[nodiscard]] DisturbanceModel parse_disturbance_model(std::string_view text,
                                                       std::string_view field = "disturbance.model");

struct DisturbanceOptions {
  DisturbanceModel model = DisturbanceModel::kNone;
  geometry::Ellipsoid3 set;    ///< E(q_w, Q_w), m/s^2 (random, worst_case)
  Vec3 wind_W = Vec3::Zero();  ///< m/s^2 (wind)
  std::uint64_t seed = 0;      ///< random
};

/// Unit (or any non-zero) direction in which the worst case pushes, e.g. towards the nearest obstacle,
/// for time t [s] and the true translational state. Must be noexcept-safe and allocation-free if the
/// caller needs a real-time loop; a zero or non-finite result means "no preferred direction".
using WorstCaseDirection = std::function<Vec3(double t, const State& truth)>;

class Disturbance {
 public:
  /// Throws InvalidArgument: "disturbance.wind" not finite, "disturbance.direction" missing for
  /// worst_case.
  explicit Disturbance(const DisturbanceOptions& options = {}, WorstCaseDirection direction = {});

  /// Disturbance acceleration [m/s^2] at time t for the true state (see the model table above).
  [[nodiscard]] Vec3 sample(double t, const State& truth) noexcept;
  /// Restarts the random sequence from the seed.
  void reset() noexcept { rng_.seed(options_.seed); }
  [[nodiscard]] const DisturbanceOptions& options() const noexcept { return options_; }

 private:
  DisturbanceOptions options_;
  WorstCaseDirection direction_;
  Mat3 L_;
  std::mt19937_64 rng_;
};

struct SensorNoiseOptions {
  bool enabled = false;
  geometry::Ellipsoid6 set;  ///< E(q_n, Q_n) on [p; v], m and m/s
  std::uint64_t seed = 0;
};

class SensorNoise {
 public:
  explicit SensorNoise(const SensorNoiseOptions& options = {});
  /// The state the assistant sees: truth + n (truth itself when disabled).
  [[nodiscard]] State observe(const State& truth) noexcept;
  void reset() noexcept { rng_.seed(options_.seed); }

 private:
  SensorNoiseOptions options_;
  Mat6 L_;
  std::mt19937_64 rng_;
};

struct ObstacleMotionOptions {
  Vec3 velocity_W = Vec3::Zero();          ///< initial velocity, m/s
  Vec3 acceleration_bound = Vec3::Zero();  ///< per-axis |a| bound, m/s^2 (>= 0)
  std::uint64_t seed = 0;
};

class ObstacleMotion {
 public:
  /// Throws InvalidArgument: "motion.velocity" not finite, "motion.acceleration_bound" negative.
  explicit ObstacleMotion(const ObstacleMotionOptions& options = {});
  /// Advances by dt [s] > 0 with a fresh bounded random acceleration; ignores a non-finite or
  /// non-positive dt (returns false).
  bool step(double dt) noexcept;
  [[nodiscard]] const Vec3& translation_W() const noexcept { return d_W_; }
  [[nodiscard]] const Vec3& velocity_W() const noexcept { return v_W_; }
  [[nodiscard]] const Vec3& acceleration_W() const noexcept { return a_W_; }
  [[nodiscard]] double time() const noexcept { return t_; }
  void reset() noexcept;

 private:
  ObstacleMotionOptions options_;
  Vec3 d_W_ = Vec3::Zero(), v_W_ = Vec3::Zero(), a_W_ = Vec3::Zero();
  double t_ = 0.0;
  std::mt19937_64 rng_;
};

}  // namespace safeteleop::sim
