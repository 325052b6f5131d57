// gateway.Ros2: the adapter to a robot that speaks ROS 2, over DDS directly (no Redis, no Python
// bridge). The robot's topics and types are used as ROS 2 puts them on the wire: topic "rt/<name>",
// type "<pkg>::msg::dds_::<Type>_" (idl/Ros2.idl).
//   robot -> us: sensor_msgs/Image or CompressedImage -> sm::Image (+ a FrameNotice),
//                sensor_msgs/LaserScan -> sm::Lidar (points in our camera frame)
//   us -> robot: sm::PoseChange -> geometry_msgs/Twist legs on cmd_vel (dx, then dy, then dyaw,
//                timed, each stopped and settled: the lab executor control's timed model expects);
//                sm::MotionStop engaged -> a zero Twist at once, motions refused until released.
// Samples keep the robot's header stamp; a frame or scan not newer than the last is not republished.
// A malformed frame or scan is dropped with an event that says what was wrong.
#include <atomic>
#include <cmath>
#include <cstdio>
#include <map>
#include <thread>

#include "leg_driven.hpp"
#include "leg_executor.hpp"
#include "leg_params.hpp"
#include "ros2_conversion.hpp"
#include "ros2_qos.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"

namespace sm::gateway {

namespace ros = ::sm::gateway_ros2;
using RosImage = ::sensor_msgs::msg::dds_::Image_;
using RosCompressedImage = ::sensor_msgs::msg::dds_::CompressedImage_;
using RosLaserScan = ::sensor_msgs::msg::dds_::LaserScan_;
using RosTwist = ::geometry_msgs::msg::dds_::Twist_;

namespace {
using gateway_ros2::kRosCommandQos;
using gateway_ros2::kRosSensorQos;
}  // namespace

class Ros2Gateway : public ros::LegDrivenComponent {
 public:
  explicit Ros2Gateway(Context ctx) : LegDrivenComponent(std::move(ctx), info()) {}
  ~Ros2Gateway() override {
    stop_sensors();
    stop();
  }

  static const ComponentInfo& info() {
    static const ComponentInfo i{
        "gateway.Ros2",
        "Bridges DDS and a ROS 2 robot directly: camera and LaserScan in, timed cmd_vel Twists out, e-stop",
        ros::with_leg_params(
            {
                ParamSpec::String("camera_format", "raw", "raw: sensor_msgs/Image; compressed: sensor_msgs/CompressedImage (PNG or JPEG)")
                    .one_of({"raw", "compressed"})
                    .fixed(),
                ParamSpec::String("camera_topic", "",
                                  "the camera's ROS 2 topic; empty: /camera/image_raw (raw) or /camera/image_raw/compressed")
                    .fixed(),
                ParamSpec::String("scan_topic", "/scan", "the LaserScan's ROS 2 topic; empty: no scan").fixed(),
                ParamSpec::String(
                    "sensor_reliability", "best_effort",
                    "camera and scan readers: best_effort (ROS 2's sensor-data QoS; also matches a reliable publisher) or reliable")
                    .one_of({"best_effort", "reliable"})
                    .fixed(),
                ParamSpec::String(
                    "image_encoding", "png",
                    "png: every frame as a PNG (as gateway.Redis publishes; the agent takes PNG or JPEG); raw: pixels (rgb8, bgr8, mono8)")
                    .one_of({"png", "raw"}),
            },
            false),
        {
            PortSpec::subscribes<RosImage>("rt/camera/image_raw", kRosSensorQos,
                                           "camera_format=raw: the robot's camera (topic: camera_topic; reliability: sensor_reliability)"),
            PortSpec::subscribes<RosCompressedImage>("rt/camera/image_raw/compressed", kRosSensorQos,
                                                     "camera_format=compressed: the robot's PNG or JPEG frames (topic: camera_topic)"),
            PortSpec::subscribes<RosLaserScan>("rt/scan", kRosSensorQos, "the robot's planar scan (topic: scan_topic)"),
            PortSpec::publishes<RosTwist>(
                "rt/cmd_vel", kRosCommandQos,
                "each leg's velocity at cmd_rate_hz, then a zero Twist (REP-103: +x forward, +y left, +z yaw left)"),
            PortSpec::publishes<::sm::Image>(topics::kImage, bus::QosPreset::BulkImage,
                                             "each camera frame (image_encoding), the robot's stamp"),
            PortSpec::publishes<::sm::FrameNotice>(topics::kFrameNotice, bus::QosPreset::Telemetry,
                                                   "after each Image: that it exists (no pixels)"),
            PortSpec::publishes<::sm::Lidar>(topics::kLidar, bus::QosPreset::State,
                                             "each scan as points in the camera frame (x forward, y right, z down)"),
            PortSpec::subscribes<::sm::PoseChange>(topics::kPoseChange, bus::QosPreset::Command,
                                                   "-> Twist legs: dx, then dy, then dyaw (dz, dpitch, droll ignored)"),
            PortSpec::subscribes<::sm::MotionStop>(topics::kMotionStop, bus::QosPreset::State,
                                                   "engaged: a zero Twist now, queued motions dropped, new ones refused"),
        },
        {},
        {{"frame_rejected", ::sm::Severity::SEVERITY_WARNING,
          "a camera frame or scan was dropped (the message says why); at most once a second per complaint"},
         {"non_planar_ignored", ::sm::Severity::SEVERITY_WARNING,
          "a motion's dz, dpitch or droll was ignored (the robot moves in the plane)"},
         {"motion_refused", ::sm::Severity::SEVERITY_WARNING,
          "a motion was not executed: the e-stop is engaged, the queue is full, or it is not finite"},
         {"estop_engaged", ::sm::Severity::SEVERITY_WARNING, "the e-stop engaged: zero Twist sent (with its latency), motions cancelled"},
         {"estop_released", ::sm::Severity::SEVERITY_INFO, "the e-stop was released: motions are accepted again"}},
        {{"images_published", "", ""},
         {"lidar_published", "", ""},
         {"frames_rejected", "", "camera frames and scans dropped as malformed"},
         {"frames_skipped", "", "frames or scans replaced by a newer one before they were converted"},
         {"stale_images", "", "frames not newer than the last one"},
         {"stale_scans", "", "scans not newer than the last one"},
         {"unstamped_frames", "", "frames or scans with a zero header stamp, stamped on arrival"},
         {"points_dropped", "", "scan ranges outside [range_min, range_max] or not finite"},
         {"motions_received", "", ""},
         {"motions_completed", "", "every leg and settle sent"},
         {"motions_cancelled", "", "running or queued when the e-stop engaged"},
         {"motions_refused", "", ""},
         {"twists_sent", "", ""},
         {"twists_lost", "", "Twists the middleware refused"},
         {"stops", "", "e-stop engagements acted on"},
         {"stop_latency_ms", "ms", "from receiving an engaged MotionStop to its zero Twist written", true}},
        {roles::kBackendBridge},
    };
    return i;
  }

