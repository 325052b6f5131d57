// gateway.Redis: the DDS <-> Redis contract bridge. The contract itself (names, every payload's
// parse and format, the validation errors) is libs/redis's; this component is the wiring.
//   Redis -> DDS: topic.img (+ latest_segmentation_data, latest_lidar_data, latest_pose_truth) ->
//                 sm::Image (+ a FrameNotice), sm::Segmentation, sm::Lidar, sm::PoseTruth (truth to
//                 the referee topic only; its delta-v, when the backend gives one, also as a
//                 PropulsionReport)
//   DDS -> Redis: sm::PoseChange -> topic.pose_change, sm::AbsolutePose -> topic.pose,
//                 sm::Exposure -> topic.exposure
// Samples keep the backend's timestamp; a sample is published only when its timestamp is newer than
// the last one of its kind (never a stale frame as new). Malformed payloads are rejected with an
// event saying what was wrong. LiDAR points leave in the body frame whatever frame the backend
// writes (lidar_frame: the lab bridge's LaserScan is REP-103, y left). A lost Redis is reconnected without touching the DDS side.
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <limits>
#include <map>
#include <regex>
#include <thread>

#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "spacemind/redis/client.hpp"
#include "spacemind/redis/contract.hpp"

namespace sm::gateway {

namespace ct = sm::contract;

class RedisGateway : public Component {
 public:
  explicit RedisGateway(Context ctx) : Component(std::move(ctx), info()) {}
  ~RedisGateway() override {
    stop_reader();
    stop();
  }

