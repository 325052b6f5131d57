#include "spacemind/sim/mesh_loader.hpp"

#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <fnmatch.h>
#include <algorithm>
#include <assimp/Importer.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <stdexcept>

#include "spacemind/paths.hpp"

namespace sm::sim {

namespace {

namespace fs = std::filesystem;
using V3f = Eigen::Vector3f;

struct Rule {
  std::string node;  // glob pattern on the node name
  int part_class = 0;
  std::string label;  // "" = the node's name
  std::optional<V3f> albedo;
};

struct Mapping {
  std::vector<Rule> rules;  // the model's own, then the common ones
  int default_class = 0;
};

std::vector<Rule> read_rules(const nlohmann::json& list, const std::string& where, const SatelliteModel& like) {
  std::vector<Rule> out;
  if (!list.is_array()) throw std::runtime_error(where + ": rules must be a list of {\"node\", \"class\"}");
  for (const auto& r : list) {
    if (!r.is_object() || !r.contains("node") || !r.contains("class"))
      throw std::runtime_error(where + ": each rule needs \"node\" (a name pattern) and \"class\"");
    Rule rule;
    rule.node = r.at("node").get<std::string>();
    const std::string cls = r.at("class").get<std::string>();
    auto it = std::find_if(like.classes.begin(), like.classes.end(), [&](const PartClass& c) { return c.name == cls; });
    if (it == like.classes.end()) throw std::runtime_error(where + ": rule '" + rule.node + "': unknown part class '" + cls + "'");
    rule.part_class = static_cast<int>(it - like.classes.begin());
    rule.label = r.value("label", "");
    if (r.contains("albedo")) {
      const auto& a = r.at("albedo");
      if (!a.is_array() || a.size() != 3) throw std::runtime_error(where + ": rule '" + rule.node + "': albedo must be [r, g, b]");
      rule.albedo = V3f(a[0].get<float>(), a[1].get<float>(), a[2].get<float>());
    }
    out.push_back(std::move(rule));
  }
  return out;
}

int class_named(const std::string& cls, const SatelliteModel& like, const std::string& where) {
  for (std::size_t i = 0; i < like.classes.size(); ++i)
    if (like.classes[i].name == cls) return static_cast<int>(i);
  throw std::runtime_error(where + ": unknown default_class '" + cls + "'");
}

Mapping read_mapping(const std::string& path, const SatelliteModel& like) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open the mesh part mapping " + path);
  nlohmann::json doc = nlohmann::json::parse(in, nullptr, false);
  if (doc.is_discarded() || !doc.is_object()) throw std::runtime_error(path + ": not valid JSON");
  try {
    Mapping m;
    m.default_class = class_named(doc.value("default_class", "body"), like, path);
    if (doc.contains("models") && doc["models"].contains(like.name)) {
      const auto& own = doc["models"][like.name];
      const std::string where = path + ": models/" + like.name;
      m.rules = read_rules(own.value("rules", nlohmann::json::array()), where, like);
      if (own.contains("default_class")) m.default_class = class_named(own["default_class"].get<std::string>(), like, where);
    }
    auto common = read_rules(doc.value("common", nlohmann::json::array()), path + ": common", like);
    m.rules.insert(m.rules.end(), common.begin(), common.end());
    return m;
  } catch (const nlohmann::json::exception& e) { throw std::runtime_error(path + ": " + e.what()); }
}

const Rule* match(const Mapping& m, const std::string& name) {
  for (const auto& r : m.rules)
    if (fnmatch(r.node.c_str(), name.c_str(), 0) == 0) return &r;
  return nullptr;
}

V3f diffuse_of(const aiMaterial* mat) {
  aiColor3D c(0.6f, 0.6f, 0.6f);
  if (mat) mat->Get(AI_MATKEY_COLOR_DIFFUSE, c);
  return V3f(std::clamp(c.r, 0.0f, 1.0f), std::clamp(c.g, 0.0f, 1.0f), std::clamp(c.b, 0.0f, 1.0f));
}

struct Builder {
  const aiScene* scene;
  const Mapping& mapping;
  const std::string& file;
  std::vector<Part> parts;
  std::map<std::string, int> label_uses;

  // `names`: this node's name first, then its ancestors' (nearest first).
  void walk(const aiNode* node, const aiMatrix4x4& parent, std::vector<std::string> names) {
    const aiMatrix4x4 world = parent * node->mTransformation;
    names.insert(names.begin(), node->mName.C_Str());
    if (node->mNumMeshes > 0) add_part(node, world, names);
    for (unsigned i = 0; i < node->mNumChildren; ++i) walk(node->mChildren[i], world, names);
  }

