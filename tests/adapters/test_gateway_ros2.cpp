// gateway.Ros2 (Fast DDS) against a robot of ours that speaks ROS 2 on the wire: a Cyclone DDS
// participant with the idlc types of idl/Ros2.idl, on ROS 2's topic names ("rt/camera/image_raw")
// and type names ("sensor_msgs::msg::dds_::Image_"). So each test is also cross-vendor interop by
// those names alone. Camera frames and scans in, timed Twist legs out, the e-stop.
#include <gtest/gtest.h>

#include <dds/dds.h>
#include <smtypes_c/Ros2.h>

#include <cmath>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <thread>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "execution_model.hpp"
#include "ros2_conversion.hpp"
#include "spacemind/codec/png.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "spacemind/redis/client.hpp"
#include "spacemind/redis/contract.hpp"
#include "support/bus_test.hpp"
#include "support/components.hpp"
#include "support/test_support.hpp"

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

namespace {

constexpr double kPi = 3.14159265358979323846;

// The ROS 2 side: what a robot's camera driver, LiDAR driver and base driver put on DDS.
class Ros2Robot {
 public:
  struct Twist {
    Clock::time_point at;
    double vx, vy, wz;
    bool zero() const { return vx == 0 && vy == 0 && wz == 0; }
  };

  Ros2Robot(int domain, bool compressed) {
    pp_ = dds_create_participant(domain, nullptr, nullptr);
    if (pp_ < 0) throw std::runtime_error(std::string("Cyclone participant: ") + dds_strretcode(-pp_));
    // sensor-data QoS, as camera and LiDAR drivers publish: best effort, volatile, keep last 5
    dds_qos_t* sensor = dds_create_qos();
    dds_qset_reliability(sensor, DDS_RELIABILITY_BEST_EFFORT, 0);
    dds_qset_durability(sensor, DDS_DURABILITY_VOLATILE);
    dds_qset_history(sensor, DDS_HISTORY_KEEP_LAST, 5);
    if (compressed)
      camera_ = writer(&sensor_msgs_msg_dds__CompressedImage__desc, "rt/camera/image_raw/compressed", sensor);
    else
      camera_ = writer(&sensor_msgs_msg_dds__Image__desc, "rt/camera/image_raw", sensor);
    scan_ = writer(&sensor_msgs_msg_dds__LaserScan__desc, "rt/scan", sensor);
    dds_delete_qos(sensor);
    // a base driver's cmd_vel subscription (ROS 2's default QoS is reliable; every Twist kept here)
    dds_qos_t* cmd = dds_create_qos();
    dds_qset_reliability(cmd, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
    dds_qset_durability(cmd, DDS_DURABILITY_VOLATILE);
    dds_qset_history(cmd, DDS_HISTORY_KEEP_ALL, 0);
    const dds_entity_t topic = dds_create_topic(pp_, &geometry_msgs_msg_dds__Twist__desc, "rt/cmd_vel", nullptr, nullptr);
    cmd_vel_ = dds_create_reader(pp_, topic, cmd, nullptr);
    dds_delete_qos(cmd);
    if (camera_ < 0 || scan_ < 0 || cmd_vel_ < 0) throw std::runtime_error("Cyclone endpoints");
    waitset_ = dds_create_waitset(pp_);
    wake_ = dds_create_guardcondition(pp_);
    dds_waitset_attach(waitset_, dds_create_readcondition(cmd_vel_, DDS_ANY_STATE), 0);
    dds_waitset_attach(waitset_, wake_, 1);
    listener_ = std::thread([this] { collect_twists(); });
  }
  ~Ros2Robot() {
    running_ = false;
    dds_set_guardcondition(wake_, true);
    listener_.join();
    dds_delete(pp_);
  }

  dds_entity_t participant() const { return pp_; }
  dds_entity_t camera_writer() const { return camera_; }
  dds_entity_t cmd_vel_reader() const { return cmd_vel_; }

  void image(std::int32_t sec, std::uint32_t nanosec, const char* encoding, std::uint32_t w, std::uint32_t h, std::uint32_t step,
             std::vector<std::uint8_t> data) {
    sensor_msgs_msg_dds__Image_ m{};
    m.header.stamp.sec = sec, m.header.stamp.nanosec = nanosec;
    m.header.frame_id = const_cast<char*>("camera_optical_frame");
    m.height = h, m.width = w, m.step = step, m.is_bigendian = 0;
    m.encoding = const_cast<char*>(encoding);
    m.data = octets(data);
    ASSERT_EQ(dds_write(camera_, &m), DDS_RETCODE_OK);
  }
  void compressed(std::int32_t sec, std::uint32_t nanosec, const char* format, std::vector<std::uint8_t> data) {
    sensor_msgs_msg_dds__CompressedImage_ m{};
    m.header.stamp.sec = sec, m.header.stamp.nanosec = nanosec;
    m.header.frame_id = const_cast<char*>("camera_optical_frame");
    m.format = const_cast<char*>(format);
    m.data = octets(data);
    ASSERT_EQ(dds_write(camera_, &m), DDS_RETCODE_OK);
  }
  void scan(std::int32_t sec, std::uint32_t nanosec, float angle_min, float angle_increment, float range_min, float range_max,
            std::vector<float> ranges) {
    sensor_msgs_msg_dds__LaserScan_ m{};
    m.header.stamp.sec = sec, m.header.stamp.nanosec = nanosec;
    m.header.frame_id = const_cast<char*>("laser");
    m.angle_min = angle_min, m.angle_increment = angle_increment;
    m.angle_max = angle_min + angle_increment * static_cast<float>(ranges.size() - 1);
    m.time_increment = 0, m.scan_time = 0.1f, m.range_min = range_min, m.range_max = range_max;
    m.ranges._length = m.ranges._maximum = static_cast<std::uint32_t>(ranges.size());
    m.ranges._buffer = ranges.data();
    m.ranges._release = false;
    ASSERT_EQ(dds_write(scan_, &m), DDS_RETCODE_OK);
  }

  // Waits until pred(every Twist received so far) holds.
  bool wait_twists(const std::function<bool(const std::vector<Twist>&)>& pred, std::chrono::milliseconds timeout) {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_for(lock, timeout, [&] { return pred(twists_); });
  }
  std::vector<Twist> twists() {
    std::lock_guard<std::mutex> lock(mu_);
    return twists_;
  }
  std::size_t twist_count() {
    std::lock_guard<std::mutex> lock(mu_);
    return twists_.size();
  }

 private:
  dds_entity_t writer(const dds_topic_descriptor_t* desc, const char* name, const dds_qos_t* qos) {
    const dds_entity_t topic = dds_create_topic(pp_, desc, name, nullptr, nullptr);
    return topic < 0 ? topic : dds_create_writer(pp_, topic, qos, nullptr);
  }
  static dds_sequence_octet octets(std::vector<std::uint8_t>& v) {
    dds_sequence_octet s{};
    s._length = s._maximum = static_cast<std::uint32_t>(v.size());
    s._buffer = v.data();
    s._release = false;
    return s;
  }
  void collect_twists() {
    while (running_) {
      dds_waitset_wait(waitset_, nullptr, 0, DDS_INFINITY);
      geometry_msgs_msg_dds__Twist_ buf[32];
      void* samples[32];
      dds_sample_info_t info[32];
      for (int i = 0; i < 32; ++i) samples[i] = &buf[i];
      for (int n; (n = dds_take(cmd_vel_, samples, info, 32, 32)) > 0;) {
        const auto now = Clock::now();
        std::lock_guard<std::mutex> lock(mu_);
        for (int i = 0; i < n; ++i)
          if (info[i].valid_data) twists_.push_back({now, buf[i].linear.x, buf[i].linear.y, buf[i].angular.z});
        cv_.notify_all();
      }
    }
  }

  dds_entity_t pp_ = 0, camera_ = 0, scan_ = 0, cmd_vel_ = 0, waitset_ = 0, wake_ = 0;
  std::atomic<bool> running_{true};
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<Twist> twists_;
  std::thread listener_;
};

// Consecutive Twists with the same velocity, from the first non-zero one at or after `from`.
struct TwistRun {
  double vx, vy, wz;
  std::size_t count;
  Clock::time_point first, last;
  bool zero() const { return vx == 0 && vy == 0 && wz == 0; }
};
std::vector<TwistRun> runs(const std::vector<Ros2Robot::Twist>& t, std::size_t from) {
  std::vector<TwistRun> out;
  while (from < t.size() && t[from].zero()) ++from;
  for (std::size_t i = from; i < t.size(); ++i) {
    if (!out.empty() && out.back().vx == t[i].vx && out.back().vy == t[i].vy && out.back().wz == t[i].wz) {
      ++out.back().count;
      out.back().last = t[i].at;
    } else {
      out.push_back({t[i].vx, t[i].vy, t[i].wz, 1, t[i].at, t[i].at});
    }
  }
  return out;
}
double seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

// The first event with this id whose message holds text, within the timeout.
std::optional<sm::Event> await_event(sm::bus::Reader<sm::Event>& events, const std::string& id, const std::string& text,
                                     std::chrono::milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  for (auto now = Clock::now(); now < deadline; now = Clock::now()) {
    auto e = events.take_wait(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - now));
    if (e && e->id() == id && e->message().find(text) != std::string::npos) return e;
  }
  return std::nullopt;
}

// The index of the first zero Twist received at or after `since`, from index `from` on; nullopt when
// none came within the timeout.
std::optional<std::size_t> zero_twist_after(Ros2Robot& robot, std::size_t from, Clock::time_point since,
                                            std::chrono::milliseconds timeout) {
  std::optional<std::size_t> at;
  robot.wait_twists(
      [&](const auto& t) {
        for (std::size_t i = from; i < t.size(); ++i)
          if (t[i].zero() && t[i].at >= since) return at = i, true;
        return false;
      },
      timeout);
  return at;
}

// Whether a non-zero Twist arrives at index `from` or later within the timeout.
bool moves_after(Ros2Robot& robot, std::size_t from, std::chrono::milliseconds timeout) {
  return robot.wait_twists(
      [&](const auto& t) {
        for (std::size_t i = from; i < t.size(); ++i)
          if (!t[i].zero()) return true;
        return false;
      },
      timeout);
}

// For a component's counters, which notify nobody: polled until pred holds, within the timeout.
bool eventually(Ros2Robot& robot, const std::function<bool()>& pred, std::chrono::milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  while (!pred()) {
    if (Clock::now() >= deadline) return false;
    robot.wait_twists([](const auto&) { return false; }, 10ms);  // the poll's pace
  }
  return true;
}

class Ros2GatewayTest : public sm::test::BusTest {
 protected:
  void start(std::map<std::string, std::string> params = {}) {
    const bool compressed = params.count("camera_format") && params["camera_format"] == "compressed";
    robot_ = std::make_unique<Ros2Robot>(domain_, compressed);
    images_ = reader<sm::Image>(sm::topics::kImage, sm::bus::QosPreset::BulkImage);
    frames_ = reader<sm::FrameNotice>(sm::topics::kFrameNotice, sm::bus::QosPreset::Telemetry);
    lidar_ = reader<sm::Lidar>(sm::topics::kLidar, sm::bus::QosPreset::State);
    events_ = reader<sm::Event>(sm::topics::kEvent, sm::bus::QosPreset::Telemetry);
    points_ = reader<sm::TelemetryPoint>(sm::topics::kTelemetry, sm::bus::QosPreset::Telemetry);
    poses_ = writer<sm::PoseChange>(sm::topics::kPoseChange, sm::bus::QosPreset::Command);
    stops_ = writer<sm::MotionStop>(sm::topics::kMotionStop, sm::bus::QosPreset::State);
    gw_ = sm::test::start_component(*host_, "gateway.Ros2", "gateway_ros2", params);
    ASSERT_TRUE(gw_);
    ASSERT_TRUE(poses_->wait_for_match(1, 10s));
    ASSERT_TRUE(events_->wait_for_match(1, 10s));
    ASSERT_TRUE(images_->wait_for_match(1, 10s));
    handshake_motion();
  }
  void TearDown() override {
    if (gw_) gw_->stop();
    gw_.reset();
    robot_.reset();
  }