 protected:
  void on_configure() override {
    const bool compressed = params().get_string("camera_format") == "compressed";
    std::string camera = params().get_string("camera_topic");
    if (camera.empty()) camera = compressed ? "/camera/image_raw/compressed" : "/camera/image_raw";
    const bus::QosSpec sensor_qos{params().get_string("sensor_reliability") == "reliable", false, kRosSensorQos.depth};
    on_param_changed("image_encoding");

    image_ = advertise<::sm::Image>(topics::kImage);
    frame_ = advertise<::sm::FrameNotice>(topics::kFrameNotice);
    lidar_ = advertise<::sm::Lidar>(topics::kLidar);
    // The robot's topics are named by params, so these are made here rather than through
    // advertise()/subscribe() (their declared topics are the defaults; the README says so).
    make_leg_driver();
    if (compressed)
      compressed_in_ =
          std::make_unique<bus::Reader<RosCompressedImage>>(participant(), dds_name(camera, "camera_topic"), sensor_qos,
                                                            [this](const RosCompressedImage& m) { hand_over(compressed_slot_, m); });
    else
      raw_in_ = std::make_unique<bus::Reader<RosImage>>(participant(), dds_name(camera, "camera_topic"), sensor_qos,
                                                        [this](const RosImage& m) { hand_over(raw_slot_, m); });
    if (!params().get_string("scan_topic").empty())
      scan_in_ = std::make_unique<bus::Reader<RosLaserScan>>(participant(), dds_name(params().get_string("scan_topic"), "scan_topic"),
                                                             sensor_qos, [this](const RosLaserScan& m) { hand_over(scan_slot_, m); });
    pose_change_ = subscribe<::sm::PoseChange>(topics::kPoseChange, [this](const ::sm::PoseChange& c) { on_pose_change(c); });
    // on the middleware thread: the stop must not wait behind anything on the executor
    stop_in_ = subscribe_direct<::sm::MotionStop>(topics::kMotionStop, [this](const ::sm::MotionStop& s) { on_motion_stop(s); });
  }
  void on_activate() override {
    {
      std::lock_guard<std::mutex> lock(slots_mu_);
      sensors_running_ = true;
    }
    sensors_ = std::thread([this] { sensor_loop(); });
  }
  // On the executor; the sensor thread reads the copy (params are not for other threads).
  void on_param_changed(const std::string& name) override {
    if (name == "image_encoding") to_png_ = params().get_string("image_encoding") == "png";
  }
  void on_deactivate() override {
    stop_sensors();
    cancel_motions();
  }

