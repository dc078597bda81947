#pragma once
// Small helpers shared by the core unit tests (header only): the shared real-data
// folder, fresh temporary folders, text files, and an icosphere mesh.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <unistd.h>
#include <utility>
#include <vector>

#include "core/mesh/mesh.h"
#include "core/util/error.h"
#include "core/sim/builtin_meshes.h"

namespace glint::testing {

// The shared real-data folder (GLINT_SHARED_DATA_DIR), or "" when it is not set or absent.
inline std::string SharedDataDir() {
  const char* env = std::getenv("GLINT_SHARED_DATA_DIR");
  if (env == nullptr || *env == '\0') return "";
  std::error_code ec;
  if (!std::filesystem::is_directory(env, ec)) return "";
  return env;
}

// A path inside the shared data folder, or "" when the folder or the file is absent.
inline std::string SharedDataFile(const std::string& relative) {
  const std::string dir = SharedDataDir();
  if (dir.empty()) return "";
  const std::filesystem::path p = std::filesystem::path(dir) / relative;
  std::error_code ec;
  return std::filesystem::exists(p, ec) ? p.string() : "";
}

// Sets `var` to the shared file's path, or skips the test saying why.
#define GLINT_SHARED_FILE_OR_SKIP(var, relative)                                                     \
  const std::string var = ::glint::testing::SharedDataFile(relative);                                \
  if (var.empty()) {                                                                                 \
    GTEST_SKIP() << "shared data file " << (relative)                                                \
                 << " not found (set GLINT_SHARED_DATA_DIR to the shared/data folder)";              \
  }

// The message of the InputError `f` throws ("" with a test failure when it throws none).
template <typename F>
std::string InputErrorOf(F f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no InputError";
  return "";
}

// A fresh, empty directory under ::testing::TempDir(), removed when the object dies.
class TempDir {
 public:
  TempDir() {
    static std::atomic<int> counter{0};
    const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = "glint_";
    if (info) name += std::string(info->test_suite_name()) + "_" + info->name();
    for (char& c : name)
      if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_') c = '_';
    name += "_" + std::to_string(::getpid()) + "_" + std::to_string(counter++);
    path_ = std::filesystem::path(::testing::TempDir()) / name;
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  std::string File(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

inline void WriteTextFile(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  ASSERT_TRUE(out.good()) << "could not write " << path;
}

inline void WriteBinaryFile(const std::string& path, const std::vector<unsigned char>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << "could not write " << path;
}

// A closed icosphere: counter-clockwise faces seen from outside, unit outward normals,
// every vertex valid. subdivisions 0 -> 12 vertices, 2 -> 162, 3 -> 642, 4 -> 2562.
inline Mesh MakeIcosphere(int subdivisions, double radius = 1.0,
                          const Eigen::Vector3d& center = Eigen::Vector3d::Zero()) {
  Mesh mesh = ::glint::MakeIcosphere(subdivisions, radius);  // core/sim's builtin
  for (auto& p : mesh.positions) p += center.cast<float>();
  mesh.valid.assign(mesh.positions.size(), 1);
  return mesh;
}

// A flat square grid in the plane z = `z` over [lo, hi]^2 (x and y), `cells` x `cells`
// quads, counter-clockwise seen from +z, normals +z.
inline Mesh MakeGridPlane(double lo, double hi, double z, int cells) {
  Mesh mesh;
  for (int j = 0; j <= cells; ++j)
    for (int i = 0; i <= cells; ++i) {
      const double x = lo + (hi - lo) * i / cells, y = lo + (hi - lo) * j / cells;
      mesh.positions.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z));
      mesh.normals.push_back(Eigen::Vector3f::UnitZ());
    }
  auto idx = [cells](int i, int j) { return j * (cells + 1) + i; };
  for (int j = 0; j < cells; ++j)
    for (int i = 0; i < cells; ++i) {
      mesh.faces.emplace_back(idx(i, j), idx(i + 1, j), idx(i + 1, j + 1));
      mesh.faces.emplace_back(idx(i, j), idx(i + 1, j + 1), idx(i, j + 1));
    }
  mesh.valid.assign(mesh.positions.size(), 1);
  return mesh;
}

// Appends `b` to `a` (indices of b shifted).
inline void AppendMesh(Mesh* a, const Mesh& b) {
  const int offset = a->NumVertices();
  a->positions.insert(a->positions.end(), b.positions.begin(), b.positions.end());
  a->normals.insert(a->normals.end(), b.normals.begin(), b.normals.end());
  a->valid.insert(a->valid.end(), b.valid.begin(), b.valid.end());
  for (const auto& f : b.faces) a->faces.push_back(f + Eigen::Vector3i::Constant(offset));
}

}  // namespace glint::testing
