#include "spacemind/redis/contract.hpp"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "spacemind/codec/base64.hpp"
#include "spacemind/codec/png.hpp"

namespace sm::contract {

using nlohmann::json;

namespace {

std::optional<json> object(const std::string& payload, std::string* error) {
  auto j = json::parse(payload, nullptr, false);
  if (j.is_discarded()) {
    if (error) *error = "not valid JSON";
    return std::nullopt;
  }
  if (!j.is_object()) {
    if (error) *error = "expected a JSON object, got " + std::string(j.type_name());
    return std::nullopt;
  }
  return j;
}

std::string shown(const json& v) { return v.dump().substr(0, 40); }

std::nullopt_t fail(std::string* error, const std::string& why) {
  if (error) *error = why;
  return std::nullopt;
}

// Present and a finite number -> value; absent -> nullopt with ok; anything else -> error.
bool number(const json& j, const char* key, std::optional<double>* out, std::string* error, const std::string& where = "") {
  if (!j.contains(key)) return true;
  const auto& v = j.at(key);
  if (!v.is_number() || !std::isfinite(v.get<double>())) {
    if (error) *error = "field '" + where + key + "' must be a finite number, got " + shown(v);
    return false;
  }
  *out = v.get<double>();
  return true;
}
bool required_number(const json& j, const char* key, double* out, std::string* error, const std::string& where = "") {
  std::optional<double> v;
  if (!number(j, key, &v, error, where)) return false;
  if (!v) {
    if (error) *error = "field '" + where + key + "' missing";
    return false;
  }
  *out = *v;
  return true;
}
// A required decimal-ns timestamp: a string of digits, or an unsigned integer.
bool stamp_field(const json& j, std::uint64_t* out, std::string* error) {
  if (!j.contains("timestamp")) {
    if (error) *error = "field 'timestamp' missing";
    return false;
  }
  const auto& t = j.at("timestamp");
  std::optional<std::uint64_t> v;
  if (t.is_string())
    v = parse_stamp(t.get<std::string>());
  else if (t.is_number_unsigned())
    v = t.get<std::uint64_t>();
  if (!v) {
    if (error) *error = "field 'timestamp' must be a decimal ns string, got " + shown(t);
    return false;
  }
  *out = *v;
  return true;
}
std::string stamp_text(const json& j) {
  if (!j.contains("timestamp")) return {};
  const auto& t = j.at("timestamp");
  return t.is_string() ? t.get<std::string>() : t.dump();
}

double round_to(double v, int dp) {
  const double k = std::pow(10.0, dp);
  return std::round(v * k) / k;
}
json vec(const Vec3& v, int dp) { return {{"x", round_to(v.x, dp)}, {"y", round_to(v.y, dp)}, {"z", round_to(v.z, dp)}}; }
json quat(const Quat& q) { return {{"w", round_to(q.w, 4)}, {"x", round_to(q.x, 4)}, {"y", round_to(q.y, 4)}, {"z", round_to(q.z, 4)}}; }
json rpy(const Rpy& r, int dp) { return {{"pitch", round_to(r.pitch, dp)}, {"roll", round_to(r.roll, dp)}, {"yaw", round_to(r.yaw, dp)}}; }

// An object field; absent -> nullptr with ok; present and not an object -> error.
bool sub_object(const json& j, const char* key, const json** out, std::string* error, const std::string& where = "") {
  *out = nullptr;
  if (!j.contains(key)) return true;
  if (!j.at(key).is_object()) {
    if (error) *error = "field '" + where + key + "' must be an object, got " + shown(j.at(key));
    return false;
  }
  *out = &j.at(key);
  return true;
}
bool parse_vec(const json& o, const std::string& where, Vec3* out, std::string* error) {
  return required_number(o, "x", &out->x, error, where) && required_number(o, "y", &out->y, error, where) &&
         required_number(o, "z", &out->z, error, where);
}
bool parse_quat(const json& o, const std::string& where, Quat* out, std::string* error) {
  return required_number(o, "w", &out->w, error, where) && required_number(o, "x", &out->x, error, where) &&
         required_number(o, "y", &out->y, error, where) && required_number(o, "z", &out->z, error, where);
}
bool parse_rpy(const json& o, const std::string& where, Rpy* out, std::string* error) {
  return required_number(o, "pitch", &out->pitch, error, where) && required_number(o, "roll", &out->roll, error, where) &&
         required_number(o, "yaw", &out->yaw, error, where);
}
template <class T, class F>
bool optional_object(const json& j, const char* key, const std::string& where, std::optional<T>* out, F parse, std::string* error) {
  const json* o = nullptr;
  if (!sub_object(j, key, &o, error, where)) return false;
  if (!o) return true;
  T v;
  if (!parse(*o, where + key + ".", &v, error)) return false;
  *out = v;
  return true;
}

}  // namespace

std::optional<std::uint64_t> parse_stamp(const std::string& ts) {
  if (ts.empty() || ts.size() > 19) return std::nullopt;  // 19 digits always fit in 64 bits
  std::uint64_t v = 0;
  for (char c : ts) {
    if (c < '0' || c > '9') return std::nullopt;
    v = v * 10 + static_cast<std::uint64_t>(c - '0');
  }
  return v;
}

// ---------------------------------------------------------------- agent -> backend

std::optional<PoseChange> parse_pose_change(const std::string& payload, std::string* error) {
  auto j = object(payload, error);
  if (!j) return std::nullopt;
  PoseChange c;
  std::optional<double> v[6];
  const char* keys[6] = {"dx", "dy", "dz", "dpitch", "droll", "dyaw"};
  for (int i = 0; i < 6; ++i)
    if (!number(*j, keys[i], &v[i], error)) return std::nullopt;
  c.dx = v[0].value_or(0), c.dy = v[1].value_or(0), c.dz = v[2].value_or(0);
  c.dpitch = v[3].value_or(0), c.droll = v[4].value_or(0), c.dyaw = v[5].value_or(0);
  c.timestamp = stamp_text(*j);
  return c;
}

std::optional<AbsolutePose> parse_pose(const std::string& payload, std::string* error) {
  auto j = object(payload, error);
  if (!j) return std::nullopt;
  AbsolutePose p;
  if (!number(*j, "x", &p.x, error) || !number(*j, "y", &p.y, error) || !number(*j, "z", &p.z, error) ||
      !number(*j, "pitch", &p.pitch, error) || !number(*j, "roll", &p.roll, error) || !number(*j, "yaw", &p.yaw, error))
    return std::nullopt;
  p.timestamp = stamp_text(*j);
  return p;
}

std::optional<double> parse_exposure(const std::string& payload, std::string* error) {
  auto j = object(payload, error);
  if (!j) return std::nullopt;
  double ev = 0;
  if (!required_number(*j, "exposure_value", &ev, error)) return std::nullopt;
  return ev;
}

std::string pose_change_message(const PoseChange& c) {
  return json{
      {"dx", c.dx}, {"dy", c.dy}, {"dz", c.dz}, {"dpitch", c.dpitch}, {"droll", c.droll}, {"dyaw", c.dyaw}, {"timestamp", c.timestamp}}
      .dump();
}

std::string stop_message(const Stop& s) { return json{{"engaged", s.engaged}, {"reason", s.reason}, {"timestamp", s.timestamp}}.dump(); }

std::optional<Stop> parse_stop(const std::string& payload, std::string* error) {
  auto j = object(payload, error);
  if (!j) return std::nullopt;
  Stop s;
  if (!j->contains("engaged") || !(*j)["engaged"].is_boolean()) {
    if (error) *error = "a stop needs \"engaged\": true or false";
    return std::nullopt;
  }
  s.engaged = (*j)["engaged"].get<bool>();
  if (j->contains("reason") && (*j)["reason"].is_string()) s.reason = (*j)["reason"].get<std::string>();
  if (j->contains("timestamp") && (*j)["timestamp"].is_string()) s.timestamp = (*j)["timestamp"].get<std::string>();
  return s;
}

std::string exposure_message(double ev, const std::string& timestamp) {
  return json{{"exposure_value", ev}, {"timestamp", timestamp}}.dump();
}

std::string pose_message(const AbsolutePose& p) {
  json j{{"timestamp", p.timestamp}};
  if (p.x) j["x"] = *p.x;
  if (p.y) j["y"] = *p.y;
  if (p.z) j["z"] = *p.z;
  if (p.pitch) j["pitch"] = *p.pitch;
  if (p.roll) j["roll"] = *p.roll;
  if (p.yaw) j["yaw"] = *p.yaw;
  return j.dump();
}

// ---------------------------------------------------------------- backend -> agent

std::string image_message(const std::string& name, std::uint64_t stamp_ns, int width, int height, const std::vector<std::uint8_t>& png) {
  // Built by hand: nlohmann would copy the multi-MiB base64 string twice more.
  std::string b64 = codec::base64_encode(png.data(), png.size());
  std::string out;
  out.reserve(b64.size() + name.size() + 96);
  out += "{\"name\":";
  out += json(name).dump();
  out += ",\"timestamp\":\"" + std::to_string(stamp_ns) + "\",\"width\":" + std::to_string(width) +
         ",\"height\":" + std::to_string(height) + ",\"data\":\"";
  out += b64;
  out += "\"}";
  return out;
}

std::optional<ImageMessage> parse_image_message(const std::string& payload, std::string* error) {
  auto j = object(payload, error);
  if (!j) return std::nullopt;
  ImageMessage m;
  double w = 0, h = 0;
  if (!stamp_field(*j, &m.stamp_ns, error) || !required_number(*j, "width", &w, error) || !required_number(*j, "height", &h, error))
    return std::nullopt;
  if (w < 1 || h < 1 || w > kMaxImageSide || h > kMaxImageSide || w != std::floor(w) || h != std::floor(h)) {
    if (error) *error = "width/height must be integers from 1 to " + std::to_string(kMaxImageSide);
    return std::nullopt;
  }
  if (!j->contains("data") || !j->at("data").is_string()) {
    if (error) *error = "field 'data' missing or not a base64 string";
    return std::nullopt;
  }
  std::string err;
  auto bytes = codec::base64_decode(j->at("data").get_ref<const std::string&>(), &err);
  if (!bytes) {
    if (error) *error = "field 'data': " + err;
    return std::nullopt;
  }
  int pw = 0, ph = 0;
  if (!codec::png_dimensions(bytes->data(), bytes->size(), &pw, &ph)) {
    if (error) *error = "field 'data' is not a PNG file";
    return std::nullopt;
  }
  if (pw != w || ph != h) {
    if (error)
      *error = "PNG is " + std::to_string(pw) + "x" + std::to_string(ph) + " but the message says " + std::to_string(static_cast<long>(w)) +
               "x" + std::to_string(static_cast<long>(h));
    return std::nullopt;
  }
  m.width = pw, m.height = ph;
  if (j->contains("name")) {
    if (!j->at("name").is_string()) {
      if (error) *error = "field 'name' must be a string, got " + shown(j->at("name"));
      return std::nullopt;
    }
    m.name = j->at("name").get<std::string>();
  }
  m.png = std::move(*bytes);
  return m;
}

std::string lidar_message(const LidarMessage& m) {
  json j{{"timestamp", std::to_string(m.stamp_ns)}, {"total_points", m.total_points}};
  json pts = json::array();
  for (float f : m.xyz) pts.push_back(std::round(f * 1000.0f) / 1000.0);
  j["points"] = std::move(pts);
  if (m.has_scan_fields) {
    j["angle_min"] = m.angle_min, j["angle_max"] = m.angle_max, j["angle_increment"] = m.angle_increment;
    j["range_min"] = m.range_min, j["range_max"] = m.range_max;
  }
  return j.dump();
}

std::optional<LidarMessage> parse_lidar_message(const std::string& payload, std::string* error) {
  auto j = object(payload, error);
  if (!j) return std::nullopt;
  LidarMessage m;
  if (!stamp_field(*j, &m.stamp_ns, error)) return std::nullopt;
  if (!j->contains("points") || !j->at("points").is_array()) {
    if (error) *error = "field 'points' missing or not an array";
    return std::nullopt;
  }
  const auto& pts = j->at("points");
  if (pts.size() % 3 != 0) {
    if (error) *error = "field 'points' has " + std::to_string(pts.size()) + " numbers, not a multiple of 3";
    return std::nullopt;
  }
  m.xyz.reserve(pts.size());
  for (const auto& p : pts) {
    if (!p.is_number() || !std::isfinite(p.get<double>())) {
      if (error) *error = "field 'points' holds a non-number";
      return std::nullopt;
    }
    m.xyz.push_back(p.get<float>());
  }
  std::optional<double> total;
  if (!number(*j, "total_points", &total, error)) return std::nullopt;
  m.total_points = static_cast<std::uint32_t>(std::clamp(total.value_or(static_cast<double>(pts.size() / 3)), 0.0, 4.0e9));
  const char* scan[5] = {"angle_min", "angle_max", "angle_increment", "range_min", "range_max"};
  float* dst[5] = {&m.angle_min, &m.angle_max, &m.angle_increment, &m.range_min, &m.range_max};
  for (int i = 0; i < 5; ++i) {
    std::optional<double> v;
    if (!number(*j, scan[i], &v, error)) return std::nullopt;
    if (v) *dst[i] = static_cast<float>(*v), m.has_scan_fields = true;
  }
  return m;
}

std::optional<LidarFrame> parse_lidar_frame(const std::string& name) {
  if (name == "body") return LidarFrame::Body;
  if (name == "rep103") return LidarFrame::Rep103;
  return std::nullopt;
}

const char* lidar_frame_name(LidarFrame f) { return f == LidarFrame::Body ? "body" : "rep103"; }

LidarMessage lidar_in_frame(LidarMessage m, LidarFrame from, LidarFrame to) {
  if (from == to) return m;
  for (std::size_t i = 0; i + 2 < m.xyz.size(); i += 3) {
    m.xyz[i + 1] = 0.0f - m.xyz[i + 1];  // 0 - v, not -v: a planar scan's z = 0 stays 0, not -0
    m.xyz[i + 2] = 0.0f - m.xyz[i + 2];
  }
  if (m.has_scan_fields) {
    const float lo = m.angle_min;
    m.angle_min = 0.0f - m.angle_max;
    m.angle_max = 0.0f - lo;
  }
  return m;
}

double PoseTruth::range() const {
  if (distance) return *distance;
  const Vec3& r = relative_position;
  return std::sqrt(r.x * r.x + r.y * r.y + r.z * r.z);
}

std::string pose_truth_message(const PoseTruth& t) {
  json j;
  j["timestamp"] = std::to_string(t.stamp_ns);
  j["relative_position"] = vec(t.relative_position, 3);
  j["distance"] = round_to(t.range(), 3);
  if (t.azimuth_deg) j["azimuth_deg"] = round_to(*t.azimuth_deg, 1);
  if (t.elevation_deg) j["elevation_deg"] = round_to(*t.elevation_deg, 1);
  json sp = {{"position", vec(t.servicer_position, 3)}};
  if (t.servicer_orientation) sp["orientation"] = quat(*t.servicer_orientation);
  if (t.servicer_attitude) sp["attitude_rpy_rad"] = rpy(*t.servicer_attitude, 4);
  if (t.velocity_world_mps) sp["velocity_world_mps"] = vec(*t.velocity_world_mps, 4);
  if (t.angular_velocity_rad_s) sp["angular_velocity_rpy_rad_s"] = rpy(*t.angular_velocity_rad_s, 4);
  j["service_spacecraft_pose"] = std::move(sp);
  if (t.camera_position) {
    json cam = {{"position", vec(*t.camera_position, 3)}};
    if (t.camera_forward) cam["forward_world"] = vec(*t.camera_forward, 4);
    if (t.camera_up) cam["up_world"] = vec(*t.camera_up, 4);
    j["camera_pose"] = std::move(cam);
  }
  if (!t.target_name.empty()) j["target_name"] = t.target_name;
  if (t.target_attitude) j["target_attitude"] = quat(*t.target_attitude);
  if (t.surface_distance_m) j["surface_distance_m"] = round_to(*t.surface_distance_m, 3);
  if (t.body_surface_distance_m) j["body_surface_distance_m"] = round_to(*t.body_surface_distance_m, 3);
  if (t.collision) j["collision"] = *t.collision;
  if (t.collision_count) j["collision_count"] = *t.collision_count;
  if (t.delta_v_used_mps) j["delta_v_used_mps"] = round_to(*t.delta_v_used_mps, 4);
  if (t.sim_time_s) j["sim_time_s"] = round_to(*t.sim_time_s, 3);
  if (t.exposure_value) j["exposure_value"] = *t.exposure_value;
  return j.dump();
}

std::optional<PoseTruth> parse_pose_truth(const std::string& payload, std::string* error) {
  auto j = object(payload, error);
  if (!j) return std::nullopt;
  PoseTruth t;
  if (!stamp_field(*j, &t.stamp_ns, error)) return std::nullopt;
  const json* rel = nullptr;
  const json* sp = nullptr;
  if (!sub_object(*j, "relative_position", &rel, error) || !sub_object(*j, "service_spacecraft_pose", &sp, error)) return std::nullopt;
  if (!rel || !sp) {
    if (error) *error = std::string("field '") + (!rel ? "relative_position" : "service_spacecraft_pose") + "' missing";
    return std::nullopt;
  }
  const json* pos = nullptr;
  if (!parse_vec(*rel, "relative_position.", &t.relative_position, error) ||
      !sub_object(*sp, "position", &pos, error, "service_spacecraft_pose."))
    return std::nullopt;
  if (!pos) {
    if (error) *error = "field 'service_spacecraft_pose.position' missing";
    return std::nullopt;
  }
  const std::string s = "service_spacecraft_pose.";
  if (!parse_vec(*pos, s + "position.", &t.servicer_position, error) ||
      !optional_object(*sp, "orientation", s, &t.servicer_orientation, parse_quat, error) ||
      !optional_object(*sp, "attitude_rpy_rad", s, &t.servicer_attitude, parse_rpy, error) ||
      !optional_object(*sp, "velocity_world_mps", s, &t.velocity_world_mps, parse_vec, error) ||
      !optional_object(*sp, "angular_velocity_rpy_rad_s", s, &t.angular_velocity_rad_s, parse_rpy, error))
    return std::nullopt;
  const json* cam = nullptr;
  if (!sub_object(*j, "camera_pose", &cam, error)) return std::nullopt;
  if (cam && (!optional_object(*cam, "position", "camera_pose.", &t.camera_position, parse_vec, error) ||
              !optional_object(*cam, "forward_world", "camera_pose.", &t.camera_forward, parse_vec, error) ||
              !optional_object(*cam, "up_world", "camera_pose.", &t.camera_up, parse_vec, error)))
    return std::nullopt;
  if (!number(*j, "distance", &t.distance, error) || !number(*j, "azimuth_deg", &t.azimuth_deg, error) ||
      !number(*j, "elevation_deg", &t.elevation_deg, error) || !number(*j, "surface_distance_m", &t.surface_distance_m, error) ||
      !number(*j, "body_surface_distance_m", &t.body_surface_distance_m, error) ||
      !number(*j, "delta_v_used_mps", &t.delta_v_used_mps, error) || !number(*j, "sim_time_s", &t.sim_time_s, error) ||
      !number(*j, "exposure_value", &t.exposure_value, error) ||
      !optional_object(*j, "target_attitude", "", &t.target_attitude, parse_quat, error))
    return std::nullopt;
  if (j->contains("target_name")) {
    if (!j->at("target_name").is_string()) {
      if (error) *error = "field 'target_name' must be a string, got " + shown(j->at("target_name"));
      return std::nullopt;
    }
    t.target_name = j->at("target_name").get<std::string>();
  }
  if (j->contains("collision")) {
    if (!j->at("collision").is_boolean()) {
      if (error) *error = "field 'collision' must be true or false, got " + shown(j->at("collision"));
      return std::nullopt;
    }
    t.collision = j->at("collision").get<bool>();
  }
  if (j->contains("collision_count")) {
    if (!j->at("collision_count").is_number_integer()) {
      if (error) *error = "field 'collision_count' must be an integer, got " + shown(j->at("collision_count"));
      return std::nullopt;
    }
    t.collision_count = j->at("collision_count").get<long>();
  }
  return t;
}

std::string scene_reset_message(const SceneReset& r) { return json{{"id", r.id}, {"argv", r.argv}}.dump(); }

std::optional<SceneReset> parse_scene_reset(const std::string& payload, std::string* error) {
  auto j = object(payload, error);
  if (!j) return std::nullopt;
  SceneReset r;
  if (!j->contains("id") || !(*j)["id"].is_string()) return fail(error, "id must be a string");
  r.id = (*j)["id"].get<std::string>();
  if (r.id.empty() || r.id.size() > 64 ||
      r.id.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_.-") != std::string::npos)
    return fail(error, "id must be 1-64 characters of A-Z a-z 0-9 _ . -");
  if (!j->contains("argv") || !(*j)["argv"].is_array()) return fail(error, "argv must be an array of strings");
  for (const auto& a : (*j)["argv"]) {
    if (!a.is_string()) return fail(error, "argv must be an array of strings");
    r.argv.push_back(a.get<std::string>());
  }
  return r;
}

std::string scene_reset_reply_message(const SceneResetReply& r) {
  return json{{"ok", r.ok}, {"error", r.error}, {"stamp_ns", r.stamp_ns}}.dump();
}

std::optional<SceneResetReply> parse_scene_reset_reply(const std::string& payload, std::string* error) {
  auto j = object(payload, error);
  if (!j) return std::nullopt;
  SceneResetReply r;
  if (!j->contains("ok") || !(*j)["ok"].is_boolean()) return fail(error, "ok must be true or false");
  r.ok = (*j)["ok"].get<bool>();
  if (j->contains("error") && (*j)["error"].is_string()) r.error = (*j)["error"].get<std::string>();
  if (j->contains("stamp_ns") && (*j)["stamp_ns"].is_number_unsigned()) r.stamp_ns = (*j)["stamp_ns"].get<std::uint64_t>();
  return r;
}

}  // namespace sm::contract
