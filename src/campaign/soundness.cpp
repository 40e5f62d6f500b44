// Soundness at scale: sampled trajectories inside the reach, deviation and mRPI ellipsoids of the
// assistant, for the configurations of the campaign generator. See include/safeteleop/campaign/soundness.hpp.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <mutex>
#include <thread>
#include <vector>

#include "internal.hpp"
#include "safeteleop/campaign/generator.hpp"
#include "safeteleop/campaign/soundness.hpp"
#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/core/seed.hpp"
#include "safeteleop/mpc/tube.hpp"
#include "safeteleop/reach/deviation.hpp"
#include "safeteleop/reach/forward.hpp"

namespace safeteleop::campaign {

namespace {

using detail::Rng;

/// Containment test of E(q, Q) for a PSD (possibly singular) Q: level = Σ (u_iᵀ d)² / λ_i on the range,
/// and the component in the null space must vanish (relative 1e-9).
template <int N>
struct Checker {
  Vec<N> q = Vec<N>::Zero();
  Mat<N, N> P = Mat<N, N>::Zero();  ///< rows u_iᵀ / sqrt(λ_i) (range) ...
  Mat<N, N> Z = Mat<N, N>::Zero();  ///< ... rows u_iᵀ of the null space
  double scale = 1.0;
  Checker() = default;
  Checker(const Vec<N>& centre, const Mat<N, N>& Q) : q(centre) {
    const Eigen::SelfAdjointEigenSolver<Mat<N, N>> eig(0.5 * (Q + Q.transpose()));
    const double lmax = std::max(eig.eigenvalues().maxCoeff(), 0.0);
    scale = std::sqrt(std::max(lmax, 1e-300));
    for (int i = 0; i < N; ++i) {
      const double l = eig.eigenvalues()(i);
      if (l > 1e-12 * lmax && l > 0.0) {
        P.row(i) = eig.eigenvectors().col(i).transpose() / std::sqrt(l);
      } else {
        Z.row(i) = eig.eigenvectors().col(i).transpose();
      }
    }
  }
  /// (level, in_range)
  [[nodiscard]] double level(const Vec<N>& x, bool& in_range) const {
    const Vec<N> d = x - q;
    in_range = (Z * d).norm() <= 1e-9 * (scale + d.norm());
    return (P * d).squaredNorm();
  }
};

template <int N>
void record(SoundnessKind& k, const Checker<N>& c, const Vec<N>& x) {
  bool in_range = true;
  const double level = c.level(x, in_range);
  ++k.states_checked;
  if (!in_range || level > 1.0 + 1e-9) ++k.violations;
  if (in_range) k.max_level = std::max(k.max_level, level);
}

/// A point of the box [lo, hi]: a corner, a face point or an interior point.
Vec3 box_point(Rng& rng, const Vec3& lo, const Vec3& hi, int mode) {
  Vec3 u;
  for (int i = 0; i < 3; ++i) {
    const double t = mode == 0 ? (rng.uniform() < 0.5 ? 0.0 : 1.0) : rng.uniform();
    u(i) = lo(i) + t * (hi(i) - lo(i));
  }
  if (mode == 1) {  // on a face
    const int i = rng.integer(0, 2);
    u(i) = rng.uniform() < 0.5 ? lo(i) : hi(i);
  }
  return u;
}

/// A point of E(c, L Lᵀ): on the surface (surface = true) or uniform inside.
template <int N>
Vec<N> ellipsoid_point(Rng& rng, const Vec<N>& c, const Mat<N, N>& L, bool surface) {
  Vec<N> s;
  for (int i = 0; i < N; ++i) {
    // Box-Muller
    const double u1 = std::max(rng.uniform(), 1e-300), u2 = rng.uniform();
    s(i) = std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * 3.14159265358979323846 * u2);
  }
  s /= std::max(s.norm(), 1e-300);
  if (!surface) s *= std::pow(rng.uniform(), 1.0 / N);
  return c + L * s;
}

template <int N>
Mat<N, N> sqrt_psd(const Mat<N, N>& Q) {
  const Eigen::SelfAdjointEigenSolver<Mat<N, N>> eig(0.5 * (Q + Q.transpose()));
  return eig.eigenvectors() * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal() *
         eig.eigenvectors().transpose();
}

struct Config {
  double Ts = 0.0;
  int N = 0;
  assist::Options options;
  geometry::Ellipsoid3 W;
};

void sample_config(const Config& c, std::int64_t per_kind, std::uint64_t seed,
                   std::vector<SoundnessKind>& kinds) {
  const Mat6 A = DoubleIntegrator::A_d(c.Ts);
  const Mat63 B = DoubleIntegrator::B_d(c.Ts);
  const Vec3 lo = c.options.acceleration.lower, hi = c.options.acceleration.upper;
  const Vec3 h = 0.5 * (hi - lo);
  const Vec3 uc = 0.5 * (hi + lo);
  const Mat3 Q_u = (3.0 * h.cwiseProduct(h)).asDiagonal();
  reach::ForwardReachOptions fo;
  fo.Ts = c.Ts;
  fo.N = c.N;
  fo.form = reach::ForwardForm::kDiscrete;
  const Mat3 L_w = sqrt_psd<3>(c.W.shape());
  const Mat6 Q_x0 = c.options.state_uncertainty.shape();
  const Mat6 L_x0 = sqrt_psd<6>(Q_x0);
  Rng rng(seed);

  // (1) forward reach (Ch. 5): inputs in the box, exact initial state, shape Q_u (as the assistant)
  {
    const reach::ForwardReach fr(fo, Q_u, Mat6::Zero());
    reach::ForwardReachSets sets = fr.make_sets();
    std::vector<Checker<6>> full(static_cast<std::size_t>(c.N) + 1);
    std::vector<Checker<3>> pos(static_cast<std::size_t>(c.N) + 1);
    SoundnessKind& k = kinds[0];
    for (std::int64_t t = 0; t < per_kind; ++t) {
      Vec6 x;
      for (int i = 0; i < 3; ++i) x(i) = rng.uniform(-5.0, 5.0);
      for (int i = 0; i < 3; ++i)
        x(i + 3) = rng.uniform(c.options.velocity.lower(i), c.options.velocity.upper(i));
      if (t % 64 == 0) {  // centres depend on x0: rebuild the checkers for a fresh x0 every 64 samples
        (void)fr.update(x, uc, sets);
        for (int s = 1; s <= c.N; ++s) {
          const auto E = fr.ellipsoid(sets, s);
          full[static_cast<std::size_t>(s)] = Checker<6>(E.center(), E.shape());
          const auto Ep = fr.position_ellipsoid(sets, s);
          pos[static_cast<std::size_t>(s)] = Checker<3>(Ep.center(), Ep.shape());
        }
      } else {
        x = sets.center(0);
      }
      const int mode = rng.integer(0, 3);
      Vec3 u = box_point(rng, lo, hi, 0);
      const int switch_at = rng.integer(1, c.N);
      for (int s = 1; s <= c.N; ++s) {
        if (mode == 1 || (mode == 2 && s == switch_at)) u = box_point(rng, lo, hi, 0);
        if (mode == 3) u = box_point(rng, lo, hi, rng.integer(0, 2));
        x = A * x + B * u;
        record(k, full[static_cast<std::size_t>(s)], x);
        record(k, pos[static_cast<std::size_t>(s)], Vec3(x.head<3>()));
      }
      ++k.trajectories;
    }
  }
  // (2) forward reach of `robust` (6.23)-(6.26): inputs u + w, u in the box, w in W, x0 in E(x0, Q_x0)
  {
    const Mat3& Q_w = c.W.shape();
    const double beta = std::sqrt(Q_u.trace() / std::max(1e-300, Q_w.trace()));
    const Mat3 Q_uw = (1.0 + 1.0 / beta) * Q_u + (1.0 + beta) * Q_w;
    const reach::ForwardReach fr(fo, Q_uw, Q_x0);
    reach::ForwardReachSets sets = fr.make_sets();
    std::vector<Checker<6>> full(static_cast<std::size_t>(c.N) + 1);
    SoundnessKind& k = kinds[1];
    Vec6 x0 = Vec6::Zero();
    for (std::int64_t t = 0; t < per_kind; ++t) {
      if (t % 64 == 0) {
        for (int i = 0; i < 3; ++i) x0(i) = rng.uniform(-5.0, 5.0);
        for (int i = 0; i < 3; ++i)
          x0(i + 3) = rng.uniform(c.options.velocity.lower(i), c.options.velocity.upper(i));
        (void)fr.update(x0, Vec3(uc + c.W.center()), sets);
        for (int s = 1; s <= c.N; ++s) {
          const auto E = fr.ellipsoid(sets, s);
          full[static_cast<std::size_t>(s)] = Checker<6>(E.center(), E.shape());
        }
      }
      Vec6 x = ellipsoid_point<6>(rng, x0, L_x0, rng.uniform() < 0.5);
      const bool held = rng.uniform() < 0.3;
      Vec3 u = box_point(rng, lo, hi, 0);
      Vec3 w = ellipsoid_point<3>(rng, c.W.center(), L_w, true);
      for (int s = 1; s <= c.N; ++s) {
        if (!held) {
          u = box_point(rng, lo, hi, rng.integer(0, 2));
          w = ellipsoid_point<3>(rng, c.W.center(), L_w, rng.uniform() < 0.8);
        }
        x = A * x + B * (u + w);
        record(k, full[static_cast<std::size_t>(s)], x);
      }
      ++k.trajectories;
    }
  }
  // (3) deviation sets (6.8)-(6.13): x_e[0] in E(0, Q_x0), w in W
  {
    const reach::DeviationSets dev(fo, c.W, c.options.state_uncertainty);
    std::vector<Checker<6>> chk(static_cast<std::size_t>(c.N) + 1);
    for (int s = 1; s <= c.N; ++s)
      chk[static_cast<std::size_t>(s)] = Checker<6>(dev.ellipsoid(s).center(), dev.ellipsoid(s).shape());
    SoundnessKind& k = kinds[2];
    for (std::int64_t t = 0; t < per_kind; ++t) {
      Vec6 e = ellipsoid_point<6>(rng, Vec6::Zero(), L_x0, rng.uniform() < 0.5);
      const bool held = rng.uniform() < 0.3;
      Vec3 w = ellipsoid_point<3>(rng, c.W.center(), L_w, true);
      for (int s = 1; s <= c.N; ++s) {
        if (!held) w = ellipsoid_point<3>(rng, c.W.center(), L_w, rng.uniform() < 0.8);
        e = A * e + B * w;
        record(k, chk[static_cast<std::size_t>(s)], e);
      }
      ++k.trajectories;
    }
  }
  // (4) mRPI tube (7.10)-(7.26): e[k+1] = A_K e[k] + B_d w from e[0] in S (or 0), 3N steps
  {
    const mpc::Tube tube = mpc::make_tube(c.options.tube_gain, c.W, c.Ts, c.N);
    const Mat6 A_K = A - B * c.options.tube_gain;
    const Checker<6> chk(tube.S.center(), tube.S.shape());
    const Mat6 L_S = sqrt_psd<6>(tube.S.shape());
    const Eigen::SelfAdjointEigenSolver<Mat6> eig(tube.S.shape());
    Mat6 S_pinv = Mat6::Zero();
    for (int i = 0; i < 6; ++i) {
      const double l = eig.eigenvalues()(i);
      if (l > 1e-12 * eig.eigenvalues().maxCoeff())
        S_pinv += eig.eigenvectors().col(i) * eig.eigenvectors().col(i).transpose() / l;
    }
    SoundnessKind& k = kinds[3];
    for (std::int64_t t = 0; t < per_kind; ++t) {
      Vec6 e = rng.uniform() < 0.2 ? Vec6(tube.S.center())
                                   : ellipsoid_point<6>(rng, tube.S.center(), L_S, rng.uniform() < 0.7);
      const int mode = rng.integer(0, 2);
      Vec3 w = ellipsoid_point<3>(rng, c.W.center(), L_w, true);
      for (int s = 1; s <= 3 * c.N; ++s) {
        if (mode == 1) w = ellipsoid_point<3>(rng, c.W.center(), L_w, rng.uniform() < 0.8);
        if (mode == 2) {  // adversarial: the support point of W pushing A_K e outwards in the S metric
          const Vec3 dir = B.transpose() * (S_pinv * (A_K * e - tube.S.center()));
          const Mat3 Qw = c.W.shape();
          const double n = std::sqrt(std::max(0.0, dir.dot(Qw * dir)));
          w = n > 0.0 ? Vec3(c.W.center() + Qw * dir / n) : c.W.center();
        }
        e = A_K * e + B * w;
        record(k, chk, e);
      }
      ++k.trajectories;
    }
  }
}

}  // namespace