  static const ComponentInfo& info() {
    static const ComponentInfo i{
        "gateway.Redis",
        "Bridges DDS and the Redis contract of the simulators and the lab robot",
        {
            ParamSpec::String("redis_host", "127.0.0.1", "Redis host").fixed(),
            ParamSpec::Int("redis_port", 6379, "", "Redis port").range(1, 65535).fixed(),
            ParamSpec::Int("redis_db", 0, "", "Redis database").range(0, 15).fixed(),
            ParamSpec::String("redis_password_file", "", "a file holding the Redis password (AUTH; mode 600), empty for none").fixed(),
            ParamSpec::String("redis_password_env", "",
                              "or: the environment variable holding it (never a param value: argv and logs show those)")
                .fixed(),
            ParamSpec::String("key_prefix", "", "prefix of the latest_* keys (the lab bridge uses agv_test:)").fixed(),
            ParamSpec::String("lidar_frame", "body",
                              "the frame the backend writes latest_lidar_data in: body (x forward, y right, z down: sm-sim, AirSim, "
                              "Three.js) or rep103 (ROS: x forward, y left, z up: the lab robot's LaserScan bridge); converted to body")
                .one_of({"body", "rep103"})
                .fixed(),
            ParamSpec::Double("max_payload_mib", 64, "MiB", "larger payloads are rejected").range(0.01, 1024),
            ParamSpec::Double("poll_hz", 10, "Hz", "how often the latest_* keys are checked between images").range(0.5, 100),
            ParamSpec::Bool("publish_truth", true, "publish latest_pose_truth on the referee topic"),
            ParamSpec::Double("scene_reset_timeout_s", 10, "s", "warm episodes: longest wait for the backend's answer to a scene reset")
                .range(0.1, 120),
            ParamSpec::Double("observation_timeout_s", 10, "s",
                              "control's: a motion stamped longer ago than this is one control has given up on (delivered after a link "
                              "outage, say): not forwarded, never executed blind; 0: any age. Needs the hosts' clocks in step")
                .range(0, 3600),
        },
        {
            PortSpec::publishes<::sm::Image>(topics::kImage, bus::QosPreset::BulkImage,
                                             "topic.img: the PNG as it came, the backend's stamp"),
            PortSpec::publishes<::sm::FrameNotice>(topics::kFrameNotice, bus::QosPreset::Telemetry,
                                                   "after each Image: that it exists (no pixels)"),
            PortSpec::publishes<::sm::Segmentation>(topics::kSegmentation, bus::QosPreset::BulkImage, "latest_segmentation_data (polled)"),
            PortSpec::publishes<::sm::Lidar>(topics::kLidar, bus::QosPreset::State, "latest_lidar_data (polled)"),
            PortSpec::publishes<::sm::PoseTruth>(
                topics::kPoseTruth, bus::QosPreset::State,
                "latest_pose_truth (polled), for the referee only; reliable, the latest kept for a late reader"),
            PortSpec::publishes<::sm::PropulsionReport>(topics::kPropulsion, bus::QosPreset::Telemetry,
                                                        "the backend's delta_v_used_mps, when it reports one"),
            PortSpec::subscribes<::sm::PoseChange>(topics::kPoseChange, bus::QosPreset::Command, "-> topic.pose_change (m, rad)"),
            PortSpec::subscribes<::sm::AbsolutePose>(topics::kAbsolutePose, bus::QosPreset::Command, "-> topic.pose"),
            PortSpec::subscribes<::sm::Exposure>(topics::kExposure, bus::QosPreset::Command, "-> topic.exposure (EV)"),
            PortSpec::subscribes<::sm::MotionStop>(topics::kMotionStop, bus::QosPreset::State,
                                                   "control's e-stop -> topic.stop at once (SpaceMind's extension)"),
        },
        {},
        {{"redis_connected", ::sm::Severity::SEVERITY_INFO, "connected (again) to Redis"},
         {"redis_unreachable", ::sm::Severity::SEVERITY_WARNING, "Redis cannot be reached; retrying, the DDS side stays up"},
         {"redis_disconnected", ::sm::Severity::SEVERITY_WARNING, "the connection was lost; reconnecting"},
         {"payload_rejected", ::sm::Severity::SEVERITY_WARNING,
          "a payload broke the contract (the message says how); at most once a second per complaint"},
         {"command_not_delivered", ::sm::Severity::SEVERITY_ERROR, "a motion or exposure command could not be published to Redis"},
         {"command_expired", ::sm::Severity::SEVERITY_WARNING,
          "a motion arrived older than observation_timeout_s (control gave up on it): not forwarded"},
         {"command_duplicate", ::sm::Severity::SEVERITY_WARNING,
          "a command sent again (control's resend) that the backend already got: not forwarded"},
         {"stop_forwarded", ::sm::Severity::SEVERITY_WARNING, "an e-stop went to the backend (with the time it took from control)"},
         {"stop_released", ::sm::Severity::SEVERITY_INFO, "the e-stop's release went to the backend"}},
        {{"images_published", "", ""},
         {"segmentations_published", "", ""},
         {"lidar_published", "", ""},
         {"truth_published", "", ""},
         {"payloads_rejected", "", "payloads that broke the contract"},
         {"commands_forwarded", "", "commands published to Redis"},
         {"commands_duplicate", "", "commands already forwarded (by this or an earlier instance): dropped"},
         {"commands_expired", "", "motions older than observation_timeout_s on arrival: dropped"},
         {"commands_lost", "", "commands that could not be"},
         {"stale_images", "", "frames older than the last one"},
         {"images_recovered", "", "frames taken from latest_image_data (bootstrap, or a lost topic.img)"},
         {"scene_resets", "", "warm episodes: scenes the backend reset"},
         {"stale_segmentations", "", ""},
         {"stale_lidar", "", ""},
         {"stale_truth", "", ""},
         {"stop_forward_ms", "ms", "from control engaging the e-stop to its PUBLISH on topic.stop", true}},
        {roles::kBackendBridge, roles::kResetsScene},
    };
    return i;
  }

