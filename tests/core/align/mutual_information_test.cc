#include "core/align/mutual_information.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace glint {
namespace {

TEST(JointHistogram, IndependentIsZeroAndDeterminedIsTheEntropy) {
  JointHistogram indep(4, 4), same(4, 4);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) {
      indep.Add(r, c, 1.0);
      if (r == c) same.Add(r, c, 1.0);
    }
  EXPECT_NEAR(indep.MutualInformation(), 0.0, 1e-12);
  EXPECT_NEAR(same.MutualInformation(), std::log(4.0), 1e-12);
  // A relabelling (any function) keeps the information: MI bridges modalities.
  JointHistogram perm(4, 4);
  for (int r = 0; r < 4; ++r) perm.Add(r, (r * 3 + 1) % 4, 2.5);
  EXPECT_NEAR(perm.MutualInformation(), std::log(4.0), 1e-12);
  EXPECT_DOUBLE_EQ(JointHistogram(3, 3).MutualInformation(), 0.0);
}

TEST(SoftBin, WeightsInterpolateBetweenBinCentres) {
  int lo, hi;
  double w;
  SoftBin(0.5, 4, &lo, &hi, &w);  // between the centres 0.375 and 0.625
  EXPECT_EQ(lo, 1);
  EXPECT_EQ(hi, 2);
  EXPECT_NEAR(w, 0.5, 1e-12);
  SoftBin(0.375, 4, &lo, &hi, &w);
  EXPECT_EQ(lo, 1);
  EXPECT_NEAR(w, 0.0, 1e-12);
  SoftBin(-3, 4, &lo, &hi, &w);
  EXPECT_EQ(lo, 0);
  EXPECT_EQ(w, 0);
  SoftBin(1.0, 4, &lo, &hi, &w);
  EXPECT_EQ(lo, 3);
  EXPECT_EQ(hi, 3);
}

// A render whose normal varies across x and a photo that is a function of it
// (shading under a light), shifted by `shift` pixels.
double MiWithShift(int shift, MiFeature feature) {
  const int w = 64, h = 48;
  AlignRender r;
  r.width = w;
  r.height = h;
  r.supersample = 1;
  r.normal_cam.assign(w * h, Eigen::Vector3f::Zero());
  r.occlusion.assign(w * h, 0.0f);
  r.covered.assign(w * h, 0);
  cv::Mat grey(h, w, CV_32F, cv::Scalar(0.02));
  for (int y = 8; y < 40; ++y)
    for (int x = 8; x < 56; ++x) {
      const float a = static_cast<float>((x - 32) / 26.0);
      const Eigen::Vector3f n(a, 0.3f * std::sin(y * 0.3f), -std::sqrt(std::max(0.0f, 1 - a * a)));
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      r.normal_cam[i] = n.normalized();
      r.occlusion[i] = 0.5f + 0.5f * std::cos(x * 0.2f);
      r.covered[i] = 1;
      const int xs = std::clamp(x + shift, 0, w - 1);
      const float shade = std::max(0.0f, -n.normalized().dot(Eigen::Vector3f(0.5f, -0.2f, -0.8f).normalized()));
      grey.at<float>(y, xs) = 0.1f + 0.8f * shade;
    }
  MiOptions o;
  o.feature = feature;
  return AlignmentMutualInformation(r, grey, cv::Mat(), o);
}

TEST(AlignmentMutualInformation, PeaksAtAlignment) {
  for (MiFeature f : {MiFeature::kNormals, MiFeature::kNormalsAndOcclusion}) {
    const double at = MiWithShift(0, f);
    EXPECT_GT(at, 0.5);
    EXPECT_GT(at, MiWithShift(2, f));
    EXPECT_GT(MiWithShift(2, f), MiWithShift(6, f));
  }
}

TEST(AlignmentMutualInformation, UnusablePixelsAreLeftOut) {
  AlignRender r;
  r.width = r.height = 8;
  r.normal_cam.assign(64, Eigen::Vector3f(0, 0, -1));
  r.occlusion.assign(64, 1.0f);
  r.covered.assign(64, 0);
  cv::Mat grey(8, 8, CV_32F, cv::Scalar(0.0));
  for (int i = 0; i < 32; ++i) r.covered[i] = 1;
  grey.rowRange(0, 4).setTo(1.0);
  cv::Mat bad = cv::Mat::zeros(8, 8, CV_8U);
  MiOptions o;
  EXPECT_NEAR(AlignmentMutualInformation(r, grey, bad, o), std::log(2.0), 1e-9);
  bad.rowRange(0, 4).setTo(1);  // only background left: no information
  EXPECT_NEAR(AlignmentMutualInformation(r, grey, bad, o), 0.0, 1e-12);
}

TEST(PhotoGreyForMi, NormalisesToTheTopPercentile) {
  cv::Mat rgb(10, 10, CV_32FC3, cv::Scalar(0.2, 0.2, 0.2));
  rgb.at<cv::Vec3f>(0, 0) = cv::Vec3f(NAN, 0, 0);
  const cv::Mat g = PhotoGreyForMi(rgb);
  EXPECT_NEAR(g.at<float>(5, 5), 1.0f, 1e-6);
  EXPECT_EQ(g.at<float>(0, 0), 0.0f);
}

TEST(MiOptions, CheckRejectsBadBins) {
  MiOptions o;
  o.photo_bins = 1;
  EXPECT_ANY_THROW(o.Check());
}

}  // namespace
}  // namespace glint
