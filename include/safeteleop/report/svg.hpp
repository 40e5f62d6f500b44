#pragma once
// Figures of a run as standalone SVG 1.1 documents (written in C++, no plotting dependency).
//   top_view_svg:       x–y plane like Fig. 5.4/5.6: obstacles (filled polygons: the x–y projection of
//                       each true polytope at its first offset; moving ones also at the snapshot
//                       instants), their inflation by R + d_s (dashed: the projection Minkowski-summed
//                       with a disc, 24-gon), the trajectory (one <polyline class="trajectory">), the
//                       vehicle disc at the snapshot instants (<circle class="vehicle">), the first
//                       collision (<path class="collision">).
//   commands_svg:       like Fig. 5.5: one panel per axis (x, y, z), each with three polylines
//                       (class operator, corrective, assisted) against t.
//   clearance_svg:      clearance (polyline class="clearance") and the zero line.
//   cycle_histogram_svg: histogram of cycle_us (one <rect class="bar"> per bin, 20 bins; outliers
//                       beyond 4 × p90 in one <rect class="bar-overflow"> past [0, 2 × p90)); a run
//                       without timing (every cycle_us 0) says so (<text class="no-timing">), no bars.
//   overlay_svg:        several trajectories (one polyline class="trajectory" each) over the obstacles.
// Every element of data carries a class attribute so tests can count them; text is XML-escaped.
// Every figure: data clipped to its axes (<clipPath>), ticks at 1/2/5·10^k with as many decimals as
// the step needs, units in the axis labels, a legend (class legend / legend-swatch), and a method
// drawn in the same colour everywhere (method_color). Labels never overlap each other or a marker
// and stay inside the plot (a label that finds no place is left out). The extent of the top view and
// the overlay ends each trajectory at its first collision (the simulated vehicle passes through). The overlay
// marks where each run came to rest (<rect class="stop">), ended
// (<circle class="end">) and first collided (<path class="collision">, a red cross).

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "safeteleop/flight/runner.hpp"
#include "safeteleop/geometry/polytope.hpp"

namespace safeteleop::report {

[[nodiscard]] std::string top_view_svg(const flight::RunOutput& run);
[[nodiscard]] std::string commands_svg(const flight::RunOutput& run);
[[nodiscard]] std::string clearance_svg(const flight::RunOutput& run);
[[nodiscard]] std::string cycle_histogram_svg(const flight::RunOutput& run, int bins = 20);

struct LabelledTrajectory {
  std::string label;
  std::vector<Vec3> p_W;
  std::optional<Vec3> stop_W;       ///< where the vehicle came to rest for good (absent: it kept moving)
  std::optional<double> stop_t;     ///< s, when
  std::optional<Vec3> collision_W;  ///< the first position with clearance < 0 (absent: none)
  std::optional<double> collision_t;
  std::string color;  ///< stroke colour; empty = method_color(label)
};
/// The trajectory of `run` with its stop (speed < 0.05 m/s from some cycle to the end, for at least
/// 0.5 s) and first collision, labelled and coloured by `label` (a method name).
[[nodiscard]] LabelledTrajectory labelled_trajectory(const flight::RunOutput& run, const std::string& label);

/// The colour of an assistance method in every figure ("none", "svm", ...; others: black).
[[nodiscard]] const char* method_color(std::string_view method) noexcept;

/// Tick values at a 1/2/5·10^k step covering [lo, hi] with about `target` ticks (tests use it).
[[nodiscard]] std::vector<double> nice_ticks(double lo, double hi, int target = 6);
/// Trajectories over the (static, offset-0) obstacles inflated by `inflation` [m].
[[nodiscard]] std::string overlay_svg(const std::vector<geometry::Polytope>& obstacles, double inflation,
                                      const std::vector<LabelledTrajectory>& trajectories,
                                      const std::string& title);

/// XML escaping of text content and attribute values (& < > " ').
[[nodiscard]] std::string xml_escape(const std::string& text);

}  // namespace safeteleop::report
