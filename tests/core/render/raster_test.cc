// Tests of core/render/raster.h: coverage, perspective-correct barycentrics and depth,
// the z-buffer, and triangles that cannot or need not be drawn.
#include "core/render/raster.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "core/camera/camera.h"

namespace glint {
namespace {

ScreenVertex Sv(double x, double y, double z) { return {x, y, z, true}; }

TEST(Rasterize, EmptyBuffer) {
  const GBuffer g = Rasterize({}, {}, 7, 5, true);
  EXPECT_EQ(g.width, 7);
  EXPECT_EQ(g.height, 5);
  ASSERT_EQ(g.depth.size(), 35u);
  for (int y = 0; y < 5; ++y)
    for (int x = 0; x < 7; ++x) {
      EXPECT_FALSE(g.Covered(x, y));
      EXPECT_EQ(g.DepthAt(x, y), std::numeric_limits<float>::infinity());
    }
}

TEST(Rasterize, KnownTriangleCoverageBarycentricsAndDepth) {
  // A right triangle with legs of 7 pixels from pixel centre (1, 1).
  const std::vector<ScreenVertex> v = {Sv(1, 1, 2), Sv(8, 1, 2), Sv(1, 8, 2)};
  for (bool perspective : {false, true}) {
    SCOPED_TRACE(perspective ? "perspective" : "orthographic");
    const GBuffer g = Rasterize(v, {{0, 1, 2}}, 10, 10, perspective);
    int covered = 0;
    for (int y = 0; y < 10; ++y)
      for (int x = 0; x < 10; ++x) {
        const bool inside = x >= 1 && y >= 1 && x + y <= 9;  // edges included
        ASSERT_EQ(g.Covered(x, y), inside) << x << "," << y;
        if (!inside) continue;
        ++covered;
        EXPECT_EQ(g.FaceAt(x, y), 0);
        EXPECT_FLOAT_EQ(g.DepthAt(x, y), 2.f);
        const Eigen::Vector2f b = g.bary[y * 10 + x];
        EXPECT_NEAR(b.x(), (x - 1) / 7.0, 1e-6) << x << "," << y;
        EXPECT_NEAR(b.y(), (y - 1) / 7.0, 1e-6) << x << "," << y;
      }
    EXPECT_EQ(covered, 36);
  }
}

TEST(Rasterize, BothWindingsAreDrawn) {
  const std::vector<ScreenVertex> v = {Sv(1, 1, 2), Sv(8, 1, 2), Sv(1, 8, 2)};
  const GBuffer a = Rasterize(v, {{0, 1, 2}}, 10, 10, false);
  const GBuffer b = Rasterize(v, {{0, 2, 1}}, 10, 10, false);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(a.face[i] >= 0, b.face[i] >= 0) << i;
  // The weights follow the vertex order of the face.
  EXPECT_NEAR(b.bary[3 * 10 + 2].x(), 2 / 7.0, 1e-6);  // vertex 2 of face {0, 2, 1} is (1, 8)
  EXPECT_NEAR(b.bary[3 * 10 + 2].y(), 1 / 7.0, 1e-6);
}

TEST(Rasterize, PerspectiveCorrectBarycentricsAndDepth) {
  // A triangle strongly slanted in depth, projected by a pinhole camera.
  Camera cam;
  cam.width = 64;
  cam.height = 48;
  cam.fx = cam.fy = 60;
  cam.cx = 31.5;
  cam.cy = 23.5;
  const Eigen::Vector3d a(-1.0, -0.8, 1.5), b(1.5, -0.5, 6.0), c(-0.5, 1.2, 3.0);
  std::vector<ScreenVertex> sv;
  for (const auto& p : {a, b, c}) {
    const Eigen::Vector2d px = *cam.ImgFromCam(p);
    sv.push_back(Sv(px.x(), px.y(), p.z()));
  }
  const GBuffer g = Rasterize(sv, {{0, 1, 2}}, cam.width, cam.height, true);
  const GBuffer affine = Rasterize(sv, {{0, 1, 2}}, cam.width, cam.height, false);
  int covered = 0;
  double max_affine_error = 0;
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      if (!g.Covered(x, y)) continue;
      ++covered;
      const Eigen::Vector2f w = g.bary[y * cam.width + x];
      const Eigen::Vector3d p = (1.0 - w.x() - w.y()) * a + w.x() * b + w.y() * c;
      // The 3D point with these weights lies on the pixel's ray, at the stored depth.
      const Eigen::Vector2d px = *cam.ImgFromCam(p);
      ASSERT_LT((px - Eigen::Vector2d(x, y)).norm(), 1e-4) << x << "," << y;
      ASSERT_NEAR(g.DepthAt(x, y), p.z(), 1e-5 * p.z());
      const Eigen::Vector2f wa = affine.bary[y * cam.width + x];
      const Eigen::Vector3d pa = (1.0 - wa.x() - wa.y()) * a + wa.x() * b + wa.y() * c;
      max_affine_error = std::max(max_affine_error, (*cam.ImgFromCam(pa) - Eigen::Vector2d(x, y)).norm());
    }
  EXPECT_GT(covered, 200);
  EXPECT_GT(max_affine_error, 0.5) << "the test must tell perspective-correct weights from affine ones";
}

TEST(Rasterize, ZBufferKeepsTheNearerTriangle) {
  const std::vector<ScreenVertex> v = {
      Sv(0, 0, 5), Sv(9, 0, 5), Sv(0, 9, 5),     // far, covers the top-left half
      Sv(9, 9, 2), Sv(0, 9, 2), Sv(9, 0, 2)};    // near, covers the bottom-right half
  for (bool near_first : {false, true}) {
    const std::vector<Eigen::Vector3i> faces =
        near_first ? std::vector<Eigen::Vector3i>{{3, 4, 5}, {0, 1, 2}} : std::vector<Eigen::Vector3i>{{0, 1, 2}, {3, 4, 5}};
    const int near_face = near_first ? 0 : 1;
    const GBuffer g = Rasterize(v, faces, 10, 10, true);
    for (int y = 0; y < 10; ++y)
      for (int x = 0; x < 10; ++x) {
        ASSERT_TRUE(g.Covered(x, y));
        if (x + y >= 9) {
          EXPECT_EQ(g.FaceAt(x, y), near_face) << x << "," << y;
          EXPECT_FLOAT_EQ(g.DepthAt(x, y), 2.f);
        } else {
          EXPECT_EQ(g.FaceAt(x, y), 1 - near_face) << x << "," << y;
          EXPECT_FLOAT_EQ(g.DepthAt(x, y), 5.f);
        }
      }
  }
}

TEST(Rasterize, InterpenetratingTrianglesSplitWhereDepthsCross) {
  // Two triangles covering the same pixels whose depths cross at x = 5.
  const std::vector<ScreenVertex> v = {Sv(-1, -1, 1), Sv(11, -1, 11), Sv(-1, 30, 1),     // depth grows with x
                                       Sv(-1, -1, 11), Sv(11, -1, 1), Sv(-1, 30, 11)};   // mirrored in depth
  const GBuffer g = Rasterize(v, {{0, 1, 2}, {3, 4, 5}}, 10, 5, false);
  for (int y = 0; y < 5; ++y)
    for (int x = 0; x < 10; ++x) {
      if (x == 5) continue;  // equal depths
      ASSERT_TRUE(g.Covered(x, y));
      EXPECT_EQ(g.FaceAt(x, y), x < 5 ? 0 : 1) << x << "," << y;
    }
}

TEST(Rasterize, SkipsBadAndDegenerateTriangles) {
  std::vector<ScreenVertex> v = {Sv(1, 1, 2), Sv(8, 1, 2), Sv(1, 8, 2), Sv(4, 4, 2), Sv(8, 8, 2)};
  v[2].ok = false;
  const GBuffer g = Rasterize(v, {{0, 1, 2}, {0, 3, 4}, {0, 0, 1}}, 10, 10, true);
  for (int i = 0; i < 100; ++i) EXPECT_FALSE(g.face[i] >= 0) << i;
}

TEST(Rasterize, ClipsToTheImage) {
  // A triangle much larger than the image covers all of it, and only it.
  const std::vector<ScreenVertex> v = {Sv(-50, -50, 3), Sv(200, -50, 3), Sv(-50, 200, 3)};
  const GBuffer g = Rasterize(v, {{0, 1, 2}}, 13, 11, true);
  for (int i = 0; i < 13 * 11; ++i) EXPECT_EQ(g.face[i], 0) << i;
  // Completely outside: nothing.
  const std::vector<ScreenVertex> w = {Sv(-50, -50, 3), Sv(-20, -50, 3), Sv(-50, -20, 3)};
  const GBuffer h = Rasterize(w, {{0, 1, 2}}, 13, 11, true);
  for (int i = 0; i < 13 * 11; ++i) EXPECT_EQ(h.face[i], -1) << i;
}

TEST(Rasterize, HugeScreenCoordinatesStillCover) {
  // A vertex just in front of the camera plane projects to an enormous pixel
  // position; the triangle must still be drawn where it covers the image.
  const std::vector<ScreenVertex> v = {Sv(-1e10, -1, 1), Sv(1e10, -1, 1), Sv(0, 1e10, 1)};
  const GBuffer g = Rasterize(v, {{0, 1, 2}}, 10, 10, false);
  int covered = 0;
  for (int i = 0; i < 100; ++i) covered += g.face[i] == 0;
  EXPECT_EQ(covered, 100);
}

TEST(Rasterize, TallImagesHaveNoGapsBetweenBands) {
  // Two triangles tiling the whole image: every row of every band is drawn.
  const int w = 37, h = 211;
  const std::vector<ScreenVertex> v = {Sv(-0.5, -0.5, 1), Sv(w - 0.5, -0.5, 1), Sv(w - 0.5, h - 0.5, 1),
                                       Sv(-0.5, h - 0.5, 1)};
  const GBuffer g = Rasterize(v, {{0, 1, 2}, {0, 2, 3}}, w, h, true);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) ASSERT_TRUE(g.Covered(x, y)) << x << "," << y;
}