 protected:
  void on_configure() override {
    opts_.host = params().get_string("redis_host");
    opts_.port = static_cast<int>(params().get_int("redis_port"));
    opts_.db = static_cast<int>(params().get_int("redis_db"));
    std::string err;
    auto password = redis::read_password(params().get_string("redis_password_file"), params().get_string("redis_password_env"), &err);
    if (!password) throw std::runtime_error(err);
    opts_.password = *password;
    opts_.timeout_s = 1.0;
    prefix_ = params().get_string("key_prefix");
    lidar_frame_ = *ct::parse_lidar_frame(params().get_string("lidar_frame"));  // one_of: always one of the two
    image_ = advertise<::sm::Image>(topics::kImage);
    frame_ = advertise<::sm::FrameNotice>(topics::kFrameNotice);
    seg_ = advertise<::sm::Segmentation>(topics::kSegmentation);
    lidar_ = advertise<::sm::Lidar>(topics::kLidar);
    truth_ = advertise<::sm::PoseTruth>(topics::kPoseTruth);
    propulsion_ = advertise<::sm::PropulsionReport>(topics::kPropulsion);
    pose_change_ = subscribe<::sm::PoseChange>(topics::kPoseChange, [this](const auto& c) {
      if (expired("pose_change", c.header().stamp_ns(), c.command_id())) return;
      ct::PoseChange m{c.dx(), c.dy(), c.dz(), c.dpitch(), c.droll(), c.dyaw(), std::to_string(c.header().stamp_ns())};
      send(ct::kPoseChangeChannel, ct::pose_change_message(m), c.command_id(), m.timestamp);
    });
    pose_ = subscribe<::sm::AbsolutePose>(topics::kAbsolutePose, [this](const auto& c) {
      if (expired("pose", c.header().stamp_ns(), c.command_id())) return;
      ct::AbsolutePose m{c.x(), c.y(), c.z(), c.pitch(), c.roll(), c.yaw(), std::to_string(c.header().stamp_ns())};
      send(ct::kPoseChannel, ct::pose_message(m), c.command_id(), m.timestamp);
    });
    exposure_ = subscribe<::sm::Exposure>(topics::kExposure, [this](const auto& c) {
      send(ct::kExposureChannel, ct::exposure_message(c.exposure_ev(), std::to_string(c.header().stamp_ns())), c.command_id(),
           std::to_string(c.header().stamp_ns()));
    });
    // control's e-stop: on to the backend at once (control's stamp is this host's clock)
    stop_ = subscribe<::sm::MotionStop>(topics::kMotionStop, [this](const ::sm::MotionStop& m) {
      if (!m.engaged() && !stop_forwarded_) return;  // control's initial "released": nothing to undo
      stop_forwarded_ = true;
      send(ct::kStopChannel, ct::stop_message({m.engaged(), m.reason(), std::to_string(m.header().stamp_ns())}), m.cancelled_command_id());
      const double ms = (static_cast<double>(bus::now_ns()) - static_cast<double>(m.header().stamp_ns())) / 1e6;
      if (m.engaged()) {
        telemetry("stop_forward_ms", ms, "ms");
        emit_event(::sm::Severity::SEVERITY_WARNING, "stop_forwarded",
                   "e-stop sent to the backend on " + std::string(ct::kStopChannel) + " " + fmt_ms(ms) + " after control engaged it");
      } else {
        emit_event(::sm::Severity::SEVERITY_INFO, "stop_released", "e-stop release sent to the backend");
      }
    });
  }
  void on_activate() override {
    running_ = true;
    reader_ = std::thread([this] { reader_loop(); });
  }
  void on_deactivate() override { stop_reader(); }

