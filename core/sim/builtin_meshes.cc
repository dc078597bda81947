#include "core/sim/builtin_meshes.h"

#include <cmath>
#include <filesystem>
#include <map>

#include "core/mesh/mesh_io.h"
#include "core/util/data_dir.h"
#include "core/util/error.h"


namespace glint {

Mesh MakeIcosphere(int subdivisions, double radius) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                                    {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (auto& p : v) p.normalize();
  std::vector<Eigen::Vector3i> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      const int idx = static_cast<int>(v.size()) - 1;
      mid.emplace(key, idx);
      return idx;
    };
    std::vector<Eigen::Vector3i> nf;
    nf.reserve(f.size() * 4);
    for (const auto& tri : f) {
      const int a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]), c = midpoint(tri[2], tri[0]);
      nf.emplace_back(tri[0], a, c);
      nf.emplace_back(tri[1], b, a);
      nf.emplace_back(tri[2], c, b);
      nf.emplace_back(a, b, c);
    }
    f.swap(nf);
  }
  Mesh m;
  for (const auto& p : v) {
    m.positions.push_back((p * radius).cast<float>());
    m.normals.push_back(p.cast<float>());
  }
  m.faces = f;
  MeshReport report;
  CleanMesh(&m, &report);
  return m;
}

Mesh MakeBumpySphere(int subdivisions, double radius, double amplitude, int frequency) {
  Mesh m = MakeIcosphere(subdivisions, 1.0);
  for (auto& p : m.positions) {
    const Eigen::Vector3d u = p.cast<double>().normalized();
    const double theta = std::acos(std::clamp(u.z(), -1.0, 1.0));
    const double phi = std::atan2(u.y(), u.x());
    const double r = radius * (1.0 + amplitude * std::sin(frequency * theta) * std::cos(frequency * phi));
    p = (u * r).cast<float>();
  }
  m.normals.clear();
  MeshReport report;
  CleanMesh(&m, &report);
  return m;
}

Mesh MakeConcaveRelief(int resolution, double half_size) {
  Mesh m;
  const int n = std::max(4, resolution);
  auto height = [&](double x, double y) {
    const double r2 = (x + 0.3) * (x + 0.3) + y * y;
    const double dent = -0.45 * std::exp(-r2 / 0.06);           // a deep pit
    const double ridge = 0.35 * std::exp(-(x - 0.35) * (x - 0.35) / 0.004);  // a wall
    return (dent + ridge) * half_size;
  };
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const double x = -1.0 + 2.0 * i / (n - 1), y = -1.0 + 2.0 * j / (n - 1);
      m.positions.emplace_back(static_cast<float>(x * half_size), static_cast<float>(y * half_size),
                               static_cast<float>(height(x, y)));
    }
  }
  for (int j = 0; j + 1 < n; ++j) {
    for (int i = 0; i + 1 < n; ++i) {
      const int a = j * n + i, b = a + 1, c = a + n, d = c + 1;
      m.faces.emplace_back(a, b, d);
      m.faces.emplace_back(a, d, c);
    }
  }
  MeshReport report;
  CleanMesh(&m, &report);
  return m;
}

Mesh BuildSceneMesh(const MeshSpec& spec) {
  if (spec.file) {
    MeshReport report;
    return ReadMesh(*spec.file, &report);
  }
  switch (spec.builtin) {
    case BuiltinMesh::kSphere:
      return MakeIcosphere(spec.subdivisions, spec.radius);
    case BuiltinMesh::kBumpySphere:
      return MakeBumpySphere(spec.subdivisions, spec.radius, spec.bump_amplitude, spec.bump_frequency);
    case BuiltinMesh::kConcave:
      return MakeConcaveRelief(20 * (1 << std::min(spec.subdivisions, 5)) / 4 + 1, spec.radius);
    case BuiltinMesh::kBunny: {
      const std::string dir = spec.data_dir.empty() ? SharedDataDir() : spec.data_dir;
      const std::string path = dir + "/meshes/stanford-bunny.obj";
      GLINT_CHECK_INPUT(std::filesystem::exists(path),
                        "scene.mesh: builtin bunny needs " << path << " (set mesh.data_dir or GLINT_SHARED_DATA_DIR)");
      MeshReport report;
      return ReadMesh(path, &report);
    }
  }
  GLINT_THROW_INPUT("scene.mesh: unknown builtin");
}

}  // namespace glint
