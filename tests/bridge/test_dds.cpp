// The DDS links on our own side (Cyclone DDS in this process, a loopback-only configuration and a domain id
// from the pid): topic names, the ENU/FLU <-> NED/FRD maps on random states, every fault of the ROS 2 and PX4
// links (wrong frame, NaN, out of order, duplicate, restart), what they send, and zero allocations per cycle.
// Their interoperability with an independent DDS (eProsima Fast DDS) is tested in test_dds_interop.cpp.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <random>
#include <thread>

#include "alloc_counter.hpp"
#include "dds_entities.hpp"
#include "malloc_counter.hpp"
#include "safeteleop/bridge/frames.hpp"
#include "safeteleop/bridge/px4_links.hpp"
#include "safeteleop/bridge/ros2_links.hpp"
#include "safeteleop/core/error.hpp"

namespace safeteleop::bridge {
namespace {

using OdomMsg = nav_msgs_msg_dds__Odometry_;
using AccelMsg = geometry_msgs_msg_dds__AccelStamped_;
using JoyMsg = sensor_msgs_msg_dds__Joy_;
using DiagMsg = diagnostic_msgs_msg_dds__DiagnosticArray_;

std::shared_ptr<DdsParticipant> loopback_participant(std::string ns = "") {
  DdsOptions o;
  o.domain_id = 150 + static_cast<int>(getpid() % 80);  // isolated from parallel test processes
  o.loopback_only = true;
  o.ros_namespace = std::move(ns);
  return std::make_shared<DdsParticipant>(o);
}

/// Polls `done` for up to 3 s (DDS delivery is asynchronous).
template <typename F>
bool eventually(F&& done) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(3);
  while (std::chrono::steady_clock::now() < until) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return false;
}

template <typename W, typename R>
bool matched(const W& writer_side, const R& reader_side) {
  return eventually([&] { return writer_side() > 0 && reader_side() > 0; });
}

Mat3 random_rotation(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  q.normalize();
  return q.toRotationMatrix();
}

TEST(DdsNames, RosNamesBecomeRtTopicsUnderTheNamespace) {
  auto p = loopback_participant("/uav1");
  EXPECT_EQ(p->dds_topic("odom", "t"), "rt/uav1/odom");
  EXPECT_EQ(p->dds_topic("fmu/in/trajectory_setpoint", "t"), "rt/uav1/fmu/in/trajectory_setpoint");
  EXPECT_EQ(p->dds_topic("/joy", "t"), "rt/joy");  // absolute: no namespace
  for (const char* bad : {"", "a//b", "a/", "2a", "a b", "a/3b", "a-b"}) {
    try {
      (void)p->dds_topic(bad, "pilot.topic");
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find("pilot.topic"), std::string::npos) << e.what();
    }
  }
}

TEST(DdsNames, OptionsNameTheBadField) {
  DdsOptions o;
  o.domain_id = 233;
  EXPECT_THROW(o.validate(), InvalidArgument);
  o.domain_id = 0;
  o.ros_namespace = "uav";
  try {
    o.validate();
    ADD_FAILURE();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("dds.namespace"), std::string::npos);
  }
  EXPECT_NE(cyclone_config(DdsOptions{0, "", true, ""}).find("127.0.0.1"), std::string::npos);
  EXPECT_TRUE(cyclone_config(DdsOptions{}).empty());  // the environment's CYCLONEDDS_URI
}

