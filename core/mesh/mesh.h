#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace glint {

// An indexed triangle mesh in the world frame (the scan's units).
struct Mesh {
  std::vector<Eigen::Vector3f> positions;  // world frame
  std::vector<Eigen::Vector3f> normals;    // unit, per vertex; zero where undefined
  std::vector<Eigen::Vector3i> faces;      // counter-clockwise triangles, indices into positions
  // Per vertex: false when the vertex cannot be fitted (NaN position, no usable normal).
  std::vector<uint8_t> valid;

  int NumVertices() const { return static_cast<int>(positions.size()); }
  int NumFaces() const { return static_cast<int>(faces.size()); }
  // Axis-aligned bounds of the valid vertices.
  void Bounds(Eigen::Vector3f* lo, Eigen::Vector3f* hi) const;
  // Mean edge length over all faces (0 for a mesh without faces).
  double MeanEdgeLength() const;
};

// What cleaning found and did; every count is also a line in Messages().
struct MeshReport {
  int nonfinite_vertices = 0;        // NaN/Inf coordinates: vertex kept, marked invalid
  int degenerate_faces = 0;          // repeated index or zero area: removed
  int out_of_range_faces = 0;        // index outside the vertex list: removed
  int faces_on_invalid_vertices = 0; // touching a NaN vertex: removed
  int unreferenced_vertices = 0;     // in no face: kept; normal from the file or marked invalid
  int duplicate_vertices = 0;        // same position as an earlier vertex: kept, normals shared
  int non_triangle_faces = 0;        // polygons fan-triangulated
  bool normals_computed = false;     // true when the file had none (area-weighted)
  int vertices_without_normal = 0;   // marked invalid

  std::vector<std::string> Messages() const;
};

// Removes bad faces, marks bad vertices invalid, fills counts in *report.
// Vertex indices are never changed, so per-vertex outputs line up with the file.
void CleanMesh(Mesh* mesh, MeshReport* report);

// Area-weighted vertex normals. Vertices at the same position (split seams) share
// their normal. Vertices in no face get a zero normal.
void ComputeVertexNormals(Mesh* mesh);

}  // namespace glint