  // Both directions of the motion path, and the event path, connected: a motion with nothing
  // planar but a dz is a stop only (one zero Twist) and a non_planar_ignored event. Repeated until
  // both arrive (a sample written before discovery completed may be lost); then every stop of the
  // handshake's motions is waited for, so a test starts on an idle executor.
  void handshake_motion() {
    bool twist = false, event = false;
    for (int i = 0; i < 40 && !(twist && event); ++i) {
      pose(900000 + i, 0, 0, 0, 0.01);
      twist = twist || robot_->wait_twists([](const auto& t) { return !t.empty(); }, 300ms);
      event = event || await_event("non_planar_ignored", "", 100ms).has_value();
    }
    ASSERT_TRUE(twist && event) << "handshake with the adapter failed (twist " << twist << ", event " << event << ")";
    ASSERT_TRUE(eventually([&] { return gw_->counter("motions_completed") == gw_->counter("motions_received"); }, 5s))
        << "the handshake's motions did not finish";
    mark_ = robot_->twist_count();
  }
  bool eventually(const std::function<bool()>& pred, std::chrono::milliseconds timeout) { return ::eventually(*robot_, pred, timeout); }
  // Frames and scans: repeated (each with a new stamp, below the tests' own) until one arrived.
  void handshake_frames(bool raw = true) {
    bool image = false, scan = false;
    for (int i = 1; i <= 50 && !(image && scan); ++i) {
      if (!image) {
        if (raw)
          robot_->image(1, static_cast<std::uint32_t>(i), "mono8", 2, 2, 2, {1, 2, 3, 4});
        else
          robot_->compressed(1, static_cast<std::uint32_t>(i), "png", png_of({1, 2, 3, 4}, 2, 2, 1));
        image = images_->take_wait(200ms).has_value();
      }
      if (!scan) {
        robot_->scan(1, static_cast<std::uint32_t>(i), 0, 0.1f, 0.1f, 10, {1});
        scan = lidar_->take_wait(200ms).has_value();
      }
    }
    ASSERT_TRUE(image && scan) << "no frame or scan came through the adapter";
  }
  static std::vector<std::uint8_t> png_of(std::vector<std::uint8_t> px, int w, int h, int ch) {
    return sm::codec::encode_png(px.data(), w, h, ch);
  }

