#include "core/mesh/mesh.h"

#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <sstream>
#include <tuple>

namespace glint {
namespace {

bool IsFinite(const Eigen::Vector3f& p) { return p.allFinite(); }

// Groups vertices with bit-identical positions; returns, per vertex, the first index.
std::vector<int> PositionGroups(const Mesh& mesh, int* num_duplicates) {
  std::map<std::tuple<float, float, float>, int> first;
  std::vector<int> group(mesh.positions.size());
  int dups = 0;
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    const auto& p = mesh.positions[i];
    if (!IsFinite(p)) {
      group[i] = static_cast<int>(i);
      continue;
    }
    auto [it, inserted] = first.emplace(std::make_tuple(p.x(), p.y(), p.z()), static_cast<int>(i));
    if (!inserted) ++dups;
    group[i] = it->second;
  }
  if (num_duplicates) *num_duplicates = dups;
  return group;
}

}  // namespace

void Mesh::Bounds(Eigen::Vector3f* lo, Eigen::Vector3f* hi) const {
  lo->setConstant(std::numeric_limits<float>::max());
  hi->setConstant(std::numeric_limits<float>::lowest());
  for (std::size_t i = 0; i < positions.size(); ++i) {
    if (!valid.empty() && !valid[i]) continue;
    if (!IsFinite(positions[i])) continue;
    *lo = lo->cwiseMin(positions[i]);
    *hi = hi->cwiseMax(positions[i]);
  }
}

double Mesh::MeanEdgeLength() const {
  if (faces.empty()) return 0.0;
  double sum = 0;
  for (const auto& f : faces) {
    for (int k = 0; k < 3; ++k) sum += (positions[f[k]] - positions[f[(k + 1) % 3]]).norm();
  }
  return sum / (3.0 * faces.size());
}

std::vector<std::string> MeshReport::Messages() const {
  std::vector<std::string> out;
  auto add = [&](int n, const char* what) {
    if (n > 0) {
      std::ostringstream s;
      s << n << " " << what;
      out.push_back(s.str());
    }
  };
  add(nonfinite_vertices, "vertices with NaN/Inf coordinates (kept, not fitted)");
  add(degenerate_faces, "degenerate faces (repeated vertex or zero area) removed");
  add(out_of_range_faces, "faces with out-of-range vertex indices removed");
  add(faces_on_invalid_vertices, "faces touching NaN vertices removed");
  add(unreferenced_vertices, "unreferenced vertices (kept; fitted only if the file gives a normal)");
  add(duplicate_vertices, "duplicate vertices (kept; they share one normal)");
  add(non_triangle_faces, "polygon faces triangulated");
  add(vertices_without_normal, "vertices without a usable normal (not fitted)");
  if (normals_computed) out.push_back("normals computed (area-weighted)");
  return out;
}

void CleanMesh(Mesh* mesh, MeshReport* report) {
  MeshReport local;
  MeshReport& r = report ? *report : local;
  const int n = mesh->NumVertices();
  mesh->valid.assign(n, 1);
  for (int i = 0; i < n; ++i) {
    if (!IsFinite(mesh->positions[i])) {
      mesh->valid[i] = 0;
      ++r.nonfinite_vertices;
    }
  }
  std::vector<Eigen::Vector3i> kept;
  kept.reserve(mesh->faces.size());
  std::vector<uint8_t> referenced(n, 0);
  for (const auto& f : mesh->faces) {
    if ((f.array() < 0).any() || (f.array() >= n).any()) {
      ++r.out_of_range_faces;
      continue;
    }
    if (!mesh->valid[f[0]] || !mesh->valid[f[1]] || !mesh->valid[f[2]]) {
      ++r.faces_on_invalid_vertices;
      continue;
    }
    const Eigen::Vector3f& a = mesh->positions[f[0]];
    const Eigen::Vector3f& b = mesh->positions[f[1]];
    const Eigen::Vector3f& c = mesh->positions[f[2]];
    const double area2 = (b - a).cast<double>().cross((c - a).cast<double>()).norm();
    const double scale = std::max({(b - a).norm(), (c - a).norm(), (c - b).norm()});
    if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2] || !(area2 > 1e-12 * scale * scale)) {
      ++r.degenerate_faces;
      continue;
    }
    kept.push_back(f);
    referenced[f[0]] = referenced[f[1]] = referenced[f[2]] = 1;
  }
  mesh->faces.swap(kept);
  for (int i = 0; i < n; ++i) {
    if (mesh->valid[i] && !referenced[i]) ++r.unreferenced_vertices;
  }
  PositionGroups(*mesh, &r.duplicate_vertices);

  const bool have_normals = static_cast<int>(mesh->normals.size()) == n;
  if (!have_normals) {
    ComputeVertexNormals(mesh);
    r.normals_computed = true;
  }
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3f& nrm = mesh->normals[i];
    const float len = nrm.allFinite() ? nrm.norm() : 0.f;
    if (len > 1e-6f) {
      nrm /= len;
    } else {
      nrm.setZero();
      if (mesh->valid[i]) {
        mesh->valid[i] = 0;
        ++r.vertices_without_normal;
      }
    }
  }
}

void ComputeVertexNormals(Mesh* mesh) {
  const int n = mesh->NumVertices();
  std::vector<Eigen::Vector3d> acc(n, Eigen::Vector3d::Zero());
  const std::vector<int> group = PositionGroups(*mesh, nullptr);
  for (const auto& f : mesh->faces) {
    const Eigen::Vector3d a = mesh->positions[f[0]].cast<double>();
    const Eigen::Vector3d b = mesh->positions[f[1]].cast<double>();
    const Eigen::Vector3d c = mesh->positions[f[2]].cast<double>();
    // The cross product's length is twice the area: area weighting for free.
    const Eigen::Vector3d fn = (b - a).cross(c - a);
    if (!fn.allFinite()) continue;
    for (int k = 0; k < 3; ++k) acc[group[f[k]]] += fn;
  }
  mesh->normals.assign(n, Eigen::Vector3f::Zero());
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d& s = acc[group[i]];
    const double len = s.norm();
    if (len > 0 && std::isfinite(len)) mesh->normals[i] = (s / len).cast<float>();
  }
}

}  // namespace glint