TEST(Frames, EnuFluAndNedFrdAgreeOnRandomStates) {
  std::mt19937_64 rng(15);
  std::uniform_real_distribution<double> u(-10.0, 10.0);
  for (int i = 0; i < 1000; ++i) {
    const Mat3 R_enu_flu = random_rotation(rng);
    const Vec3 v_flu(u(rng), u(rng), u(rng));
    const Vec3 p_enu(u(rng), u(rng), u(rng));
    const Mat3 R_ned_frd = ned_frd_from_enu_flu(R_enu_flu);
    // The same physical vector in both conventions.
    EXPECT_LT((R_ned_frd * frd_from_flu(v_flu) - ned_from_enu(R_enu_flu * v_flu)).norm(), 1e-12);
    EXPECT_NEAR(R_ned_frd.determinant(), 1.0, 1e-12);
    EXPECT_LT((R_ned_frd.transpose() * R_ned_frd - Mat3::Identity()).norm(), 1e-12);
    // Both ways.
    EXPECT_LT((enu_flu_from_ned_frd(R_ned_frd) - R_enu_flu).norm(), 1e-12);
    EXPECT_LT((enu_from_ned(ned_from_enu(p_enu)) - p_enu).norm(), 0.0 + 1e-15);
    EXPECT_LT((flu_from_frd(frd_from_flu(v_flu)) - v_flu).norm(), 1e-15);
    // Through the quaternion form the links use (PX4 q = (w, x, y, z)).
    const Eigen::Quaterniond q(R_ned_frd);
    const Mat3 back = rotation_from_quaternion({static_cast<float>(q.w()), static_cast<float>(q.x()),
                                                static_cast<float>(q.y()), static_cast<float>(q.z())});
    EXPECT_LT((back - R_ned_frd).norm(), 1e-6);
  }
  // A heading: ENU yaw ψ from east counter-clockwise is NED yaw π/2 − ψ from north clockwise.
  for (const double yaw : {0.0, 0.3, 1.2, -2.0, 3.0}) {
    const Mat3 R = ned_frd_from_enu_flu(enu_flu_from_yaw(yaw));
    const double ned_yaw = std::atan2(R(1, 0), R(0, 0));
    EXPECT_NEAR(std::remainder(ned_yaw - (std::numbers::pi / 2 - yaw), 2 * std::numbers::pi), 0.0, 1e-12);
  }
}

OdomMsg odometry(double stamp, const Vec3& p, const Mat3& R_WB, const Vec3& v_B, char* frame, char* child) {
  OdomMsg m{};
  m.header.stamp = {static_cast<std::int32_t>(std::floor(stamp)),
                    static_cast<std::uint32_t>(std::llround((stamp - std::floor(stamp)) * 1e9))};
  m.header.frame_id = frame;
  m.child_frame_id = child;
  const Eigen::Quaterniond q(R_WB);
  m.pose.pose.position = {p.x(), p.y(), p.z()};
  m.pose.pose.orientation = {q.x(), q.y(), q.z(), q.w()};
  m.twist.twist.linear = {v_B.x(), v_B.y(), v_B.z()};
  return m;
}

