// Tests of core/mesh/mesh.h: CleanMesh, ComputeVertexNormals, Bounds, MeanEdgeLength.
#include "core/mesh/mesh.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "tests/core/test_helpers.h"

namespace glint {
namespace {

Mesh MeshFrom(std::vector<Eigen::Vector3f> positions, std::vector<Eigen::Vector3i> faces) {
  Mesh m;
  m.positions = std::move(positions);
  m.faces = std::move(faces);
  return m;
}

bool HasMessageContaining(const MeshReport& r, const std::string& text) {
  for (const auto& m : r.Messages())
    if (m.find(text) != std::string::npos) return true;
  return false;
}

TEST(ComputeVertexNormals, AreaWeightedAtASharedVertex) {
  // Triangle A (area 1) in the z=0 plane, normal +z; triangle B (area 3) in the
  // x=0 plane, normal +x. They share vertex 0 (the origin).
  Mesh m = MeshFrom({{0, 0, 0}, {2, 0, 0}, {0, 1, 0}, {0, 2, 0}, {0, 0, 3}}, {{0, 1, 2}, {0, 3, 4}});
  ComputeVertexNormals(&m);
  ASSERT_EQ(m.normals.size(), 5u);
  // Area weighting: (3, 0, 1) / sqrt(10); angle weighting would give (1, 0, 1) / sqrt(2).
  const Eigen::Vector3f expected = Eigen::Vector3f(3, 0, 1).normalized();
  EXPECT_LT((m.normals[0] - expected).norm(), 1e-6f) << m.normals[0].transpose();
  EXPECT_LT((m.normals[1] - Eigen::Vector3f::UnitZ()).norm(), 1e-6f);
  EXPECT_LT((m.normals[2] - Eigen::Vector3f::UnitZ()).norm(), 1e-6f);
  EXPECT_LT((m.normals[3] - Eigen::Vector3f::UnitX()).norm(), 1e-6f);
  EXPECT_LT((m.normals[4] - Eigen::Vector3f::UnitX()).norm(), 1e-6f);
}

TEST(ComputeVertexNormals, CounterClockwiseGivesRightHandNormal) {
  Mesh m = MeshFrom({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 1, 2}});
  ComputeVertexNormals(&m);
  for (const auto& n : m.normals) EXPECT_LT((n - Eigen::Vector3f::UnitZ()).norm(), 1e-6f);
  m.faces = {{0, 2, 1}};
  ComputeVertexNormals(&m);
  for (const auto& n : m.normals) EXPECT_LT((n + Eigen::Vector3f::UnitZ()).norm(), 1e-6f);
}

TEST(ComputeVertexNormals, SplitSeamVerticesShareOneNormal) {
  // Two triangles folded along the y axis, their shared edge stored twice (a seam).
  Mesh m = MeshFrom({{0, 0, 0}, {0, 1, 0}, {1, 0, 0},     // face 0 (normal -z)
                     {0, 0, 0}, {0, 1, 0}, {0, 0, 1}},    // face 1 (normal -x), duplicates 0 and 1
                    {{0, 1, 2}, {3, 5, 4}});
  ComputeVertexNormals(&m);
  EXPECT_LT((m.normals[0] - m.normals[3]).norm(), 1e-7f);
  EXPECT_LT((m.normals[1] - m.normals[4]).norm(), 1e-7f);
  const Eigen::Vector3f fold = Eigen::Vector3f(-1, 0, -1).normalized();
  EXPECT_LT((m.normals[0] - fold).norm(), 1e-6f) << m.normals[0].transpose();
  EXPECT_LT((m.normals[2] + Eigen::Vector3f::UnitZ()).norm(), 1e-6f);
  EXPECT_LT((m.normals[5] + Eigen::Vector3f::UnitX()).norm(), 1e-6f);
}

TEST(ComputeVertexNormals, UnreferencedVertexGetsZeroNormal) {
  Mesh m = MeshFrom({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {5, 5, 5}}, {{0, 1, 2}});
  ComputeVertexNormals(&m);
  EXPECT_EQ(m.normals[3], Eigen::Vector3f::Zero());
}

TEST(ComputeVertexNormals, IcosphereNormalsPointOutwards) {
  Mesh m = glint::testing::MakeIcosphere(2);
  const std::vector<Eigen::Vector3f> analytic = m.normals;
  ComputeVertexNormals(&m);
  for (int i = 0; i < m.NumVertices(); ++i) {
    EXPECT_GT(m.normals[i].dot(analytic[i]), 0.995f) << "vertex " << i;
    EXPECT_NEAR(m.normals[i].norm(), 1.f, 1e-5f);
  }
}

TEST(CleanMesh, CleanMeshIsUnchanged) {
  Mesh m = glint::testing::MakeIcosphere(1);
  const auto faces = m.faces;
  MeshReport r;
  CleanMesh(&m, &r);
  EXPECT_EQ(m.faces, faces);
  EXPECT_EQ(r.degenerate_faces + r.out_of_range_faces + r.faces_on_invalid_vertices + r.nonfinite_vertices +
                r.unreferenced_vertices + r.duplicate_vertices + r.vertices_without_normal,
            0);
  EXPECT_FALSE(r.normals_computed) << "the mesh came with normals";
  EXPECT_TRUE(r.Messages().empty());
  for (auto v : m.valid) EXPECT_EQ(v, 1);
}

TEST(CleanMesh, DegenerateFacesRemovedAndCounted) {
  Mesh m = MeshFrom({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {2, 0, 0}},
                    {{0, 1, 2},      // good
                     {0, 0, 2},      // repeated index
                     {1, 2, 2},      // repeated index
                     {0, 1, 3}});    // collinear: zero area
  MeshReport r;
  CleanMesh(&m, &r);
  ASSERT_EQ(m.NumFaces(), 1);
  EXPECT_EQ(m.faces[0], Eigen::Vector3i(0, 1, 2));
  EXPECT_EQ(r.degenerate_faces, 3);
  EXPECT_EQ(r.unreferenced_vertices, 1) << "vertex 3 is only in the removed face";
  EXPECT_TRUE(r.normals_computed);
  EXPECT_EQ(r.vertices_without_normal, 1);
  EXPECT_EQ(m.valid[3], 0);
  EXPECT_TRUE(HasMessageContaining(r, "3 degenerate faces"));
}

TEST(CleanMesh, OutOfRangeIndicesRemoved) {
  Mesh m = MeshFrom({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 1, 2}, {0, 1, 3}, {-1, 1, 2}, {0, 1, 1000000}});
  MeshReport r;
  CleanMesh(&m, &r);
  EXPECT_EQ(m.NumFaces(), 1);
  EXPECT_EQ(r.out_of_range_faces, 3);
  EXPECT_EQ(r.degenerate_faces, 0);
  EXPECT_TRUE(HasMessageContaining(r, "3 faces with out-of-range"));
}

