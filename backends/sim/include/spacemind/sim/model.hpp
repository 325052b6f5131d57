// Procedural, part-labelled satellite models. Each model is a list of primitives (box, cylinder,
// frustum, dish, sphere) with a semantic part class; the data file describes them, the builder turns
// them into triangle meshes scaled so the largest bounding-box dimension equals the satellite's
// maximum diameter and centred on the bounding-box centre (as the reference loads its FBX files).
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "spacemind/sim/frames.hpp"

namespace sm::sim {

struct PartClass {
  std::string name;                 // "body", "solar_panel", ...
  std::array<std::uint8_t, 3> seg;  // fixed segmentation colour
};

struct Mesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;
};

struct Part {
  std::string label;   // "solar_panel_left"
  int part_class = 0;  // index into SatelliteModel::classes
  Eigen::Vector3f albedo{0.6f, 0.6f, 0.6f};
  Mesh mesh;  // in the target body frame, metres, after scaling
};

struct SatelliteModel {
  std::string name;
  std::string description;
  double max_diameter_m = 1.0;
  std::vector<PartClass> classes;  // shared palette (all models use the same list)
  std::vector<Part> parts;
  // Anomalies the model can show (config/sim/satellites.json "variants"): parts removed, a spin.
  struct Variant {
    std::vector<std::string> remove;  // part labels
    double spin_deg_s = 0;
    std::string spin_axis;
  };
  std::map<std::string, Variant> variants;
  // Where the geometry came from: "" for the procedural model, else the mesh file (mesh_loader.hpp).
  std::string source;
  // Variants of the procedural model this geometry cannot show (a mesh without the part a variant
  // removes): name -> why. with_variant refuses them with that reason.
  std::map<std::string, std::string> unavailable_variants;
  // The model with one anomaly applied (its parts removed); throws std::runtime_error naming the
  // known variants when there is no such one or it is unavailable. "" or "none": the model as it is.
  SatelliteModel with_variant(const std::string& name) const;
  // Ground truth for inspection: part class name -> number of parts of that class.
  std::map<std::string, int> part_counts() const;
  double bounding_radius() const;  // of the scaled mesh, about the origin
};

// The reference's loading rule, for procedural and mesh models alike: scales the parts uniformly so
// the largest bounding-box dimension equals max_diameter_m and centres them on the bounding-box
// centre. Throws std::runtime_error when the parts have no finite, non-zero extent.
void fit_to_diameter(SatelliteModel& m);

// Loads every model from the data file (JSON). Throws std::runtime_error naming the file and entry.
std::vector<SatelliteModel> load_satellites(const std::string& path);
const SatelliteModel* find_model(const std::vector<SatelliteModel>& models, const std::string& name);

// The shipped models: config/sim/satellites.json in the SpaceMind home.
std::string default_satellites_file();

}  // namespace sm::sim
