// The `safeteleop` Python package's native part (pybind11, Debian's pybind11-dev; docs/python.md). Thin:
// every number comes from the C++ API (assist::Assistant, io::load_scenario, flight::run_scenario,
// campaign::run); the package's __init__.py adds the numpy structured array / pandas conversion and the
// docstrings' examples. Errors: safeteleop::InvalidArgument → ValueError with the C++ message (it names the
// field); long runs release the GIL.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "safeteleop/assist/assistant.hpp"
#include "safeteleop/assist/diagnostics.hpp"
#include "safeteleop/campaign/campaign.hpp"
#include "safeteleop/campaign/table.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/core/version.hpp"
#include "safeteleop/flight/runner.hpp"
#include "safeteleop/io/log.hpp"
#include "safeteleop/io/scenario.hpp"

namespace py = pybind11;
using namespace safeteleop;

namespace {

Vec3 vec3(const py::handle& h, const char* field) {
  const auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(h);
  if (!a || a.size() != 3) throw InvalidArgument(std::string(field) + ": must be 3 numbers");
  return {a.at(0), a.at(1), a.at(2)};
}
py::array_t<double> array_of(const Vec3& v) {
  py::array_t<double> a(3);
  for (int i = 0; i < 3; ++i) a.mutable_at(i) = v(i);
  return a;
}
py::array_t<double> rows_of(const std::vector<Vec3>& points) {
  py::array_t<double> a({static_cast<py::ssize_t>(points.size()), py::ssize_t{3}});
  for (std::size_t i = 0; i < points.size(); ++i)
    for (int j = 0; j < 3; ++j) a.mutable_at(i, j) = points[i](j);
  return a;
}
py::array_t<double> shapes_of(const std::vector<Mat3>& shapes) {
  py::array_t<double> a({static_cast<py::ssize_t>(shapes.size()), py::ssize_t{3}, py::ssize_t{3}});
  for (std::size_t i = 0; i < shapes.size(); ++i)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) a.mutable_at(i, r, c) = shapes[i](r, c);
  return a;
}

assist::Box3 box(const py::handle& h, const char* field) {
  if (!py::isinstance<py::sequence>(h) || py::len(h) != 2)
    throw InvalidArgument(std::string(field) + ": must be (lower, upper)");
  const py::sequence t = py::reinterpret_borrow<py::sequence>(h);
  return {vec3(t[0], field), vec3(t[1], field)};
}

/// assist::Options from keyword arguments (the names are Options' fields; unknown ones are errors).
assist::Options options_from(const py::kwargs& kw) {
  assist::Options o;
  for (const auto& [key_handle, value] : kw) {
    const std::string key = py::str(key_handle);
    if (key == "method") {
      o.method = assist::parse_method(py::str(value).cast<std::string>(), "method");
    } else if (key == "rate") {
      o.rate = value.cast<double>();
    } else if (key == "horizon") {
      o.horizon = value.cast<double>();
    } else if (key == "acceleration") {
      o.acceleration = box(value, "acceleration");
    } else if (key == "velocity") {
      o.velocity = box(value, "velocity");
    } else if (key == "vehicle_radius") {
      o.vehicle_radius = value.cast<double>();
    } else if (key == "safety_distance") {
      o.safety_distance = value.cast<double>();
    } else if (key == "comfort_margin") {
      o.comfort_margin = value.cast<double>();
    } else if (key == "deadline_us") {
      o.deadline_us = value.cast<double>();
    } else if (key == "max_obstacles") {
      o.max_obstacles = value.cast<int>();
    } else {
      throw InvalidArgument(
          key +
          ": unknown option (method, rate, horizon, acceleration, velocity, vehicle_radius, "
          "safety_distance, comfort_margin, deadline_us, max_obstacles)");
    }
  }
  return o;
}

/// An assistant with the obstacle shapes it was given (the Python side keeps them alive here).
class PyAssistant {
 public:
  explicit PyAssistant(const assist::Options& options) : assistant_(options) {}

