// Real satellite meshes (the NASA FBX models the reference flies in UE5), read with assimp. Every
// node that carries triangles becomes one Part; its part class comes from an ordered list of
// node-name patterns (config/sim/mesh_parts.json). The model is scaled so its largest bounding-box
// dimension equals the satellite's max diameter and centred on the bounding-box centre, as the
// procedural models are; the file's axes are kept (the reference does not re-orient its meshes).
#pragma once

#include <string>

#include "spacemind/sim/model.hpp"

namespace sm::sim {

// The node-name -> part-class mapping: config/sim/mesh_parts.json in the SpaceMind home.
std::string default_mesh_parts_file();

// The model in `mesh_file`, standing in for `procedural` (same name, description, diameter and
// class palette). Its anomaly variants are the procedural model's that the mesh can show: one that
// removes a part label the mesh does not have is left out and listed in `unavailable_variants`.
// Throws std::runtime_error naming the file for a missing or unreadable file, a file without
// triangles, or a bad mapping file.
SatelliteModel load_mesh_model(const std::string& mesh_file, const SatelliteModel& procedural, const std::string& parts_file = "");

// The target sm-sim flies: DIR/<name>.fbx when mesh_dir is set and that file exists, else the
// procedural model. `note` (when given) gets one line saying which was chosen and why.
SatelliteModel select_model(const SatelliteModel& procedural, const std::string& mesh_dir, std::string* note = nullptr,
                            const std::string& parts_file = "");

}  // namespace sm::sim