TEST(Ros2VehicleLink, ReadsOdometryInTheBodyFrameAndCountsEveryFault) {
  auto p = loopback_participant();
  Ros2VehicleOptions options;
  options.odom_topic = "test_odom_a";
  options.accel_topic = "test_accel_a";
  Ros2VehicleLink link(p, options);
  dds::Writer<OdomMsg> odom(*p, "rt/test_odom_a", DdsQos::reliable, "t");
  dds::Reader<AccelMsg> accel(*p, "rt/test_accel_a", DdsQos::reliable, "t");
  ASSERT_TRUE(matched([&] { return odom.matched(); }, [&] { return link.matched_state(); }));
  ASSERT_TRUE(matched([&] { return link.matched_command(); }, [&] { return accel.matched(); }));

  char frame[] = "odom", child[] = "base_link", other[] = "map";
  std::mt19937_64 rng(3);
  const Mat3 R = random_rotation(rng);
  const Vec3 v_B(0.4, -0.2, 0.1), p_W(1.0, 2.0, 3.0);
  VehicleSample s;
  const auto deliver = [&](const OdomMsg& m, std::uint64_t LinkCounters::*counter, std::uint64_t expected) {
    ASSERT_TRUE(odom.write(m));
    EXPECT_TRUE(eventually([&] {
      link.poll(1.0, s);
      return link.counters().*counter == expected;
    })) << "counter not reached";
  };
  deliver(odometry(10.0, p_W, R, v_B, frame, child), &LinkCounters::accepted, 1);
  EXPECT_LT((s.state.p_W - p_W).norm(), 1e-12);
  EXPECT_LT((s.state.v_W - R * v_B).norm(), 1e-12);  // REP 105: twist in the child frame
  EXPECT_EQ(s.samples, 1U);
  deliver(odometry(10.1, p_W, R, v_B, other, child), &LinkCounters::wrong_frame, 1);
  deliver(odometry(10.1, p_W, R, v_B, frame, other), &LinkCounters::wrong_frame, 2);
  deliver(odometry(10.1, Vec3(NAN, 0, 0), R, v_B, frame, child), &LinkCounters::invalid_values, 1);
  OdomMsg bad_q = odometry(10.1, p_W, R, v_B, frame, child);
  bad_q.pose.pose.orientation = {0, 0, 0, 0};
  deliver(bad_q, &LinkCounters::invalid_values, 2);
  deliver(odometry(9.9, p_W, R, v_B, frame, child), &LinkCounters::out_of_order, 1);
  deliver(odometry(10.0, p_W, R, v_B, frame, child), &LinkCounters::duplicates, 1);
  deliver(odometry(2.0, p_W + Vec3::UnitX(), R, v_B, frame, child), &LinkCounters::restarts, 1);  // restart
  EXPECT_EQ(link.counters().accepted, 2U);
  EXPECT_EQ(s.samples, 2U);
  EXPECT_NEAR(s.state.p_W.x(), 2.0, 1e-12);

  // Out: the assisted acceleration, in the world frame; a brake / hold setpoint publishes nothing.
  Setpoint sp;
  sp.kind = Setpoint::Kind::acceleration;
  sp.a_W = Vec3(0.5, -1.25, 2.0);
  link.send(1.0, sp);
  const AccelMsg* got = nullptr;
  ASSERT_TRUE(eventually([&] { return (got = accel.take()) != nullptr; }));
  EXPECT_STREQ(got->header.frame_id, "odom");
  EXPECT_EQ(got->accel.linear.x, 0.5);
  EXPECT_EQ(got->accel.linear.y, -1.25);
  EXPECT_EQ(got->accel.linear.z, 2.0);
  sp.kind = Setpoint::Kind::velocity;
  link.send(1.1, sp);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(accel.take(), nullptr);
  EXPECT_EQ(link.counters().sent, 1U);
}

TEST(Ros2PilotLink, MapsJoyAxesAndDropsBadSamples) {
  auto p = loopback_participant();
  Ros2PilotOptions options;
  options.topic = "test_joy_b";
  options.forward = {3, false};
  options.left = {0, true};
  options.up = {1, false};
  options.hold_button = 2;
  Ros2PilotLink link(p, options);
  dds::Writer<JoyMsg> joy(*p, "rt/test_joy_b", DdsQos::reliable, "t");
  ASSERT_TRUE(matched([&] { return joy.matched(); }, [&] { return link.matched(); }));
  float axes[5] = {0.5F, -0.25F, 0.0F, 1.0F, 0.0F};
  std::int32_t buttons[3] = {0, 0, 1};
  JoyMsg m{};
  m.axes = {5, 5, axes, false};
  m.buttons = {3, 3, buttons, false};
  char frame[] = "";
  m.header.frame_id = frame;
  PilotSample s;
  const auto deliver = [&](std::uint64_t LinkCounters::*counter, std::uint64_t expected) {
    ASSERT_TRUE(joy.write(m));
    EXPECT_TRUE(eventually([&] {
      link.poll(1.0, s);
      return link.counters().*counter == expected;
    }));
  };
  deliver(&LinkCounters::accepted, 1);  // unstamped (zero stamp): by arrival
  EXPECT_EQ(s.stick, Vec3(1.0, -0.5, -0.25));
  EXPECT_TRUE(s.hold);
  EXPECT_FALSE(s.acceleration);
  deliver(&LinkCounters::accepted, 2);  // a second unstamped sample is not a duplicate
  axes[3] = 1.5F;
  deliver(&LinkCounters::invalid_values, 1);
  axes[3] = NAN;
  deliver(&LinkCounters::invalid_values, 2);
  axes[3] = 0.2F;
  m.axes._length = 3;  // axis 3 missing
  deliver(&LinkCounters::invalid_values, 3);
  m.axes._length = 5;
  m.header.stamp = {100, 0};
  deliver(&LinkCounters::accepted, 3);
  m.header.stamp = {99, 900000000};
  deliver(&LinkCounters::out_of_order, 1);
  EXPECT_NEAR(s.stick.x(), 0.2, 1e-7);
}

