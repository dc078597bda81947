// Tests of core/sim/builtin_meshes.h: icosphere counts and normals, the bumpy sphere's
// and the concave relief's normals, and BuildSceneMesh's dispatch (file, builtins, bunny).
#include "core/sim/builtin_meshes.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "core/mesh/mesh_io.h"
#include "core/util/data_dir.h"
#include "core/util/error.h"
#include "tests/core/test_helpers.h"

namespace glint {
namespace {

// Every vertex valid with a unit normal; every face references valid, distinct vertices.
void ExpectWellFormed(const Mesh& m) {
  ASSERT_EQ(m.normals.size(), m.positions.size());
  ASSERT_EQ(m.valid.size(), m.positions.size());
  for (int i = 0; i < m.NumVertices(); ++i) {
    ASSERT_TRUE(m.valid[i]) << "vertex " << i;
    ASSERT_TRUE(m.positions[i].allFinite()) << "vertex " << i;
    ASSERT_NEAR(m.normals[i].norm(), 1.0, 1e-5) << "vertex " << i;
  }
  for (const auto& f : m.faces) {
    for (int k = 0; k < 3; ++k) ASSERT_TRUE(f[k] >= 0 && f[k] < m.NumVertices());
    ASSERT_TRUE(f[0] != f[1] && f[1] != f[2] && f[0] != f[2]);
  }
}

// The geometric normal of a face (counter-clockwise).
Eigen::Vector3d FaceNormal(const Mesh& m, const Eigen::Vector3i& f) {
  const Eigen::Vector3d a = m.positions[f[0]].cast<double>(), b = m.positions[f[1]].cast<double>(),
                        c = m.positions[f[2]].cast<double>();
  return (b - a).cross(c - a).normalized();
}

TEST(MakeIcosphere, VertexAndFaceCounts) {
  for (int s = 0; s <= 4; ++s) {
    const Mesh m = MakeIcosphere(s, 1.0);
    const int p = 1 << (2 * s);  // 4^s
    EXPECT_EQ(m.NumVertices(), 10 * p + 2) << "subdivisions " << s;
    EXPECT_EQ(m.NumFaces(), 20 * p) << "subdivisions " << s;
  }
}

TEST(MakeIcosphere, OnTheSphereWithRadialUnitNormalsAndOutwardFaces) {
  const double radius = 2.5;
  const Mesh m = MakeIcosphere(3, radius);
  ExpectWellFormed(m);
  for (int i = 0; i < m.NumVertices(); ++i) {
    const Eigen::Vector3d p = m.positions[i].cast<double>();
    EXPECT_NEAR(p.norm(), radius, 1e-5);
    EXPECT_GT(m.normals[i].cast<double>().dot(p.normalized()), 1.0 - 1e-5) << "vertex " << i;
  }
  for (const auto& f : m.faces) {
    const Eigen::Vector3d centroid =
        (m.positions[f[0]] + m.positions[f[1]] + m.positions[f[2]]).cast<double>() / 3.0;
    EXPECT_GT(FaceNormal(m, f).dot(centroid.normalized()), 0.9);
  }
}

TEST(MakeBumpySphere, RadiiFollowTheBumpFormulaAndNormalsAreValid) {
  const double radius = 1.5, amp = 0.08;
  const int freq = 4;
  const Mesh m = MakeBumpySphere(4, radius, amp, freq);
  EXPECT_EQ(m.NumVertices(), 2562);
  ExpectWellFormed(m);
  double min_r = 1e9, max_r = 0, min_radial_cos = 1;
  for (int i = 0; i < m.NumVertices(); ++i) {
    const Eigen::Vector3d p = m.positions[i].cast<double>();
    const Eigen::Vector3d u = p.normalized();
    const double theta = std::acos(std::clamp(u.z(), -1.0, 1.0)), phi = std::atan2(u.y(), u.x());
    EXPECT_NEAR(p.norm(), radius * (1 + amp * std::sin(freq * theta) * std::cos(freq * phi)), 1e-4);
    min_r = std::min(min_r, p.norm());
    max_r = std::max(max_r, p.norm());
    const double c = m.normals[i].cast<double>().dot(u);
    EXPECT_GT(c, 0.5) << "vertex " << i << ": normal points inwards or sideways";
    min_radial_cos = std::min(min_radial_cos, c);
  }
  EXPECT_GT(max_r - min_r, 1.5 * amp * radius);  // the bumps are there
  EXPECT_LT(min_radial_cos, std::cos(5 * M_PI / 180));  // and tilt the normals
  // Normals agree with the faces around them (outward, counter-clockwise).
  for (const auto& f : m.faces) {
    const Eigen::Vector3d vn = (m.normals[f[0]] + m.normals[f[1]] + m.normals[f[2]]).cast<double>().normalized();
    EXPECT_GT(FaceNormal(m, f).dot(vn), 0.5);
  }
}

TEST(MakeConcaveRelief, HeightfieldFacingPlusZWithTiltedNormals) {
  const int res = 41;
  const double half = 1.0;
  const Mesh m = MakeConcaveRelief(res, half);
  EXPECT_EQ(m.NumVertices(), res * res);
  EXPECT_EQ(m.NumFaces(), 2 * (res - 1) * (res - 1));
  ExpectWellFormed(m);
  Eigen::Vector3f lo, hi;
  m.Bounds(&lo, &hi);
  EXPECT_NEAR(lo.x(), -half, 1e-6);
  EXPECT_NEAR(hi.x(), half, 1e-6);
  EXPECT_NEAR(lo.y(), -half, 1e-6);
  EXPECT_NEAR(hi.y(), half, 1e-6);
  EXPECT_LT(lo.z(), -0.3 * half);  // the dent
  EXPECT_GT(hi.z(), 0.25 * half);  // the ridge
  int tilted = 0;
  for (int i = 0; i < m.NumVertices(); ++i) {
    EXPECT_GT(m.normals[i].z(), 0.0) << "vertex " << i << " faces away from +z";
    if (m.normals[i].z() < std::cos(30 * M_PI / 180)) ++tilted;
  }
  EXPECT_GT(tilted, 20);
  for (const auto& f : m.faces) EXPECT_GT(FaceNormal(m, f).z(), 0.0);
}

TEST(BuildSceneMesh, BuiltinsFollowTheSpec) {
  MeshSpec spec;
  spec.builtin = BuiltinMesh::kSphere;
  spec.subdivisions = 2;
  spec.radius = 3.0;
  Mesh m = BuildSceneMesh(spec);
  EXPECT_EQ(m.NumVertices(), 162);
  EXPECT_NEAR(m.positions[0].norm(), 3.0, 1e-5);

  spec.builtin = BuiltinMesh::kBumpySphere;
  m = BuildSceneMesh(spec);
  EXPECT_EQ(m.NumVertices(), 162);
  ExpectWellFormed(m);

  spec.builtin = BuiltinMesh::kConcave;
  spec.subdivisions = 2;
  m = BuildSceneMesh(spec);
  ExpectWellFormed(m);
  Eigen::Vector3f lo, hi;
  m.Bounds(&lo, &hi);
  EXPECT_NEAR(hi.x(), 3.0, 1e-5);  // half size = radius
  const int side = static_cast<int>(std::lround(std::sqrt(m.NumVertices())));
  EXPECT_EQ(side * side, m.NumVertices());
}

TEST(BuildSceneMesh, ReadsAFile) {
  glint::testing::TempDir dir;
  const std::string path = dir.File("ico.ply");
  WritePly(path, MakeIcosphere(1, 1.0), PlyVertexProperties{});
  MeshSpec spec;
  spec.file = path;
  spec.builtin = BuiltinMesh::kConcave;  // ignored when a file is given
  const Mesh m = BuildSceneMesh(spec);
  EXPECT_EQ(m.NumVertices(), 42);
  EXPECT_EQ(m.NumFaces(), 80);
}

TEST(BuildSceneMesh, MissingFileIsInputError) {
  MeshSpec spec;
  spec.file = (std::filesystem::path(::testing::TempDir()) / "no_such_mesh_glint.ply").string();
  EXPECT_THROW(BuildSceneMesh(spec), InputError);
}

TEST(BuildSceneMesh, BunnyWithoutDataIsInputErrorNamingThePath) {
  MeshSpec spec;
  spec.builtin = BuiltinMesh::kBunny;
  spec.data_dir = (std::filesystem::path(::testing::TempDir()) / "glint_no_data_here").string();
  try {
    BuildSceneMesh(spec);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("stanford-bunny.obj"), std::string::npos) << e.what();
  }
}

TEST(BuildSceneMesh, BunnyFromSharedData) {
  const std::string path = SharedDataDir() + "/meshes/stanford-bunny.obj";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " not found (set GLINT_SHARED_DATA_DIR)";
  MeshSpec spec;
  spec.builtin = BuiltinMesh::kBunny;
  const Mesh m = BuildSceneMesh(spec);
  EXPECT_EQ(m.NumVertices(), 35947);
  EXPECT_EQ(m.NumFaces(), 69451);
  ASSERT_EQ(m.normals.size(), m.positions.size());
  ASSERT_EQ(m.valid.size(), m.positions.size());
  // The scan has 1,113 vertices in no face: kept, marked invalid. Every other one has a
  // unit (computed) normal.
  int valid = 0;
  for (int i = 0; i < m.NumVertices(); ++i) {
    if (!m.valid[i]) continue;
    ++valid;
    ASSERT_NEAR(m.normals[i].norm(), 1.0f, 1e-4f) << "vertex " << i;
  }
  EXPECT_EQ(valid, 35947 - 1113);
}

}  // namespace
}  // namespace glint
