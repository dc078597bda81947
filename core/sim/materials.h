#pragma once
#include <string>
#include <vector>

#include "core/mesh/mesh.h"
#include "core/model/phong.h"
#include "core/sim/scene.h"

namespace glint {

// One row of the MERL single-lobe Lafortune table, mapped to Phong: albedo = kd RGB,
// ks = mean of ks RGB (the lobe is close to a mirror lobe, Cxy ~ -Cz), shininess = n
// clamped to [1, 10000].
struct MerlMaterial {
  int index = 0;
  std::string name;
  PhongParams params;
};

// Reads the CSV (header `index,material,kd_r,...,n`). Throws InputError on a bad row.
std::vector<MerlMaterial> ReadMerlTable(const std::string& path);

// Per-vertex true parameters for a scene's material on a mesh.
std::vector<PhongParams> AssignMaterials(const Mesh& mesh, const MaterialSpec& spec, const std::string& data_dir);

}  // namespace glint
