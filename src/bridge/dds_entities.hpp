#pragma once
// Private to src/bridge (and its tests): typed Cyclone DDS readers and writers of the idlc-generated C
// types (ros2.h, px4_v1_14.h in the build tree), with the QoS of DdsQos and XCDR1 set explicitly.
// Construction throws InvalidArgument naming the field; take() and write() never throw or block, and take()
// deserialises into one sample kept by the reader, so after the first samples have grown its strings and
// sequences it reuses them (our code allocates nothing per cycle; Cyclone's receive threads and its
// serialiser own their memory).

#include <dds/dds.h>

#include <cstdint>
#include <ctime>
#include <string>

#include "px4.h"
#include "px4_v1_14.h"
#include "ros2.h"
#include "safeteleop/bridge/dds.hpp"

namespace safeteleop::bridge::dds {

/// QoS of a reader or writer of `profile` (caller deletes with dds_delete_qos).
dds_qos_t* make_qos(DdsQos profile);

/// A topic of `descriptor` named `dds_name` on `participant`.
dds_entity_t make_topic(const DdsParticipant& participant, const dds_topic_descriptor_t& descriptor,
                        const std::string& dds_name, std::string_view field);

/// The descriptor of a px4_v1_14.idl type under px4_msgs' DDS type name `type_name` (a copy kept for the
/// process's life; the C layout and the serialisation program are the generated ones).
const dds_topic_descriptor_t& px4_v1_14_descriptor(const dds_topic_descriptor_t& generated,
                                                   const char* type_name);

/// The topic descriptor of each generated type: the one place that pairs them, so a reader or writer can
/// never be given another type's descriptor.
template <typename T>
const dds_topic_descriptor_t& descriptor();
#define SAFETELEOP_DDS_DESCRIPTOR(T)                     \
  template <>                                            \
  inline const dds_topic_descriptor_t& descriptor<T>() { \
    return T##_desc;                                     \
  }
SAFETELEOP_DDS_DESCRIPTOR(sensor_msgs_msg_dds__Joy_)
SAFETELEOP_DDS_DESCRIPTOR(geometry_msgs_msg_dds__AccelStamped_)
SAFETELEOP_DDS_DESCRIPTOR(nav_msgs_msg_dds__Odometry_)
SAFETELEOP_DDS_DESCRIPTOR(sensor_msgs_msg_dds__PointCloud2_)
SAFETELEOP_DDS_DESCRIPTOR(diagnostic_msgs_msg_dds__DiagnosticArray_)
SAFETELEOP_DDS_DESCRIPTOR(px4_msgs_msg_dds__TrajectorySetpoint_)
SAFETELEOP_DDS_DESCRIPTOR(px4_msgs_msg_dds__OffboardControlMode_)
SAFETELEOP_DDS_DESCRIPTOR(px4_msgs_msg_dds__VehicleOdometry_)
SAFETELEOP_DDS_DESCRIPTOR(px4_msgs_msg_dds__VehicleCommand_)
#undef SAFETELEOP_DDS_DESCRIPTOR
template <>
inline const dds_topic_descriptor_t& descriptor<px4_v1_14_OffboardControlMode_>() {
  return px4_v1_14_descriptor(px4_v1_14_OffboardControlMode__desc,
                              "px4_msgs::msg::dds_::OffboardControlMode_");
}
template <>
inline const dds_topic_descriptor_t& descriptor<px4_v1_14_VehicleCommand_>() {
  return px4_v1_14_descriptor(px4_v1_14_VehicleCommand__desc, "px4_msgs::msg::dds_::VehicleCommand_");
}

/// Throws InvalidArgument "<field>: <what> DDS topic '<name>': <Cyclone's message>".
[[noreturn]] void throw_entity_error(std::string_view field, const char* what, const std::string& name,
                                     dds_return_t rc);

template <typename T>
class Reader {
 public:
  Reader(const DdsParticipant& participant, const std::string& name, DdsQos qos, std::string_view field)
      : descriptor_(&descriptor<T>()) {
    topic_ = make_topic(participant, *descriptor_, name, field);
    dds_qos_t* q = make_qos(qos);
    reader_ = dds_create_reader(participant.handle(), topic_, q, nullptr);
    dds_delete_qos(q);
    if (reader_ < 0) throw_entity_error(field, "could not create a reader on", name, reader_);
    sample_ = static_cast<T*>(dds_alloc(sizeof(T)));  // zeroed
  }
  ~Reader() {
    dds_delete(reader_);
    dds_sample_free(sample_, descriptor_, DDS_FREE_ALL);
  }
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  /// The next waiting sample (valid until the next call), or nullptr when none waits. Samples without data
  /// (a writer's disposal or unregistration) are skipped.
  const T* take() noexcept {
    for (;;) {
      void* buffers[1] = {sample_};
      dds_sample_info_t info;
      const dds_return_t n = dds_take(reader_, buffers, &info, 1, 1);
      if (n <= 0) return nullptr;
      if (info.valid_data) return sample_;
    }
  }
  [[nodiscard]] dds_entity_t handle() const noexcept { return reader_; }
  /// Writers matched now (discovery).
  [[nodiscard]] int matched() const noexcept {
    dds_subscription_matched_status_t status{};
    return dds_get_subscription_matched_status(reader_, &status) == DDS_RETCODE_OK
               ? static_cast<int>(status.current_count)
               : 0;
  }

 private:
  const dds_topic_descriptor_t* descriptor_;
  dds_entity_t topic_ = 0;
  dds_entity_t reader_ = 0;
  T* sample_ = nullptr;
};

template <typename T>
class Writer {
 public:
  Writer(const DdsParticipant& participant, const std::string& name, DdsQos qos, std::string_view field) {
    topic_ = make_topic(participant, descriptor<T>(), name, field);
    dds_qos_t* q = make_qos(qos);
    writer_ = dds_create_writer(participant.handle(), topic_, q, nullptr);
    dds_delete_qos(q);
    if (writer_ < 0) throw_entity_error(field, "could not create a writer on", name, writer_);
  }
  ~Writer() { dds_delete(writer_); }
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  /// Publishes `sample`; false when the DDS refused it (counted by the caller).
  bool write(const T& sample) noexcept { return dds_write(writer_, &sample) >= 0; }
  [[nodiscard]] int matched() const noexcept {
    dds_publication_matched_status_t status{};
    return dds_get_publication_matched_status(writer_, &status) == DDS_RETCODE_OK
               ? static_cast<int>(status.current_count)
               : 0;
  }

 private:
  dds_entity_t topic_ = 0;
  dds_entity_t writer_ = 0;
};

/// ROS time (CLOCK_REALTIME, as rclcpp's system clock) of header stamps.
[[nodiscard]] inline builtin_interfaces_msg_dds__Time_ ros_now() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return {static_cast<std::int32_t>(ts.tv_sec), static_cast<std::uint32_t>(ts.tv_nsec)};
}
[[nodiscard]] inline double seconds(const builtin_interfaces_msg_dds__Time_& t) noexcept {
  return static_cast<double>(t.sec) + 1e-9 * static_cast<double>(t.nanosec);
}
/// PX4's `timestamp` of messages we send [µs] (the agent's clock, CLOCK_REALTIME, as px4_ros_com does).
[[nodiscard]] inline std::uint64_t px4_now_us() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1000000U + static_cast<std::uint64_t>(ts.tv_nsec) / 1000U;
}

}  // namespace safeteleop::bridge::dds
