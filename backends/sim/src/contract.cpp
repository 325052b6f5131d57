#include "spacemind/sim/contract.hpp"

#include <cmath>

#include "spacemind/sim/codec.hpp"

namespace sm::contract {

std::string image_message(const std::string& name, std::uint64_t stamp_ns, int width, int height,
                          const std::vector<std::uint8_t>& png) {
  // Built by hand: nlohmann would copy the multi-MiB base64 string twice more.
  std::string b64 = sim::base64_encode(png.data(), png.size());
  std::string out;
  out.reserve(b64.size() + name.size() + 96);
  out += "{\"name\":";
  out += nlohmann::json(name).dump();
  out += ",\"timestamp\":\"" + std::to_string(stamp_ns) + "\",\"width\":" + std::to_string(width) +
         ",\"height\":" + std::to_string(height) + ",\"data\":\"";
  out += b64;
  out += "\"}";
  return out;
}

namespace {
std::optional<nlohmann::json> object(const std::string& payload, std::string* error) {
  auto j = nlohmann::json::parse(payload, nullptr, false);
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
// Present and a finite number -> value; absent -> nullopt with ok; anything else -> error.
bool number(const nlohmann::json& j, const char* key, std::optional<double>* out, std::string* error) {
  if (!j.contains(key)) return true;
  const auto& v = j.at(key);
  if (!v.is_number() || !std::isfinite(v.get<double>())) {
    if (error) *error = std::string("field '") + key + "' must be a finite number, got " + v.dump().substr(0, 40);
    return false;
  }
  *out = v.get<double>();
  return true;
}
std::string stamp_of(const nlohmann::json& j) {
  if (!j.contains("timestamp")) return {};
  const auto& t = j.at("timestamp");
  return t.is_string() ? t.get<std::string>() : t.dump();
}
}  // namespace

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
  c.timestamp = stamp_of(*j);
  return c;
}

std::optional<AbsolutePose> parse_pose(const std::string& payload, std::string* error) {
  auto j = object(payload, error);
  if (!j) return std::nullopt;
  AbsolutePose p;
  if (!number(*j, "x", &p.x, error) || !number(*j, "y", &p.y, error) || !number(*j, "z", &p.z, error) ||
      !number(*j, "pitch", &p.pitch, error) || !number(*j, "roll", &p.roll, error) || !number(*j, "yaw", &p.yaw, error))
    return std::nullopt;
  p.timestamp = stamp_of(*j);
  return p;
}

std::optional<double> parse_exposure(const std::string& payload, std::string* error) {
  auto j = object(payload, error);
  if (!j) return std::nullopt;
  std::optional<double> ev;
  if (!number(*j, "exposure_value", &ev, error)) return std::nullopt;
  if (!ev) {
    if (error) *error = "missing field 'exposure_value'";
    return std::nullopt;
  }
  return ev;
}

std::string pose_change_message(const PoseChange& c) {
  return nlohmann::json{{"dx", c.dx}, {"dy", c.dy}, {"dz", c.dz}, {"dpitch", c.dpitch}, {"droll", c.droll},
                        {"dyaw", c.dyaw}, {"timestamp", c.timestamp}}
      .dump();
}

std::string exposure_message(double ev, const std::string& timestamp) {
  return nlohmann::json{{"exposure_value", ev}, {"timestamp", timestamp}}.dump();
}

std::string pose_message(const AbsolutePose& p) {
  nlohmann::json j{{"timestamp", p.timestamp}};
  if (p.x) j["x"] = *p.x;
  if (p.y) j["y"] = *p.y;
  if (p.z) j["z"] = *p.z;
  if (p.pitch) j["pitch"] = *p.pitch;
  if (p.roll) j["roll"] = *p.roll;
  if (p.yaw) j["yaw"] = *p.yaw;
  return j.dump();
}

std::optional<std::uint64_t> parse_stamp(const std::string& ts) {
  if (ts.empty() || ts.size() > 20) return std::nullopt;
  std::uint64_t v = 0;
  for (char c : ts) {
    if (c < '0' || c > '9') return std::nullopt;
    v = v * 10 + static_cast<std::uint64_t>(c - '0');
  }
  return v;
}

}  // namespace sm::contract