  void add_part(const aiNode* node, const aiMatrix4x4& world, const std::vector<std::string>& names) {
    Part part;
    const Rule* rule = nullptr;
    for (const auto& n : names)
      if ((rule = match(mapping, n))) break;
    part.part_class = rule ? rule->part_class : mapping.default_class;
    V3f colour_sum = V3f::Zero();
    double area_sum = 0;
    for (unsigned i = 0; i < node->mNumMeshes; ++i) {
      const unsigned mi = node->mMeshes[i];
      if (mi >= scene->mNumMeshes) throw std::runtime_error(file + ": node '" + names.front() + "' refers to a missing mesh");
      const aiMesh* mesh = scene->mMeshes[mi];
      const auto base = static_cast<std::uint32_t>(part.mesh.vertices.size());
      for (unsigned k = 0; k < mesh->mNumVertices; ++k) {
        const aiVector3D v = world * mesh->mVertices[k];
        if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z))
          throw std::runtime_error(file + ": node '" + names.front() + "' has a vertex that is not a finite number");
        part.mesh.vertices.emplace_back(v.x, v.y, v.z);
      }
      const V3f colour = diffuse_of(mesh->mMaterialIndex < scene->mNumMaterials ? scene->mMaterials[mesh->mMaterialIndex] : nullptr);
      for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
        const aiFace& face = mesh->mFaces[f];
        if (face.mNumIndices != 3) continue;  // points and lines: nothing a ray can hit
        std::array<std::uint32_t, 3> t{};
        for (int c = 0; c < 3; ++c) {
          if (face.mIndices[c] >= mesh->mNumVertices)
            throw std::runtime_error(file + ": node '" + names.front() + "' has a face with a bad vertex index");
          t[c] = base + face.mIndices[c];
        }
        part.mesh.triangles.push_back(t);
        const V3f& a = part.mesh.vertices[t[0]];
        const double area = 0.5 * (part.mesh.vertices[t[1]] - a).cross(part.mesh.vertices[t[2]] - a).norm();
        colour_sum += colour * static_cast<float>(area);
        area_sum += area;
      }
    }
    if (part.mesh.triangles.empty()) return;  // a node of points or lines only
    if (rule && rule->albedo)
      part.albedo = *rule->albedo;
    else if (area_sum > 0)
      part.albedo = colour_sum / static_cast<float>(area_sum);
    const std::string base_label = rule && !rule->label.empty() ? rule->label : names.front();
    const int use = ++label_uses[base_label];
    part.label = use == 1 ? base_label : base_label + "_" + std::to_string(use);
    parts.push_back(std::move(part));
  }
};

}  // namespace

std::string default_mesh_parts_file() { return paths::config_file("sim/mesh_parts.json"); }

SatelliteModel load_mesh_model(const std::string& mesh_file, const SatelliteModel& procedural, const std::string& parts_file) {
  std::error_code ec;
  if (!fs::is_regular_file(mesh_file, ec)) throw std::runtime_error("mesh file " + mesh_file + " does not exist or is not a file");
  const Mapping mapping = read_mapping(parts_file.empty() ? default_mesh_parts_file() : parts_file, procedural);
  Assimp::Importer importer;
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* scene = importer.ReadFile(
      mesh_file, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_SortByPType | aiProcess_ValidateDataStructure);
  if (!scene) throw std::runtime_error("cannot read mesh file " + mesh_file + ": " + importer.GetErrorString());
  if ((scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE) || !scene->mRootNode)
    throw std::runtime_error("mesh file " + mesh_file + " is incomplete (no node hierarchy)");
  Builder b{scene, mapping, mesh_file, {}, {}};
  b.walk(scene->mRootNode, aiMatrix4x4(), {});
  if (b.parts.empty()) throw std::runtime_error("mesh file " + mesh_file + " has no triangles");

  SatelliteModel m;
  m.name = procedural.name;
  m.description = procedural.description;
  m.max_diameter_m = procedural.max_diameter_m;
  m.classes = procedural.classes;
  m.parts = std::move(b.parts);
  m.source = mesh_file;
  fit_to_diameter(m);
  std::set<std::string> labels;
  for (const auto& p : m.parts) labels.insert(p.label);
  for (const auto& [name, v] : procedural.variants) {
    auto missing = std::find_if(v.remove.begin(), v.remove.end(), [&](const std::string& l) { return !labels.count(l); });
    if (missing == v.remove.end())
      m.variants[name] = v;
    else
      m.unavailable_variants[name] = "the mesh has no part '" + *missing + "' to remove";
  }
  return m;
}

SatelliteModel select_model(const SatelliteModel& procedural, const std::string& mesh_dir, std::string* note,
                            const std::string& parts_file) {
  if (note) note->clear();
  if (mesh_dir.empty()) return procedural;
  std::error_code ec;
  if (!fs::is_directory(mesh_dir, ec)) throw std::runtime_error("--mesh-dir " + mesh_dir + " is not a directory");
  const std::string file = (fs::path(mesh_dir) / (procedural.name + ".fbx")).string();
  if (!fs::exists(file, ec)) {
    if (note) *note = "no mesh " + file + ": " + procedural.name + " is the procedural model";
    return procedural;
  }
  SatelliteModel m = load_mesh_model(file, procedural, parts_file);
  if (note) {
    std::size_t triangles = 0;
    for (const auto& p : m.parts) triangles += p.mesh.triangles.size();
    *note = procedural.name + " from mesh " + file + ": " + std::to_string(m.parts.size()) + " parts, " + std::to_string(triangles) +
            " triangles";
    for (const auto& [v, why] : m.unavailable_variants) *note += "; variant " + v + " unavailable (" + why + ")";
  }
  return m;
}

}  // namespace sm::sim