TEST(Ros2PilotLink, AccelInputMustNameTheWorldFrame) {
  auto p = loopback_participant();
  Ros2PilotOptions options;
  options.input = Ros2PilotInput::accel;
  options.topic = "test_pilot_accel_c";
  Ros2PilotLink link(p, options);
  dds::Writer<AccelMsg> w(*p, "rt/test_pilot_accel_c", DdsQos::reliable, "t");
  ASSERT_TRUE(matched([&] { return w.matched(); }, [&] { return link.matched(); }));
  AccelMsg m{};
  char odom[] = "odom", body[] = "base_link";
  m.header.frame_id = body;
  m.accel.linear = {1.0, 0.5, -0.25};
  PilotSample s;
  ASSERT_TRUE(w.write(m));
  EXPECT_TRUE(eventually([&] {
    link.poll(1.0, s);
    return link.counters().wrong_frame == 1;
  }));
  m.header.frame_id = odom;
  ASSERT_TRUE(w.write(m));
  EXPECT_TRUE(eventually([&] {
    link.poll(1.0, s);
    return link.counters().accepted == 1;
  }));
  EXPECT_TRUE(s.acceleration);
  EXPECT_EQ(s.a_W, Vec3(1.0, 0.5, -0.25));
}

using Px4Odometry = px4_msgs_msg_dds__VehicleOdometry_;
using Px4Setpoint = px4_msgs_msg_dds__TrajectorySetpoint_;
using Px4Mode = px4_msgs_msg_dds__OffboardControlMode_;
using Px4Command = px4_msgs_msg_dds__VehicleCommand_;

