// Chrome sphere detection: synthetic discs with a known sub-pixel circle, the user's
// region, circle fitting, validation, and failures.
#include "core/calib/chrome_sphere.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>

#include "core/util/error.h"

namespace glint {
namespace {

// An anti-aliased disc (16x16 supersampling) on a background, with noise, 8-bit.
cv::Mat Disc(int w, int h, const ImageCircle& c, double inside, double outside, double noise, uint64_t seed = 1) {
  cv::Mat img(h, w, CV_8U);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0, noise);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      int hits = 0;
      for (int sy = 0; sy < 16; ++sy)
        for (int sx = 0; sx < 16; ++sx) {
          const double px = x - 0.5 + (sx + 0.5) / 16, py = y - 0.5 + (sy + 0.5) / 16;
          hits += std::hypot(px - c.center_px.x(), py - c.center_px.y()) <= c.radius_px;
        }
      const double f = hits / 256.0;
      img.at<uint8_t>(y, x) = cv::saturate_cast<uint8_t>(f * inside + (1 - f) * outside + (noise > 0 ? n(rng) : 0));
    }
  return img;
}

TEST(ChromeSphere, FindsADiscToSubPixel) {
  const ImageCircle truth{Eigen::Vector2d(143.3, 97.7), 41.6};
  const cv::Mat img = Disc(320, 240, truth, 40, 150, 3);
  const SphereSearch s = FindChromeSpheres(img);
  ASSERT_EQ(s.spheres.size(), 1u) << s.failure;
  const DetectedSphere& d = s.spheres[0];
  EXPECT_LT((d.circle.center_px - truth.center_px).norm(), 0.1);
  EXPECT_NEAR(d.circle.radius_px, truth.radius_px, 0.1);
  EXPECT_GT(d.contrast, 0.3);
  EXPECT_LT(d.edge_rms_px, 0.3);
  EXPECT_GT(d.edge_coverage, 0.9);
  EXPECT_FALSE(d.manual);
}

TEST(ChromeSphere, RegionRestrictsTheSearchAndSeveralAreFound) {
  cv::Mat img = Disc(360, 200, {Eigen::Vector2d(80.4, 100.2), 35.0}, 30, 160, 2);
  const cv::Mat right = Disc(360, 200, {Eigen::Vector2d(270.6, 90.9), 30.0}, 30, 160, 2, 2);
  img(cv::Rect(180, 0, 180, 200)).setTo(0);
  img(cv::Rect(180, 0, 180, 200)) += right(cv::Rect(180, 0, 180, 200));
  ChromeSphereOptions o;
  o.max_spheres = 2;
  const SphereSearch both = FindChromeSpheres(img, o);
  ASSERT_EQ(both.spheres.size(), 2u) << both.failure;
  o.max_spheres = 1;
  o.region = cv::Rect(190, 20, 160, 160);
  const SphereSearch one = FindChromeSpheres(img, o);
  ASSERT_EQ(one.spheres.size(), 1u) << one.failure;
  EXPECT_LT((one.spheres[0].circle.center_px - Eigen::Vector2d(270.6, 90.9)).norm(), 0.2);
  EXPECT_NEAR(one.spheres[0].circle.radius_px, 30.0, 0.2);
}

TEST(ChromeSphere, RefinementRecoversFromARoughGuess) {
  const ImageCircle truth{Eigen::Vector2d(100.25, 80.75), 50.0};
  const cv::Mat img = Disc(200, 160, truth, 200, 20, 2);
  const auto d = RefineSphereCircle(img, {Eigen::Vector2d(103, 78), 53});
  ASSERT_TRUE(d);
  EXPECT_LT((d->circle.center_px - truth.center_px).norm(), 0.1);
  EXPECT_NEAR(d->circle.radius_px, truth.radius_px, 0.1);
}

