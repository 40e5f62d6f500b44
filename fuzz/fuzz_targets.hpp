#pragma once
// The fuzz properties, shared by the libFuzzer entry points (fuzz_*.cpp) and by the regression test that
// replays the committed corpus and every crash input (tests/io/test_campaign_fuzz.cpp). Each function
// returns "" when the property holds and a description of the violation otherwise; the libFuzzer
// targets abort on a non-empty answer, the test reports it.
//
//  scenario_parser(bytes): io::parse_scenario on arbitrary text either returns a Scenario or throws
//    InvalidArgument (no other exception, no crash); an accepted scenario is written back by
//    io::write_scenario into a file that parses again to the same text (write ∘ parse ∘ write = write).
//  assistant_step(bytes): the bytes choose a method (and a disturbance or none) among assistants built once
//    per process (assistant_step_options), obstacles (boxes, random point sets, degenerate sets, null
//    shapes, duplicate ids, NaN / huge offsets, velocities and uncertainty shapes; registered by
//    prepare() or first met in a cycle; shown, hidden and moving from cycle to cycle) and a sequence of
//    states and commands (NaN, Inf, ±1e308, denormals, out-of-range); every Assistant::step must return
//    a finite command inside the acceleration box (the contract of assist/assistant.hpp), whatever the
//    status.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <exception>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/core/double_integrator.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/geometry/polytope.hpp"
#include "safeteleop/io/scenario.hpp"

