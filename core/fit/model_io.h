#pragma once
// The result PLY: the mesh with per-vertex float properties kd, ks, shininess,
// diffuse_red/green/blue (C), fit_rms, kd_sigma, ks_sigma, log_shininess_sigma,
// num_samples, num_specular, uchar coverage (Coverage) and determined (DeterminedBit),
// and uchar red/green/blue holding the sRGB albedo kd*C so MeshLab shows it.
#include <string>
#include <vector>

#include "core/fit/vertex_model.h"
#include "core/mesh/mesh.h"

namespace glint {

void WriteModelPly(const std::string& path, const Mesh& mesh, const std::vector<VertexModel>& model);

// Truth for simulated scenes, in the same layout (every parameter determined;
// shininess marked undetermined where ks = 0).
void WriteTruthPly(const std::string& path, const Mesh& mesh, const std::vector<PhongParams>& truth);

struct ModelFile {
  Mesh mesh;
  std::vector<VertexModel> model;
};
// Reads a PLY written by WriteModelPly/WriteTruthPly. Throws InputError naming a
// missing property.
ModelFile ReadModelPly(const std::string& path);

}  // namespace glint