  void pose(std::uint64_t id, double dx, double dy, double dyaw_deg, double dz = 0) {
    sm::PoseChange c;
    c.command_id(id);
    c.dx(dx), c.dy(dy), c.dz(dz), c.dyaw(dyaw_deg * kPi / 180);
    ASSERT_TRUE(poses_->write(c));
  }
  void estop(bool engaged) {
    sm::MotionStop s;
    s.engaged(engaged);
    s.reason(engaged ? "test: operator e-stop" : "test: operator reset");
    ASSERT_TRUE(stops_->write(s));
  }
  // The first sample newer than the tests' handshakes (stamps of second 1).
  template <class T>
  std::optional<T> next(sm::bus::Reader<T>& r, std::uint64_t stamp, std::chrono::milliseconds timeout) {
    const auto deadline = Clock::now() + timeout;
    for (auto now = Clock::now(); now < deadline; now = Clock::now()) {
      auto s = r.take_wait(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - now));
      if (s && s->header().stamp_ns() == stamp) return s;
    }
    return std::nullopt;
  }
  std::optional<sm::Event> await_event(const std::string& id, const std::string& text, std::chrono::milliseconds timeout) {
    return ::await_event(*events_, id, text, timeout);
  }

  std::unique_ptr<Ros2Robot> robot_;
  std::unique_ptr<sm::bus::Reader<sm::Image>> images_;
  std::unique_ptr<sm::bus::Reader<sm::FrameNotice>> frames_;
  std::unique_ptr<sm::bus::Reader<sm::Lidar>> lidar_;
  std::unique_ptr<sm::bus::Reader<sm::Event>> events_;
  std::unique_ptr<sm::bus::Reader<sm::TelemetryPoint>> points_;
  std::unique_ptr<sm::bus::Writer<sm::PoseChange>> poses_;
  std::unique_ptr<sm::bus::Writer<sm::MotionStop>> stops_;
  std::unique_ptr<sm::Component> gw_;
  std::size_t mark_ = 0;  // Twists before the test's own
};

constexpr std::int32_t kSec = 1751597219;
constexpr std::uint32_t kNsec = 123456789;
constexpr std::uint64_t kStamp = 1751597219123456789ull;

}  // namespace

// ------------------------------------------------------------------------------------ no DDS

TEST(Ros2Names, RosTopicNamesBecomeRtTopicsAndBadOnesAreRefusedWithAReason) {
  std::string err;
  EXPECT_EQ(sm::gateway_ros2::dds_topic_name("/camera/image_raw", &err), "rt/camera/image_raw");
  EXPECT_EQ(sm::gateway_ros2::dds_topic_name("scan", &err), "rt/scan");
  for (const char* bad : {"", "/", "/cmd_vel/", "/a//b", "/cmd vel", "/2d/scan"}) {
    EXPECT_FALSE(sm::gateway_ros2::dds_topic_name(bad, &err)) << bad;
    EXPECT_FALSE(err.empty()) << bad;
  }
}

TEST(Ros2Legs, APoseChangeBecomesDxThenDyThenDyawWithRep103Signs) {
  const auto legs = sm::gateway_ros2::plan_legs(0.15, 0.06, 8 * kPi / 180, {});
  ASSERT_EQ(legs.size(), 3u);
  EXPECT_STREQ(legs[0].axis, "dx");
  EXPECT_DOUBLE_EQ(legs[0].velocity.vx, 0.3);
  EXPECT_NEAR(legs[0].duration_s, 0.5, 1e-9);
  EXPECT_STREQ(legs[1].axis, "dy");
  EXPECT_DOUBLE_EQ(legs[1].velocity.vy, -0.3) << "dy > 0 is to the right: ROS's -y";
  EXPECT_NEAR(legs[1].duration_s, 0.2, 1e-9);
  EXPECT_STREQ(legs[2].axis, "dyaw");
  EXPECT_NEAR(legs[2].velocity.wz, -16 * kPi / 180, 1e-12) << "dyaw > 0 turns right: ROS's -z";
  EXPECT_NEAR(legs[2].duration_s, 0.5, 1e-9);
  EXPECT_TRUE(sm::gateway_ros2::plan_legs(0, 0, 0, {}).empty()) << "a zero motion is a stop only";
  const auto back = sm::gateway_ros2::plan_legs(-0.3, 0, 0, {});
  ASSERT_EQ(back.size(), 1u);
  EXPECT_DOUBLE_EQ(back[0].velocity.vx, -0.3);
}