  // Warm episodes: {"scene": [the backend's options]} resets a simulated backend's scene through
  // the contract's extension (contract.hpp) and waits for its answer; a backend that refuses, or
  // never answers, refuses the episode (it would fly in the last episode's scene).
  void on_begin_episode(const nlohmann::json& args, std::uint64_t) override {
    if (!args.contains("scene")) return;
    ct::SceneReset r;
    if (!args["scene"].is_array()) throw std::runtime_error("scene must be an array of the backend's options");
    for (const auto& a : args["scene"]) r.argv.push_back(a.is_string() ? a.get<std::string>() : a.dump());
    r.id = name() + "." + std::to_string(::getpid()) + "." + std::to_string(++resets_);
    redis::Options o = opts_;
    const double wait_s = params().get_double("scene_reset_timeout_s");
    o.timeout_s = wait_s + 2;
    redis::Client c;
    std::string err;
    if (!c.connect(o, &err)) throw std::runtime_error("scene reset: Redis: " + err);
    const std::string reply_key = std::string(ct::kSceneResetReplyPrefix) + r.id;
    auto pub = c.command({"PUBLISH", ct::kSceneResetChannel, ct::scene_reset_message(r)}, &err);
    if (!pub || pub->type == redis::Reply::Type::Error) throw std::runtime_error("scene reset: PUBLISH failed: " + (pub ? pub->str : err));
    if (pub->integer == 0)
      throw std::runtime_error("scene reset: no backend listens on " + std::string(ct::kSceneResetChannel) +
                               " (is this a simulated backend?)");
    char t[32];
    std::snprintf(t, sizeof t, "%.3f", wait_s);
    auto got = c.command({"BLPOP", reply_key, t}, &err);
    if (!got || got->type != redis::Reply::Type::Array || got->elements.size() != 2)
      throw std::runtime_error("scene reset: the backend did not answer within " + std::string(t) + " s" + (err.empty() ? "" : ": " + err));
    auto rep = ct::parse_scene_reset_reply(got->elements[1].str, &err);
    if (!rep) throw std::runtime_error("scene reset: a malformed answer: " + err);
    if (!rep->ok) throw std::runtime_error("scene reset refused by the backend: " + rep->error);
    count("scene_resets");
  }

 private:
  void stop_reader() {
    running_ = false;
    if (reader_.joinable()) reader_.join();
  }

  // ------------------------------------------------------------------ DDS -> Redis (executor thread)
  // once: a command's stamp (unique per command; a resend keeps it). It is forwarded only if it is
  // not the last one forwarded on its channel, by this instance or an earlier one (the stamp is
  // kept in Redis, set in the same script as the PUBLISH): a restarted gateway never makes a motion
  // twice. A Redis without scripting gets a plain PUBLISH (this instance's memory still dedupes).
  // A motion control has given up on (older than observation_timeout_s: it arrived after an outage, say)
  // is dropped with an event, never executed without anyone waiting for its observation.
  bool expired(const char* what, std::uint64_t stamp_ns, std::uint64_t command_id) {
    const double max_age = params().get_double("observation_timeout_s");
    if (max_age <= 0 || stamp_ns == 0) return false;
    const double age = (static_cast<double>(bus::now_ns()) - static_cast<double>(stamp_ns)) / 1e9;
    if (age <= max_age) return false;
    count("commands_expired");
    emit_event(::sm::Severity::SEVERITY_WARNING, "command_expired",
               std::string(what) + " " + std::to_string(command_id) + " is " + std::to_string(static_cast<int>(age)) +
                   " s old (observation_timeout_s " + std::to_string(static_cast<int>(max_age)) + "): not forwarded");
    return true;
  }

  void send(const char* channel, const std::string& payload, std::uint64_t command_id, std::string once = "") {
    std::string err;
    if (once == "0") once.clear();  // no stamp: nothing to tell a resend by
    if (!once.empty() && last_sent_[channel] == once) return duplicate(channel, command_id);
    static const char* kOnce =
        "if redis.call('GET', KEYS[1]) == ARGV[2] then return -1 end "
        "redis.call('SET', KEYS[1], ARGV[2]) return redis.call('PUBLISH', ARGV[1], ARGV[3])";
    for (int attempt = 0; attempt < 2; ++attempt) {
      if (!cmd_.connected() && !cmd_.connect(opts_, &err)) continue;
      std::optional<redis::Reply> r;
      if (!once.empty() && scripting_) {
        r = cmd_.command({"EVAL", kOnce, "1", prefix_ + "spacemind:gateway:last_forwarded:" + channel, channel, once, payload}, &err);
        if (r && r->type == redis::Reply::Type::Error) {
          scripting_ = false;  // no scripting here: plain PUBLISH from now on
          r = std::nullopt;
        }
      }
      if (!r) r = cmd_.command({"PUBLISH", channel, payload}, &err);
      if (r && r->type != redis::Reply::Type::Error) {
        if (!once.empty()) last_sent_[channel] = once;
        if (r->type == redis::Reply::Type::Integer && r->integer == -1) return duplicate(channel, command_id);
        count("commands_forwarded");
        return;
      }
      if (r) err = r->str;
    }
    count("commands_lost");
    emit_event(::sm::Severity::SEVERITY_ERROR, "command_not_delivered",
               std::string("command ") + std::to_string(command_id) + " for " + channel + " not delivered: " + err);
  }

