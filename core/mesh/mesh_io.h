#pragma once
#include <map>
#include <string>
#include <vector>

#include "core/mesh/mesh.h"

namespace glint {

// Reads PLY (ascii or binary, faces as `face` lists or `tristrips`) or OBJ with Glint's
// strict readers, OFF or STL through OpenMesh, then cleans it (CleanMesh). Polygons
// are fan-triangulated. Throws InputError naming the file (and the line, for OBJ) when
// it cannot be read or holds no vertex.
Mesh ReadMesh(const std::string& path, MeshReport* report = nullptr);

// Per-vertex properties written beside the geometry.
struct PlyVertexProperties {
  std::vector<std::pair<std::string, std::vector<float>>> floats;
  std::vector<std::pair<std::string, std::vector<uint8_t>>> uchars;
  std::vector<Eigen::Matrix<uint8_t, 3, 1>> colors;  // written as red green blue when set
};

// Writes a binary little-endian PLY with positions, normals, faces and the given
// per-vertex properties, through OpenMesh. Faces OpenMesh cannot represent
// (non-manifold) are left out and their count returned.
int WritePly(const std::string& path, const Mesh& mesh, const PlyVertexProperties& props,
             bool binary = true);

// Reads the named float and uchar per-vertex properties of a PLY written by WritePly
// (or any PLY with such properties). Missing names are absent from the maps.
struct PlyContents {
  Mesh mesh;
  std::map<std::string, std::vector<float>> floats;
  std::map<std::string, std::vector<uint8_t>> uchars;
};
PlyContents ReadPlyProperties(const std::string& path, const std::vector<std::string>& float_names,
                              const std::vector<std::string>& uchar_names);

}  // namespace glint
