#include "spacemind/sim/model.hpp"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "spacemind/paths.hpp"

namespace sm::sim {

namespace {

using V3f = Eigen::Vector3f;

void add_quad(Mesh& m, const V3f& a, const V3f& b, const V3f& c, const V3f& d) {
  auto base = static_cast<std::uint32_t>(m.vertices.size());
  m.vertices.insert(m.vertices.end(), {a, b, c, d});
  m.triangles.push_back({base, base + 1, base + 2});
  m.triangles.push_back({base, base + 2, base + 3});
}

Mesh make_box(const V3f& size) {
  Mesh m;
  V3f h = size * 0.5f;
  V3f p[8];
  for (int i = 0; i < 8; ++i) p[i] = V3f((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(), (i & 4) ? h.z() : -h.z());
  add_quad(m, p[0], p[1], p[3], p[2]);
  add_quad(m, p[4], p[6], p[7], p[5]);
  add_quad(m, p[0], p[4], p[5], p[1]);
  add_quad(m, p[2], p[3], p[7], p[6]);
  add_quad(m, p[0], p[2], p[6], p[4]);
  add_quad(m, p[1], p[5], p[7], p[3]);
  return m;
}

// Surface of revolution about +x: profile of (x, r) points; closed with caps where r > 0 at the ends.
Mesh make_revolution(const std::vector<std::pair<float, float>>& profile, int segments, bool cap_ends) {
  Mesh m;
  const int n = static_cast<int>(profile.size());
  for (int i = 0; i < n; ++i)
    for (int s = 0; s < segments; ++s) {
      float a = 2.0f * static_cast<float>(M_PI) * s / segments;
      m.vertices.emplace_back(profile[i].first, profile[i].second * std::cos(a), profile[i].second * std::sin(a));
    }
  for (int i = 0; i + 1 < n; ++i)
    for (int s = 0; s < segments; ++s) {
      std::uint32_t a = i * segments + s, b = i * segments + (s + 1) % segments;
      std::uint32_t c = (i + 1) * segments + (s + 1) % segments, d = (i + 1) * segments + s;
      m.triangles.push_back({a, b, c});
      m.triangles.push_back({a, c, d});
    }
  if (cap_ends) {
    for (int end : {0, n - 1}) {
      if (profile[end].second <= 0) continue;
      auto centre = static_cast<std::uint32_t>(m.vertices.size());
      m.vertices.emplace_back(profile[end].first, 0.f, 0.f);
      for (int s = 0; s < segments; ++s)
        m.triangles.push_back(
            {centre, static_cast<std::uint32_t>(end * segments + s), static_cast<std::uint32_t>(end * segments + (s + 1) % segments)});
    }
  }
  return m;
}

Mesh make_primitive(const nlohmann::json& p, const std::string& where) {
  const std::string shape = p.at("shape").get<std::string>();
  const int seg = p.value("segments", 24);
  if (shape == "box") {
    auto s = p.at("size");
    return make_box(V3f(s[0].get<float>(), s[1].get<float>(), s[2].get<float>()));
  }
  if (shape == "cylinder" || shape == "frustum") {
    float len = p.at("length").get<float>();
    float r0 = shape == "cylinder" ? p.at("radius").get<float>() : p.at("radius0").get<float>();
    float r1 = shape == "cylinder" ? r0 : p.at("radius1").get<float>();
    return make_revolution({{-len / 2, r0}, {len / 2, r1}}, seg, true);
  }
  if (shape == "dish") {  // paraboloid opening towards +x, with thickness so it has a back
    float r = p.at("radius").get<float>(), depth = p.at("depth").get<float>();
    std::vector<std::pair<float, float>> prof;
    const int rings = 8;
    for (int i = 0; i <= rings; ++i) {
      float rr = r * i / rings;
      prof.emplace_back(depth * (rr / r) * (rr / r), rr);
    }
    for (int i = rings; i >= 0; --i) {  // back surface, 2 cm behind
      float rr = r * i / rings;
      prof.emplace_back(depth * (rr / r) * (rr / r) - 0.02f, rr);
    }
    return make_revolution(prof, seg, false);
  }
  if (shape == "sphere") {
    float r = p.at("radius").get<float>();
    std::vector<std::pair<float, float>> prof;
    const int rings = 12;
    for (int i = 0; i <= rings; ++i) {
      float a = static_cast<float>(M_PI) * i / rings;
      prof.emplace_back(-r * std::cos(a), r * std::sin(a));
    }
    return make_revolution(prof, seg, false);
  }
  throw std::runtime_error(where + ": unknown shape '" + shape + "' (box, cylinder, frustum, dish, sphere)");
}

V3f vec(const nlohmann::json& j, V3f def) {
  if (j.is_null()) return def;
  return V3f(j.at(0).get<float>(), j.at(1).get<float>(), j.at(2).get<float>());
}

}  // namespace

std::map<std::string, int> SatelliteModel::part_counts() const {
  std::map<std::string, int> out;
  for (const auto& p : parts) ++out[classes.at(p.part_class).name];
  return out;
}

double SatelliteModel::bounding_radius() const {
  double r = 0;
  for (const auto& p : parts)
    for (const auto& v : p.mesh.vertices) r = std::max(r, static_cast<double>(v.norm()));
  return r;
}

void fit_to_diameter(SatelliteModel& m) {
  V3f lo = V3f::Constant(std::numeric_limits<float>::max()), hi = -lo;
  for (const auto& p : m.parts)
    for (const auto& v : p.mesh.vertices) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
  const float extent = (hi - lo).maxCoeff();
  if (!(extent > 0) || !std::isfinite(extent))
    throw std::runtime_error(m.name + ": the model has no finite extent to scale to " + std::to_string(m.max_diameter_m) + " m");
  const float scale = static_cast<float>(m.max_diameter_m) / extent;
  const V3f centre = (lo + hi) * 0.5f;
  for (auto& p : m.parts)
    for (auto& v : p.mesh.vertices) v = (v - centre) * scale;
}

std::string default_satellites_file() { return paths::config_file("sim/satellites.json"); }

std::vector<SatelliteModel> load_satellites(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open satellite data file " + path);
  nlohmann::json doc = nlohmann::json::parse(in, nullptr, false);
  if (doc.is_discarded()) throw std::runtime_error(path + ": not valid JSON");
  // the part classes and their segmentation colours: the one legend perception counts regions by
  const std::string legend_path = paths::config_file("segmentation_legend.json");
  std::ifstream legend_in(legend_path);
  if (!legend_in) throw std::runtime_error("cannot open the segmentation legend " + legend_path);
  nlohmann::json legend = nlohmann::json::parse(legend_in, nullptr, false);
  if (legend.is_discarded() || !legend.contains("classes")) throw std::runtime_error(legend_path + ": needs \"classes\"");
  std::vector<PartClass> classes;
  std::map<std::string, int> class_index;
  for (const auto& c : legend.at("classes")) {
    PartClass pc{c.at("name").get<std::string>(),
                 {c.at("seg_rgb")[0].get<std::uint8_t>(), c.at("seg_rgb")[1].get<std::uint8_t>(), c.at("seg_rgb")[2].get<std::uint8_t>()}};
    class_index[pc.name] = static_cast<int>(classes.size());
    classes.push_back(pc);
  }
  std::vector<SatelliteModel> models;
  for (const auto& s : doc.at("satellites")) {
    SatelliteModel m;
    m.name = s.at("name").get<std::string>();
    m.description = s.value("description", "");
    m.max_diameter_m = s.at("max_diameter_m").get<double>();
    m.classes = classes;
    for (const auto& p : s.at("parts")) {
      const std::string where = path + ": " + m.name + "/" + p.value("label", "?");
      const std::string cls = p.at("class").get<std::string>();
      if (!class_index.count(cls)) throw std::runtime_error(where + ": unknown part class '" + cls + "'");
      Part part;
      part.label = p.value("label", cls);
      part.part_class = class_index[cls];
      part.albedo = vec(p.value("albedo", nlohmann::json()), part.albedo);
      part.mesh = make_primitive(p, where);
      // orient (rpy in degrees, same convention as the frames) then place
      V3f rpy = vec(p.value("rpy_deg", nlohmann::json()), V3f::Zero());
      Eigen::Matrix3f R = quat_from_euler(Euler{rad(rpy.y()), rad(rpy.x()), rad(rpy.z())}).toRotationMatrix().cast<float>();
      V3f at = vec(p.value("at", nlohmann::json()), V3f::Zero());
      for (auto& v : part.mesh.vertices) v = R * v + at;
      m.parts.push_back(std::move(part));
    }
    if (m.parts.empty()) throw std::runtime_error(path + ": " + m.name + " has no parts");
    if (s.contains("variants"))
      for (auto it = s["variants"].begin(); it != s["variants"].end(); ++it) {
        SatelliteModel::Variant v;
        for (const auto& r : it->value("remove", nlohmann::json::array())) {
          const std::string label = r.get<std::string>();
          const bool known = std::any_of(m.parts.begin(), m.parts.end(), [&](const Part& p) { return p.label == label; });
          if (!known) throw std::runtime_error(path + ": " + m.name + " variant " + it.key() + " removes unknown part '" + label + "'");
          v.remove.push_back(label);
        }
        v.spin_deg_s = it->value("spin_deg_s", 0.0);
        v.spin_axis = it->value("spin_axis", "");
        m.variants[it.key()] = v;
      }
    fit_to_diameter(m);
    models.push_back(std::move(m));
  }
  return models;
}

SatelliteModel SatelliteModel::with_variant(const std::string& variant) const {
  if (variant.empty() || variant == "none") return *this;
  auto it = variants.find(variant);
  if (it == variants.end()) {
    std::string known;
    for (const auto& [k, _] : variants) known += (known.empty() ? "" : ", ") + k;
    if (auto u = unavailable_variants.find(variant); u != unavailable_variants.end())
      throw std::runtime_error(name + " from " + source + " cannot show anomaly '" + variant + "': " + u->second +
                               " (it can show: " + (known.empty() ? "none" : known) + ")");
    throw std::runtime_error(name + " has no anomaly '" + variant + "' (known: " + (known.empty() ? "none" : known) + ")");
  }
  SatelliteModel m = *this;
  m.parts.erase(std::remove_if(m.parts.begin(), m.parts.end(),
                               [&](const Part& p) {
                                 return std::find(it->second.remove.begin(), it->second.remove.end(), p.label) != it->second.remove.end();
                               }),
                m.parts.end());
  return m;
}

const SatelliteModel* find_model(const std::vector<SatelliteModel>& models, const std::string& name) {
  for (const auto& m : models)
    if (m.name == name) return &m;
  return nullptr;
}

}  // namespace sm::sim