std::int64_t SoundnessReport::trajectories() const {
  std::int64_t n = 0;
  for (const SoundnessKind& k : kinds) n += k.trajectories;
  return n;
}
std::int64_t SoundnessReport::violations() const {
  std::int64_t n = 0;
  for (const SoundnessKind& k : kinds) n += k.violations;
  return n;
}

SoundnessReport soundness_check(const SoundnessOptions& options) {
  require(options.trajectories >= 0, "--samples", "must be >= 0", options.trajectories);
  require(options.configurations >= 1, "configurations", "must be >= 1", options.configurations);
  require(options.threads >= 1, "--threads", "must be >= 1", options.threads);
  const std::vector<const char*> names = {"forward_reach", "forward_reach_robust", "deviation", "mrpi"};
  const std::int64_t per_kind = std::max<std::int64_t>(
      1, (options.trajectories + 4 * options.configurations - 1) / (4 * options.configurations));
  SoundnessReport report;
  report.configurations = options.configurations;
  for (const char* n : names) report.kinds.push_back({n, 0, 0, 0, 0.0});
  std::mutex mutex;
  std::atomic<int> next{0};
  std::string error;
  auto worker = [&] {
    for (;;) {
      const int i = next.fetch_add(1);
      if (i >= options.configurations) return;
      std::vector<SoundnessKind> kinds;
      for (const char* n : names) kinds.push_back({n, 0, 0, 0, 0.0});
      try {
        CampaignOptions co;
        co.seed = options.seed;
        const GeneratedScenario g = generate_scenario(options.seed, i, co);
        Config c;
        c.options = g.scenario.assist;
        c.Ts = 1.0 / c.options.rate;
        c.N = static_cast<int>(std::round(c.options.horizon * c.options.rate));
        c.W = c.options.disturbance;
        if (c.W.shape().isZero(
                0.0)) {  // every configuration exercises the robust sets: a W of the family's range
          Rng rng(mix_seed(options.seed, 0xD157ull + static_cast<std::uint64_t>(i)));
          const Vec3 sigma(rng.uniform(0.05, 0.3), rng.uniform(0.02, 0.15), rng.uniform(0.05, 0.3));
          c.W = geometry::Ellipsoid3(Vec3::Zero(), sigma.cwiseProduct(sigma).asDiagonal().toDenseMatrix());
        }
        sample_config(c, per_kind, mix_seed(options.seed, 0x50D0ull + static_cast<std::uint64_t>(i)), kinds);
      } catch (const std::exception& e) {
        const std::lock_guard lock(mutex);
        error = e.what();
        return;
      }
      const std::lock_guard lock(mutex);
      for (std::size_t k = 0; k < kinds.size(); ++k) {
        report.kinds[k].trajectories += kinds[k].trajectories;
        report.kinds[k].states_checked += kinds[k].states_checked;
        report.kinds[k].violations += kinds[k].violations;
        report.kinds[k].max_level = std::max(report.kinds[k].max_level, kinds[k].max_level);
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < options.threads; ++t) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();
  if (!error.empty()) throw InvalidArgument("soundness: " + error);
  return report;
}

nlohmann::json soundness_to_json(const SoundnessReport& r) {
  nlohmann::json j;
  j["configurations"] = r.configurations;
  j["trajectories"] = r.trajectories();
  j["violations"] = r.violations();
  nlohmann::json kinds = nlohmann::json::array();
  for (const SoundnessKind& k : r.kinds) {
    kinds.push_back({{"kind", k.kind},
                     {"trajectories", k.trajectories},
                     {"states_checked", k.states_checked},
                     {"violations", k.violations},
                     {"max_level", k.max_level}});
  }
  j["kinds"] = kinds;
  return j;
}

}  // namespace safeteleop::campaign
