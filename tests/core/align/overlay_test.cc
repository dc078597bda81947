#include "core/align/overlay.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/sim/builtin_meshes.h"

namespace glint {
namespace {

TEST(MeshViewImage, ShadesTheMeshOverTheBackground) {
  const Mesh sphere = MakeIcosphere(4, 1.0);
  const Camera cam = LookAtCamera({0, 0, 5}, {0, 0, 0}, {0, 1, 0}, 120, 100, 40);
  const cv::Mat v = MeshViewImage(sphere, cam);
  ASSERT_EQ(v.type(), CV_8UC3);
  ASSERT_EQ(v.cols, 120);
  const cv::Vec3b centre = v.at<cv::Vec3b>(50, 60), rim = v.at<cv::Vec3b>(50, 60 + 18), corner = v.at<cv::Vec3b>(0, 0);
  EXPECT_EQ(corner, cv::Vec3b(60, 30, 20));  // background
  EXPECT_EQ(centre[0], centre[2]);            // grey
  EXPECT_GT(centre[0], 220);                  // facing the camera: bright
  EXPECT_LT(rim[0], centre[0]);               // towards the silhouette: darker
}

TEST(MeshEdgeMask, SphereSilhouetteIsARing) {
  const Mesh sphere = MakeIcosphere(4, 1.0);
  const Camera cam = LookAtCamera({0, 0, 5}, {0, 0, 0}, {0, 1, 0}, 120, 100, 40);
  const cv::Mat e = MeshEdgeMask(sphere, cam);
  const double rad = cam.fx * std::tan(std::asin(0.2));
  int on_ring = 0, total = 0;
  for (int y = 0; y < e.rows; ++y)
    for (int x = 0; x < e.cols; ++x) {
      if (!e.at<uint8_t>(y, x)) continue;
      ++total;
      const double d = std::hypot(x - cam.cx, y - cam.cy);
      on_ring += std::abs(d - rad) < 2.5;
    }
  EXPECT_GT(total, 2 * M_PI * rad * 0.7);
  EXPECT_GE(on_ring, 0.95 * total);  // a smooth sphere has no creases
}

TEST(MeshEdgeMask, CubeCreasesAreEdges) {
  // A box seen from a corner: the creases between its faces are marked.
  Mesh box;
  for (int i = 0; i < 8; ++i) box.positions.emplace_back(i & 1 ? 1 : -1, i & 2 ? 1 : -1, i & 4 ? 1 : -1);
  const int f[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                        {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  for (const auto& t : f) box.faces.emplace_back(t[0], t[1], t[2]);
  MeshReport report;
  CleanMesh(&box, &report);
  const Camera cam = LookAtCamera({4, 3.5, 5}, {0, 0, 0}, {0, 1, 0}, 120, 120, 45);
  const cv::Mat e = MeshEdgeMask(box, cam);
  // The corner nearest the camera projects inside the silhouette and lies on three creases.
  const Eigen::Vector2d corner = *cam.ImgFromCam(cam.CamFromWorld({1, 1, 1}));
  int near_corner = 0;
  for (int dy = -2; dy <= 2; ++dy)
    for (int dx = -2; dx <= 2; ++dx)
      near_corner += e.at<uint8_t>(static_cast<int>(std::lround(corner.y())) + dy, static_cast<int>(std::lround(corner.x())) + dx) > 0;
  EXPECT_GE(near_corner, 3);
}

TEST(AlignmentOverlay, DrawsEdgesAndPairsOverThePhoto) {
  const Mesh sphere = MakeIcosphere(3, 1.0);
  const Camera cam = LookAtCamera({0, 0, 5}, {0, 0, 0}, {0, 1, 0}, 100, 80, 40);
  cv::Mat photo(80, 100, CV_32FC3, cv::Scalar(0.2, 0.2, 0.2));
  std::vector<PairResidual> flags(2);
  flags[1].outlier = true;
  const cv::Mat ov = AlignmentOverlay(sphere, cam, photo, {{0, 0, 1}, {0.5, 0, 0.8}}, {{49.5, 39.5}, {20, 20}}, flags);
  ASSERT_EQ(ov.type(), CV_8UC3);
  ASSERT_EQ(ov.size(), photo.size());
  int green = 0, red = 0;
  for (int y = 0; y < ov.rows; ++y)
    for (int x = 0; x < ov.cols; ++x) {
      const cv::Vec3b p = ov.at<cv::Vec3b>(y, x);
      green += p == cv::Vec3b(0, 255, 0);
      red += p[2] > 200 && p[1] < 80 && p[0] < 80;
    }
  EXPECT_GT(green, 50);
  EXPECT_GT(red, 5);  // the flagged click
  // Background keeps the photo (0.2 linear -> sRGB ~124).
  EXPECT_NEAR(ov.at<cv::Vec3b>(2, 2)[0], 124, 2);
}

}  // namespace
}  // namespace glint