 private:
  std::string dds_name(const std::string& ros_name, const char* param) {
    std::string err;
    auto n = ros::dds_topic_name(ros_name, &err);
    if (!n) throw std::runtime_error(std::string(param) + ": " + err);
    return *n;
  }

  // ------------------------------------------------------------------ robot -> DDS
  // On the middleware thread: the newest sample waits for the sensor thread (a MiB frame is
  // converted there, not on the middleware's or the executor's thread).
  template <class T>
  void hand_over(std::optional<T>& slot, const T& sample) {
    {
      std::lock_guard<std::mutex> lock(slots_mu_);
      if (slot) count("frames_skipped");
      slot = sample;
    }
    slots_cv_.notify_one();
  }

  void stop_sensors() {
    {
      std::lock_guard<std::mutex> lock(slots_mu_);
      sensors_running_ = false;
    }
    slots_cv_.notify_all();
    if (sensors_.joinable()) sensors_.join();
  }

  void sensor_loop() {
    std::unique_lock<std::mutex> lock(slots_mu_);
    for (;;) {
      slots_cv_.wait(lock, [&] { return !sensors_running_ || raw_slot_ || compressed_slot_ || scan_slot_; });
      if (!sensors_running_) return;
      auto raw = std::move(raw_slot_);
      auto compressed = std::move(compressed_slot_);
      auto scan = std::move(scan_slot_);
      raw_slot_.reset(), compressed_slot_.reset(), scan_slot_.reset();
      lock.unlock();
      try {
        if (raw) on_raw_image(*raw);
        if (compressed) on_compressed_image(*compressed);
        if (scan) on_scan(*scan);
      } catch (const std::exception& e) {  // a bad sample must not take the process down
        reject("sensor sample", e.what());
      }
      lock.lock();
    }
  }

  void reject(const std::string& where, const std::string& why) {
    count("frames_rejected");
    const auto now = std::chrono::steady_clock::now();
    std::lock_guard<std::mutex> l(reject_mu_);
    auto& last = last_reject_event_[where + why];
    if (now - last < std::chrono::seconds(1)) return;  // the same complaint at most once a second
    last = now;
    emit_event(::sm::Severity::SEVERITY_WARNING, "frame_rejected", where + ": " + why);
  }

  // The robot's stamp in ns, or our receive time for a zero stamp; nullopt (rejected) when invalid.
  std::optional<std::uint64_t> robot_stamp(const ::std_msgs::msg::dds_::Header_& h, const std::string& where) {
    if (h.stamp().sec() == 0 && h.stamp().nanosec() == 0) {
      count("unstamped_frames");
      return bus::now_ns();
    }
    auto s = ros::stamp_ns(h.stamp().sec(), h.stamp().nanosec());
    if (!s) reject(where, "invalid header stamp " + std::to_string(h.stamp().sec()) + " s " + std::to_string(h.stamp().nanosec()) + " ns");
    return s;
  }

  bool fresh(std::uint64_t& last, std::uint64_t stamp, const char* stale_counter) {
    if (stamp <= last) {
      count(stale_counter);
      return false;
    }
    last = stamp;
    return true;
  }

  void on_raw_image(const RosImage& m) {
    const std::string where = "sensor_msgs/Image " + m.header().frame_id();
    auto stamp = robot_stamp(m.header(), where);
    if (!stamp) return;
    std::string err;
    auto f = ros::convert_raw_image(m.encoding(), m.width(), m.height(), m.step(), m.data(), to_png(), &err);
    if (!f) return reject(where, err);
    publish_frame(*stamp, std::move(*f));
  }

  void on_compressed_image(const RosCompressedImage& m) {
    const std::string where = "sensor_msgs/CompressedImage " + m.header().frame_id();
    auto stamp = robot_stamp(m.header(), where);
    if (!stamp) return;
    std::string err;
    auto f = ros::convert_compressed_image(m.format(), m.data(), to_png(), &err);
    if (!f) return reject(where, err);
    publish_frame(*stamp, std::move(*f));
  }

  bool to_png() const { return to_png_.load(); }