// Control's timed completion models the executor with its own params; the adapter that is the
// executor must default to the same speeds and settle, or control completes motions too early.
TEST(Ros2Legs, TheAdaptersDefaultsAreControlsExecutionModel) {
  const auto* entry = sm::Registry::instance().find("gateway.Ros2");
  ASSERT_TRUE(entry);
  sm::Params p(entry->info.params);
  ASSERT_TRUE(p.load({}).empty());
  const sm::control::ExecutionModel model;
  EXPECT_DOUBLE_EQ(p.get_double("linear_mps"), model.speeds.linear_mps);
  EXPECT_DOUBLE_EQ(p.get_double("angular_degps"), model.speeds.angular_degps);
  EXPECT_DOUBLE_EQ(p.get_double("settle_s"), model.speeds.settle_s);
  EXPECT_DOUBLE_EQ(p.get_double("cmd_rate_hz"), 20.0);
}

TEST(Ros2Scan, RangesBecomePointsInOurFrameAndNoReturnsAreDropped) {
  const float inf = std::numeric_limits<float>::infinity(), nan = std::numeric_limits<float>::quiet_NaN();
  const float a0 = static_cast<float>(-kPi / 2), inc = static_cast<float>(kPi / 2);
  const auto s = sm::gateway_ros2::scan_to_points(a0, a0 + 6 * inc, inc, 0.1f, 12.0f, {1.0f, 2.0f, 3.0f, inf, nan, 0.05f, 50.0f});
  ASSERT_EQ(s.xyz.size(), 9u);
  EXPECT_EQ(s.dropped, 4u);
  // ROS -90 deg (its right) is our +y; ROS +90 deg (its left) is our -y; z stays 0 (z up -> z down)
  EXPECT_NEAR(s.xyz[0], 0, 1e-6);
  EXPECT_NEAR(s.xyz[1], 1, 1e-6);
  EXPECT_EQ(s.xyz[2], 0);
  EXPECT_NEAR(s.xyz[3], 2, 1e-6);
  EXPECT_NEAR(s.xyz[4], 0, 1e-6);
  EXPECT_NEAR(s.xyz[6], 0, 1e-6);
  EXPECT_NEAR(s.xyz[7], -3, 1e-6);
  EXPECT_FLOAT_EQ(s.angle_min, -(a0 + 6 * inc));
  EXPECT_FLOAT_EQ(s.angle_max, -a0);
}

// ------------------------------------------------------------------------------------ on DDS

// What a ROS 2 graph sees of the adapter: readers and a writer on exactly ROS 2's topic and type
// names, with the QoS a robot's drivers match; read from Cyclone's built-in discovery topics.
TEST_F(Ros2GatewayTest, TheAdaptersEndpointsCarryExactlyRos2sTopicAndTypeNames) {
  start();
  struct Seen {
    std::string type;
    dds_reliability_kind_t reliability;
  };
  std::map<std::string, Seen> subs, pubs;
  const dds_entity_t sub_reader = dds_create_reader(robot_->participant(), DDS_BUILTIN_TOPIC_DCPSSUBSCRIPTION, nullptr, nullptr);
  const dds_entity_t pub_reader = dds_create_reader(robot_->participant(), DDS_BUILTIN_TOPIC_DCPSPUBLICATION, nullptr, nullptr);
  ASSERT_GT(sub_reader, 0);
  ASSERT_GT(pub_reader, 0);
  dds_guid_t own;
  ASSERT_EQ(dds_get_guid(robot_->participant(), &own), DDS_RETCODE_OK);
  auto drain = [&](dds_entity_t r, std::map<std::string, Seen>& into) {
    void* samples[64] = {nullptr};
    dds_sample_info_t info[64];
    const int n = dds_take(r, samples, info, 64, 64);
    for (int i = 0; i < n; ++i) {
      if (!info[i].valid_data) continue;
      const auto* e = static_cast<const dds_builtintopic_endpoint_t*>(samples[i]);
      if (std::memcmp(&e->participant_key, &own, sizeof own) == 0) continue;  // the robot's own
      dds_reliability_kind_t kind = DDS_RELIABILITY_BEST_EFFORT;
      dds_duration_t blocking;
      dds_qget_reliability(e->qos, &kind, &blocking);
      into[e->topic_name] = {e->type_name, kind};
    }
    if (n > 0) dds_return_loan(r, samples, n);
  };
  const dds_entity_t ws = dds_create_waitset(robot_->participant());
  dds_waitset_attach(ws, dds_create_readcondition(sub_reader, DDS_ANY_STATE), 0);
  dds_waitset_attach(ws, dds_create_readcondition(pub_reader, DDS_ANY_STATE), 1);
  const auto deadline = Clock::now() + 10s;
  while (Clock::now() < deadline && !(subs.count("rt/camera/image_raw") && subs.count("rt/scan") && pubs.count("rt/cmd_vel"))) {
    dds_waitset_wait(ws, nullptr, 0, DDS_MSECS(200));
    drain(sub_reader, subs);
    drain(pub_reader, pubs);
  }
  ASSERT_TRUE(subs.count("rt/camera/image_raw")) << "no reader on rt/camera/image_raw";
  EXPECT_EQ(subs["rt/camera/image_raw"].type, "sensor_msgs::msg::dds_::Image_");
  EXPECT_EQ(subs["rt/camera/image_raw"].reliability, DDS_RELIABILITY_BEST_EFFORT) << "sensor-data QoS by default";
  ASSERT_TRUE(subs.count("rt/scan"));
  EXPECT_EQ(subs["rt/scan"].type, "sensor_msgs::msg::dds_::LaserScan_");
  ASSERT_TRUE(pubs.count("rt/cmd_vel"));
  EXPECT_EQ(pubs["rt/cmd_vel"].type, "geometry_msgs::msg::dds_::Twist_");
  EXPECT_EQ(pubs["rt/cmd_vel"].reliability, DDS_RELIABILITY_RELIABLE) << "a base driver's default (reliable) reader must match";
  for (const auto& [topic, seen] : subs)
    if (topic.rfind("sm/", 0) != 0) { EXPECT_EQ(topic.rfind("rt/", 0), 0u) << topic << ": every ROS-side topic has the rt/ prefix"; }
  // and the robot's endpoints matched the adapter's by those names
  dds_publication_matched_status_t pm;
  ASSERT_EQ(dds_get_publication_matched_status(robot_->camera_writer(), &pm), DDS_RETCODE_OK);
  EXPECT_GE(pm.current_count, 1u);
  dds_subscription_matched_status_t sm_status;
  ASSERT_EQ(dds_get_subscription_matched_status(robot_->cmd_vel_reader(), &sm_status), DDS_RETCODE_OK);
  EXPECT_GE(sm_status.current_count, 1u);
}