TEST(Px4VehicleLink, ReadsNedAndBodyVelocitiesAndStreamsOffboardSetpoints) {
  auto p = loopback_participant("/px4_d");
  Px4Options options;
  options.offboard = true;
  options.arm = true;
  options.command_delay = 0.2;
  Px4VehicleLink link(p, options);
  dds::Writer<Px4Odometry> odom(*p, "rt/px4_d/fmu/out/vehicle_odometry", DdsQos::sensor, "t");
  dds::Reader<Px4Setpoint> setpoints(*p, "rt/px4_d/fmu/in/trajectory_setpoint", DdsQos::reliable, "t");
  dds::Reader<Px4Mode> modes(*p, "rt/px4_d/fmu/in/offboard_control_mode", DdsQos::reliable, "t");
  dds::Reader<Px4Command> commands(*p, "rt/px4_d/fmu/in/vehicle_command", DdsQos::reliable, "t");
  ASSERT_TRUE(matched([&] { return odom.matched(); }, [&] { return link.matched_state(); }));
  ASSERT_TRUE(matched([&] { return link.matched_setpoint(); }, [&] { return setpoints.matched(); }));

  std::mt19937_64 rng(4);
  const Mat3 R_ned_frd = random_rotation(rng);
  const Eigen::Quaterniond q(R_ned_frd);
  Px4Odometry m{};
  m.timestamp = m.timestamp_sample = 5000000;
  m.pose_frame = kPx4FrameNed;
  m.velocity_frame = kPx4FrameBodyFrd;
  const float pos[3] = {1.0F, 2.0F, -3.0F}, vel[3] = {0.5F, -0.25F, 0.125F};
  std::copy(pos, pos + 3, m.position);
  std::copy(vel, vel + 3, m.velocity);
  m.q[0] = static_cast<float>(q.w());
  m.q[1] = static_cast<float>(q.x());
  m.q[2] = static_cast<float>(q.y());
  m.q[3] = static_cast<float>(q.z());
  VehicleSample s;
  const auto deliver = [&](std::uint64_t LinkCounters::*counter, std::uint64_t expected) {
    ASSERT_TRUE(odom.write(m));
    EXPECT_TRUE(eventually([&] {
      link.poll(1.0, s);
      return link.counters().*counter == expected;
    }));
  };
  deliver(&LinkCounters::accepted, 1);
  EXPECT_LT((s.state.p_W - Vec3(2.0, 1.0, 3.0)).norm(), 1e-6);  // NED (1, 2, -3) is ENU (2, 1, 3)
  const Vec3 v_ned = R_ned_frd * Vec3(0.5, -0.25, 0.125);
  EXPECT_LT((s.state.v_W - enu_from_ned(v_ned)).norm(), 1e-5);
  m.timestamp_sample += 20000;
  m.pose_frame = 2;  // FRD world: not flown
  deliver(&LinkCounters::wrong_frame, 1);
  m.pose_frame = kPx4FrameNed;
  m.velocity[1] = NAN;
  deliver(&LinkCounters::invalid_values, 1);
  m.velocity[1] = 0.0F;
  m.timestamp_sample = 4990000;
  deliver(&LinkCounters::out_of_order, 1);
  m.timestamp_sample = 5000000;
  deliver(&LinkCounters::duplicates, 1);
  m.timestamp_sample = 1000;  // 5 s back: a reboot
  deliver(&LinkCounters::restarts, 1);

  // Streaming: acceleration only (NaN elsewhere), then a brake (zero velocity) and a hold (position).
  Setpoint sp;
  sp.kind = Setpoint::Kind::acceleration;
  sp.a_W = Vec3(1.0, -0.5, 0.25);
  link.send(0.0, sp);
  const Px4Setpoint* got = nullptr;
  const Px4Mode* mode = nullptr;
  ASSERT_TRUE(eventually([&] { return (got = setpoints.take()) != nullptr; }));
  for (int i = 0; i < 3; ++i) {
    EXPECT_TRUE(std::isnan(got->position[i]));
    EXPECT_TRUE(std::isnan(got->velocity[i]));
    EXPECT_TRUE(std::isnan(got->jerk[i]));
  }
  EXPECT_EQ(got->acceleration[0], -0.5F);  // NED north = ENU y
  EXPECT_EQ(got->acceleration[1], 1.0F);
  EXPECT_EQ(got->acceleration[2], -0.25F);
  EXPECT_TRUE(std::isnan(got->yaw));
  ASSERT_TRUE(eventually([&] { return (mode = modes.take()) != nullptr; }));
  EXPECT_TRUE(mode->acceleration);
  EXPECT_FALSE(mode->position || mode->velocity || mode->attitude || mode->body_rate);
  EXPECT_NE(mode->timestamp, 0U);
  sp.kind = Setpoint::Kind::velocity;
  sp.v_W.setZero();
  link.send(0.1, sp);
  ASSERT_TRUE(eventually([&] { return (got = setpoints.take()) != nullptr; }));
  EXPECT_EQ(got->velocity[0], 0.0F);
  EXPECT_TRUE(std::isnan(got->acceleration[0]));
  ASSERT_TRUE(eventually([&] { return (mode = modes.take()) != nullptr; }));
  EXPECT_TRUE(mode->velocity);
  EXPECT_FALSE(mode->acceleration);
  sp.kind = Setpoint::Kind::position;
  sp.p_W = Vec3(4.0, 5.0, 6.0);
  link.send(0.2, sp);  // command_delay reached: the mode request
  ASSERT_TRUE(eventually([&] { return (got = setpoints.take()) != nullptr; }));
  EXPECT_EQ(got->position[0], 5.0F);
  EXPECT_EQ(got->position[1], 4.0F);
  EXPECT_EQ(got->position[2], -6.0F);
  link.send(0.3, sp);  // then the arm request
  const Px4Command* c = nullptr;
  ASSERT_TRUE(eventually([&] { return (c = commands.take()) != nullptr; }));
  EXPECT_EQ(c->command, kPx4CmdDoSetMode);
  EXPECT_EQ(c->param1, 1.0F);
  EXPECT_EQ(c->param2, 6.0F);
  EXPECT_EQ(c->target_system, 1);
  EXPECT_TRUE(c->from_external);
  ASSERT_TRUE(eventually([&] { return (c = commands.take()) != nullptr; }));
  EXPECT_EQ(c->command, kPx4CmdArmDisarm);
  EXPECT_EQ(c->param1, 1.0F);
  link.send(0.4, sp);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(commands.take(), nullptr);  // each request once
  EXPECT_EQ(link.commands_sent(), 2);
}

