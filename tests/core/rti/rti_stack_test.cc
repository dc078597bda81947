#include "core/rti/rti_stack.h"

#include <gtest/gtest.h>

#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "core/lights/lp_file.h"
#include "core/util/error.h"
#include "tests/core/test_helpers.h"

namespace glint {
namespace {

Photo Flat(int w, int h, float value) {
  Photo p;
  p.rgb = cv::Mat(h, w, CV_32FC3, cv::Scalar::all(value));
  p.unusable = cv::Mat::zeros(h, w, CV_8U);
  return p;
}

std::vector<LightSpec> Lights(int n) {
  std::vector<LightSpec> l(n);
  for (int i = 0; i < n; ++i) {
    l[i].dir_rti = Eigen::Vector3d(0.1 * i, 0, 1).normalized();
    l[i].photo_path = "p" + std::to_string(i);
  }
  return l;
}

TEST(RtiStack, BlocksAverageTheMaskedPixelsAndCarryTheirFlags) {
  Photo p = Flat(5, 4, 0.2f);
  p.rgb.at<cv::Vec3f>(0, 1) = cv::Vec3f(0.6f, 0.6f, 0.6f);
  p.unusable.at<uint8_t>(3, 4) = kPixelSaturated;
  cv::Mat mask(4, 5, CV_8U, cv::Scalar(255));
  mask.at<uint8_t>(1, 1) = 0;
  RtiStackOptions o;
  o.block = 2;
  const RtiStack s = StackFromPhotos({p}, Lights(1), mask, o);
  ASSERT_EQ(s.cols, 3);
  ASSERT_EQ(s.rows, 2);
  // Cell (0, 0): pixels 0.2, 0.6, 0.2 (the fourth is outside the mask).
  EXPECT_NEAR(s.rgb[0][0].x(), (0.2 + 0.6 + 0.2) / 3, 1e-6);
  EXPECT_EQ(s.flags[0][0], 0);
  // Cell (2, 1) holds the saturated pixel (column 4 is a half-width cell).
  EXPECT_EQ(s.flags[0][1 * 3 + 2], kPixelSaturated);
  EXPECT_EQ(s.cell_mask.at<uint8_t>(0, 0), 255);  // 3 of 4 inside
}

TEST(RtiStack, WithoutPhotoDropsExactlyThatPhoto) {
  const RtiStack s = StackFromPhotos({Flat(4, 4, 0.1f), Flat(4, 4, 0.2f), Flat(4, 4, 0.3f)}, Lights(3), std::nullopt, {});
  const RtiStack r = s.WithoutPhoto(1);
  ASSERT_EQ(r.NumPhotos(), 2);
  EXPECT_NEAR(r.rgb[1][0].x(), 0.3, 1e-6);
  EXPECT_EQ(r.lights[1].photo_path, "p2");
}

TEST(RtiStack, BadInputsNameWhatIsWrong) {
  EXPECT_THROW(StackFromPhotos({Flat(4, 4, 0.1f), Flat(5, 4, 0.1f)}, Lights(2), std::nullopt, {}), InputError);
  EXPECT_THROW(StackFromPhotos({Flat(4, 4, 0.1f)}, Lights(2), std::nullopt, {}), InputError);
  std::vector<LightSpec> nan = Lights(1);
  nan[0].dir_rti = Eigen::Vector3d(NAN, 0, 1);
  EXPECT_THROW(StackFromPhotos({Flat(4, 4, 0.1f)}, nan, std::nullopt, {}), InputError);
  EXPECT_THROW(StackFromPhotos({Flat(4, 4, 0.1f)}, Lights(1), cv::Mat(3, 3, CV_8U, cv::Scalar(1)), {}), InputError);
  RtiStackOptions o;
  o.block = 0;
  EXPECT_THROW(o.Check(), InputError);
}

TEST(RtiStack, LightListWithPatternNamesThePhotos) {
  const testing::TempDir tmp;
  const std::string dir = tmp.path().string();
  {
    std::ofstream f(dir + "/lights.txt");
    f << "2\n0 0 1\n0.5 0 0.8\n";
  }
  const std::vector<LightSpec> l = ReadLightListWithPattern(dir + "/lights.txt", "obj.{K}.png");
  ASSERT_EQ(l.size(), 2u);
  EXPECT_EQ(l[1].photo_path, dir + "/obj.1.png");
  EXPECT_NEAR(l[1].dir_rti.norm(), 1.0, 1e-12);
  EXPECT_THROW(ReadLightListWithPattern(dir + "/lights.txt", "obj.png"), InputError);
  {
    std::ofstream f(dir + "/bad.txt");
    f << "2\n0 0 1\n0.5 zero 0.8\n";
  }
  EXPECT_THROW(ReadLightListWithPattern(dir + "/bad.txt", "{K}.png"), InputError);
  {
    std::ofstream f(dir + "/short.txt");
    f << "3\n0 0 1\n";
  }
  EXPECT_THROW(ReadLightListWithPattern(dir + "/short.txt", "{K}.png"), InputError);
}

TEST(RtiStack, MaskImageSizeIsChecked) {
  const testing::TempDir tmp;
  const std::string dir = tmp.path().string();
  cv::imwrite(dir + "/m.png", cv::Mat(3, 4, CV_8U, cv::Scalar(255)));
  EXPECT_EQ(cv::countNonZero(ReadMaskImage(dir + "/m.png", 4, 3)), 12);
  EXPECT_THROW(ReadMaskImage(dir + "/m.png", 5, 3), InputError);
  EXPECT_THROW(ReadMaskImage(dir + "/none.png", 4, 3), InputError);
}

TEST(RtiStack, LoadsTheLoewenkopfCapture) {
  GLINT_SHARED_FILE_OR_SKIP(lp, "rti/loewenkopf/dirs.lp");
  const RtiStack s = LoadRtiStack(ReadLpFile(lp), std::nullopt, {});
  EXPECT_EQ(s.NumPhotos(), 240);
  EXPECT_EQ(s.image_width, 64);
  EXPECT_EQ(s.image_height, 43);
  EXPECT_EQ(s.encoding, PhotoEncoding::kSrgb);
}

}  // namespace
}  // namespace glint