TEST_F(Ros2GatewayTest, RawFramesArriveAsPngWithTheRobotsStampAndTheirPixels) {
  start();
  handshake_frames();
  // 3x2 rgb8 with padded rows (step 12 > 9): the padding must not reach the picture
  std::vector<std::uint8_t> rgb = {10, 20, 30, 40, 50, 60, 70, 80, 90, 0, 0, 0, 11, 21, 31, 41, 51, 61, 71, 81, 91, 0, 0, 0};
  robot_->image(kSec, kNsec, "rgb8", 3, 2, 12, rgb);
  auto img = next(*images_, kStamp, 5s);
  ASSERT_TRUE(img) << "no sm::Image with the robot's stamp";
  EXPECT_EQ(img->encoding(), "png");
  EXPECT_EQ(img->width(), 3u);
  EXPECT_EQ(img->height(), 2u);
  std::string err;
  auto px = sm::codec::decode_png(img->data().data(), img->data().size(), &err);
  ASSERT_TRUE(px) << err;
  EXPECT_EQ(px->pixels, (std::vector<std::uint8_t>{10, 20, 30, 40, 50, 60, 70, 80, 90, 11, 21, 31, 41, 51, 61, 71, 81, 91}));
  auto notice = next(*frames_, kStamp, 5s);
  ASSERT_TRUE(notice) << "a FrameNotice follows each Image (control completes motions on it)";
  EXPECT_EQ(notice->name(), img->name());

  // bgr8: channels swapped into RGB
  robot_->image(kSec, kNsec + 1, "bgr8", 1, 1, 3, {1, 2, 3});
  img = next(*images_, kStamp + 1, 5s);
  ASSERT_TRUE(img);
  px = sm::codec::decode_png(img->data().data(), img->data().size(), &err);
  ASSERT_TRUE(px) << err;
  EXPECT_EQ(px->pixels, (std::vector<std::uint8_t>{3, 2, 1}));

  // mono8: a grey PNG (decoded to three equal channels)
  robot_->image(kSec, kNsec + 2, "mono8", 2, 1, 2, {7, 200});
  img = next(*images_, kStamp + 2, 5s);
  ASSERT_TRUE(img);
  px = sm::codec::decode_png(img->data().data(), img->data().size(), &err);
  ASSERT_TRUE(px) << err;
  EXPECT_EQ(px->pixels, (std::vector<std::uint8_t>{7, 7, 7, 200, 200, 200}));
}

TEST_F(Ros2GatewayTest, RawFramesPassAsTheyCameWhenImageEncodingIsRaw) {
  start({{"image_encoding", "raw"}});
  handshake_frames();
  robot_->image(kSec, kNsec, "bgr8", 2, 1, 6, {1, 2, 3, 4, 5, 6});
  auto img = next(*images_, kStamp, 5s);
  ASSERT_TRUE(img);
  EXPECT_EQ(img->encoding(), "bgr8");
  EXPECT_EQ(img->step(), 6u);
  EXPECT_EQ(img->data(), (std::vector<std::uint8_t>{1, 2, 3, 4, 5, 6}));
}

TEST_F(Ros2GatewayTest, MalformedAndStaleFramesAreDroppedWithAReasonAndTheAdapterCarriesOn) {
  start();
  handshake_frames();
  robot_->image(kSec, kNsec, "mono8", 2, 2, 2, {1, 2, 3, 4});
  ASSERT_TRUE(next(*images_, kStamp, 5s));
  robot_->image(kSec, kNsec, "mono8", 2, 2, 2, {1, 2, 3, 4});                          // the same stamp again
  robot_->image(kSec, kNsec + 5, "rgb8", 4, 4, 12, std::vector<std::uint8_t>(47, 1));  // one byte short
  auto e = await_event("frame_rejected", "step * height", 5s);
  ASSERT_TRUE(e) << "a frame whose data disagrees with step * height is dropped with an event";
  EXPECT_NE(e->message().find("47 bytes"), std::string::npos) << e->message();
  robot_->image(kSec, kNsec + 6, "16UC1", 2, 2, 4, std::vector<std::uint8_t>(8, 1));
  e = await_event("frame_rejected", "16UC1", 5s);
  ASSERT_TRUE(e) << "an unsupported encoding is named";
  EXPECT_GE(gw_->counter("frames_rejected"), 2u);
  EXPECT_GE(gw_->counter("stale_images") + gw_->counter("frames_skipped"), 1u) << "the repeated stamp was not republished";
  robot_->image(kSec, kNsec + 7, "mono8", 1, 1, 1, {9});
  auto img = next(*images_, kStamp + 7, 5s);
  ASSERT_TRUE(img) << "a good frame after the bad ones still comes through";
}

TEST_F(Ros2GatewayTest, CompressedPngPassesAsItCameAndJpegIsDecodedToPng) {
  start({{"camera_format", "compressed"}});
  handshake_frames(false);
  const auto png = png_of({10, 20, 30, 40, 50, 60}, 2, 1, 3);
  robot_->compressed(kSec, kNsec, "png", png);
  auto img = next(*images_, kStamp, 5s);
  ASSERT_TRUE(img) << "no frame from rt/camera/image_raw/compressed";
  EXPECT_EQ(img->encoding(), "png");
  EXPECT_EQ(img->data(), png) << "a PNG travels as the robot encoded it";
  EXPECT_EQ(img->width(), 2u);

  cv::Mat bgr(8, 16, CV_8UC3, cv::Scalar(40, 120, 200));  // B, G, R
  std::vector<std::uint8_t> jpeg;
  ASSERT_TRUE(cv::imencode(".jpg", bgr, jpeg));
  robot_->compressed(kSec, kNsec + 1, "bgr8; jpeg compressed bgr8", jpeg);
  img = next(*images_, kStamp + 1, 5s);
  ASSERT_TRUE(img);
  EXPECT_EQ(img->encoding(), "png");
  std::string err;
  auto px = sm::codec::decode_png(img->data().data(), img->data().size(), &err);
  ASSERT_TRUE(px) << err;
  ASSERT_EQ(px->width, 16);
  ASSERT_EQ(px->height, 8);
  EXPECT_NEAR(px->pixels[0], 200, 8) << "red first: RGB";
  EXPECT_NEAR(px->pixels[1], 120, 8);
  EXPECT_NEAR(px->pixels[2], 40, 8);

  robot_->compressed(kSec, kNsec + 2, "jpeg", {1, 2, 3, 4});
  EXPECT_TRUE(await_event("frame_rejected", "neither PNG nor JPEG", 5s));
}