TEST(CleanMesh, NanVertexMarkedInvalidAndItsFacesRemoved) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  Mesh m = MeshFrom({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {nan, 0, 0}, {0, inf, 0}},
                    {{0, 1, 2}, {0, 1, 3}, {3, 1, 2}, {0, 4, 1}});
  MeshReport r;
  CleanMesh(&m, &r);
  EXPECT_EQ(r.nonfinite_vertices, 2);
  EXPECT_EQ(r.faces_on_invalid_vertices, 3);
  EXPECT_EQ(m.NumFaces(), 1);
  EXPECT_EQ(m.valid[3], 0);
  EXPECT_EQ(m.valid[4], 0);
  EXPECT_EQ(m.valid[0], 1);
  EXPECT_EQ(r.vertices_without_normal, 0) << "invalid vertices are not counted twice";
  EXPECT_EQ(r.unreferenced_vertices, 0) << "invalid vertices are not counted as unreferenced";
  for (const auto& n : m.normals) EXPECT_TRUE(n.allFinite());
  EXPECT_EQ(m.normals[3], Eigen::Vector3f::Zero());
  // Bounds ignore the invalid vertices.
  Eigen::Vector3f lo, hi;
  m.Bounds(&lo, &hi);
  EXPECT_EQ(lo, Eigen::Vector3f(0, 0, 0));
  EXPECT_EQ(hi, Eigen::Vector3f(1, 1, 0));
}