  void duplicate(const char* channel, std::uint64_t command_id) {
    count("commands_duplicate");
    emit_event(::sm::Severity::SEVERITY_WARNING, "command_duplicate",
               "command " + std::to_string(command_id) + " for " + channel + " was already forwarded: not sent again");
  }

  // ------------------------------------------------------------------ Redis -> DDS (reader thread)
  void reader_loop() {
    redis::Client sub, get;
    bool was_connected = false;
    std::string last_error;
    const int poll_ms = static_cast<int>(1000.0 / params().get_double("poll_hz"));
    while (running_) {
      std::string err;
      if (!sub.connected() || !get.connected()) {
        sub.close();
        get.close();
        if (sub.connect(opts_, &err) && get.connect(opts_, &err) && sub.subscribe({ct::kImageChannel}, &err)) {
          emit_event(::sm::Severity::SEVERITY_INFO, "redis_connected",
                     "connected to Redis " + opts_.host + ":" + std::to_string(opts_.port));
          was_connected = true;
          last_error.clear();
          // bootstrap: the newest frame is on DDS at once, not at the next capture (a gateway
          // started, or reconnected, after the backend)
          last_image_head_.clear();
          recover_image(get, true);
        } else {
          if (was_connected || last_error != err)
            emit_event(::sm::Severity::SEVERITY_WARNING, "redis_unreachable",
                       "Redis " + opts_.host + ":" + std::to_string(opts_.port) + ": " + err + " (retrying)");
          was_connected = false;
          last_error = err;
          sub.close();
          get.close();
          for (int i = 0; i < 5 && running_; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));  // back-off
          continue;
        }
      }
      std::vector<redis::Message> msgs;
      if (!sub.read_messages(&msgs, poll_ms, &err)) {
        emit_event(::sm::Severity::SEVERITY_WARNING, "redis_disconnected", "lost Redis: " + err + " (reconnecting)");
        get.close();
        continue;
      }
      for (const auto& m : msgs) on_image_payload(m.payload);
      recover_image(get, false);
      poll_keys(get);
    }
  }

  // A topic.img message lost (a reconnect, a slow subscriber) is recovered from latest_image_data:
  // its head (the timestamp comes before the MiB of base64) is read each poll, and the whole key
  // only when it holds a frame newer than the last published.
  void recover_image(redis::Client& get, bool always) {
    std::string err;
    const std::string key = prefix_ + ct::kImageKey;
    auto head = get.command({"GETRANGE", key, "0", "255"}, &err);
    if (!head || head->type != redis::Reply::Type::String || head->str.empty()) return;
    static const std::regex stamp_re(R"re("timestamp"\s*:\s*"?([0-9]{1,19}))re");
    std::smatch m;
    bool newer;
    if (std::regex_search(head->str, m, stamp_re))
      newer = std::stoull(m[1].str()) > last_image_.load();
    else
      newer = always || head->str != last_image_head_;  // a backend that writes the timestamp later in the JSON
    last_image_head_ = head->str;
    if (!newer) return;
    auto full = get.command({"GET", key}, &err);
    if (full && full->type == redis::Reply::Type::String) on_image_payload(full->str, key, "images_recovered");
  }

  void poll_keys(redis::Client& get) {
    std::string err;
    auto r = get.command({"MGET", prefix_ + ct::kSegmentationKey, prefix_ + ct::kLidarKey, prefix_ + ct::kPoseTruthKey}, &err);
    if (!r || r->type != redis::Reply::Type::Array || r->elements.size() != 3) return;
    // A key that has not changed since the last poll is not parsed again (it may hold MiB of base64).
    auto changed = [this](int i, const redis::Reply& v) {
      if (v.type != redis::Reply::Type::String || v.str == last_raw_[i]) return false;
      last_raw_[i] = v.str;
      return true;
    };
    if (changed(0, r->elements[0])) on_segmentation_payload(r->elements[0].str);
    if (changed(1, r->elements[1])) on_lidar_payload(r->elements[1].str);
    if (params().get_bool("publish_truth") && changed(2, r->elements[2])) on_truth_payload(r->elements[2].str);
  }