TEST(Rasterize, DepthOnlyIsTheGBuffersDepthBitForBit) {
  // Overlapping triangles at random (more than one thread's share, so the per-thread
  // buffers and their merge run), with and without perspective.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> xy(-5, 70), z(1, 4);
  std::vector<ScreenVertex> v;
  std::vector<Eigen::Vector3i> faces;
  for (int f = 0; f < 20000; ++f) {
    const double cx = xy(rng), cy = xy(rng);
    for (int k = 0; k < 3; ++k) v.push_back(Sv(cx + 4 * (xy(rng) / 75), cy + 4 * (xy(rng) / 75), z(rng)));
    faces.push_back({3 * f, 3 * f + 1, 3 * f + 2});
  }
  v[7].ok = false;  // a vertex behind the camera
  for (const bool perspective : {true, false}) {
    const GBuffer whole = Rasterize(v, faces, 64, 48, perspective);
    const GBuffer depth = Rasterize(v, faces, 64, 48, perspective, RasterOutput::kDepth);
    ASSERT_EQ(depth.width, 64);
    ASSERT_EQ(depth.height, 48);
    EXPECT_TRUE(depth.face.empty() && depth.bary.empty());
    ASSERT_EQ(depth.depth.size(), whole.depth.size());
    int covered = 0;
    for (std::size_t i = 0; i < whole.depth.size(); ++i) {
      EXPECT_EQ(std::memcmp(&depth.depth[i], &whole.depth[i], sizeof(float)), 0) << "pixel " << i;
      covered += whole.face[i] >= 0;
    }
    EXPECT_GT(covered, 64 * 48 * 9 / 10);
  }
}

}  // namespace
}  // namespace glint