TEST_F(Ros2GatewayTest, LaserScansArriveAsPointsInTheCameraFrameWithTheRobotsStamp) {
  start();
  handshake_frames();
  const float inf = std::numeric_limits<float>::infinity();
  robot_->scan(kSec, kNsec, static_cast<float>(-kPi / 2), static_cast<float>(kPi / 2), 0.1f, 12.0f, {1.0f, 2.0f, 3.0f, inf, 0.05f});
  auto l = next(*lidar_, kStamp, 5s);
  ASSERT_TRUE(l) << "no sm::Lidar with the robot's stamp";
  ASSERT_EQ(l->xyz().size(), 9u) << "inf and below range_min dropped";
  EXPECT_EQ(l->total_points(), 3u);
  EXPECT_NEAR(l->xyz()[1], 1.0, 1e-5) << "the robot's right (ROS -y) is our +y";
  EXPECT_NEAR(l->xyz()[3], 2.0, 1e-5) << "straight ahead";
  EXPECT_NEAR(l->xyz()[7], -3.0, 1e-5) << "the robot's left is our -y";
  EXPECT_FLOAT_EQ(l->range_max(), 12.0f);
  EXPECT_GE(gw_->counter("points_dropped"), 2u);
}

// dx, then dy, then dyaw, each streamed at cmd_rate_hz for |d| / speed, stopped with a zero Twist
// and settled; dz ignored with a warning. Durations on the receiving side, on the steady clock.
TEST_F(Ros2GatewayTest, APoseChangeIsStreamedAsTimedTwistLegsWithRep103Signs) {
  start();
  pose(1, 0.15, -0.06, 8.0, 0.2);  // 0.5 s forward, 0.2 s to the left, 0.5 s turning right; dz ignored
  ASSERT_TRUE(robot_->wait_twists(
      [&](const auto& t) {
        const auto r = runs(t, mark_);
        return r.size() >= 6 && r[5].zero();
      },
      10s))
      << "the motion's three legs and their stops did not arrive";
  const auto r = runs(robot_->twists(), mark_);
  ASSERT_GE(r.size(), 6u);
  EXPECT_TRUE(await_event("non_planar_ignored", "motion 1: dz 0.200", 5s));
  const double wz = -16 * kPi / 180;
  struct Expect {
    double vx, vy, wz, duration;
  } legs[3] = {{0.3, 0, 0, 0.5}, {0, 0.3, 0, 0.2}, {0, 0, wz, 0.5}};
  const double tolerance = 0.1;  // s, on a loaded 2-core machine
  for (int i = 0; i < 3; ++i) {
    const TwistRun& leg = r[2 * i];
    const TwistRun& stop = r[2 * i + 1];
    SCOPED_TRACE("leg " + std::to_string(i));
    EXPECT_DOUBLE_EQ(leg.vx, legs[i].vx);
    EXPECT_DOUBLE_EQ(leg.vy, legs[i].vy) << "dy < 0 is to the left: ROS's +y";
    EXPECT_NEAR(leg.wz, legs[i].wz, 1e-12) << "dyaw > 0 turns right: ROS's -z";
    EXPECT_TRUE(stop.zero());
    EXPECT_EQ(stop.count, 1u) << "one zero Twist after each leg";
    EXPECT_NEAR(static_cast<double>(leg.count), legs[i].duration * 20, 1.0) << "streamed at 20 Hz for the leg";
    EXPECT_NEAR(seconds(stop.first - leg.first), legs[i].duration, tolerance) << "the leg lasts |d| / speed";
    if (i < 2) { EXPECT_NEAR(seconds(r[2 * i + 2].first - stop.first), 0.2, tolerance) << "settle after each leg"; }
  }
  EXPECT_EQ(r.size(), 6u) << "nothing after the final zero Twist";
  EXPECT_TRUE(r.back().zero());
  ASSERT_TRUE(robot_->wait_twists([&](const auto&) { return gw_->counter("motions_completed") >= 1; }, 2s));
}

// Commands run in order, one at a time: the second motion's first Twist comes after the first's
// stop and settle, never interleaved.
TEST_F(Ros2GatewayTest, MotionsRunStrictlyInOrderWithoutOverlapping) {
  start({{"settle_s", "0.3"}});
  pose(1, -0.09, 0, 0);  // 0.3 s backwards
  pose(2, 0, 0, -4.8);   // then 0.3 s turning left
  ASSERT_TRUE(robot_->wait_twists(
      [&](const auto& t) {
        const auto r = runs(t, mark_);
        return r.size() >= 4 && r[3].zero();
      },
      10s));
  const auto r = runs(robot_->twists(), mark_);
  ASSERT_GE(r.size(), 4u);
  EXPECT_DOUBLE_EQ(r[0].vx, -0.3);
  EXPECT_TRUE(r[1].zero());
  EXPECT_NEAR(r[2].wz, 16 * kPi / 180, 1e-12) << "the second motion, after the first";
  EXPECT_TRUE(r[3].zero());
  EXPECT_NEAR(seconds(r[2].first - r[1].first), 0.3, 0.1) << "after the first motion's settle (settle_s)";
  EXPECT_EQ(r.size(), 4u);
}

