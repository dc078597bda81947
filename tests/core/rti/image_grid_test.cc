#include "core/rti/image_grid.h"

#include <gtest/gtest.h>

#include "core/util/error.h"

namespace glint {
namespace {

TEST(ImageGrid, OneVertexPerCellInsideTheMask) {
  cv::Mat mask(3, 4, CV_8U, cv::Scalar(0));
  mask.at<uint8_t>(0, 1) = 255;
  mask.at<uint8_t>(2, 3) = 255;
  const ImageGrid g = MakeImageGrid(mask);
  ASSERT_EQ(g.NumVertices(), 2);
  EXPECT_EQ(g.Col(0), 1);
  EXPECT_EQ(g.Row(0), 0);
  EXPECT_EQ(g.Col(1), 3);
  EXPECT_EQ(g.Row(1), 2);
  EXPECT_EQ(g.vertex_of_cell[2 * 4 + 3], 1);
  EXPECT_EQ(g.vertex_of_cell[0], -1);
  EXPECT_THROW(MakeImageGrid(cv::Mat(3, 4, CV_8U, cv::Scalar(0))), InputError);
}

TEST(ImageGrid, CameraSeesCellsAtTheirPixelsAndWorldIsTheRtiFrame) {
  const ImageGrid g = MakeImageGrid(cv::Mat(5, 6, CV_8U, cv::Scalar(255)));
  const Camera cam = ImageGridCamera(g);
  EXPECT_NO_THROW(cam.Check());
  std::vector<Eigen::Vector3d> n(g.NumVertices(), Eigen::Vector3d::UnitZ());
  const Mesh m = MakeGridMesh(g, n, std::vector<float>(g.NumVertices(), 2.5f));
  for (int v = 0; v < g.NumVertices(); ++v) {
    const auto px = cam.ImgFromCam(cam.CamFromWorld(m.positions[v].cast<double>()));
    ASSERT_TRUE(px.has_value());
    EXPECT_NEAR(px->x(), g.Col(v), 1e-9);
    EXPECT_NEAR(px->y(), g.Row(v), 1e-9);
  }
  const Eigen::Vector3d l(0.3, -0.4, 0.866);
  EXPECT_NEAR((cam.LightDirWorldFromRti(l) - l.normalized()).norm(), 0, 1e-12);
  EXPECT_NEAR((cam.ViewDirWorld(Eigen::Vector3d::Zero()) - Eigen::Vector3d::UnitZ()).norm(), 0, 1e-12);
  // 2 triangles per 2 x 2 block, counter-clockwise seen from +z.
  EXPECT_EQ(m.NumFaces(), 2 * 5 * 4);
  for (const auto& f : m.faces) {
    const Eigen::Vector3f e1 = m.positions[f[1]] - m.positions[f[0]], e2 = m.positions[f[2]] - m.positions[f[0]];
    EXPECT_GT(e1.cross(e2).z(), 0);
  }
}

TEST(ImageGrid, VerticesWithoutANormalAreInvalid) {
  const ImageGrid g = MakeImageGrid(cv::Mat(2, 2, CV_8U, cv::Scalar(255)));
  std::vector<Eigen::Vector3d> n(4, Eigen::Vector3d::UnitZ());
  n[2].setZero();
  n[3] = Eigen::Vector3d(NAN, 0, 1);
  const Mesh m = MakeGridMesh(g, n, {});
  EXPECT_EQ(m.valid, (std::vector<uint8_t>{1, 1, 0, 0}));
}

TEST(ImageGrid, MaskFromPhotosNeedsEnoughLitPhotos) {
  RtiStack s;
  s.cols = 2;
  s.rows = 1;
  s.cell_mask = cv::Mat(1, 2, CV_8U, cv::Scalar(255));
  for (int k = 0; k < 4; ++k) {
    s.lights.emplace_back();
    s.rgb.push_back({Eigen::Vector3f::Constant(0.5f), Eigen::Vector3f::Constant(k < 2 ? 0.5f : 0.001f)});
    s.flags.push_back({0, 0});
  }
  s.flags[3][0] = kPixelSaturated;  // saturated does not count as lit
  MaskFromPhotosOptions o;
  o.min_lit_photos = 3;
  const cv::Mat m = CellMaskFromPhotos(s, o);
  EXPECT_EQ(m.at<uint8_t>(0, 0), 255);  // lit in 3 unsaturated photos
  EXPECT_EQ(m.at<uint8_t>(0, 1), 0);    // lit in 2
}

}  // namespace
}  // namespace glint