TEST(ChromeSphere, NothingRoundGivesAReasonNotAnError) {
  cv::Mat img(200, 300, CV_8U, cv::Scalar(90));
  cv::rectangle(img, cv::Rect(50, 40, 120, 80), cv::Scalar(200), cv::FILLED);  // a box, no circle
  const SphereSearch s = FindChromeSpheres(img);
  EXPECT_TRUE(s.spheres.empty());
  EXPECT_NE(s.failure.find("no chrome sphere found"), std::string::npos) << s.failure;
}

TEST(ChromeSphere, ValidationRejectsLowContrastAndNonRoundOutlines) {
  DetectedSphere s;
  s.circle = {Eigen::Vector2d(50, 50), 40};
  s.contrast = 0.01;
  s.edge_rms_px = 0.2;
  s.edge_coverage = 1;
  std::string why;
  EXPECT_FALSE(ValidateSphere(s, {}, &why));
  EXPECT_NE(why.find("contrast"), std::string::npos);
  s.contrast = 0.5;
  s.edge_rms_px = 3;
  EXPECT_FALSE(ValidateSphere(s, {}, &why));
  EXPECT_NE(why.find("not round"), std::string::npos);
  s.edge_rms_px = 0.2;
  s.edge_coverage = 0.3;
  EXPECT_FALSE(ValidateSphere(s, {}, &why));
  s.edge_coverage = 0.9;
  EXPECT_TRUE(ValidateSphere(s, {}, &why)) << why;
}

TEST(ChromeSphere, FitCircleIsExactOnCirclePointsAndRejectsDegenerateInput) {
  std::vector<Eigen::Vector2d> pts;
  for (int k = 0; k < 7; ++k) pts.push_back(Eigen::Vector2d(3, -2) + 5.5 * Eigen::Vector2d(std::cos(k), std::sin(k)));
  const auto c = FitCircle(pts);
  ASSERT_TRUE(c);
  EXPECT_NEAR(c->center_px.x(), 3, 1e-9);
  EXPECT_NEAR(c->center_px.y(), -2, 1e-9);
  EXPECT_NEAR(c->radius_px, 5.5, 1e-9);
  EXPECT_FALSE(FitCircle({Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 1)}));
}

TEST(ChromeSphere, BadInputThrows) {
  EXPECT_THROW(FindChromeSpheres(cv::Mat()), InputError);
  ChromeSphereOptions o;
  o.region = cv::Rect(250, 0, 100, 100);
  EXPECT_THROW(FindChromeSpheres(cv::Mat(100, 300, CV_8U, cv::Scalar(0)), o), InputError);
  o = {};
  o.min_radius_fraction = 0.6;
  EXPECT_THROW(o.Check(), InputError);
  EXPECT_THROW(SphereDetectionImage({}), InputError);
}

TEST(ChromeSphere, DetectionImageAveragesPhotos) {
  std::vector<cv::Mat> photos = {cv::Mat(10, 10, CV_32FC3, cv::Scalar(0.04, 0.04, 0.04)),
                                 cv::Mat(10, 10, CV_32FC3, cv::Scalar(0.0, 0.0, 0.0))};
  photos[0].at<cv::Vec3f>(5, 5) = cv::Vec3f(1, 1, 1);
  const cv::Mat d = SphereDetectionImage(photos);
  ASSERT_EQ(d.type(), CV_8U);
  // sqrt of the mean, scaled so the 97th percentile (here every pixel but the bright
  // one) maps to 255: the bright pixel clips.
  EXPECT_EQ(d.at<uint8_t>(0, 0), 255);
  EXPECT_EQ(d.at<uint8_t>(5, 5), 255);
  photos[1].at<cv::Vec3f>(0, 0) = cv::Vec3f(0.0, 0.0, 0.0);
  photos[0].at<cv::Vec3f>(0, 0) = cv::Vec3f(0.0, 0.0, 0.0);
  EXPECT_EQ(SphereDetectionImage(photos).at<uint8_t>(0, 0), 0);
}

}  // namespace
}  // namespace glint
