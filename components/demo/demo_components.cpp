// Demo components: a synthetic camera and a frame counter, to show a deployment working end to end
// (samples crossing processes, params, a service address handed to a component, housekeeping).

#include <cmath>
#include <thread>

#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "spacemind/lidar/summary.hpp"
#include "spacemind/redis/client.hpp"

namespace sm::demo {

// Publishes rgb8 frames with a moving gradient at a fixed rate.
class FramePublisher : public Component {
 public:
  explicit FramePublisher(Context ctx) : Component(std::move(ctx), info()) {
    // a process that hangs before its first heartbeat (health's and the launcher's tests)
    std::this_thread::sleep_for(std::chrono::duration<double>(params().get_double("start_delay_s")));
  }
  static const ComponentInfo& info() {
    static const ComponentInfo i{
        "demo.FramePublisher",
        "Synthetic camera: rgb8 frames with a moving gradient",
        {
            ParamSpec::Double("rate_hz", 5, "Hz", "frame rate").range(0.1, 200),
            ParamSpec::Int("width", 320, "px", "frame width").range(1, 8192).fixed(),
            ParamSpec::Int("height", 240, "px", "frame height").range(1, 8192).fixed(),
            ParamSpec::Double("start_delay_s", 0, "s", "the component takes this long to be created: no heartbeat meanwhile (a hung start)")
                .range(0, 3600)
                .fixed(),
        },
        {PortSpec::publishes<::sm::Image>(topics::kImage, bus::QosPreset::BulkImage, "rgb8 frames")},
        {},
        {},
        {{"frames_published", "", ""}, {"frames_dropped", "", "frames the middleware refused"}}};
    return i;
  }

 protected:
  void on_configure() override { writer_ = advertise<::sm::Image>(topics::kImage); }
  void on_activate() override { restart_timer(); }
  void on_deactivate() override { cancel_timer(timer_); }
  void on_param_changed(const std::string& name) override {
    if (name == "rate_hz" && state() == ::sm::ComponentState::STATE_ACTIVE) restart_timer();
  }

 private:
  void restart_timer() {
    if (timer_) cancel_timer(timer_);
    auto period = std::chrono::duration<double>(1.0 / params().get_double("rate_hz"));
    timer_ = every(std::chrono::duration_cast<std::chrono::nanoseconds>(period), [this] { publish(); });
  }
  void publish() {
    const auto w = static_cast<uint32_t>(params().get_int("width"));
    const auto h = static_cast<uint32_t>(params().get_int("height"));
    ::sm::Image img;
    img.name("demo_" + std::to_string(frame_) + ".raw");
    img.width(w);
    img.height(h);
    img.encoding("rgb8");
    img.step(w * 3);
    auto& data = img.data();
    data.resize(static_cast<std::size_t>(w) * h * 3);
    for (uint32_t y = 0; y < h; ++y)
      for (uint32_t x = 0; x < w; ++x) {
        auto* px = &data[(static_cast<std::size_t>(y) * w + x) * 3];
        px[0] = static_cast<uint8_t>((x + frame_ * 4) & 0xff);
        px[1] = static_cast<uint8_t>(y & 0xff);
        px[2] = static_cast<uint8_t>(frame_ & 0xff);
      }
    ++frame_;
    if (writer_->write(img))
      count("frames_published");
    else
      count("frames_dropped");
  }

  std::unique_ptr<bus::Writer<::sm::Image>> writer_;
  std::uint64_t timer_ = 0;
  std::uint64_t frame_ = 0;
};
SM_REGISTER_COMPONENT(FramePublisher)

// Counts frames, checks that sequence numbers arrive in order, and (when given a Redis address)
// stores the count in Redis once a second.
class FrameCounter : public Component {
 public:
  explicit FrameCounter(Context ctx) : Component(std::move(ctx), info()) {}
  ~FrameCounter() override { stop(); }
  static const ComponentInfo& info() {
    static const ComponentInfo i{
        "demo.FrameCounter",
        "Counts frames and gaps; optionally mirrors the count into Redis",
        {
            ParamSpec::String("redis_host", "127.0.0.1", "Redis host (loopback)").fixed(),
            ParamSpec::Int("redis_port", 0, "", "Redis port, 0 = do not use Redis").range(0, 65535).fixed(),
            ParamSpec::String("redis_key", "spacemind:demo:frames_received", "key to SET"),
        },
        {PortSpec::subscribes<::sm::Image>(topics::kImage, bus::QosPreset::BulkImage, "frames to count")},
        {},
        {{"redis_unreachable", ::sm::Severity::SEVERITY_WARNING, "the Redis given in redis_port cannot be reached"}},
        {{"frames_received", "", ""},
         {"frames_gap", "", "frames missing from a source's sequence"},
         {"frames_malformed", "", "data size not step x height"},
         {"redis_writes", "", ""},
         {"redis_errors", "", ""},
         {"frames_per_s", "Hz", "frames in the last second", true}}};
    return i;
  }

