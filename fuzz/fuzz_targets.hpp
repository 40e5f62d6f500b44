#pragma once
// The fuzz properties, shared by the libFuzzer entry points (fuzz_*.cpp) and by the regression test that
// replays the committed corpus and every crash input (tests/io/test_campaign_fuzz.cpp). Each function
// returns "" when the property holds and a description of the violation otherwise; the libFuzzer
// targets abort on a non-empty answer, the test reports it.
//
//  scenario_parser(bytes): io::parse_scenario on arbitrary text either returns a Scenario or throws
//    InvalidArgument (no other exception, no crash); an accepted scenario is written back by
//    io::write_scenario into a file that parses again to the same text (write ∘ parse ∘ write = write).
//  assistant_step(bytes): the bytes choose a method and configuration, obstacles (boxes, random point sets,
//    degenerate sets, null shapes, duplicate ids, NaN / huge offsets, velocities and uncertainty shapes)
//    and a sequence of states and commands (NaN, Inf, ±1e308, denormals, out-of-range); every
//    Assistant::step must return a finite command inside the acceleration box (the contract of
//    assist/assistant.hpp), whatever the status.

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

inline std::string assistant_step(const std::uint8_t* data, std::size_t size) {
  if (size > 4096) return {};
  Bytes in(data, size);
  assist::Options o;
  o.method = static_cast<assist::Method>(1 + in.byte() % 7);  // svm .. guarded (none is a pass-through)
  static constexpr double kRates[] = {20.0, 30.0, 50.0};
  o.rate = kRates[in.byte() % 3];
  o.horizon = (3 + in.byte() % 18) / o.rate;  // N = 3 .. 20
  const Vec3 a(0.5 + (in.byte() % 8) * 0.4, 0.3 + (in.byte() % 8) * 0.2, 0.5 + (in.byte() % 8) * 0.4);
  o.acceleration = {-a, a};
  const Vec3 v(0.3 + (in.byte() % 8) * 0.25, 0.2 + (in.byte() % 8) * 0.15, 0.3 + (in.byte() % 8) * 0.2);
  o.velocity = {-v, v};
  o.vehicle_radius = 0.1 + (in.byte() % 8) * 0.05;
  o.safety_distance = (in.byte() % 4) * 0.05;
  if (in.byte() % 2 == 1) {
    const double s = 0.01 + (in.byte() % 8) * 0.02;
    o.disturbance = geometry::Ellipsoid3(Vec3::Zero(), Mat3::Identity() * s * s);
  }
  o.max_obstacles = 1 + in.byte() % 8;
  o.deadline_us = 1e9;  // deterministic: no wall-clock time limit
  std::unique_ptr<assist::Assistant> assistant;
  try {
    assistant = std::make_unique<assist::Assistant>(o);
  } catch (const InvalidArgument&) {
    return {};
  }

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
    if (in.byte() % 2) assistant->prepare(obstacles);
  } catch (const InvalidArgument&) {
    // rejected shapes at setup are allowed
  }

  State x;
  x.p_W = in.vec3(-3, 3);
  x.v_W = in.vec3(-2, 2);
  const int steps = 1 + in.byte() % 6;
  double t = 0.0;
  for (int k = 0; k < steps; ++k) {
    const Vec3 a_op = in.vec3(-4, 4);
    std::size_t shown = obstacles.size();
    if (!obstacles.empty() && in.byte() % 4 == 0) shown = in.byte() % obstacles.size();
    const assist::Result r =
        assistant->step(t, x, a_op, std::span<const assist::Obstacle>(obstacles.data(), shown));
    if (!r.a_assisted.allFinite())
      return "step returned a non-finite command (status " + std::string(to_string(r.status)) + ")";
    for (int i = 0; i < 3; ++i) {
      if (r.a_assisted(i) < o.acceleration.lower(i) - 1e-9 ||
          r.a_assisted(i) > o.acceleration.upper(i) + 1e-9)
        return "step returned a command outside the acceleration box (status " +
               std::string(to_string(r.status)) + ")";
    }
    // next state: follow the command, or jump (teleport / NaN) as the bytes say
    if (in.byte() % 3 == 0) {
      x.p_W = in.vec3(-3, 3);
      x.v_W = in.vec3(-2, 2);
    } else if (x.p_W.allFinite() && x.v_W.allFinite()) {
      const double Ts = 1.0 / o.rate;
      x = State::from_stacked(DoubleIntegrator::step(x.stacked(), r.a_assisted, Ts));
    }
    t += in.byte() % 8 == 0 ? in.number(-1, 1) : 1.0 / o.rate;
  }
  return {};
}

}  // namespace safeteleop::fuzz