TEST(Px4VehicleLink, SpeaksTheV1_14LayoutsWhenAsked) {
  // PX4 1.14: OffboardControlMode ends with one `actuator` flag, VehicleCommand.source_component is a uint8
  // (px4_msgs release/1.14); the types keep px4_msgs' DDS names.
  auto p = loopback_participant("/px4_g");
  Px4Options options;
  options.version = "1.14";
  options.arm = true;
  options.command_delay = 0.0;
  options.source_component = 190;
  Px4VehicleLink link(p, options);
  const auto& mode_desc = dds::descriptor<px4_v1_14_OffboardControlMode_>();
  const auto& command_desc = dds::descriptor<px4_v1_14_VehicleCommand_>();
  EXPECT_STREQ(mode_desc.m_typename, "px4_msgs::msg::dds_::OffboardControlMode_");
  EXPECT_STREQ(command_desc.m_typename, "px4_msgs::msg::dds_::VehicleCommand_");
  dds::Reader<px4_v1_14_OffboardControlMode_> modes(*p, "rt/px4_g/fmu/in/offboard_control_mode",
                                                    DdsQos::reliable, "t");
  dds::Reader<px4_v1_14_VehicleCommand_> commands(*p, "rt/px4_g/fmu/in/vehicle_command", DdsQos::reliable,
                                                  "t");
  ASSERT_TRUE(eventually([&] { return modes.matched() > 0 && commands.matched() > 0; }));
  Setpoint sp;
  sp.kind = Setpoint::Kind::acceleration;
  link.send(0.0, sp);
  const px4_v1_14_OffboardControlMode_* m = nullptr;
  ASSERT_TRUE(eventually([&] { return (m = modes.take()) != nullptr; }));
  EXPECT_TRUE(m->acceleration);
  EXPECT_FALSE(m->actuator || m->position || m->velocity);
  const px4_v1_14_VehicleCommand_* c = nullptr;
  ASSERT_TRUE(eventually([&] { return (c = commands.take()) != nullptr; }));
  EXPECT_EQ(c->command, kPx4CmdArmDisarm);
  EXPECT_EQ(c->source_component, 190);
  EXPECT_EQ(c->confirmation, 0);
  EXPECT_TRUE(c->from_external);
  options.source_component = 300;  // does not fit 1.14's uint8
  EXPECT_THROW(options.validate(), InvalidArgument);
  options.version = "1.13";  // the old microRTPS bridge, not uXRCE-DDS
  EXPECT_THROW(options.validate(), InvalidArgument);
}

