#include "core/rti/normal_maps.h"

#include <gtest/gtest.h>

#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "core/util/error.h"
#include "tests/core/test_helpers.h"

namespace glint {
namespace {

ImageGrid Full(int w, int h) { return MakeImageGrid(cv::Mat(h, w, CV_8U, cv::Scalar(255))); }

TEST(NormalMaps, WriteThenReadRoundTrips) {
  const testing::TempDir tmp;
  const ImageGrid g = Full(4, 3);
  std::vector<Eigen::Vector3d> n(g.NumVertices());
  for (int v = 0; v < g.NumVertices(); ++v) n[v] = Eigen::Vector3d(0.1 * g.Col(v), -0.2 * g.Row(v), 1).normalized();
  n[5].setZero();
  WriteNormalMap(tmp.File("n.png"), g, n);
  const cv::Mat img = ReadNormalMapImage(tmp.File("n.png"), 4, 3);
  const std::vector<Eigen::Vector3d> back = NormalsFromImage(img, g, 1);
  for (int v = 0; v < g.NumVertices(); ++v) {
    if (v == 5) {
      EXPECT_EQ(back[v].norm(), 0.0);
      continue;
    }
    EXPECT_LT((back[v] - n[v]).norm(), 1e-4) << v;
  }
  EXPECT_THROW(ReadNormalMapImage(tmp.File("n.png"), 5, 3), InputError);
  cv::imwrite(tmp.File("grey.png"), cv::Mat(3, 4, CV_8U, cv::Scalar(3)));
  EXPECT_THROW(ReadNormalMapImage(tmp.File("grey.png"), 4, 3), InputError);
}

TEST(NormalMaps, EightBitMapsUseTheRgbConvention) {
  const testing::TempDir tmp;
  cv::Mat img(1, 1, CV_8UC3, cv::Scalar(255, 128, 128));  // BGR: x = 0, y = 0, z = 1
  cv::imwrite(tmp.File("z.png"), img);
  const cv::Vec3f n = ReadNormalMapImage(tmp.File("z.png"), 1, 1).at<cv::Vec3f>(0, 0);
  EXPECT_NEAR(n[2], 1.0, 1e-3);
  EXPECT_NEAR(n[0], 0.0, 5e-3);
}

TEST(NormalMaps, DepthOfATiltedPlaneGivesItsNormal) {
  // height = 0.5 x + 0.25 (up) per photo pixel, stored row-major with rows going down.
  const int w = 8, h = 6;
  cv::Mat depth(h, w, CV_64F);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) depth.at<double>(y, x) = 0.5 * x + 0.25 * (h - 1 - y);
  for (int block : {1, 2}) {
    const ImageGrid g = Full((w + block - 1) / block, (h + block - 1) / block);
    std::vector<Eigen::Vector3d> n;
    std::vector<float> heights;
    NormalsFromDepth(depth, g, block, {}, &n, &heights);
    const Eigen::Vector3d want = Eigen::Vector3d(-0.5, -0.25, 1).normalized();
    for (int v = 0; v < g.NumVertices(); ++v) EXPECT_LT((n[v] - want).norm(), 1e-9) << "block " << block;
  }
  DepthNormalsOptions bad;
  bad.height_per_unit = 0;
  EXPECT_THROW(bad.Check(), InputError);
}

TEST(NormalMaps, UwDatLayoutIsReadBottomUp) {
  const testing::TempDir tmp;
  {
    std::ofstream f(tmp.File("x.dat"), std::ios::binary);
    const int32_t wh[2] = {1, 2};
    f.write(reinterpret_cast<const char*>(wh), 8);
    const float rows[6] = {0, 0, 1, 1, 0, 0};  // file row 0 (bottom): +z; file row 1 (top): +x
    f.write(reinterpret_cast<const char*>(rows), sizeof(rows));
  }
  const cv::Mat m = ReadUwNormalsDat(tmp.File("x.dat"));
  EXPECT_NEAR(m.at<cv::Vec3f>(0, 0)[0], 1.0, 1e-6);
  EXPECT_NEAR(m.at<cv::Vec3f>(1, 0)[2], 1.0, 1e-6);
  {
    std::ofstream f(tmp.File("short.dat"), std::ios::binary);
    const int32_t wh[2] = {4, 4};
    f.write(reinterpret_cast<const char*>(wh), 8);
  }
  EXPECT_THROW(ReadUwNormalsDat(tmp.File("short.dat")), InputError);
}

TEST(NormalMaps, AngularErrorStatistics) {
  std::vector<Eigen::Vector3d> a = {Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitZ(), Eigen::Vector3d::Zero()};
  std::vector<Eigen::Vector3d> b = {Eigen::Vector3d::UnitZ(), Eigen::Vector3d(1, 0, 1).normalized(),
                                    Eigen::Vector3d::UnitZ()};
  const AngularErrorStats s = AngularError(a, b);
  EXPECT_EQ(s.count, 2);
  EXPECT_NEAR(s.mean_deg, 22.5, 1e-9);
  EXPECT_NEAR(s.within_10deg, 0.5, 1e-12);
}

}  // namespace
}  // namespace glint
