#pragma once
// Figures of a run as standalone SVG 1.1 documents (written in C++, no plotting dependency).
//   top_view_svg:       x–y plane like Fig. 5.4/5.6: obstacles (filled polygons: the x–y projection of
//                       each true polytope at its first offset; moving ones also at the snapshot
//                       instants), their inflation by R + d_s (dashed: the projection Minkowski-summed
//                       with a disc, 24-gon), the trajectory (one <polyline class="trajectory">), the
//                       vehicle disc at the snapshot instants (<circle class="vehicle">).
//   commands_svg:       like Fig. 5.5: one panel per axis (x, y, z), each with three polylines
//                       (class operator, corrective, assisted) against t.
//   clearance_svg:      clearance (polyline class="clearance") and the zero line.
//   cycle_histogram_svg: histogram of cycle_us (one <rect class="bar"> per bin, 20 bins).
//   overlay_svg:        several trajectories (one polyline class="trajectory" each) over the obstacles.
// Every element of data carries a class attribute so tests can count them; text is XML-escaped.

#include <string>
#include <vector>

#include "safeteleop/geometry/polytope.hpp"
#include "safeteleop/io/runner.hpp"

namespace safeteleop::io {

[[nodiscard]] std::string top_view_svg(const RunOutput& run);
[[nodiscard]] std::string commands_svg(const RunOutput& run);
[[nodiscard]] std::string clearance_svg(const RunOutput& run);
[[nodiscard]] std::string cycle_histogram_svg(const RunOutput& run, int bins = 20);

struct LabelledTrajectory {
  std::string label;
  std::vector<Vec3> p_W;
};
/// Trajectories over the (static, offset-0) obstacles inflated by `inflation` [m].
[[nodiscard]] std::string overlay_svg(const std::vector<geometry::Polytope>& obstacles, double inflation,
                                      const std::vector<LabelledTrajectory>& trajectories,
                                      const std::string& title);

/// XML escaping of text content and attribute values (& < > " ').
[[nodiscard]] std::string xml_escape(const std::string& text);

}  // namespace safeteleop::io