TEST(Ros2StatusLink, PublishesEveryValueOfTheCycle) {
  auto p = loopback_participant();
  Ros2StatusOptions options;
  options.topic = "test_status_e";
  Ros2StatusLink link(p, options, "guarded");
  dds::Reader<DiagMsg> reader(*p, "rt/test_status_e", DdsQos::reliable, "t");
  ASSERT_TRUE(matched([&] { return link.matched(); }, [&] { return reader.matched(); }));
  CycleReport r;
  r.mode = Mode::assisting;
  r.assistant_ran = true;
  r.result.status = assist::Status::correcting;
  r.a_operator = Vec3(2.0, 0.0, -0.5);
  r.result.a_corrective = Vec3(-1.5, 0.25, 0.0);
  r.result.a_assisted = r.a_operator + r.result.a_corrective;
  r.clearance = 0.734;
  r.cycle_us = 41.5;
  r.cycle = 17;
  link.publish(r);
  const DiagMsg* m = nullptr;
  ASSERT_TRUE(eventually([&] { return (m = reader.take()) != nullptr; }));
  ASSERT_EQ(m->status._length, 1U);
  const auto& st = m->status._buffer[0];
  EXPECT_STREQ(st.name, "safeteleop/assistant");
  EXPECT_EQ(st.level, 1);  // WARN: correcting
  EXPECT_STREQ(st.message, "assisting: correcting");
  ASSERT_EQ(st.values._length, kStatusKeys.size());
  for (std::size_t i = 0; i < kStatusKeys.size(); ++i) EXPECT_STREQ(st.values._buffer[i].key, kStatusKeys[i]);
  const auto value = [&](std::size_t i) { return std::stod(st.values._buffer[i].value); };
  EXPECT_STREQ(st.values._buffer[1].value, "guarded");
  EXPECT_EQ(value(3), 2.0);
  EXPECT_EQ(value(6), -1.5);
  EXPECT_EQ(value(9), 0.5);
  EXPECT_EQ(value(12), 0.734);
  EXPECT_EQ(value(13), 41.5);
  EXPECT_EQ(value(18), 17.0);
}

TEST(DdsLinks, PollSendAndPublishAllocateNothingAfterTheFirstSamples) {
  auto p = loopback_participant();
  Ros2VehicleOptions vo;
  vo.odom_topic = "test_odom_f";
  vo.accel_topic = "test_accel_f";
  Ros2VehicleLink vehicle(p, vo);
  Ros2StatusOptions so;
  so.topic = "test_status_f";
  Ros2StatusLink status(p, so, "guarded");
  Px4VehicleLink px4(p, Px4Options{});
  dds::Writer<OdomMsg> odom(*p, "rt/test_odom_f", DdsQos::reliable, "t");
  ASSERT_TRUE(matched([&] { return odom.matched(); }, [&] { return vehicle.matched_state(); }));
  char frame[] = "odom", child[] = "base_link";
  VehicleSample s;
  Setpoint sp;
  sp.kind = Setpoint::Kind::acceleration;
  CycleReport r;
  std::size_t read_mallocs = 0, write_mallocs = 0;
  const auto cycle = [&](int i) {
    EXPECT_TRUE(
        odom.write(odometry(1.0 + 0.01 * i, Vec3(i, 0, 1), Mat3::Identity(), Vec3::Zero(), frame, child)));
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    testing::AllocationScope count;
    {
      testing::MallocScope reads;
      vehicle.poll(0.0, s);
      px4.poll(0.0, s);
      read_mallocs += reads.mallocs();
    }
    testing::MallocScope writes;
    vehicle.send(0.0, sp);
    px4.send(0.0, sp);
    r.cycle = static_cast<std::uint64_t>(i);
    status.publish(r);
    write_mallocs += writes.mallocs();
    return count.allocations();
  };
  for (int i = 0; i < 5; ++i) (void)cycle(i);  // the reader's sample grows its strings once
  read_mallocs = write_mallocs = 0;
  std::size_t allocations = 0;
  for (int i = 5; i < 50; ++i) allocations += cycle(i);
  EXPECT_EQ(allocations, 0U);  // no operator new anywhere in the links' cycle
  // Taking a sample into the reader's kept one: no malloc either. Writing: Cyclone's serialiser allocates
  // the serialised sample (malloc) in the caller's thread; printed for docs/bridges.md, not ours to remove.
  EXPECT_EQ(read_mallocs, 0U);
  std::printf(
      "DDS writes: %.1f mallocs per cycle (4 writes: AccelStamped, OffboardControlMode, "
      "TrajectorySetpoint, DiagnosticArray)\n",
      static_cast<double>(write_mallocs) / 45.0);
  EXPECT_GE(vehicle.counters().accepted, 40U);
}

}  // namespace
}  // namespace safeteleop::bridge