  py::dict step(double t, const py::handle& p, const py::handle& v, const py::handle& a_operator,
                const py::list& obstacles) {
    State x;
    x.p_W = vec3(p, "p");
    x.v_W = vec3(v, "v");
    const Vec3 a = vec3(a_operator, "a_operator");
    shapes_.clear();
    shapes_.reserve(obstacles.size());
    std::vector<assist::Obstacle> list;
    for (std::size_t i = 0; i < obstacles.size(); ++i) {
      const py::handle o = obstacles[i];
      const std::string field = "obstacles[" + std::to_string(i) + "]";
      py::handle vertices = o;
      assist::Obstacle ob;
      ob.id = static_cast<int>(i);
      if (py::isinstance<py::dict>(o)) {
        const py::dict d = py::reinterpret_borrow<py::dict>(o);
        if (!d.contains("vertices")) throw InvalidArgument(field + ".vertices: missing");
        vertices = d["vertices"];
        if (d.contains("offset")) ob.offset_W = vec3(d["offset"], (field + ".offset").c_str());
        if (d.contains("velocity")) ob.velocity_W = vec3(d["velocity"], (field + ".velocity").c_str());
        if (d.contains("id")) ob.id = d["id"].cast<int>();
      }
      const auto V = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(vertices);
      if (!V || V.ndim() != 2 || V.shape(1) != 3 || V.shape(0) < 4)
        throw InvalidArgument(field + ": vertices must be an (n, 3) array with n >= 4");
      std::vector<Vec3> points;
      for (py::ssize_t r = 0; r < V.shape(0); ++r) points.emplace_back(V.at(r, 0), V.at(r, 1), V.at(r, 2));
      try {
        shapes_.push_back(geometry::Polytope::from_vertices(std::span<const Vec3>(points)));
      } catch (const InvalidArgument& e) {
        throw InvalidArgument(field + ": " + e.what());
      }
      list.push_back(ob);
    }
    for (std::size_t i = 0; i < list.size(); ++i) list[i].shape = &shapes_[i];
    const assist::Result r = assistant_.step(t, x, a, list);
    const assist::Diagnostics& d = assistant_.diagnostics();
    py::dict out;
    out["a_assisted"] = array_of(r.a_assisted);
    out["a_corrective"] = array_of(r.a_corrective);
    out["status"] = std::string(assist::to_string(r.status));
    out["notes"] = r.notes;
    out["active_obstacles"] = r.active_obstacles;
    out["qp_iterations"] = r.qp_iterations;
    out["plan"] = d.plan_valid ? rows_of(d.planned_p) : rows_of({});
    py::list halfspaces;
    for (int k = 1; k <= d.horizon; ++k) {
      const auto rows = d.step_halfspaces(k);
      py::array_t<double> h({static_cast<py::ssize_t>(rows.size()), py::ssize_t{4}});
      for (std::size_t i = 0; i < rows.size(); ++i) {
        for (int j = 0; j < 3; ++j) h.mutable_at(i, j) = rows[i].a(j);
        h.mutable_at(i, 3) = rows[i].b - rows[i].margin;  // a·p[k] <= this
      }
      halfspaces.append(h);
    }
    out["halfspaces"] = halfspaces;
    out["reach_center"] = d.reach_valid ? rows_of(d.reach_center) : rows_of({});
    out["reach_shape"] = d.reach_valid ? shapes_of(d.reach_shape) : shapes_of({});
    out["times_us"] = r.times.total_us;
    return out;
  }
  void reset() { assistant_.reset(); }
  [[nodiscard]] std::string method() const { return assist::to_string(assistant_.options().method); }
  [[nodiscard]] double rate() const { return assistant_.options().rate; }

 private:
  assist::Assistant assistant_;
  std::vector<geometry::Polytope> shapes_;
};

py::dict run_dict(const flight::RunOutput& run) {
  const std::size_t n = run.log.size();
  py::dict columns;
  const auto column = [&](const char* name, auto get) {
    py::array_t<double> a(static_cast<py::ssize_t>(n));
    for (std::size_t i = 0; i < n; ++i) a.mutable_at(i) = get(run.log[i]);
    columns[name] = a;
  };
  column("t", [](const io::LogRow& r) { return r.t; });
  const char* p[] = {"px", "py", "pz"};
  const char* v[] = {"vx", "vy", "vz"};
  const char* ah[] = {"ahx", "ahy", "ahz"};
  const char* ax[] = {"ax", "ay", "az"};
  for (int i = 0; i < 3; ++i) {
    column(p[i], [i](const io::LogRow& r) { return r.state.p_W(i); });
    column(v[i], [i](const io::LogRow& r) { return r.state.v_W(i); });
    column(ah[i], [i](const io::LogRow& r) { return r.a_operator(i); });
    column(ax[i], [i](const io::LogRow& r) { return r.a_assisted(i); });
  }
  column("cycle_us", [](const io::LogRow& r) { return r.cycle_us; });
  column("clearance", [](const io::LogRow& r) { return r.clearance; });
  column("clearance_min", [](const io::LogRow& r) { return r.clearance_min; });
  column("active", [](const io::LogRow& r) { return static_cast<double>(r.active_obstacles); });
  py::list status;
  for (const io::LogRow& r : run.log) status.append(std::string(assist::to_string(r.status)));
  columns["status"] = status;
  py::dict out;
  out["columns"] = columns;
  out["summary_json"] = io::summary_to_json(run.summary).dump();
  out["seed"] = run.seed;
  out["scenario"] = run.scenario.name;
  out["method"] = std::string(assist::to_string(run.scenario.assist.method));
  return out;
}