TEST(CleanMesh, UnreferencedVertexKeepsFileNormal) {
  Mesh m = MeshFrom({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {3, 3, 3}, {4, 4, 4}}, {{0, 1, 2}});
  m.normals = {{0, 0, 1}, {0, 0, 1}, {0, 0, 1}, {0, 2, 0}, {0, 0, 0}};
  MeshReport r;
  CleanMesh(&m, &r);
  EXPECT_EQ(r.unreferenced_vertices, 2);
  EXPECT_FALSE(r.normals_computed);
  EXPECT_EQ(m.valid[3], 1) << "its file normal makes it fittable";
  EXPECT_LT((m.normals[3] - Eigen::Vector3f::UnitY()).norm(), 1e-7f) << "file normals are normalised";
  EXPECT_EQ(m.valid[4], 0) << "a zero file normal is unusable";
  EXPECT_EQ(r.vertices_without_normal, 1);
}

TEST(CleanMesh, NonFiniteFileNormalMarksVertexInvalid) {
  Mesh m = MeshFrom({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 1, 2}});
  m.normals = {{0, 0, 1}, {std::nanf(""), 0, 1}, {0, 0, 1}};
  MeshReport r;
  CleanMesh(&m, &r);
  EXPECT_EQ(m.valid[1], 0);
  EXPECT_EQ(m.normals[1], Eigen::Vector3f::Zero());
  EXPECT_EQ(r.vertices_without_normal, 1);
}

TEST(CleanMesh, DuplicateVerticesCountedAndShareNormal) {
  Mesh m = MeshFrom({{0, 0, 0}, {0, 1, 0}, {1, 0, 0}, {0, 0, 0}, {0, 1, 0}, {0, 0, 1}}, {{0, 1, 2}, {3, 5, 4}});
  MeshReport r;
  CleanMesh(&m, &r);
  EXPECT_EQ(r.duplicate_vertices, 2);
  EXPECT_EQ(m.normals[0], m.normals[3]);
  EXPECT_EQ(m.normals[1], m.normals[4]);
  EXPECT_TRUE(HasMessageContaining(r, "2 duplicate vertices"));
}

TEST(CleanMesh, NullReportIsAllowed) {
  Mesh m = MeshFrom({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 1, 2}, {0, 0, 1}});
  CleanMesh(&m, nullptr);
  EXPECT_EQ(m.NumFaces(), 1);
  EXPECT_EQ(m.valid.size(), 3u);
}

TEST(Mesh, MeanEdgeLengthAndBounds) {
  Mesh empty;
  EXPECT_EQ(empty.MeanEdgeLength(), 0.0);
  Mesh m = MeshFrom({{0, 0, 0}, {3, 0, 0}, {0, 4, 0}}, {{0, 1, 2}});
  EXPECT_NEAR(m.MeanEdgeLength(), (3.0 + 4.0 + 5.0) / 3.0, 1e-9);
  Eigen::Vector3f lo, hi;
  m.Bounds(&lo, &hi);  // valid is empty: every vertex counts
  EXPECT_EQ(lo, Eigen::Vector3f(0, 0, 0));
  EXPECT_EQ(hi, Eigen::Vector3f(3, 4, 0));
  m.valid = {1, 0, 1};
  m.Bounds(&lo, &hi);
  EXPECT_EQ(hi, Eigen::Vector3f(0, 4, 0));
}

TEST(MeshReport, MessagesListEveryNonZeroCount) {
  MeshReport r;
  EXPECT_TRUE(r.Messages().empty());
  r.nonfinite_vertices = 1;
  r.degenerate_faces = 2;
  r.out_of_range_faces = 3;
  r.faces_on_invalid_vertices = 4;
  r.unreferenced_vertices = 5;
  r.duplicate_vertices = 6;
  r.non_triangle_faces = 7;
  r.vertices_without_normal = 8;
  r.normals_computed = true;
  EXPECT_EQ(r.Messages().size(), 9u);
}

}  // namespace
}  // namespace glint