  void reject(const std::string& where, const std::string& why) {
    count("payloads_rejected");
    auto now = std::chrono::steady_clock::now();
    std::lock_guard<std::mutex> l(reject_mu_);
    auto& last = last_reject_event_[where + why];
    if (now - last < std::chrono::seconds(1)) return;  // the same complaint at most once a second
    last = now;
    emit_event(::sm::Severity::SEVERITY_WARNING, "payload_rejected", where + ": " + why);
  }

  // The payload within the size limit, parsed by the contract; a rejection says why.
  template <class Parse>
  auto parsed(const std::string& payload, const std::string& where, Parse parse) -> decltype(parse(payload, nullptr)) {
    const double limit = params().get_double("max_payload_mib") * 1024 * 1024;
    if (static_cast<double>(payload.size()) > limit) {
      reject(where, "payload of " + std::to_string(payload.size()) + " bytes exceeds max_payload_mib");
      return std::nullopt;
    }
    std::string err;
    auto m = parse(payload, &err);
    if (!m) reject(where, err);
    return m;
  }

  // Publishes only samples newer than the last of their kind.
  bool fresh(std::atomic<std::uint64_t>& last, std::uint64_t stamp, const char* kind) {
    if (stamp <= last.load()) {
      if (stamp < last.load()) count(std::string("stale_") + kind);
      return false;
    }
    last = stamp;
    return true;
  }

  // Image and segmentation messages share one schema; both become a PNG-encoded DDS sample.
  template <class Msg>
  bool image_sample(const std::string& payload, const std::string& where, std::atomic<std::uint64_t>& last, const char* kind, Msg* out) {
    auto m = parsed(payload, where, ct::parse_image_message);
    if (!m || !fresh(last, m->stamp_ns, kind)) return false;
    out->header().stamp_ns(m->stamp_ns);
    out->name(m->name);
    out->width(static_cast<std::uint32_t>(m->width));
    out->height(static_cast<std::uint32_t>(m->height));
    out->encoding("png");
    out->data(std::move(m->png));
    return true;
  }

  // also_count: counted once the frame is known good, before it is on DDS (a reader that has the
  // frame sees the counter too)
  bool on_image_payload(const std::string& payload, const std::string& where = ct::kImageChannel, const char* also_count = nullptr) {
    ::sm::Image img;
    if (!image_sample(payload, where, last_image_, "images", &img)) return false;
    if (also_count) count(also_count);
    if (!image_->write(img)) return false;
    count("images_published");
    ::sm::FrameNotice f;
    f.header().stamp_ns(img.header().stamp_ns());
    f.name(img.name());
    f.width(img.width());
    f.height(img.height());
    frame_->write(f);
    return true;
  }

  void on_segmentation_payload(const std::string& payload) {
    ::sm::Segmentation seg;
    if (image_sample(payload, prefix_ + ct::kSegmentationKey, last_seg_, "segmentations", &seg) && seg_->write(seg))
      count("segmentations_published");
  }

  void on_lidar_payload(const std::string& payload) {
    auto m = parsed(payload, prefix_ + ct::kLidarKey, ct::parse_lidar_message);
    if (!m || !fresh(last_lidar_, m->stamp_ns, "lidar")) return;
    *m = ct::lidar_in_frame(std::move(*m), lidar_frame_, ct::LidarFrame::Body);
    ::sm::Lidar l;
    l.header().stamp_ns(m->stamp_ns);
    l.xyz(std::move(m->xyz));
    l.total_points(m->total_points);
    l.angle_min(m->angle_min), l.angle_max(m->angle_max), l.angle_increment(m->angle_increment);
    l.range_min(m->range_min), l.range_max(m->range_max);
    if (lidar_->write(l)) count("lidar_published");
  }

