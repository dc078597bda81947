// Highlight detection on synthetic spheres: sub-pixel centres (weighted and saturated
// cores), and each expected failure: none, several, in shadow, clipped by the rim.
#include "core/calib/highlight.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/util/error.h"

namespace glint {
namespace {

const ImageCircle kSphere{Eigen::Vector2d(100, 90), 60};

// A dim sphere with faint room reflections, plus Gaussian spots (linear, may exceed 1).
struct Spot {
  Eigen::Vector2d c;
  double peak, sigma;
};
cv::Mat Sphere(const std::vector<Spot>& spots, double background = 0.3, double sphere_level = 0.03,
               uint64_t seed = 1) {
  cv::Mat g(180, 200, CV_32F);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0, 0.003);
  for (int y = 0; y < g.rows; ++y)
    for (int x = 0; x < g.cols; ++x) {
      const double d = std::hypot(x - kSphere.center_px.x(), y - kSphere.center_px.y());
      double v = d <= kSphere.radius_px ? sphere_level + 0.01 * std::sin(0.2 * x) : background;
      if (d <= kSphere.radius_px)
        for (const Spot& s : spots) v += s.peak * std::exp(-0.5 * ((Eigen::Vector2d(x, y) - s.c).squaredNorm()) / (s.sigma * s.sigma));
      g.at<float>(y, x) = static_cast<float>(v + n(rng));
    }
  return g;
}

cv::Mat Saturate(cv::Mat* g) {
  cv::Mat sat = *g >= 1.0f;
  sat /= 255;
  cv::min(*g, 1.0f, *g);
  return sat;
}

TEST(Highlight, WeightedCentroidIsSubPixel) {
  const Eigen::Vector2d c(112.3, 71.6);
  const cv::Mat g = Sphere({{c, 0.6, 2.0}});
  const Highlight h = FindHighlight(g, cv::Mat(), kSphere);
  ASSERT_EQ(h.status, HighlightStatus::kOk) << h.message;
  EXPECT_LT((h.center_px - c).norm(), 0.1);
  EXPECT_FALSE(h.saturated_core);
  EXPECT_EQ(h.candidates, 1);
}

TEST(Highlight, SaturatedCoreGivesItsCentre) {
  const Eigen::Vector2d c(88.7, 101.2);
  cv::Mat g = Sphere({{c, 8.0, 2.5}});
  const cv::Mat sat = Saturate(&g);
  const Highlight h = FindHighlight(g, sat, kSphere);
  ASSERT_EQ(h.status, HighlightStatus::kOk) << h.message;
  EXPECT_TRUE(h.saturated_core);
  EXPECT_LT((h.center_px - c).norm(), 0.3);
}

TEST(Highlight, DimRoomReflectionsAreRejected) {
  const Eigen::Vector2d c(100, 80);
  // A broad, dim window reflection beside the lamp.
  const cv::Mat g = Sphere({{c, 0.8, 1.5}, {Eigen::Vector2d(70, 110), 0.12, 6.0}});
  const Highlight h = FindHighlight(g, cv::Mat(), kSphere);
  ASSERT_EQ(h.status, HighlightStatus::kOk) << h.message;
  EXPECT_LT((h.center_px - c).norm(), 0.1);
}

TEST(Highlight, TwoLampsAreFlaggedAndTheStrongerReported) {
  const cv::Mat g = Sphere({{Eigen::Vector2d(90, 80), 0.9, 1.5}, {Eigen::Vector2d(120, 100), 0.7, 1.5}});
  const Highlight h = FindHighlight(g, cv::Mat(), kSphere);
  EXPECT_EQ(h.status, HighlightStatus::kSeveralHighlights);
  EXPECT_EQ(h.candidates, 2);
  EXPECT_LT((h.center_px - Eigen::Vector2d(90, 80)).norm(), 0.2);
  EXPECT_NE(h.message.find("candidate highlights"), std::string::npos);
}

TEST(Highlight, NoHighlightAndShadowAreTold) {
  const Highlight none = FindHighlight(Sphere({}, 0.03), cv::Mat(), kSphere);
  EXPECT_EQ(none.status, HighlightStatus::kNoHighlight);
  EXPECT_FALSE(std::isfinite(none.center_px.x()));
  EXPECT_NE(none.message.find("no highlight"), std::string::npos);
  // A lit room around a dark sphere: the sphere is in shadow.
  const Highlight shadow = FindHighlight(Sphere({}, 0.6, 0.01), cv::Mat(), kSphere);
  EXPECT_EQ(shadow.status, HighlightStatus::kSphereInShadow) << shadow.message;
  EXPECT_NE(shadow.message.find("shadow"), std::string::npos);
}

TEST(Highlight, SpotAtTheRimIsClipped) {
  const Eigen::Vector2d c = kSphere.center_px + Eigen::Vector2d(kSphere.radius_px - 2, 0);
  const Highlight h = FindHighlight(Sphere({{c, 0.9, 2.0}}), cv::Mat(), kSphere);
  EXPECT_EQ(h.status, HighlightStatus::kClippedByRim) << h.message;
  EXPECT_NE(h.message.find("rim"), std::string::npos);
}

TEST(Highlight, BadInputThrows) {
  EXPECT_THROW(FindHighlight(cv::Mat(), cv::Mat(), kSphere), InputError);
  EXPECT_THROW(FindHighlight(cv::Mat(10, 10, CV_8U), cv::Mat(), kSphere), InputError);
  EXPECT_THROW(FindHighlight(Sphere({}), cv::Mat(5, 5, CV_8U), kSphere), InputError);
  EXPECT_THROW(FindHighlight(Sphere({}), cv::Mat(), {Eigen::Vector2d(900, 900), 10}), InputError);
  HighlightOptions o;
  o.threshold_fraction = 1.5;
  EXPECT_THROW(o.Check(), InputError);
}

}  // namespace
}  // namespace glint