namespace safeteleop::fuzz {

inline std::string scenario_parser(const std::uint8_t* data, std::size_t size) {
  if (size > 64 * 1024) return {};
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  io::Scenario s;
  try {
    s = io::parse_scenario(text, "fuzz.yaml");
  } catch (const InvalidArgument&) {
    return {};  // rejected with the documented error type
  } catch (const std::exception& e) {
    return std::string("parse_scenario threw a non-InvalidArgument exception: ") + e.what();
  }
  std::string first, second;
  try {
    first = io::write_scenario(s);
    second = io::write_scenario(io::parse_scenario(first, "rewritten.yaml"));
  } catch (const std::exception& e) {
    return std::string("an accepted scenario, written back, does not parse: ") + e.what();
  }
  if (first != second) return "write_scenario(parse_scenario(write_scenario(s))) != write_scenario(s)";
  return {};
}

/// Reads the fuzz input as a stream of decisions.
class Bytes {
 public:
  Bytes(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  std::uint8_t byte() { return pos_ < size_ ? data_[pos_++] : 0; }
  [[nodiscard]] bool empty() const { return pos_ >= size_; }
  /// Mostly sane values in [lo, hi], sometimes a raw double or a special value.
  double number(double lo, double hi) {
    const std::uint8_t mode = byte();
    if (mode < 200) {
      const double u = static_cast<double>(byte() | (byte() << 8)) / 65535.0;
      return lo + u * (hi - lo);
    }
    if (mode < 228) {
      std::uint64_t bits = 0;
      for (int i = 0; i < 8; ++i) bits |= static_cast<std::uint64_t>(byte()) << (8 * i);
      double d;
      std::memcpy(&d, &bits, sizeof d);
      return d;
    }
    static constexpr double kSpecial[] = {std::numeric_limits<double>::quiet_NaN(),
                                          std::numeric_limits<double>::infinity(),
                                          -std::numeric_limits<double>::infinity(),
                                          1e308,
                                          -1e308,
                                          0.0,
                                          -0.0,
                                          4.9e-324,
                                          1e5 + 1.0,
                                          -1e3 - 1.0,
                                          1e-300,
                                          1e12};
    return kSpecial[byte() % (sizeof kSpecial / sizeof kSpecial[0])];
  }
  Vec3 vec3(double lo, double hi) {
    const double x = number(lo, hi), y = number(lo, hi), z = number(lo, hi);
    return {x, y, z};
  }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

/// The configuration of the assistant_step target: one per method and disturbance (W = 0 or a ball of
/// 5 cm/s²), fixed so that each assistant is built once per process (the bytes only choose among them):
/// 30 Hz, N = 12, small limits (the stopping condition of Options::validate holds with N − 1 = 11 steps),
/// max_obstacles 8 and a registry of 8 slots (the input lists up to 9 obstacles: dropped ones, and the
/// retirement of absent shapes, are exercised), no wall-clock deadline (deterministic).
inline assist::Options assistant_step_options(assist::Method method, bool disturbed) {
  assist::Options o;
  o.method = method;
  o.rate = 30.0;
  o.horizon = 12.0 / o.rate;
  o.acceleration = {Vec3(-2.0, -1.0, -2.0), Vec3(2.0, 1.0, 2.0)};
  o.velocity = {Vec3(-0.5, -0.3, -0.5), Vec3(0.5, 0.3, 0.5)};
  o.vehicle_radius = 0.2;
  o.safety_distance = 0.05;
  if (disturbed) o.disturbance = geometry::Ellipsoid3(Vec3::Zero(), Mat3::Identity() * 0.05 * 0.05);
  o.max_obstacles = 8;
  o.max_registered_obstacles = 8;
  o.deadline_us = 1e9;  // deterministic: no wall-clock time limit
  return o;
}

/// The header of an assistant_step input: the method and the disturbance switch. The bytes that chose the
/// rate, horizon, limits, radii and max_obstacles when an assistant was built per input (before issue 19)
/// are still read, so every input of the committed corpus decodes to the same obstacles and cycles.
struct AssistantStepHeader {
  assist::Method method = assist::Method::guarded;
  bool disturbed = false;
};
inline AssistantStepHeader assistant_step_header(Bytes& in) {
  AssistantStepHeader h;
  h.method = static_cast<assist::Method>(1 + in.byte() % 7);  // svm .. guarded (none is a pass-through)
  for (int i = 0; i < 10; ++i) (void)in.byte();  // rate, horizon, 3 + 3 limits, radius, safety distance
  h.disturbed = in.byte() % 2 == 1;
  if (h.disturbed) (void)in.byte();  // its size
  (void)in.byte();                   // max_obstacles
  return h;
}

/// The cycles of one input (after the header) against `assistant`; each result is appended to `results`
/// when given. "" when every step returned a finite command inside the acceleration box.
inline std::string assistant_step_cycles(assist::Assistant& assistant, Bytes& in,
                                         std::vector<assist::Result>* results = nullptr) {
  const assist::Options& o = assistant.options();
  // obstacles: boxes, point sets (possibly degenerate: rejected by the Polytope factory), null shapes
  std::vector<geometry::Polytope> shapes;
  shapes.reserve(16);
  std::vector<assist::Obstacle> obstacles;
  const int count = in.byte() % 10;
  for (int i = 0; i < count; ++i) {
    assist::Obstacle ob;
    const std::uint8_t kind = in.byte() % 4;
    try {
      if (kind == 0) {
        const Vec3 lo = in.vec3(-5, 5);
        const Vec3 ext(std::abs(in.number(0, 2)), std::abs(in.number(0, 2)), std::abs(in.number(0, 2)));
        shapes.push_back(geometry::Polytope::box(lo, lo + ext));
        ob.shape = &shapes.back();
      } else if (kind == 1 || kind == 2) {
        std::vector<Vec3> pts;
        const int n = 1 + in.byte() % 12;
        const Vec3 c = in.vec3(-5, 5);
        for (int k = 0; k < n; ++k)
          pts.push_back(kind == 1 ? Vec3(c + in.vec3(-1, 1)) : Vec3(c + in.vec3(0, 1e-9)));
        shapes.push_back(geometry::Polytope::from_vertices(pts));
        ob.shape = &shapes.back();
      }  // kind 3: null shape
    } catch (const InvalidArgument&) {
      continue;  // degenerate geometry is rejected at construction: not an Obstacle
    }
    ob.offset_W = in.byte() % 2 ? in.vec3(-3, 3) : Vec3::Zero();
    if (in.byte() % 2) {
      ob.velocity_W = in.vec3(-1, 1);
      const double q = in.number(0, 0.1);
      ob.Q_state = Mat6::Identity() * q;
      ob.Q_accel = Mat3::Identity() * in.number(0, 0.1);
      if (in.byte() % 8 == 0) ob.Q_state(0, 1) = in.number(-1, 1);  // asymmetric / indefinite
    }
    ob.id = static_cast<int>(in.byte() % 6) - 1;
    obstacles.push_back(ob);
  }
  try {
    // brod: prepare() builds a BackwardReach table per new shape (N x 1120 tight ellipsoids, about 0.1 s
    // under the sanitizers) — setup work, tested in tests/reach and tests/region; the fuzzer keeps to the
    // cycle, where brod's new shapes are pending (the byte is read all the same)
    if (in.byte() % 2 && o.method != assist::Method::brod) assistant.prepare(obstacles);
  } catch (const InvalidArgument&) {
    // rejected shapes at setup are allowed
  }

  State x;
  x.p_W = in.vec3(-3, 3);
  x.v_W = in.vec3(-2, 2);
  const int steps = 1 + in.byte() % 6;
  const double Ts = 1.0 / o.rate;
  double t = 0.0;
  for (int k = 0; k < steps; ++k) {
    const Vec3 a_op = in.vec3(-4, 4);
    // obstacles appear and vanish (a prefix of the list is shown), moving ones move
    std::size_t shown = obstacles.size();
    if (!obstacles.empty() && in.byte() % 4 == 0) shown = in.byte() % obstacles.size();
    const assist::Result r =
        assistant.step(t, x, a_op, std::span<const assist::Obstacle>(obstacles.data(), shown));
    if (results != nullptr) results->push_back(r);
    if (!r.a_assisted.allFinite())
      return "step returned a non-finite command (status " + std::string(to_string(r.status)) + ")";
    for (int i = 0; i < 3; ++i) {
      if (r.a_assisted(i) < o.acceleration.lower(i) - 1e-9 ||
          r.a_assisted(i) > o.acceleration.upper(i) + 1e-9)
        return "step returned a command outside the acceleration box (status " +
               std::string(to_string(r.status)) + ")";
    }
    for (assist::Obstacle& ob : obstacles) {
      const Vec3 next = ob.offset_W + Ts * ob.velocity_W;
      if (next.allFinite()) ob.offset_W = next;
    }
    // next state: follow the command, or jump (teleport / NaN) as the bytes say
    if (in.byte() % 3 == 0) {
      x.p_W = in.vec3(-3, 3);
      x.v_W = in.vec3(-2, 2);
    } else if (x.p_W.allFinite() && x.v_W.allFinite()) {
      x = State::from_stacked(DoubleIntegrator::step(x.stacked(), r.a_assisted, Ts));
    }
    t += in.byte() % 8 == 0 ? in.number(-1, 1) : Ts;
  }
  return {};
}

/// The assistant of (method, disturbed), built on first use and kept for the process (one per method
/// and disturbance): each input starts from Assistant::clear_obstacles() and reset(), which make it
/// answer as a new one (tests/io/test_campaign_fuzz.cpp checks that against fresh assistants).
inline assist::Assistant& assistant_step_pooled(const AssistantStepHeader& h) {
  static std::unique_ptr<assist::Assistant> pool[assist::kAllMethods.size()][2];
  std::unique_ptr<assist::Assistant>& a = pool[static_cast<std::size_t>(h.method)][h.disturbed ? 1 : 0];
  if (!a) a = std::make_unique<assist::Assistant>(assistant_step_options(h.method, h.disturbed));
  a->clear_obstacles();
  a->reset();
  return *a;
}

inline std::string assistant_step(const std::uint8_t* data, std::size_t size,
                                  std::vector<assist::Result>* results = nullptr) {
  if (size > 4096) return {};
  Bytes in(data, size);
  const AssistantStepHeader h = assistant_step_header(in);
  return assistant_step_cycles(assistant_step_pooled(h), in, results);
}

/// The same input against an assistant built for it alone (the reference of the pooled one).
inline std::string assistant_step_fresh(const std::uint8_t* data, std::size_t size,
                                        std::vector<assist::Result>* results = nullptr) {
  if (size > 4096) return {};
  Bytes in(data, size);
  const AssistantStepHeader h = assistant_step_header(in);
  assist::Assistant assistant(assistant_step_options(h.method, h.disturbed));
  return assistant_step_cycles(assistant, in, results);
}

}  // namespace safeteleop::fuzz
