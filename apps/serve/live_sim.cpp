// The live flight of `safeteleop serve`: see live_sim.hpp.
#include "live_sim.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <limits>
#include <utility>

#include <Eigen/Eigenvalues>
#include <nlohmann/json.hpp>

#include "safeteleop/assist/diagnostics.hpp"
#include "safeteleop/core/clock.hpp"
#include "safeteleop/core/error.hpp"
#include "safeteleop/flight/runner.hpp"
#include "safeteleop/io/log.hpp"
#include "safeteleop/operator/hmi.hpp"
#include "safeteleop/report/mcap_log.hpp"
#include "safeteleop/report/report.hpp"

namespace safeteleop::serve {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

json vec(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

/// L with L Lᵀ = Q (Q symmetric PSD): E(c, Q) = { c + L u : |u| <= 1 }; row-major, 9 numbers.
json ellipsoid_transform(const Mat3& Q) {
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(0.5 * (Q + Q.transpose()));
  const Mat3 L = eig.eigenvectors() * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
  json out = json::array();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out.push_back(L(r, c));
  return out;
}

const char* hud_status(assist::Status s) noexcept {
  switch (s) {
    case assist::Status::inactive:
      return "inactive";
    case assist::Status::limited:
      return "limited";  // a limit clip (velocity / input box), no obstacle in reach
    case assist::Status::monitoring:
      return "monitoring";  // obstacles near, the command passes through
    case assist::Status::correcting:
      return "correcting";
    case assist::Status::fallback_previous_plan:
    case assist::Status::fallback_previous_region:
      return "fallback";
    case assist::Status::braking:
    case assist::Status::invalid_input:
    case assist::Status::tightening_empty:
      return "braking";
  }
  return "inactive";
}

/// Per-axis half-width of a box that contains 0 (the smaller side), at least 1e-6.
Vec3 half_width(const assist::Box3& box) { return (-box.lower).cwiseMin(box.upper).cwiseMax(1e-6); }

flight::FlightOptions live_flight_options() {
  flight::FlightOptions o;
  o.endless = true;
  o.record_timing = true;
  o.record_obstacle_log = true;
  o.record_physics_positions = true;
  return o;
}

std::map<std::string, std::string> list_scenarios(const fs::path& first) {
  std::map<std::string, std::string> names;
  std::error_code ec;
  const fs::path dir = first.has_parent_path() ? first.parent_path() : fs::path(".");
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->path().extension() == ".yaml" && valid_scenario_name(it->path().stem().string()))
      names[it->path().stem().string()] = it->path().string();
  }
  names[first.stem().string()] = first.string();
  return names;
}

double unix_ms() {
  return std::chrono::duration<double, std::milli>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::shared_ptr<const std::string> shared(std::string s) {
  return std::make_shared<const std::string>(std::move(s));
}

/// JSON text of `j`; a string that is not UTF-8 (the loader refuses them, this is the last line of
/// defence) is written with U+FFFD instead of throwing on the sim thread.
std::string dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

/// |a_c| above which the assistant counts as changing the command (the page's cue uses the same).
constexpr double kCorrectingThreshold = 0.02;  // m/s²

void print_warnings(const io::Scenario& scenario, const std::string& file) {
  for (const std::string& w : scenario.warnings)
    std::cerr << "[serve] warning: " << file << ": " << w << '\n';
}

}  // namespace

LiveSim::LiveSim(LiveOptions options, Broadcast broadcast, Reply reply)
    : options_(std::move(options)), broadcast_(std::move(broadcast)), reply_(std::move(reply)) {
  const io::Scenario scenario = io::load_scenario(options_.scenario_path);
  print_warnings(scenario, options_.scenario_path);
  flight_ = std::make_unique<flight::Flight>(scenario, live_flight_options());
  scenario_name_ = fs::path(options_.scenario_path).stem().string();
  restart_mapping();
  catalogue_ = list_scenarios(fs::path(options_.scenario_path));
  rebuild_hello();
}