// The e-stop: the running leg is cut, a zero Twist arrives at once, nothing moves afterwards, a
// motion while engaged is refused; after the release motions run again.
TEST_F(Ros2GatewayTest, AnEngagedStopSendsAZeroTwistAtOnceAndRefusesMotionUntilReleased) {
  start();
  pose(1, 0.6, 0, 0);  // 2 s forward
  pose(2, 0, 0, 10);   // queued behind it: cancelled too
  ASSERT_TRUE(robot_->wait_twists([&](const auto& t) { return runs(t, mark_).size() >= 1 && runs(t, mark_)[0].count >= 3; }, 5s));
  const auto stopped_at = Clock::now();
  estop(true);
  const auto zero = zero_twist_after(*robot_, mark_, stopped_at, 2s);
  ASSERT_TRUE(zero) << "no zero Twist after the stop";
  const std::size_t zero_at = *zero;
  const double latency_ms = seconds(robot_->twists()[zero_at].at - stopped_at) * 1000;
  std::printf("e-stop: MotionStop written -> zero Twist received by the robot: %.2f ms\n", latency_ms);
  RecordProperty("stop_to_zero_twist_ms", std::to_string(latency_ms));
  EXPECT_LT(latency_ms, 200.0) << "the zero Twist must follow the stop at once (a leg is 2 s)";
  auto engaged = await_event("estop_engaged", "2 motion(s) cancelled", 5s);
  ASSERT_TRUE(engaged) << "the running and the queued motion are both cancelled";
  std::printf("e-stop: adapter's own figure: %s\n", engaged->message().c_str());
  // Nothing non-zero follows for the rest of the leg that was cut (and the turn that was queued).
  EXPECT_FALSE(moves_after(*robot_, zero_at, 2500ms)) << "a non-zero Twist after the stop";
  EXPECT_EQ(gw_->counter("stops"), 1u);
  EXPECT_EQ(gw_->counter("motions_cancelled"), 2u);
  bool latency_point = false;
  for (auto p = points_->take_wait(2s); p && !latency_point; p = points_->take_wait(2s))
    if (p->name() == "gateway_ros2.stop_latency_ms") {
      latency_point = true;
      EXPECT_LT(p->value(), 50.0) << "ms from the stop's arrival to its zero Twist written";
    }
  EXPECT_TRUE(latency_point) << "the stop latency is telemetry";

  // while engaged: refused, and no motion
  const auto before = robot_->twist_count();
  pose(3, 0.3, 0, 0);
  EXPECT_TRUE(await_event("motion_refused", "motion 3 not executed: the e-stop is engaged", 5s));
  EXPECT_FALSE(robot_->wait_twists([&](const auto& t) { return t.size() > before; }, 500ms)) << "a refused motion moved the robot";

  estop(false);
  ASSERT_TRUE(await_event("estop_released", "operator reset", 5s));
  pose(4, 0.03, 0, 0);
  EXPECT_TRUE(robot_->wait_twists(
      [&](const auto& t) {
        for (std::size_t i = before; i < t.size(); ++i)
          if (t[i].vx == 0.3) return true;
        return false;
      },
      5s))
      << "after the release motions run again";
}

// A stop engaged before the adapter started (State QoS: transient local) holds from the start.
TEST_F(Ros2GatewayTest, AStopEngagedBeforeTheAdapterStartedHoldsFromItsStart) {
  stops_ = writer<sm::MotionStop>(sm::topics::kMotionStop, sm::bus::QosPreset::State);
  estop(true);
  robot_ = std::make_unique<Ros2Robot>(domain_, false);
  events_ = reader<sm::Event>(sm::topics::kEvent, sm::bus::QosPreset::Telemetry);
  poses_ = writer<sm::PoseChange>(sm::topics::kPoseChange, sm::bus::QosPreset::Command);
  gw_ = sm::test::start_component(*host_, "gateway.Ros2", "gateway_ros2");
  ASSERT_TRUE(gw_);
  ASSERT_TRUE(poses_->wait_for_match(1, 10s));
  ASSERT_TRUE(events_->wait_for_match(1, 10s));
  ASSERT_TRUE(eventually([&] { return gw_->counter("stops") == 1; }, 10s)) << "the latched stop never reached the adapter";
  bool refused = false;
  for (int i = 0; i < 20 && !refused; ++i) {
    pose(10 + i, 0.3, 0, 0);
    refused = await_event("motion_refused", "e-stop is engaged", 500ms).has_value();
  }
  EXPECT_TRUE(refused) << "the latched stop was not applied at start-up";
  EXPECT_EQ(gw_->counter("motions_completed"), 0u);
  EXPECT_FALSE(robot_->wait_twists(
      [](const auto& t) {
        for (const auto& x : t)
          if (!x.zero()) return true;
        return false;
      },
      300ms));
}

// ---------------------------------------------------------------- lab.RedisExecutor

namespace {

namespace ct = sm::contract;

// lab.RedisExecutor, the lab PC's executor of ours: the Redis contract's motion topics in (a real
// redis-server), timed cmd_vel Twists out to the robot (the Cyclone base driver above). The
// reference's executor ignores topic.stop, so the console's e-stop did not stop a robot driven
// through Redis; this one must.
class LabExecutorTest : public sm::test::BusTest {
 protected:
  void SetUp() override {
    BusTest::SetUp();
    robot_ = std::make_unique<Ros2Robot>(domain_, false);
    events_ = reader<sm::Event>(sm::topics::kEvent, sm::bus::QosPreset::Telemetry);
    exec_ = sm::test::start_component(*host_, "lab.RedisExecutor", "lab_executor", {{"redis_port", std::to_string(redis_.port())}});
    ASSERT_TRUE(exec_);
    sm::redis::Options where;
    where.port = redis_.port();
    std::string err;
    ASSERT_TRUE(cli_.connect(where, &err)) << err;
    ASSERT_TRUE(events_->wait_for_match(1, 10s));
    ASSERT_TRUE(subscribed()) << "the executor never subscribed to topic.stop";
    // Twists reach the robot: a tiny motion, repeated until one arrives (before discovery has
    // completed a Twist may be lost); then every handshake motion is waited for
    bool twist = false;
    for (int i = 0; i < 40 && !twist; ++i) {
      pose(0.003, 0, 0);
      twist = robot_->wait_twists([](const auto& t) { return !t.empty(); }, 300ms);
    }
    ASSERT_TRUE(twist) << "no Twist reached the robot";
    ASSERT_TRUE(eventually([&] { return exec_->counter("motions_completed") == exec_->counter("motions_received"); }, 10s));
    mark_ = robot_->twist_count();
  }
  void TearDown() override {
    if (exec_) exec_->stop();
    exec_.reset();
    robot_.reset();
  }
  bool subscribed() {
    for (int i = 0; i < 100; ++i) {
      std::string err;
      auto r = cli_.command({"PUBSUB", "NUMSUB", ct::kStopChannel}, &err);
      if (r && r->elements.size() == 2 && r->elements[1].integer > 0) return true;
      std::this_thread::sleep_for(50ms);  // polling the server's subscriber count, bounded
    }
    return false;
  }
  void publish(const char* channel, const std::string& payload) {
    std::string err;
    ASSERT_TRUE(cli_.command({"PUBLISH", channel, payload}, &err)) << err;
  }
  void pose(double dx, double dy, double dyaw_rad) {
    ct::PoseChange c;
    c.dx = dx, c.dy = dy, c.dyaw = dyaw_rad;
    c.timestamp = std::to_string(++stamp_);
    publish(ct::kPoseChangeChannel, ct::pose_change_message(c));
  }
  void estop(bool engaged) {
    publish(ct::kStopChannel,
            ct::stop_message({engaged, engaged ? "operator e-stop" : "operator reset", std::to_string(sm::bus::now_ns())}));
  }
  bool eventually(const std::function<bool()>& pred, std::chrono::milliseconds timeout) { return ::eventually(*robot_, pred, timeout); }
  std::optional<sm::Event> await_event(const std::string& id, const std::string& text, std::chrono::milliseconds timeout) {
    return ::await_event(*events_, id, text, timeout);
  }