 protected:
  void on_configure() override {
    reader_ = subscribe<::sm::Image>(topics::kImage, [this](const ::sm::Image& img) { on_frame(img); });
  }
  void on_activate() override {
    timer_ = every(std::chrono::seconds(1), [this] { report(); });
  }
  void on_deactivate() override { cancel_timer(timer_); }

 private:
  void on_frame(const ::sm::Image& img) {
    const auto& src = img.header().source();
    auto& last = last_seq_[src];
    if (last != 0 && img.header().seq() != last + 1) count("frames_gap", img.header().seq() - last - 1);
    last = img.header().seq();
    if (img.data().size() != static_cast<std::size_t>(img.step()) * img.height()) count("frames_malformed");
    count("frames_received");
  }

  void report() {
    const auto received = counter("frames_received");
    log().info("frames received " + std::to_string(received) + " (+" + std::to_string(received - last_report_) + "/s), gaps " +
               std::to_string(counter("frames_gap")));
    telemetry("frames_per_s", static_cast<double>(received - last_report_), "Hz");
    last_report_ = received;
    const int port = static_cast<int>(params().get_int("redis_port"));
    if (port == 0) return;
    std::string err;
    if (!redis_.connected() && !redis_.connect({params().get_string("redis_host"), port, 0, "", 1.0}, &err)) {
      emit_event(::sm::Severity::SEVERITY_WARNING, "redis_unreachable",
                 "cannot connect to Redis at " + params().get_string("redis_host") + ":" + std::to_string(port) + ": " + err);
      return;
    }
    const std::string value = std::to_string(received);
    auto reply = redis_.command({"SET", params().get_string("redis_key"), value}, &err);
    if (!reply || reply->type == redis::Reply::Type::Error) {
      count("redis_errors");
      return;
    }
    count("redis_writes");
  }

  std::unique_ptr<bus::Reader<::sm::Image>> reader_;
  std::map<std::string, std::uint64_t> last_seq_;
  std::uint64_t timer_ = 0;
  std::uint64_t last_report_ = 0;
  redis::Client redis_;  // executor thread only
};
SM_REGISTER_COMPONENT(FrameCounter)

}  // namespace sm::demo

namespace sm::demo {

// Logs what arrives from a backend through gateway_redis: one line per image, a LiDAR summary, and
// (when enabled) the referee's pose truth.
class SensorLogger : public Component {
 public:
  explicit SensorLogger(Context ctx) : Component(std::move(ctx), info()) {}
  static const ComponentInfo& info() {
    static const ComponentInfo i{"demo.SensorLogger",
                                 "Logs images, LiDAR summaries and (optionally) pose truth as they arrive",
                                 {ParamSpec::Bool("log_truth", true, "also log the referee's pose truth")},
                                 {PortSpec::subscribes<::sm::Image>(topics::kImage, bus::QosPreset::BulkImage, "one log line per frame"),
                                  PortSpec::subscribes<::sm::Lidar>(topics::kLidar, bus::QosPreset::State, "one log line per scan"),
                                  PortSpec::subscribes<::sm::PoseTruth>(topics::kPoseTruth, bus::QosPreset::Sensor, "with log_truth")},
                                 {},
                                 {},
                                 {{"images", "", ""}, {"lidar_scans", "", ""}, {"truth", "", ""}}};
    return i;
  }

 protected:
  void on_configure() override {
    images_ = subscribe<::sm::Image>(topics::kImage, [this](const ::sm::Image& img) {
      count("images");
      log().info("image " + img.name() + " " + std::to_string(img.width()) + "x" + std::to_string(img.height()) + " " + img.encoding() +
                 " " + std::to_string(img.data().size() / 1024) + " KiB stamp " + std::to_string(img.header().stamp_ns()));
    });
    lidar_ = subscribe<::sm::Lidar>(topics::kLidar, [this](const ::sm::Lidar& l) {
      count("lidar_scans");
      const lidar::Summary s = lidar::summarize(l.xyz());
      char buf[128];
      std::snprintf(buf, sizeof buf, "lidar %zu points (total %u), nearest %.2f m", s.points, l.total_points(), s.nearest_m.value_or(-1.0));
      log().info(buf);
    });
    if (params().get_bool("log_truth"))
      truth_ = subscribe<::sm::PoseTruth>(topics::kPoseTruth, [this](const ::sm::PoseTruth& t) {
        count("truth");
        char buf[160];
        std::snprintf(buf, sizeof buf, "truth: distance %.2f m, azimuth %.1f deg, elevation %.1f deg, collision %s", t.distance(),
                      t.azimuth_deg(), t.elevation_deg(), t.collision() ? "yes" : "no");
        log().info(buf);
      });
  }

 private:
  std::unique_ptr<bus::Reader<::sm::Image>> images_;
  std::unique_ptr<bus::Reader<::sm::Lidar>> lidar_;
  std::unique_ptr<bus::Reader<::sm::PoseTruth>> truth_;
};
SM_REGISTER_COMPONENT(SensorLogger)

}  // namespace sm::demo