LiveSim::~LiveSim() { stop(); }

void LiveSim::start() {
  if (thread_.joinable()) return;
  {
    std::lock_guard lock(wake_mutex_);
    stopping_ = false;
  }
  thread_ = std::thread([this] { run(); });
}

void LiveSim::stop() {
  {
    std::lock_guard lock(wake_mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
  for (std::thread& w : writers_) {
    if (w.joinable()) w.join();
  }
  writers_.clear();
}

void LiveSim::on_input(std::uint64_t client, const ClientMessage& m) {
  std::lock_guard lock(input_mutex_);
  // A page's input replaces the current one (several pages: the latest message wins).
  input_.h = m.h;
  input_.seq = m.seq;
  input_.client = client;
  input_.source = m.source;
  input_.stop = input_.stop || m.stop;
  input_.received_ns = monotonic_ns();
  input_.received_unix_ms = unix_ms();
}

void LiveSim::on_command(std::uint64_t client, const ClientMessage& m) {
  std::lock_guard lock(input_mutex_);
  commands_.push_back({client, m});
}

void LiveSim::on_disconnect(std::uint64_t client) {
  std::lock_guard lock(input_mutex_);
  if (input_.client == client) {
    input_.h.setZero();
    input_.received_ns = 0;
  }
}

std::shared_ptr<const std::string> LiveSim::hello() const {
  std::lock_guard lock(flight_mutex_);
  return hello_;
}

std::string LiveSim::log_csv() const {
  std::vector<io::LogRow> rows;
  {
    std::lock_guard lock(flight_mutex_);
    rows = flight_->log();
  }
  return io::log_csv(rows);
}

std::string LiveSim::summary_json() const {
  io::Summary s;
  {
    std::lock_guard lock(flight_mutex_);
    s = flight_->summary();
  }
  return io::summary_to_json(s).dump(2, ' ', false, json::error_handler_t::replace) + "\n";
}

LiveStats LiveSim::stats() const { return {cycles_.load(), overruns_.load(), commands_applied_.load()}; }

void LiveSim::send_error(std::uint64_t client, const std::string& reason) {
  std::cerr << "[serve] command from client " << client << " failed: " << reason << '\n';
  reply_(client, shared(dump(json{{"type", "error"}, {"reason", reason}})));
}

// Called with flight_mutex_ held.
void LiveSim::rebuild_hello() {
  const io::Scenario& sc = flight_->scenario();
  json j;
  j["type"] = "hello";
  j["scenario"] = {{"name", sc.name}, {"file", scenario_name_}, {"description", sc.description}};
  json names = json::array();
  for (const auto& [name, path] : catalogue_) names.push_back(name);
  j["scenarios"] = names;
  json methods = json::array();
  for (const assist::Method method : assist::kAllMethods) methods.push_back(assist::to_string(method));
  j["methods"] = methods;
  j["method"] = assist::to_string(flight_->method());
  j["mapping"] = to_string(mapping_);
  j["paused"] = paused_;
  j["Ts"] = flight_->Ts();
  j["horizon"] = sc.assist.horizon;
  j["radius"] = sc.vehicle.radius;
  j["safety_distance"] = sc.assist.safety_distance;
  j["limits"] = {
      {"acceleration",
       {{"lower", vec(sc.assist.acceleration.lower)}, {"upper", vec(sc.assist.acceleration.upper)}}},
      {"velocity", {{"lower", vec(sc.assist.velocity.lower)}, {"upper", vec(sc.assist.velocity.upper)}}}};
  j["initial"] = vec(sc.vehicle.initial.p_W);
  json obstacles = json::array();
  Vec3 lo = sc.vehicle.initial.p_W, hi = sc.vehicle.initial.p_W;
  for (std::size_t i = 0; i < flight_->obstacles().size(); ++i) {
    const geometry::Polytope& P = flight_->obstacles()[i];
    json vertices = json::array();
    for (int c = 0; c < P.num_vertices(); ++c) {
      const Vec3 v = P.vertices().col(c);
      vertices.push_back(vec(v));
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
    obstacles.push_back({{"name", flight_->obstacle_names()[i]},
                         {"vertices", vertices},
                         {"moving", sc.obstacles[i].motion.has_value()}});
  }
  j["obstacles"] = obstacles;
  j["bounds"] = {{"min", vec(lo)}, {"max", vec(hi)}};
  if (sc.goal) {
    j["goal"] = {{"position", vec(sc.goal->position)}, {"tolerance", sc.goal->tolerance}};
  } else {
    j["goal"] = nullptr;
  }
  hello_ = shared(dump(j));
}

// Called with flight_mutex_ held.
void LiveSim::apply(const Command& command) {
  const ClientMessage& m = command.message;
  ++commands_applied_;
  switch (m.type) {
    case ClientMessage::Type::method:
      try {
        flight_->set_method(m.method);
        std::cerr << "[serve] method " << assist::to_string(m.method) << '\n';
      } catch (const std::exception& e) {
        send_error(command.client, std::string("method: ") + e.what());
      }
      break;
    case ClientMessage::Type::pause:
      paused_ = m.paused;
      break;
    case ClientMessage::Type::reset:
      flight_->reset();
      min_clearance_ = std::numeric_limits<double>::infinity();
      restart_mapping();
      break;
    case ClientMessage::Type::load: {
      const auto it = catalogue_.find(m.scenario);
      if (it == catalogue_.end()) {
        send_error(command.client, "load: no shipped scenario named '" + m.scenario + "'");
        break;
      }
      try {
        const io::Scenario scenario = io::load_scenario(it->second);
        print_warnings(scenario, it->second);
        auto flight = std::make_unique<flight::Flight>(scenario, live_flight_options());
        flight_ = std::move(flight);
        scenario_name_ = it->first;
        min_clearance_ = std::numeric_limits<double>::infinity();
        restart_mapping();
        std::cerr << "[serve] loaded scenario " << it->first << '\n';
      } catch (const std::exception& e) {
        // The page gets no part of the message: it may quote the file (a symlink to any file).
        std::cerr << "[serve] load " << it->first << " failed: " << e.what() << '\n';
        send_error(command.client,
                   "load: scenario '" + it->first +
                       "' is not a valid scenario file (the reason is printed on the server's "
                       "console); the current flight goes on");
      }
      break;
    }
    case ClientMessage::Type::mapping:
      mapping_ = m.mapping;
      restart_mapping();
      break;
    case ClientMessage::Type::save: {
      auto run = std::make_shared<flight::RunOutput>(flight::output_of(*flight_));
      const std::time_t now = std::time(nullptr);
      std::tm utc{};
      gmtime_r(&now, &utc);
      char stamp[32];
      std::strftime(stamp, sizeof stamp, "%Y%m%d-%H%M%S", &utc);
      const std::string dir = options_.out_dir + "/" + scenario_name_ + "-" + run->summary.method + "-" +
                              stamp + "-" + std::to_string(commands_applied_.load());
      const std::uint64_t client = command.client;
      writers_.emplace_back([this, run, dir, client] {
        try {
          std::vector<std::string> files = report::write_run(*run, dir);
          (void)report::write_mcap(*run, dir + "/flight.mcap");  // Foxglove / Lichtblick (docs/mcap.md)
          files.push_back(dir + "/flight.mcap");
          std::cerr << "[serve] saved " << run->log.size() << " cycles to " << dir << '\n';
          reply_(client, shared(dump(json{{"type", "saved"}, {"dir", dir}, {"files", files}})));
        } catch (const std::exception& e) {
          send_error(client, std::string("save: ") + e.what());
        }
      });
      break;
    }
    case ClientMessage::Type::input:
      break;
  }
}

// Called with flight_mutex_ held: a new flight, reset or mapping starts the mapping from rest.
void LiveSim::restart_mapping() {
  handle_.setZero();
  operators::HmiOptions o;
  o.type = operators::HmiMappingType::kVelocity;
  o.gain = 1.0;  // applied to k_m ⊙ h, so that a = k_m (h[k] − h[k−1]) / Ts per axis
  o.sample_time = flight_->Ts();
  hmi_ = std::make_unique<operators::HmiMapping>(o);
  (void)hmi_->map(Vec3::Zero());  // the first sample only stores h[−1] = 0
}

// Called with flight_mutex_ held: the HMI mapping of the header comment.
Vec3 LiveSim::operator_command(const Input& input) {
  const io::Scenario& sc = flight_->scenario();
  const assist::Box3& box = sc.assist.acceleration;
  const Vec3 a_max = half_width(box);
  const Vec3 v_max = half_width(sc.assist.velocity);
  const double Ts = flight_->Ts();
  const bool fresh =
      input.received_ns != 0 &&
      static_cast<double>(monotonic_ns() - input.received_ns) * 1e-9 <= options_.input_timeout_s;
  const Vec3 target = fresh ? input.h : Vec3::Zero();
  const Vec3 v = flight_->true_state().v_W;
  switch (mapping_) {
    case Mapping::position:
      handle_ = target;
      return a_max.cwiseProduct(handle_);
    case Mapping::velocity: {
      constexpr double kReferenceFraction = 0.8, kTau = 1.0;  // [-], [s]
      handle_ = target;
      const Vec3 v_ref = kReferenceFraction * v_max.cwiseProduct(target);
      return ((v_ref - v) / kTau).cwiseMax(box.lower).cwiseMin(box.upper);
    }
    case Mapping::rate: {
      const Vec3 k_m = v_max;
      if (input.stop) {
        handle_ = v.cwiseQuotient(k_m).cwiseMax(-1.0).cwiseMin(1.0);
        hmi_->reset();
        (void)hmi_->map(k_m.cwiseProduct(handle_));
      }
      // (3.14) by the backward difference (operators::HmiMapping), the handle's rate limited to
      // a_max / k_m so that a_h stays inside the acceleration box.
      const Vec3 step = a_max.cwiseQuotient(k_m) * Ts;
      handle_ += (target - handle_).cwiseMax(-step).cwiseMin(step);
      return hmi_->map(k_m.cwiseProduct(handle_));
    }
  }
  return Vec3::Zero();
}

// Called with flight_mutex_ held.
std::string LiveSim::frame(const Input& input) const {
  const flight::Flight& f = *flight_;
  const State x = f.true_state();
  json j;
  j["type"] = "state";
  j["t"] = f.t();
  j["cycle"] = f.cycles();
  j["input_seq"] = input.seq;
  j["input_received_unix_ms"] = input.received_unix_ms;
  j["frame_unix_ms"] = unix_ms();
  j["paused"] = paused_;
  j["method"] = assist::to_string(f.method());
  j["mapping"] = to_string(mapping_);
  j["source"] = to_string(input.source);
  j["p"] = vec(x.p_W);
  j["v"] = vec(x.v_W);
  j["speed"] = x.v_W.norm();
  j["clearance"] = f.clearance();
  j["handle"] = vec(handle_);
  if (f.log().empty()) {
    j["status"] = "inactive";
    j["hud_status"] = "inactive";
    j["a_operator"] = vec(Vec3::Zero());
    j["a_assisted"] = vec(Vec3::Zero());
    j["a_corrective"] = vec(Vec3::Zero());
    j["cycle_us"] = 0.0;
    j["clearance_min"] = f.clearance();
    j["active"] = 0;
  } else {
    const io::LogRow& row = f.log().back();
    j["status"] = assist::to_string(row.status);
    // "correcting" only while the command is changed: a QP whose answer equals the operator's
    // command is the assistant watching, not correcting.
    const bool changes = (row.a_assisted - row.a_operator).norm() > kCorrectingThreshold;
    j["hud_status"] =
        row.status == assist::Status::correcting && !changes ? "inactive" : hud_status(row.status);
    j["a_operator"] = vec(row.a_operator);
    j["a_assisted"] = vec(row.a_assisted);
    j["a_corrective"] = vec(row.a_assisted - row.a_operator);
    j["cycle_us"] = row.cycle_us;
    j["clearance_min"] = min_clearance_;
    j["active"] = row.active_obstacles;
  }
  if (f.obstacles_move()) {
    json offsets = json::array();
    for (std::size_t i = 0; i < f.obstacles().size(); ++i) offsets.push_back(vec(f.obstacle_offset(i)));
    j["obstacle_offsets"] = offsets;
  }
  json planes = json::array(), plan = json::array(), reach = json::array(), rpi = json::array();
  if (const assist::Diagnostics* d = f.diagnostics()) {
    if (d->horizon >= 1 && !d->halfspace_count.empty()) {
      for (const assist::DiagnosticHalfspace& hs : d->step_halfspaces(1))
        planes.push_back({{"a", vec(hs.a)}, {"b", hs.b - hs.margin}, {"id", hs.obstacle_id}});
    }
    if (d->plan_valid) {
      for (const Vec3& p : d->planned_p) plan.push_back(vec(p));
    }
    const int N = d->horizon;
    auto sets = [N](bool valid, const std::vector<Vec3>& c, const std::vector<Mat3>& Q, json& out) {
      if (!valid) return;
      for (int k : {N / 4, N / 2, (3 * N) / 4, N}) {
        if (k < 1 || k >= static_cast<int>(c.size()) || k >= static_cast<int>(Q.size())) continue;
        const auto i = static_cast<std::size_t>(k);
        out.push_back({{"k", k}, {"c", vec(c[i])}, {"L", ellipsoid_transform(Q[i])}});
      }
    };
    sets(d->reach_valid, d->reach_center, d->reach_shape, reach);
    sets(d->rpi_valid, d->rpi_center, d->rpi_shape, rpi);
    j["qp_iterations"] = d->qp_iterations;
  }
  j["planes"] = planes;
  j["plan"] = plan;
  j["reach"] = reach;
  j["rpi"] = rpi;
  j["overruns"] = overruns_.load();
  return dump(j);
}

void LiveSim::run() {
  using clock = std::chrono::steady_clock;
  auto next = clock::now();
  for (;;) {
    std::vector<Command> commands;
    Input input;
    {
      std::lock_guard lock(input_mutex_);
      commands.swap(commands_);
      input = input_;
      input_.stop = false;
    }
    std::shared_ptr<const std::string> state, hello;
    double Ts = 1.0 / 30.0;
    {
      std::lock_guard lock(flight_mutex_);
      // Nothing a page sends or a file holds may end the sim thread (std::terminate): a failed
      // command is reported and the flight goes on.
      try {
        for (const Command& c : commands) apply(c);
        if (!commands.empty()) {
          rebuild_hello();
          hello = hello_;
        }
      } catch (const std::exception& e) {
        std::cerr << "[serve] command failed: " << e.what() << '\n';
      }
      if (!paused_) {
        const Vec3 a_operator = operator_command(input);
        const io::LogRow& row = flight_->step_cycle(a_operator);
        min_clearance_ = std::min(min_clearance_, row.clearance_min);
        ++cycles_;
      }
      try {
        state = shared(frame(input));
      } catch (const std::exception& e) {
        std::cerr << "[serve] state frame failed: " << e.what() << '\n';
      }
      Ts = flight_->Ts();
    }
    if (hello) broadcast_(hello, false);
    if (state) broadcast_(state, true);

    next += std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(Ts));
    const auto now = clock::now();
    if (now > next + std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(Ts))) {
      ++overruns_;  // behind by more than a period: start again from now rather than rush
      next = now;
    }
    std::unique_lock lock(wake_mutex_);
    if (wake_.wait_until(lock, next, [this] { return stopping_; })) return;
  }
}

}  // namespace safeteleop::serve
