#include "core/rti/maps_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgcodecs.hpp>

#include "tests/core/rti/rti_test_scene.h"
#include "tests/core/test_helpers.h"

namespace glint {
namespace {

TEST(MapsIo, MapsDecodeToTheFittedParameters) {
  testing::RtiSceneSpec spec;
  spec.size = 32;
  spec.material = PhongParams::FromAlbedo(Eigen::Vector3d(0.5, 0.4, 0.3), 0.3, 30.0);
  const testing::RtiScene scene = testing::MakeRtiScene(spec);
  const RtiStack stack = StackFromPhotos(scene.photos, scene.lights, scene.mask, {});
  const ImageGrid grid = MakeImageGrid(stack.cell_mask);
  const ImageFit fit = FitImageSpace(stack, grid, {}, {});
  const testing::TempDir tmp;
  const RtiMapsInfo info = WriteImageFitMaps(tmp.path().string(), stack, grid, fit);
  EXPECT_EQ(info.cols, 32);
  EXPECT_GT(info.fitted_vertices, 0);
  const cv::Mat albedo = cv::imread(tmp.File("albedo.png"), cv::IMREAD_UNCHANGED);
  const cv::Mat ks = cv::imread(tmp.File("ks.png"), cv::IMREAD_UNCHANGED);
  const cv::Mat shin = cv::imread(tmp.File("shininess.png"), cv::IMREAD_UNCHANGED);
  const cv::Mat det = cv::imread(tmp.File("determined.png"), cv::IMREAD_UNCHANGED);
  const cv::Mat normal = cv::imread(tmp.File("normal.png"), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(albedo.type(), CV_16UC3);
  ASSERT_EQ(ks.type(), CV_16U);
  ASSERT_EQ(shin.type(), CV_16U);
  ASSERT_EQ(det.type(), CV_8U);
  ASSERT_EQ(normal.type(), CV_16UC3);
  for (int v = 0; v < grid.NumVertices(); v += 13) {
    const int r = grid.Row(v), c = grid.Col(v);
    const VertexModel& m = fit.model[v];
    EXPECT_NEAR(albedo.at<cv::Vec3w>(r, c)[2] / 65535.0, m.params.Albedo().x(), 1e-4);
    EXPECT_NEAR(ks.at<uint16_t>(r, c) / 65535.0 * info.ks_scale, m.params.ks, 1e-4);
    EXPECT_NEAR(std::exp(shin.at<uint16_t>(r, c) / 65535.0 * info.log_shininess_scale), m.params.shininess,
                1e-3 * m.params.shininess);
    EXPECT_EQ(det.at<uint8_t>(r, c), m.determined);
    if (fit.normals[v].norm() > 0.5)
      EXPECT_NEAR(normal.at<cv::Vec3w>(r, c)[0] / 65535.0 * 2 - 1, fit.normals[v].z(), 1e-4);
  }
}

}  // namespace
}  // namespace glint