  sm::test::RedisServer redis_;
  sm::redis::Client cli_;
  std::unique_ptr<Ros2Robot> robot_;
  std::unique_ptr<sm::bus::Reader<sm::Event>> events_;
  std::unique_ptr<sm::Component> exec_;
  std::size_t mark_ = 0;
  std::uint64_t stamp_ = 0;
};

}  // namespace

TEST_F(LabExecutorTest, RedisMotionBecomesTimedTwistLegsAndTopicStopStopsTheRobotAtOnce) {
  pose(0.6, 0, 0);     // 2 s forward at 0.3 m/s
  pose(0, 0, 0.1745);  // a 10 degree turn queued behind it: cancelled too
  ASSERT_TRUE(robot_->wait_twists([&](const auto& t) { return runs(t, mark_).size() >= 1 && runs(t, mark_)[0].count >= 3; }, 5s));
  const auto first = runs(robot_->twists(), mark_)[0];
  EXPECT_DOUBLE_EQ(first.vx, 0.3) << "dx forward at libs/motion's speed, REP-103 +x";
  const auto stopped_at = Clock::now();
  estop(true);
  const auto zero = zero_twist_after(*robot_, mark_, stopped_at, 2s);
  ASSERT_TRUE(zero) << "no zero Twist after topic.stop";
  const std::size_t zero_at = *zero;
  const double latency_ms = seconds(robot_->twists()[zero_at].at - stopped_at) * 1000;
  std::printf("lab executor e-stop: PUBLISH topic.stop -> zero Twist received by the robot: %.2f ms\n", latency_ms);
  RecordProperty("stop_to_zero_twist_ms", std::to_string(latency_ms));
  EXPECT_LT(latency_ms, 1000.0) << "the stop cuts the 2 s leg";
  EXPECT_TRUE(await_event("estop_engaged", "2 motion(s) cancelled", 5s)) << "the running and the queued motion are both cancelled";
  EXPECT_FALSE(moves_after(*robot_, zero_at, 2500ms)) << "a non-zero Twist after the stop";
  // while engaged: refused, and no motion
  const auto before = robot_->twist_count();
  pose(0.3, 0, 0);
  EXPECT_TRUE(await_event("motion_refused", "the e-stop is engaged", 5s));
  EXPECT_FALSE(robot_->wait_twists([&](const auto& t) { return t.size() > before; }, 500ms)) << "a refused motion moved the robot";
  // released: motion again
  estop(false);
  ASSERT_TRUE(await_event("estop_released", "operator reset", 5s));
  pose(0.03, 0, 0);
  EXPECT_TRUE(robot_->wait_twists(
      [&](const auto& t) {
        for (std::size_t i = before; i < t.size(); ++i)
          if (t[i].vx > 0) return true;
        return false;
      },
      5s))
      << "no motion after the release";
}

// A stop message that cannot be read is a stop: the executor fails closed.
TEST_F(LabExecutorTest, AStopMessageThatCannotBeReadEngagesTheStop) {
  publish(ct::kStopChannel, "{not json");
  EXPECT_TRUE(await_event("estop_engaged", "topic.stop could not be read", 5s));
  const auto before = robot_->twist_count();
  pose(0.3, 0, 0);
  EXPECT_TRUE(await_event("motion_refused", "the e-stop is engaged", 5s));
  EXPECT_FALSE(moves_after(*robot_, before, 500ms));
}

// The operator's e-stop end to end, through the lab PC's executor: control's estop command ->
// MotionStop -> gateway_redis -> topic.stop on the robot's Redis -> lab.RedisExecutor -> a zero
// Twist at the robot, and every motion refused until the operator resets it.
TEST_F(LabExecutorTest, TheOperatorsEStopReachesTheRobotThroughTheGatewayAndTheExecutor) {
  auto gateway = sm::test::start_component(*host_, "gateway.Redis", "gateway_redis", {{"redis_port", std::to_string(redis_.port())}});
  auto control = sm::test::start_component(*host_, "control.Control", "control");
  ASSERT_TRUE(gateway && control);
  sm::bus::Client<sm::Command, sm::CommandAck> commands(*world_, sm::topics::kCommandService);
  ASSERT_TRUE(commands.wait_for_service(10s));
  auto command = [&](const std::string& name) {
    sm::Command c;
    c.target("control");
    c.name(name);
    c.args_json(R"({"reason": "hand on the robot"})");
    return commands.call(c, 10s);
  };
  pose(0.6, 0, 0);  // 2 s forward, as gateway_redis forwards a motion of control's
  ASSERT_TRUE(robot_->wait_twists([&](const auto& t) { return runs(t, mark_).size() >= 1 && runs(t, mark_)[0].count >= 3; }, 5s));
  const auto stopped_at = Clock::now();
  auto ack = command("estop");
  ASSERT_TRUE(ack && ack->accepted()) << (ack ? ack->message() : "no ack");
  const auto zero = zero_twist_after(*robot_, mark_, stopped_at, 5s);
  ASSERT_TRUE(zero) << "the operator's e-stop did not reach the robot";
  const std::size_t zero_at = *zero;
  std::printf("operator e-stop -> control -> gateway_redis -> topic.stop -> executor -> zero Twist: %.2f ms\n",
              seconds(robot_->twists()[zero_at].at - stopped_at) * 1000);
  EXPECT_TRUE(await_event("estop_engaged", "hand on the robot", 5s)) << "the executor names the operator's reason";
  EXPECT_FALSE(moves_after(*robot_, zero_at, 2500ms)) << "a non-zero Twist after the stop";
  const auto ack2 = command("reset_estop");
  ASSERT_TRUE(ack2 && ack2->accepted());
  EXPECT_TRUE(await_event("estop_released", "", 5s)) << "the release reaches the executor too";
  control->stop();
  gateway->stop();
}