  void publish_frame(std::uint64_t stamp, ros::Frame f) {
    if (!fresh(last_image_, stamp, "stale_images")) return;
    ::sm::Image img;
    img.header().stamp_ns(stamp);
    img.name(std::to_string(stamp) + "." + f.encoding);
    img.width(f.width);
    img.height(f.height);
    img.encoding(f.encoding);
    img.step(f.step);
    img.data(std::move(f.data));
    if (!image_->write(img)) return;
    count("images_published");
    ::sm::FrameNotice n;
    n.header().stamp_ns(stamp);
    n.name(img.name());
    n.width(img.width());
    n.height(img.height());
    frame_->write(n);
  }

  void on_scan(const RosLaserScan& m) {
    const std::string where = "sensor_msgs/LaserScan " + m.header().frame_id();
    auto stamp = robot_stamp(m.header(), where);
    if (!stamp) return;
    if (!std::isfinite(m.angle_min()) || !std::isfinite(m.angle_increment()))
      return reject(where, "angle_min or angle_increment is not finite");
    if (!fresh(last_scan_, *stamp, "stale_scans")) return;
    auto pts = ros::scan_to_points(m.angle_min(), m.angle_max(), m.angle_increment(), m.range_min(), m.range_max(), m.ranges());
    count("points_dropped", pts.dropped);
    ::sm::Lidar l;
    l.header().stamp_ns(*stamp);
    l.total_points(static_cast<std::uint32_t>(pts.xyz.size() / 3));
    l.xyz(std::move(pts.xyz));
    l.angle_min(pts.angle_min), l.angle_max(pts.angle_max), l.angle_increment(pts.angle_increment);
    l.range_min(m.range_min()), l.range_max(m.range_max());
    if (lidar_->write(l)) count("lidar_published");
  }

  // ------------------------------------------------------------------ DDS -> robot
  // On the executor: checked and queued; the legs run on the leg executor's own thread.
  void on_pose_change(const ::sm::PoseChange& c) {
    count("motions_received");
    const std::string id = std::to_string(c.command_id());
    for (double v : {c.dx(), c.dy(), c.dz(), c.dpitch(), c.droll(), c.dyaw()})
      if (!std::isfinite(v)) return refuse(id, "a component is not finite");
    if (c.dz() != 0 || c.dpitch() != 0 || c.droll() != 0) {
      char b[200];
      std::snprintf(b, sizeof b, "motion %s: dz %.3f m, dpitch %.4f rad, droll %.4f rad ignored (the robot moves in x, y and yaw only)",
                    id.c_str(), c.dz(), c.dpitch(), c.droll());
      emit_event(::sm::Severity::SEVERITY_WARNING, "non_planar_ignored", b);
    }
    queue_motion(c.command_id(), id, c.dx(), c.dy(), c.dyaw(),
                 {params().get_double("linear_mps"), params().get_double("angular_degps"), params().get_double("settle_s")},
                 params().get_double("cmd_rate_hz"));
  }

  // On the middleware thread, as it arrives.
  void on_motion_stop(const ::sm::MotionStop& s) {
    const auto received = std::chrono::steady_clock::now();
    if (s.engaged())
      engage_stop(s.reason(), received);
    else
      release_stop(s.reason());
  }

  std::unique_ptr<bus::Writer<::sm::Image>> image_;
  std::unique_ptr<bus::Writer<::sm::FrameNotice>> frame_;
  std::unique_ptr<bus::Writer<::sm::Lidar>> lidar_;

  std::mutex slots_mu_;
  std::condition_variable slots_cv_;
  bool sensors_running_ = false;
  std::optional<RosImage> raw_slot_;
  std::optional<RosCompressedImage> compressed_slot_;
  std::optional<RosLaserScan> scan_slot_;
  std::thread sensors_;
  std::uint64_t last_image_ = 0, last_scan_ = 0;  // sensor thread only
  std::atomic<bool> to_png_{true};

  std::mutex reject_mu_;
  std::map<std::string, std::chrono::steady_clock::time_point> last_reject_event_;

  std::unique_ptr<bus::Reader<RosImage>> raw_in_;
  std::unique_ptr<bus::Reader<RosCompressedImage>> compressed_in_;
  std::unique_ptr<bus::Reader<RosLaserScan>> scan_in_;
  std::unique_ptr<bus::Reader<::sm::PoseChange>> pose_change_;
  std::unique_ptr<bus::Reader<::sm::MotionStop>> stop_in_;
};
SM_REGISTER_COMPONENT(Ros2Gateway)

}  // namespace sm::gateway
