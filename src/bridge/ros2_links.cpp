#include "safeteleop/bridge/ros2_links.hpp"

#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <span>
#include <vector>

#include "dds_entities.hpp"
#include "safeteleop/core/error.hpp"

namespace safeteleop::bridge {

namespace {

using JoyMsg = sensor_msgs_msg_dds__Joy_;
using AccelMsg = geometry_msgs_msg_dds__AccelStamped_;
using OdomMsg = nav_msgs_msg_dds__Odometry_;
using DiagArrayMsg = diagnostic_msgs_msg_dds__DiagnosticArray_;
using DiagStatusMsg = diagnostic_msgs_msg_dds__DiagnosticStatus_;
using KeyValueMsg = diagnostic_msgs_msg_dds__KeyValue_;

bool same_frame(const char* got, const std::string& want) noexcept {
  return got != nullptr && std::strcmp(got, want.c_str()) == 0;
}

/// Orders stamped samples of one publisher: the outcome of a new stamp against the newest accepted one.
enum class Order : std::uint8_t { newer, restart, duplicate, older };
Order order(double stamp, double last, double restart_threshold) noexcept {
  if (stamp == 0.0 || last == kNever) return Order::newer;  // unstamped or first: by arrival
  if (stamp > last) return Order::newer;
  if (stamp == last) return Order::duplicate;
  return last - stamp > restart_threshold ? Order::restart : Order::older;
}

/// Counts the outcome; true when the sample is to be accepted.
bool admit(Order o, LinkCounters& c) noexcept {
  switch (o) {
    case Order::newer:
      return true;
    case Order::restart:
      ++c.restarts;
      return true;
    case Order::duplicate:
      ++c.duplicates;
      return false;
    case Order::older:
      ++c.out_of_order;
      return false;
  }
  return false;
}

void check_restart_threshold(double value, std::string_view field) {
  require(std::isfinite(value) && value > 0.0, field, "must be > 0", value);
}

}  // namespace

const char* to_string(Ros2PilotInput input) noexcept {
  switch (input) {
    case Ros2PilotInput::joy:
      return "joy";
    case Ros2PilotInput::accel:
      return "accel";
  }
  return "?";
}

// ---- pilot ----

void Ros2PilotOptions::validate() const {
  for (const auto& [axis, field] : {std::pair{&forward, "pilot.axes.forward"},
                                    std::pair{&left, "pilot.axes.left"}, std::pair{&up, "pilot.axes.up"}})
    require(axis->index >= 0 && axis->index < 64, field, "must be a Joy axis index in [0, 63]", axis->index);
  require(hold_button >= -1 && hold_button < 64, "pilot.hold_button", "must be -1 (none) or in [0, 63]",
          hold_button);
  require(!frame_id.empty(), "pilot.frame_id", "must not be empty");
  check_restart_threshold(restart_threshold, "pilot.restart_threshold");
  check_ros_topic_name(topic, "pilot.topic");
}

struct Ros2PilotLink::Impl {
  std::shared_ptr<DdsParticipant> participant;  // first: destroyed after the readers
  std::unique_ptr<dds::Reader<JoyMsg>> joy;
  std::unique_ptr<dds::Reader<AccelMsg>> accel;
};

Ros2PilotLink::Ros2PilotLink(std::shared_ptr<DdsParticipant> participant, const Ros2PilotOptions& options)
    : impl_(std::make_unique<Impl>()), options_(options) {
  options_.validate();
  require(participant != nullptr, "pilot", "a DDS participant is required");
  topic_ = participant->dds_topic(options_.topic, "pilot.topic");
  if (options_.input == Ros2PilotInput::joy) {
    impl_->joy = std::make_unique<dds::Reader<JoyMsg>>(*participant, topic_, options_.qos, "pilot.topic");
  } else {
    impl_->accel = std::make_unique<dds::Reader<AccelMsg>>(*participant, topic_, options_.qos, "pilot.topic");
  }
  impl_->participant = std::move(participant);
}

Ros2PilotLink::~Ros2PilotLink() = default;

int Ros2PilotLink::matched() const noexcept {
  return impl_->joy ? impl_->joy->matched() : impl_->accel->matched();
}

void Ros2PilotLink::poll(double now, PilotSample& newest) noexcept {
  if (impl_->joy) {
    while (const JoyMsg* m = impl_->joy->take()) {
      ++counters_.datagrams;
      const double stamp = dds::seconds(m->header.stamp);
      Vec3 stick;
      bool valid = true;
      const JoyAxis* axes[3] = {&options_.forward, &options_.left, &options_.up};
      for (int i = 0; i < 3; ++i) {
        const auto index = static_cast<std::uint32_t>(axes[i]->index);
        if (index >= m->axes._length) {
          valid = false;
          break;
        }
        const float value = m->axes._buffer[index];
        if (!std::isfinite(value) || std::fabs(value) > 1.0F + 1e-3F) {
          valid = false;
          break;
        }
        stick[i] = std::clamp(static_cast<double>(axes[i]->negate ? -value : value), -1.0, 1.0);
      }
      bool hold = false;
      if (options_.hold_button >= 0) {
        const auto b = static_cast<std::uint32_t>(options_.hold_button);
        if (b < m->buttons._length) hold = m->buttons._buffer[b] != 0;
      }
      if (!valid) {
        ++counters_.invalid_values;
        continue;
      }
      if (!admit(order(stamp, last_stamp_, options_.restart_threshold), counters_)) continue;
      last_stamp_ = stamp == 0.0 ? last_stamp_ : stamp;
      newest.stick = stick;
      newest.acceleration = false;
      newest.hold = hold;
      newest.t_received = now;
      ++newest.samples;
      ++counters_.accepted;
    }
  } else {
    while (const AccelMsg* m = impl_->accel->take()) {
      ++counters_.datagrams;
      if (!same_frame(m->header.frame_id, options_.frame_id)) {
        ++counters_.wrong_frame;
        continue;
      }
      const Vec3 a(m->accel.linear.x, m->accel.linear.y, m->accel.linear.z);
      if (!a.allFinite()) {
        ++counters_.invalid_values;
        continue;
      }
      const double stamp = dds::seconds(m->header.stamp);
      if (!admit(order(stamp, last_stamp_, options_.restart_threshold), counters_)) continue;
      last_stamp_ = stamp == 0.0 ? last_stamp_ : stamp;
      newest.acceleration = true;
      newest.a_W = a;
      newest.stick.setZero();
      newest.hold = false;
      newest.t_received = now;
      ++newest.samples;
      ++counters_.accepted;
    }
  }
}

// ---- vehicle ----

void Ros2VehicleOptions::validate() const {
  require(!world_frame.empty(), "vehicle.world_frame", "must not be empty");
  check_ros_topic_name(odom_topic, "vehicle.odom_topic");
  check_ros_topic_name(accel_topic, "vehicle.accel_topic");
  check_restart_threshold(restart_threshold, "vehicle.restart_threshold");
}

struct Ros2VehicleLink::Impl {
  std::shared_ptr<DdsParticipant> participant;
  std::unique_ptr<dds::Reader<OdomMsg>> odom;
  std::unique_ptr<dds::Writer<AccelMsg>> accel;
  AccelMsg out{};
};

Ros2VehicleLink::Ros2VehicleLink(std::shared_ptr<DdsParticipant> participant,
                                 const Ros2VehicleOptions& options)
    : impl_(std::make_unique<Impl>()), options_(options) {
  options_.validate();
  require(participant != nullptr, "vehicle", "a DDS participant is required");
  impl_->odom = std::make_unique<dds::Reader<OdomMsg>>(
      *participant, participant->dds_topic(options_.odom_topic, "vehicle.odom_topic"), options_.odom_qos,
      "vehicle.odom_topic");
  impl_->accel = std::make_unique<dds::Writer<AccelMsg>>(
      *participant, participant->dds_topic(options_.accel_topic, "vehicle.accel_topic"), options_.accel_qos,
      "vehicle.accel_topic");
  impl_->out.header.frame_id = options_.world_frame.data();  // never written through
  impl_->participant = std::move(participant);
}

Ros2VehicleLink::~Ros2VehicleLink() = default;
int Ros2VehicleLink::matched_state() const noexcept { return impl_->odom->matched(); }
int Ros2VehicleLink::matched_command() const noexcept { return impl_->accel->matched(); }

void Ros2VehicleLink::poll(double now, VehicleSample& newest) noexcept {
  while (const OdomMsg* m = impl_->odom->take()) {
    ++counters_.datagrams;
    if (!same_frame(m->header.frame_id, options_.world_frame) ||
        (!options_.body_frame.empty() && !same_frame(m->child_frame_id, options_.body_frame))) {
      ++counters_.wrong_frame;
      continue;
    }
    const auto& pose = m->pose.pose;
    const Vec3 p(pose.position.x, pose.position.y, pose.position.z);
    const Eigen::Quaterniond q(pose.orientation.w, pose.orientation.x, pose.orientation.y,
                               pose.orientation.z);
    const Vec3 v_body(m->twist.twist.linear.x, m->twist.twist.linear.y, m->twist.twist.linear.z);
    const double n = q.norm();
    if (!p.allFinite() || !v_body.allFinite() || !std::isfinite(n) || std::fabs(n - 1.0) > 1e-2) {
      ++counters_.invalid_values;
      continue;
    }
    const double stamp = dds::seconds(m->header.stamp);
    if (!admit(order(stamp, last_stamp_, options_.restart_threshold), counters_)) continue;
    last_stamp_ = stamp == 0.0 ? last_stamp_ : stamp;
    // REP 105: the twist is in the child (body FLU) frame: v_W = R_WB v_B.
    newest.state.p_W = p;
    newest.state.v_W = q.normalized().toRotationMatrix() * v_body;
    newest.t_received = now;
    ++newest.samples;
    ++counters_.accepted;
  }
}

void Ros2VehicleLink::send(double /*now*/, const Setpoint& setpoint) noexcept {
  if (setpoint.kind != Setpoint::Kind::acceleration) return;  // see the header: ROS has no brake setpoint
  AccelMsg& m = impl_->out;
  m.header.stamp = dds::ros_now();
  m.accel.linear = {setpoint.a_W.x(), setpoint.a_W.y(), setpoint.a_W.z()};
  m.accel.angular = {0.0, 0.0, 0.0};
  if (impl_->accel->write(m)) {
    ++counters_.sent;
  } else {
    ++counters_.send_failures;
  }
}

// ---- point clouds ----

void Ros2PointCloudOptions::validate() const {
  check_ros_topic_name(topic, "obstacles.topic");
  require(!frame_id.empty(), "obstacles.frame_id", "must not be empty");
  sensor.validate();
}

namespace {
using CloudMsg = sensor_msgs_msg_dds__PointCloud2_;
constexpr std::uint8_t kFloat32 = 7;  // sensor_msgs/PointField datatypes
constexpr std::uint8_t kFloat64 = 8;
constexpr double kCloudRestartThreshold = 0.5;  // [s] a stamp this far back: a restarted sensor driver

/// The x, y, z of a PointCloud2 into `out` (at most out.size()); false for a cloud we cannot read (the
/// fields missing or of another type, big endian, steps that do not fit the data). NaN points are passed on
/// (SensorObstacles counts and skips them).
bool decode_xyz(const CloudMsg& m, std::span<Vec3> out, std::size_t& count, std::size_t& total) noexcept {
  count = 0;
  total = 0;
  if (m.is_bigendian) return false;
  std::uint32_t offset[3] = {0, 0, 0};
  std::uint8_t type[3] = {0, 0, 0};
  const char* names[3] = {"x", "y", "z"};
  int found = 0;
  for (std::uint32_t f = 0; f < m.fields._length; ++f) {
    const auto& field = m.fields._buffer[f];
    for (int i = 0; i < 3; ++i) {
      if (field.name != nullptr && std::strcmp(field.name, names[i]) == 0 && type[i] == 0) {
        if ((field.datatype != kFloat32 && field.datatype != kFloat64) || field.count != 1) return false;
        offset[i] = field.offset;
        type[i] = field.datatype;
        ++found;
      }
    }
  }
  if (found != 3) return false;
  const std::uint64_t width = m.width, height = m.height, step = m.point_step, row = m.row_step;
  for (int i = 0; i < 3; ++i)
    if (std::uint64_t{offset[i]} + (type[i] == kFloat32 ? 4U : 8U) > step) return false;
  if (width * step > row || row * height > m.data._length) return false;
  total = static_cast<std::size_t>(width * height);
  const std::uint8_t* data = m.data._buffer;
  for (std::uint64_t r = 0; r < height; ++r) {
    for (std::uint64_t c = 0; c < width; ++c) {
      if (count == out.size()) return true;
      const std::uint8_t* point = data + r * row + c * step;
      Vec3 p;
      for (int i = 0; i < 3; ++i) {
        if (type[i] == kFloat32) {
          float v;
          std::memcpy(&v, point + offset[i], sizeof v);
          p[i] = v;
        } else {
          double v;
          std::memcpy(&v, point + offset[i], sizeof v);
          p[i] = v;
        }
      }
      out[count++] = p;
    }
  }
  return true;
}
}  // namespace

struct Ros2PointCloudLink::Impl {
  std::shared_ptr<DdsParticipant> participant;
  std::unique_ptr<dds::Reader<CloudMsg>> reader;
  region::SensorObstacles sensor;
  std::vector<Vec3> points;
  std::vector<assist::Obstacle> obstacles;
  explicit Impl(const region::SensorObstaclesOptions& o) : sensor(o) {}
};

Ros2PointCloudLink::Ros2PointCloudLink(std::shared_ptr<DdsParticipant> participant,
                                       const Ros2PointCloudOptions& options)
    : options_(options) {
  options_.validate();
  require(participant != nullptr, "obstacles", "a DDS participant is required");
  impl_ = std::make_unique<Impl>(options_.sensor);
  impl_->reader = std::make_unique<dds::Reader<CloudMsg>>(
      *participant, participant->dds_topic(options_.topic, "obstacles.topic"), options_.qos,
      "obstacles.topic");
  impl_->points.resize(static_cast<std::size_t>(options_.sensor.max_points));
  impl_->obstacles.reserve(static_cast<std::size_t>(options_.sensor.max_obstacles));
  impl_->participant = std::move(participant);
}

Ros2PointCloudLink::~Ros2PointCloudLink() = default;
const region::SensorObstacles& Ros2PointCloudLink::sensor() const noexcept { return impl_->sensor; }
int Ros2PointCloudLink::matched() const noexcept { return impl_->reader->matched(); }

std::span<const assist::Obstacle> Ros2PointCloudLink::poll(double /*now*/, const State& state) noexcept {
  Impl& s = *impl_;
  std::size_t count = 0;
  bool fresh = false;
  while (const CloudMsg* m = s.reader->take()) {
    ++counters_.datagrams;
    if (!same_frame(m->header.frame_id, options_.frame_id)) {
      ++counters_.wrong_frame;
      continue;
    }
    const double stamp = dds::seconds(m->header.stamp);
    if (!admit(order(stamp, last_stamp_, kCloudRestartThreshold), counters_)) continue;
    std::size_t n = 0, total = 0;
    if (!decode_xyz(*m, s.points, n, total)) {  // checks everything before it writes a point
      ++counters_.malformed;
      continue;
    }
    count = n;
    last_stamp_ = stamp == 0.0 ? last_stamp_ : stamp;
    decode_.points_truncated += total - count;
    decode_.last_points = static_cast<std::uint32_t>(total);
    fresh = true;  // the newest readable cloud of this cycle: its points are in s.points[0, count)
    ++counters_.accepted;
  }
  if (fresh) {
    (void)s.sensor.update(std::span<const Vec3>(s.points.data(), count), state.p_W);
    ++decode_.frames;
    s.obstacles.clear();
    const auto shapes = s.sensor.obstacles();
    const auto ids = s.sensor.ids();
    for (std::size_t i = 0; i < shapes.size() && i < s.obstacles.capacity(); ++i) {
      assist::Obstacle o;
      o.shape = shapes[i];
      o.id = kSensorIdBase + ids[i] % (std::numeric_limits<int>::max() - kSensorIdBase);
      s.obstacles.push_back(o);
    }
  }
  return s.obstacles;
}

// ---- status ----

void Ros2StatusOptions::validate() const {
  require(every >= 1 && every <= 1000, "status.every", "must be in [1, 1000]", every);
  require(!frame_id.empty(), "status.frame_id", "must not be empty");
  check_ros_topic_name(topic, "status.topic");
}

struct Ros2StatusLink::Impl {
  std::shared_ptr<DdsParticipant> participant;
  std::unique_ptr<dds::Writer<DiagArrayMsg>> writer;
  DiagArrayMsg out{};
  DiagStatusMsg status{};
  std::array<KeyValueMsg, kStatusKeys.size()> values{};
  std::array<std::array<char, 40>, kStatusKeys.size()> text{};
  std::array<char, 64> message{};
  std::string frame_id;
  std::string method;
  char name[24] = "safeteleop/assistant";
  char hardware_id[1] = "";
  std::uint64_t cycles = 0;
};

Ros2StatusLink::Ros2StatusLink(std::shared_ptr<DdsParticipant> participant, const Ros2StatusOptions& options,
                               const char* method_name)
    : impl_(std::make_unique<Impl>()), options_(options) {
  options_.validate();
  require(participant != nullptr, "status", "a DDS participant is required");
  Impl& s = *impl_;
  s.writer = std::make_unique<dds::Writer<DiagArrayMsg>>(
      *participant, participant->dds_topic(options_.topic, "status.topic"), options_.qos, "status.topic");
  s.frame_id = options_.frame_id;
  s.method = method_name;
  // Every string and sequence points into this object's own storage (never released by Cyclone).
  for (std::size_t i = 0; i < kStatusKeys.size(); ++i) {
    s.values[i].key = const_cast<char*>(kStatusKeys[i]);  // NOLINT: read only by dds_write
    s.values[i].value = s.text[i].data();
  }
  s.status.name = s.name;
  s.status.hardware_id = s.hardware_id;
  s.status.message = s.message.data();
  s.status.values = {static_cast<std::uint32_t>(s.values.size()), static_cast<std::uint32_t>(s.values.size()),
                     s.values.data(), false};
  s.out.header.frame_id = s.frame_id.data();
  s.out.status = {1, 1, &s.status, false};
  impl_->participant = std::move(participant);
}

Ros2StatusLink::~Ros2StatusLink() = default;
int Ros2StatusLink::matched() const noexcept { return impl_->writer->matched(); }

namespace {
template <std::size_t N>
void put_text(std::array<char, N>& out, const char* text) noexcept {
  std::strncpy(out.data(), text, N - 1);
  out[N - 1] = '\0';
}
template <std::size_t N>
void put_number(std::array<char, N>& out, double value) noexcept {
  if (!std::isfinite(value)) {
    put_text(out, std::isnan(value) ? "nan" : (value > 0 ? "inf" : "-inf"));
    return;
  }
  const auto r = std::to_chars(out.data(), out.data() + N - 1, value);
  *(r.ec == std::errc() ? r.ptr : out.data()) = '\0';
}
}  // namespace

void Ros2StatusLink::publish(const CycleReport& r) noexcept {
  Impl& s = *impl_;
  if (s.cycles++ % static_cast<std::uint64_t>(options_.every) != 0) return;
  const char* status = r.assistant_ran ? assist::to_string(r.result.status) : "not_run";
  std::uint8_t level = 0;  // OK
  if (r.mode == Mode::waiting_for_state || r.mode == Mode::state_stale) {
    level = 2;  // ERROR
  } else if (r.mode != Mode::assisting || r.result.status == assist::Status::correcting ||
             r.result.status == assist::Status::fallback_previous_plan ||
             r.result.status == assist::Status::fallback_previous_region ||
             r.result.status == assist::Status::braking || r.result.status == assist::Status::invalid_input) {
    level = 1;  // WARN
  }
  s.status.level = level;
  std::snprintf(s.message.data(), s.message.size(), "%s: %s", to_string(r.mode), status);
  put_text(s.text[0], to_string(r.mode));
  put_text(s.text[1], s.method.c_str());
  put_text(s.text[2], status);
  for (int i = 0; i < 3; ++i) {
    put_number(s.text[3 + i], r.a_operator[i]);
    put_number(s.text[6 + i], r.result.a_corrective[i]);
    put_number(s.text[9 + i], r.result.a_assisted[i]);
  }
  put_number(s.text[12], r.clearance);
  put_number(s.text[13], r.cycle_us);
  put_number(s.text[14], r.state_age);
  put_number(s.text[15], r.pilot_age);
  put_number(s.text[16], r.sensor_obstacles);
  put_number(s.text[17], r.result.qp_iterations);
  put_number(s.text[18], static_cast<double>(r.cycle));
  s.out.header.stamp = dds::ros_now();
  if (s.writer->write(s.out)) {
    ++counters_.sent;
  } else {
    ++counters_.send_failures;
  }
}

}  // namespace safeteleop::bridge