  void on_truth_payload(const std::string& payload) {
    auto m = parsed(payload, prefix_ + ct::kPoseTruthKey, ct::parse_pose_truth);
    if (!m || !fresh(last_truth_, m->stamp_ns, "truth")) return;
    auto vec = [](const ct::Vec3& v, ::sm::Vec3& out) { out.x(v.x), out.y(v.y), out.z(v.z); };
    ::sm::PoseTruth t;
    t.header().stamp_ns(m->stamp_ns);
    vec(m->relative_position, t.relative_position());
    t.distance(m->range());
    t.azimuth_deg(m->azimuth_deg.value_or(0));
    t.elevation_deg(m->elevation_deg.value_or(0));
    vec(m->servicer_position, t.servicer_position());
    if (m->servicer_orientation) {
      const auto& q = *m->servicer_orientation;
      t.servicer_orientation().w(q.w), t.servicer_orientation().x(q.x), t.servicer_orientation().y(q.y), t.servicer_orientation().z(q.z);
      t.has_orientation(true);
    }
    if (m->servicer_attitude) {
      const auto& e = *m->servicer_attitude;
      t.servicer_attitude().pitch(e.pitch), t.servicer_attitude().roll(e.roll), t.servicer_attitude().yaw(e.yaw);
      t.has_orientation(true);
    }
    if (m->velocity_world_mps) vec(*m->velocity_world_mps, t.velocity_world_mps());
    t.delta_v_used_mps(m->delta_v_used_mps.value_or(0));
    t.collision(m->collision.value_or(false));
    t.surface_distance_m(m->surface_distance_m.value_or(std::numeric_limits<double>::quiet_NaN()));
    t.collision_count(m->collision_count ? static_cast<std::int32_t>(*m->collision_count) : -1);
    t.collision_known(m->collision.has_value() || m->collision_count.has_value());
    t.target_name(m->target_name);
    if (truth_->write(t)) count("truth_published");
    if (m->delta_v_used_mps) {
      ::sm::PropulsionReport r;
      r.header().stamp_ns(m->stamp_ns);
      r.delta_v_used_mps(*m->delta_v_used_mps);
      propulsion_->write(r);
    }
  }

  redis::Options opts_;
  std::string prefix_;
  redis::Client cmd_;                             // executor thread only
  std::map<std::string, std::string> last_sent_;  // per channel: the stamp of the last command forwarded (executor thread)
  bool scripting_ = true;                         // the Redis runs EVAL (else plain PUBLISH)
  std::uint64_t resets_ = 0;
  std::atomic<bool> running_{false};
  std::thread reader_;
  ct::LidarFrame lidar_frame_ = ct::LidarFrame::Body;  // the backend's (lidar_frame)
  std::atomic<std::uint64_t> last_image_{0}, last_seg_{0}, last_lidar_{0}, last_truth_{0};
  std::string last_raw_[3];      // reader thread: last polled segmentation, lidar and truth payloads
  std::string last_image_head_;  // reader thread: the head of latest_image_data at the last poll
  std::mutex reject_mu_;
  std::map<std::string, std::chrono::steady_clock::time_point> last_reject_event_;
  std::unique_ptr<bus::Writer<::sm::Image>> image_;
  std::unique_ptr<bus::Writer<::sm::FrameNotice>> frame_;
  std::unique_ptr<bus::Writer<::sm::Segmentation>> seg_;
  std::unique_ptr<bus::Writer<::sm::Lidar>> lidar_;
  std::unique_ptr<bus::Writer<::sm::PoseTruth>> truth_;
  std::unique_ptr<bus::Writer<::sm::PropulsionReport>> propulsion_;
  std::unique_ptr<bus::Reader<::sm::PoseChange>> pose_change_;
  std::unique_ptr<bus::Reader<::sm::MotionStop>> stop_;
  bool stop_forwarded_ = false;
  static std::string fmt_ms(double ms) {
    char b[32];
    std::snprintf(b, sizeof b, "%.1f ms", ms);
    return b;
  }
  std::unique_ptr<bus::Reader<::sm::AbsolutePose>> pose_;
  std::unique_ptr<bus::Reader<::sm::Exposure>> exposure_;
};
SM_REGISTER_COMPONENT(RedisGateway)

}  // namespace sm::gateway