flight::RunOutput fly(const std::string& path, const std::optional<std::string>& method,
                      const std::optional<std::uint64_t>& seed, const std::optional<double>& duration,
                      bool timing) {
  const io::Scenario scenario = io::load_scenario(path);
  flight::RunOptions o;
  if (method) o.method = assist::parse_method(*method, "method");
  o.seed = seed;
  o.duration = duration;
  o.record_timing = timing;
  py::gil_scoped_release release;  // the flight is pure C++
  return flight::run_scenario(scenario, o);
}

}  // namespace

PYBIND11_MODULE(_safeteleop, m) {
  m.doc() = "safeteleop's native module (use the `safeteleop` package).";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InvalidArgument& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });
  m.attr("__version__") = std::string(version());
  m.attr("methods") = [] {
    std::vector<std::string> names;
    for (const assist::Method x : assist::kAllMethods) names.emplace_back(assist::to_string(x));
    return names;
  }();

  py::class_<PyAssistant>(m, "Assistant")
      .def(py::init([](const py::kwargs& kw) { return PyAssistant(options_from(kw)); }))
      .def_static(
          "from_scenario",
          [](const std::string& path) { return PyAssistant(io::load_scenario(path).assist); },
          py::arg("path"))
      .def("step", &PyAssistant::step, py::arg("t"), py::arg("p"), py::arg("v"), py::arg("a_operator"),
           py::arg("obstacles") = py::list())
      .def("reset", &PyAssistant::reset)
      .def_property_readonly("method", &PyAssistant::method)
      .def_property_readonly("rate", &PyAssistant::rate);

  m.def(
      "load_scenario",
      [](const std::string& path) {
        const io::Scenario s = io::load_scenario(path);
        py::dict d;
        d["name"] = s.name;
        d["description"] = s.description;
        d["duration"] = s.duration;
        d["seed"] = s.seed;
        d["method"] = std::string(assist::to_string(s.assist.method));
        d["rate"] = s.assist.rate;
        d["horizon"] = s.assist.horizon;
        d["vehicle_radius"] = s.vehicle.radius;
        d["acceleration"] =
            py::make_tuple(array_of(s.assist.acceleration.lower), array_of(s.assist.acceleration.upper));
        d["velocity"] = py::make_tuple(array_of(s.assist.velocity.lower), array_of(s.assist.velocity.upper));
        py::list obstacles;
        for (const io::ObstacleSpec& o : s.obstacles) {
          py::dict od;
          od["name"] = o.name;
          const geometry::Polytope P = io::make_polytope(o);
          std::vector<Vec3> V;
          for (int j = 0; j < P.num_vertices(); ++j) V.push_back(P.vertices().col(j));
          od["vertices"] = rows_of(V);
          od["moving"] = o.motion.has_value();
          obstacles.append(od);
        }
        d["obstacles"] = obstacles;
        d["warnings"] = s.warnings;
        return d;
      },
      py::arg("path"));
  m.def(
      "run",
      [](const std::string& path, const std::optional<std::string>& method,
         const std::optional<std::uint64_t>& seed, const std::optional<double>& duration,
         bool timing) { return run_dict(fly(path, method, seed, duration, timing)); },
      py::arg("path"), py::arg("method") = py::none(), py::arg("seed") = py::none(),
      py::arg("duration") = py::none(), py::arg("timing") = false);
  m.def(
      "campaign",
      [](std::int64_t runs, std::uint64_t seed, const std::vector<std::string>& methods, double duration,
         int threads, const std::string& out) {
        campaign::RunSettings settings;
        settings.options.runs = runs;
        settings.options.seed = seed;
        settings.options.duration = duration;
        settings.options.record_timing = false;
        settings.options.methods.clear();
        for (const std::string& name : methods)
          settings.options.methods.push_back(assist::parse_method(name, "methods"));
        settings.threads = threads;
        campaign::Result result;
        {
          py::gil_scoped_release release;
          result = campaign::run(settings, std::filesystem::path(out));
        }
        py::dict d;
        d["table_json"] = campaign::table_to_json(result.table).dump();
        d["markdown"] = result.markdown;
        d["errors"] = result.errors;
        d["scenarios"] = result.scenarios;
        return d;
      },
      py::arg("runs"), py::arg("seed") = 1,
      py::arg("methods") = std::vector<std::string>{"terminal", "tube", "guarded"}, py::arg("duration") = 8.0,
      py::arg("threads") = 0, py::arg("out"));
}
