// gateway.Redis: the DDS <-> Redis contract bridge.
//   Redis -> DDS: topic.img (+ latest_segmentation_data, latest_lidar_data, latest_pose_truth) ->
//                 sm::Image, sm::Segmentation, sm::Lidar, sm::PoseTruth (truth to the referee topic only)
//   DDS -> Redis: sm::PoseChange -> topic.pose_change, sm::AbsolutePose -> topic.pose,
//                 sm::Exposure -> topic.exposure
// Samples keep the backend's timestamp; a sample is published only when its timestamp is newer than
// the last one of its kind (never a stale frame as new). Malformed payloads are rejected with an
// event saying what was wrong. A lost Redis is reconnected without touching the DDS side.
#include <atomic>
#include <cmath>
#include <limits>
#include <thread>

#include "redis_client.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "spacemind/sim/codec.hpp"
#include "spacemind/sim/contract.hpp"

namespace sm::gateway {

namespace ct = sm::contract;
using nlohmann::json;

namespace {
// Reads a JSON number that must be finite.
bool finite_number(const json& j, const char* key, double* out, std::string* err) {
  if (!j.contains(key) || !j.at(key).is_number() || !std::isfinite(j.at(key).get<double>())) {
    *err = std::string("field '") + key + "' missing or not a finite number";
    return false;
  }
  *out = j.at(key).get<double>();
  return true;
}
bool stamp_field(const json& j, std::uint64_t* out, std::string* err) {
  if (!j.contains("timestamp")) {
    *err = "field 'timestamp' missing";
    return false;
  }
  const auto& t = j.at("timestamp");
  std::optional<std::uint64_t> v;
  if (t.is_string()) v = ct::parse_stamp(t.get<std::string>());
  else if (t.is_number_unsigned()) v = t.get<std::uint64_t>();
  if (!v) {
    *err = "field 'timestamp' must be a decimal ns string, got " + t.dump().substr(0, 40);
    return false;
  }
  *out = *v;
  return true;
}
}  // namespace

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
            ParamSpec::String("redis_password", "", "Redis password (AUTH), empty for none").fixed(),
            ParamSpec::String("key_prefix", "", "prefix of the latest_* keys (the lab bridge uses agv_test:)").fixed(),
            ParamSpec::Double("max_payload_mib", 64, "MiB", "larger payloads are rejected").range(0.01, 1024),
            ParamSpec::Double("poll_hz", 10, "Hz", "how often the latest_* keys are checked between images").range(0.5, 100),
            ParamSpec::Bool("publish_truth", true, "publish latest_pose_truth on the referee topic"),
        }};
    return i;
  }

 protected:
  void on_configure() override {
    opts_.host = params().get_string("redis_host");
    opts_.port = static_cast<int>(params().get_int("redis_port"));
    opts_.db = static_cast<int>(params().get_int("redis_db"));
    opts_.password = params().get_string("redis_password");
    opts_.timeout_s = 1.0;
    prefix_ = params().get_string("key_prefix");
    image_ = advertise<::sm::Image>(topics::kImage, bus::QosPreset::BulkImage);
    seg_ = advertise<::sm::Segmentation>(topics::kSegmentation, bus::QosPreset::BulkImage);
    lidar_ = advertise<::sm::Lidar>(topics::kLidar, bus::QosPreset::Sensor);
    truth_ = advertise<::sm::PoseTruth>(topics::kPoseTruth, bus::QosPreset::Sensor);
    pose_change_ = subscribe<::sm::PoseChange>(topics::kPoseChange, bus::QosPreset::Command, [this](const auto& c) {
      ct::PoseChange m{c.dx(), c.dy(), c.dz(), c.dpitch(), c.droll(), c.dyaw(), std::to_string(c.header().stamp_ns())};
      send(ct::kPoseChangeChannel, ct::pose_change_message(m), c.command_id());
    });
    pose_ = subscribe<::sm::AbsolutePose>(topics::kAbsolutePose, bus::QosPreset::Command, [this](const auto& c) {
      ct::AbsolutePose m{c.x(), c.y(), c.z(), c.pitch(), c.roll(), c.yaw(), std::to_string(c.header().stamp_ns())};
      send(ct::kPoseChannel, ct::pose_message(m), c.command_id());
    });
    exposure_ = subscribe<::sm::Exposure>(topics::kExposure, bus::QosPreset::Command, [this](const auto& c) {
      send(ct::kExposureChannel, ct::exposure_message(c.exposure_ev(), std::to_string(c.header().stamp_ns())), c.command_id());
    });
  }
  void on_activate() override {
    running_ = true;
    reader_ = std::thread([this] { reader_loop(); });
  }
  void on_deactivate() override { stop_reader(); }

 private:
  void stop_reader() {
    running_ = false;
    if (reader_.joinable()) reader_.join();
  }

  // ------------------------------------------------------------------ DDS -> Redis (executor thread)
  void send(const char* channel, const std::string& payload, std::uint64_t command_id) {
    std::string err;
    for (int attempt = 0; attempt < 2; ++attempt) {
      if (!cmd_.connected() && !cmd_.connect(opts_, &err)) continue;
      auto r = cmd_.command({"PUBLISH", channel, payload}, &err);
      if (r && r->type != redis::Reply::Type::Error) {
        count("commands_forwarded");
        return;
      }
      if (r) err = r->str;
    }
    count("commands_lost");
    emit_event(::sm::Severity::SEVERITY_ERROR, "command_not_delivered",
               std::string("command ") + std::to_string(command_id) + " for " + channel + " not delivered: " + err);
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
      for (const auto& m : msgs) on_image_payload(m.payload, "topic.img");
      poll_keys(get);
    }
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

  std::optional<json> parse(const std::string& payload, const std::string& where) {
    const double limit = params().get_double("max_payload_mib") * 1024 * 1024;
    if (static_cast<double>(payload.size()) > limit) {
      reject(where, "payload of " + std::to_string(payload.size()) + " bytes exceeds max_payload_mib");
      return std::nullopt;
    }
    auto j = json::parse(payload, nullptr, false);
    if (j.is_discarded() || !j.is_object()) {
      reject(where, j.is_discarded() ? "not valid JSON" : "not a JSON object");
      return std::nullopt;
    }
    return j;
  }

  // Common part of image and segmentation messages.
  bool decode_image(const json& j, const std::string& where, std::uint64_t* stamp, std::string* name, std::uint32_t* w,
                    std::uint32_t* h, std::vector<std::uint8_t>* png) {
    std::string err;
    double dw = 0, dh = 0;
    if (!stamp_field(j, stamp, &err) || !finite_number(j, "width", &dw, &err) || !finite_number(j, "height", &dh, &err)) {
      reject(where, err);
      return false;
    }
    if (dw < 1 || dh < 1 || dw > 16384 || dh > 16384 || dw != std::floor(dw) || dh != std::floor(dh)) {
      reject(where, "width/height must be integers from 1 to 16384");
      return false;
    }
    if (!j.contains("data") || !j.at("data").is_string()) {
      reject(where, "field 'data' missing or not a base64 string");
      return false;
    }
    auto bytes = sim::base64_decode(j.at("data").get_ref<const std::string&>(), &err);
    if (!bytes) {
      reject(where, "field 'data': " + err);
      return false;
    }
    int pw = 0, ph = 0;
    if (!sim::png_dimensions(bytes->data(), bytes->size(), &pw, &ph)) {
      reject(where, "field 'data' is not a PNG file");
      return false;
    }
    if (pw != dw || ph != dh) {
      reject(where, "PNG is " + std::to_string(pw) + "x" + std::to_string(ph) + " but the message says " +
                        std::to_string(static_cast<long>(dw)) + "x" + std::to_string(static_cast<long>(dh)));
      return false;
    }
    *w = pw, *h = ph;
    *name = j.contains("name") && j.at("name").is_string() ? j.at("name").get<std::string>() : "";
    *png = std::move(*bytes);
    return true;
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
  bool image_sample(const std::string& payload, const std::string& where, std::atomic<std::uint64_t>& last,
                    const char* kind, Msg* out) {
    auto j = parse(payload, where);
    if (!j) return false;
    std::uint64_t stamp;
    std::string name;
    std::uint32_t w, h;
    std::vector<std::uint8_t> png;
    if (!decode_image(*j, where, &stamp, &name, &w, &h, &png) || !fresh(last, stamp, kind)) return false;
    out->header().stamp_ns(stamp);
    out->name(name);
    out->width(w);
    out->height(h);
    out->encoding("png");
    out->data(std::move(png));
    return true;
  }

  void on_image_payload(const std::string& payload, const std::string& where) {
    ::sm::Image img;
    if (image_sample(payload, where, last_image_, "images", &img) && image_->write(img)) count("images_published");
  }

  void on_segmentation_payload(const std::string& payload) {
    ::sm::Segmentation seg;
    if (image_sample(payload, prefix_ + ct::kSegmentationKey, last_seg_, "segmentations", &seg) && seg_->write(seg))
      count("segmentations_published");
  }

  void on_lidar_payload(const std::string& payload) {
    const std::string where = prefix_ + ct::kLidarKey;
    auto j = parse(payload, where);
    if (!j) return;
    std::uint64_t stamp;
    std::string err;
    if (!stamp_field(*j, &stamp, &err)) return reject(where, err);
    if (stamp <= last_lidar_.load()) return;
    if (!j->contains("points") || !j->at("points").is_array()) return reject(where, "field 'points' missing or not an array");
    const auto& pts = j->at("points");
    if (pts.size() % 3 != 0) return reject(where, "field 'points' has " + std::to_string(pts.size()) + " numbers, not a multiple of 3");
    ::sm::Lidar l;
    l.xyz().reserve(pts.size());
    for (const auto& p : pts) {
      if (!p.is_number() || !std::isfinite(p.get<double>())) return reject(where, "field 'points' holds a non-number");
      l.xyz().push_back(p.get<float>());
    }
    double total = static_cast<double>(pts.size() / 3);
    if (j->contains("total_points") && !finite_number(*j, "total_points", &total, &err)) return reject(where, err);
    l.total_points(static_cast<std::uint32_t>(std::max(0.0, total)));
    double v;
    if (j->contains("angle_min") && finite_number(*j, "angle_min", &v, &err)) l.angle_min(static_cast<float>(v));
    if (j->contains("angle_max") && finite_number(*j, "angle_max", &v, &err)) l.angle_max(static_cast<float>(v));
    if (j->contains("angle_increment") && finite_number(*j, "angle_increment", &v, &err)) l.angle_increment(static_cast<float>(v));
    if (j->contains("range_min") && finite_number(*j, "range_min", &v, &err)) l.range_min(static_cast<float>(v));
    if (j->contains("range_max") && finite_number(*j, "range_max", &v, &err)) l.range_max(static_cast<float>(v));
    if (!fresh(last_lidar_, stamp, "lidar")) return;
    l.header().stamp_ns(stamp);
    if (lidar_->write(l)) count("lidar_published");
  }

  void on_truth_payload(const std::string& payload) {
    const std::string where = prefix_ + ct::kPoseTruthKey;
    auto j = parse(payload, where);
    if (!j) return;
    std::uint64_t stamp;
    std::string err;
    if (!stamp_field(*j, &stamp, &err)) return reject(where, err);
    if (stamp <= last_truth_.load()) return;
    auto vec = [&](const json& o, const char* key, ::sm::Vec3* out) {
      if (!o.contains(key) || !o.at(key).is_object()) {
        err = std::string("field '") + key + "' missing";
        return false;
      }
      double x, y, z;
      if (!finite_number(o.at(key), "x", &x, &err) || !finite_number(o.at(key), "y", &y, &err) ||
          !finite_number(o.at(key), "z", &z, &err))
        return false;
      out->x(x), out->y(y), out->z(z);
      return true;
    };
    ::sm::PoseTruth t;
    if (!vec(*j, "relative_position", &t.relative_position())) return reject(where, err);
    if (!j->contains("service_spacecraft_pose") || !j->at("service_spacecraft_pose").is_object())
      return reject(where, "field 'service_spacecraft_pose' missing");
    const auto& sp = j->at("service_spacecraft_pose");
    if (!vec(sp, "position", &t.servicer_position())) return reject(where, "service_spacecraft_pose: " + err);
    double v;
    const auto& rp = t.relative_position();
    t.distance(j->contains("distance") && finite_number(*j, "distance", &v, &err) ? v : std::sqrt(rp.x() * rp.x() + rp.y() * rp.y() + rp.z() * rp.z()));
    if (finite_number(*j, "azimuth_deg", &v, &err)) t.azimuth_deg(v);
    if (finite_number(*j, "elevation_deg", &v, &err)) t.elevation_deg(v);
    if (sp.contains("orientation") && sp.at("orientation").is_object()) {
      const auto& q = sp.at("orientation");
      double w, x, y, z;
      if (finite_number(q, "w", &w, &err) && finite_number(q, "x", &x, &err) && finite_number(q, "y", &y, &err) &&
          finite_number(q, "z", &z, &err)) {
        t.has_orientation(true);
        t.servicer_orientation().w(w), t.servicer_orientation().x(x), t.servicer_orientation().y(y), t.servicer_orientation().z(z);
      }
    }
    if (sp.contains("attitude_rpy_rad") && sp.at("attitude_rpy_rad").is_object()) {
      const auto& e = sp.at("attitude_rpy_rad");
      double p, r, y;
      if (finite_number(e, "pitch", &p, &err) && finite_number(e, "roll", &r, &err) && finite_number(e, "yaw", &y, &err)) {
        t.servicer_attitude().pitch(p), t.servicer_attitude().roll(r), t.servicer_attitude().yaw(y);
        t.has_orientation(true);
      }
    }
    if (finite_number(*j, "delta_v_used_mps", &v, &err)) t.delta_v_used_mps(v);
    if (j->contains("collision") && j->at("collision").is_boolean()) t.collision(j->at("collision").get<bool>());
    t.surface_distance_m(std::numeric_limits<double>::quiet_NaN());
    if (j->contains("surface_distance_m") && finite_number(*j, "surface_distance_m", &v, &err)) t.surface_distance_m(v);
    t.collision_count(-1);
    if (j->contains("collision_count") && j->at("collision_count").is_number_integer()) t.collision_count(j->at("collision_count").get<int>());
    if (j->contains("target_name") && j->at("target_name").is_string()) t.target_name(j->at("target_name").get<std::string>());
    if (!fresh(last_truth_, stamp, "truth")) return;
    t.header().stamp_ns(stamp);
    if (truth_->write(t)) count("truth_published");
  }

  redis::Options opts_;
  std::string prefix_;
  redis::Client cmd_;  // executor thread only
  std::atomic<bool> running_{false};
  std::thread reader_;
  std::atomic<std::uint64_t> last_image_{0}, last_seg_{0}, last_lidar_{0}, last_truth_{0};
  std::string last_raw_[3];  // reader thread: last polled segmentation, lidar and truth payloads
  std::mutex reject_mu_;
  std::map<std::string, std::chrono::steady_clock::time_point> last_reject_event_;
  std::unique_ptr<bus::Writer<::sm::Image>> image_;
  std::unique_ptr<bus::Writer<::sm::Segmentation>> seg_;
  std::unique_ptr<bus::Writer<::sm::Lidar>> lidar_;
  std::unique_ptr<bus::Writer<::sm::PoseTruth>> truth_;
  std::unique_ptr<bus::Reader<::sm::PoseChange>> pose_change_;
  std::unique_ptr<bus::Reader<::sm::AbsolutePose>> pose_;
  std::unique_ptr<bus::Reader<::sm::Exposure>> exposure_;
};
SM_REGISTER_COMPONENT(RedisGateway)

}  // namespace sm::gateway
