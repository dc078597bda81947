// Tests of core/sim/effects.h on hand-made images and cameras: the ColorChecker table,
// the chrome sphere's highlight position and occlusion, the chart's patch values, the
// sensor effects (each only when set) and the encodings.
#include "core/sim/effects.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <set>

#include "core/util/color.h"

namespace glint {
namespace {

constexpr int kW = 128, kH = 128;

Camera FrontCamera(int w = kW, int h = kH) {
  return LookAtCamera(Eigen::Vector3d(0, 0, 5), Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 1, 0), w, h, 30.0);
}

// A G-buffer with nothing rasterised (every pixel infinitely far), or at a constant depth.
GBuffer FlatGBuffer(int w, int h, float depth = std::numeric_limits<float>::infinity()) {
  GBuffer g;
  g.width = w;
  g.height = h;
  g.depth.assign(static_cast<std::size_t>(w) * h, depth);
  g.face.assign(static_cast<std::size_t>(w) * h, std::isinf(depth) ? -1 : 0);
  g.bary.assign(static_cast<std::size_t>(w) * h, Eigen::Vector2f::Zero());
  return g;
}

cv::Mat Constant(float r, float g, float b, int w = kW, int h = kH) {
  return cv::Mat(h, w, CV_32FC3, cv::Scalar(r, g, b));
}

// Where the mirror reflection of the camera ray is `l`: the sphere point whose normal
// bisects l and the direction to the camera (fixed-point iteration).
Eigen::Vector2d PredictedHighlight(const Camera& cam, const Eigen::Vector3d& center, double radius,
                                   const Eigen::Vector3d& l) {
  const Eigen::Vector3d eye = cam.CenterWorld();
  Eigen::Vector3d n = (l + (eye - center).normalized()).normalized();
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector3d p = center + radius * n;
    n = (l + (eye - p).normalized()).normalized();
  }
  return *cam.ImgFromCam(cam.CamFromWorld(center + radius * n));
}

Eigen::Vector2i ArgMaxLuminance(const cv::Mat& img) {
  double best = -1;
  Eigen::Vector2i at(-1, -1);
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3f v = img.at<cv::Vec3f>(y, x);
      if (v[0] + v[1] + v[2] > best) {
        best = v[0] + v[1] + v[2];
        at = {x, y};
      }
    }
  return at;
}

TEST(ColorCheckerLinearSrgb, TwentyFourLinearAlbedos) {
  const auto& t = ColorCheckerLinearSrgb();
  ASSERT_EQ(t.size(), 24u);
  for (const auto& p : t) {
    EXPECT_TRUE((p.array() > 0).all() && (p.array() <= 1).all()) << p.transpose();
  }
  // A01 dark skin = sRGB (115, 82, 68), linearised.
  EXPECT_NEAR(t[0].x(), SrgbToLinear(115 / 255.0), 1e-12);
  EXPECT_NEAR(t[0].y(), SrgbToLinear(82 / 255.0), 1e-12);
  EXPECT_NEAR(t[0].z(), SrgbToLinear(68 / 255.0), 1e-12);
  // Row D is the neutral ramp, white to black.
  for (int i = 18; i < 24; ++i) {
    EXPECT_NEAR(t[i].x(), t[i].y(), 0.01) << "patch " << i;
    EXPECT_NEAR(t[i].y(), t[i].z(), 0.01) << "patch " << i;
    if (i > 18) {
      EXPECT_LT(t[i].y(), t[i - 1].y()) << "patch " << i;
    }
  }
  EXPECT_GT(t[18].y(), 0.85);
  EXPECT_LT(t[23].y(), 0.05);
}


TEST(DrawChromeSphere, HighlightWhereTheMirrorFormulaPredicts) {
  const Camera cam = FrontCamera();
  ChromeSphereEffect fx;
  ChromeSphereTruth s;
  s.center_world = Eigen::Vector3d(0.2, -0.1, 0.0);
  s.radius = 1.0;
  const GBuffer g = FlatGBuffer(kW, kH);
  for (const Eigen::Vector3d& l : {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0.4, 0.3, 0.87).normalized(),
                                  Eigen::Vector3d(-0.6, 0.2, 0.77).normalized(),
                                  Eigen::Vector3d(0.1, -0.7, 0.7).normalized()}) {
    cv::Mat img = Constant(0, 0, 0);
    DrawChromeSphere(fx, s, cam, l, Eigen::Vector3d::Ones(), g, &img);
    const Eigen::Vector2d want = PredictedHighlight(cam, s.center_world, s.radius, l);
    const Eigen::Vector2i got = ArgMaxLuminance(img);
    EXPECT_LT((got.cast<double>() - want).norm(), 1.5)
        << "light " << l.transpose() << ": brightest " << got.transpose() << ", predicted " << want.transpose();
    // The lamp is bright; the rest of the mirror reflects the dark room.
    EXPECT_GT(img.at<cv::Vec3f>(got.y(), got.x())[1], 1.0f);
  }
}

TEST(DrawChromeSphere, EnvironmentInsideUntouchedOutsideAndHiddenBehindNearerSurface) {
  const Camera cam = FrontCamera();
  ChromeSphereEffect fx;
  fx.environment = 0.05;
  ChromeSphereTruth s;
  s.center_world = Eigen::Vector3d::Zero();
  s.radius = 1.0;
  const Eigen::Vector3d l(0, 0, 1);
  const Eigen::Vector2d c = *cam.ImgFromCam(cam.CamFromWorld(s.center_world));
  cv::Mat img = Constant(0.3f, 0.3f, 0.3f);
  DrawChromeSphere(fx, s, cam, l, Eigen::Vector3d::Ones(), FlatGBuffer(kW, kH), &img);
  // Off-highlight, inside the disc: the environment.
  const cv::Vec3f inside = img.at<cv::Vec3f>(static_cast<int>(c.y()) + 30, static_cast<int>(c.x()));
  EXPECT_NEAR(inside[0], 0.05, 1e-4);
  // Outside the disc: unchanged.
  EXPECT_FLOAT_EQ(img.at<cv::Vec3f>(2, 2)[0], 0.3f);
  // A surface nearer than the sphere hides it completely.
  cv::Mat hidden = Constant(0.3f, 0.3f, 0.3f);
  DrawChromeSphere(fx, s, cam, l, Eigen::Vector3d::Ones(), FlatGBuffer(kW, kH, 1.0f), &hidden);
  EXPECT_EQ(cv::norm(hidden, Constant(0.3f, 0.3f, 0.3f), cv::NORM_INF), 0.0);
}

// A chart in the plane z = 1 facing the camera, with the camera's right and down axes.
ColorCheckerTruth FrontChart(const Camera& cam) {
  ColorCheckerTruth c;
  const Eigen::Matrix3d r_wc = cam.RotationCamFromWorld().transpose();
  c.right_world = r_wc.col(0);
  c.down_world = r_wc.col(1);
  c.center_world = Eigen::Vector3d(0.1, 0.05, 1.0);
  c.width = 1.8;
  c.height = 1.2;
  c.patch_linear_rgb = ColorCheckerLinearSrgb();
  const Eigen::Vector3d hw = 0.5 * c.width * c.right_world, hh = 0.5 * c.height * c.down_world;
  const Eigen::Vector3d corners[4] = {c.center_world - hw - hh, c.center_world + hw - hh, c.center_world + hw + hh,
                                      c.center_world - hw + hh};
  for (int k = 0; k < 4; ++k) c.corners_px[k] = *cam.ImgFromCam(cam.CamFromWorld(corners[k]));
  return c;
}

// The image position of patch (row, col)'s centre, bilinear in the chart's corners.
Eigen::Vector2d PatchCenterPx(const ColorCheckerTruth& c, int row, int col) {
  const double u = (col + 0.5) / 6.0, v = (row + 0.5) / 4.0;
  const Eigen::Vector2d top = (1 - u) * c.corners_px[0] + u * c.corners_px[1];
  const Eigen::Vector2d bottom = (1 - u) * c.corners_px[3] + u * c.corners_px[2];
  return (1 - v) * top + v * bottom;
}

TEST(DrawColorChecker, PatchCentresAreAlbedoTimesCosineTimesLight) {
  const Camera cam = FrontCamera(160, 120);
  const ColorCheckerTruth chart = FrontChart(cam);
  const Eigen::Matrix3d r_wc = cam.RotationCamFromWorld().transpose();
  const Eigen::Vector3d to_cam = -r_wc.col(2);
  const Eigen::Vector3d light_rgb(0.9, 0.8, 0.7);
  for (const Eigen::Vector3d& l : {to_cam, Eigen::Vector3d(to_cam + 0.6 * r_wc.col(0) - 0.3 * r_wc.col(1)).normalized()}) {
    cv::Mat img = Constant(0, 0, 0, 160, 120);
    DrawColorChecker(chart, cam, l, light_rgb, FlatGBuffer(160, 120), &img);
    const double nl = to_cam.dot(l);
    for (int row = 0; row < 4; ++row) {
      for (int col = 0; col < 6; ++col) {
        const Eigen::Vector2d px = PatchCenterPx(chart, row, col);
        ASSERT_TRUE(cam.InImage(px, 1));
        const cv::Vec3f v = img.at<cv::Vec3f>(static_cast<int>(std::lround(px.y())), static_cast<int>(std::lround(px.x())));
        const Eigen::Vector3d want = chart.patch_linear_rgb[row * 6 + col].cwiseProduct(light_rgb) * nl;
        for (int ch = 0; ch < 3; ++ch)
          EXPECT_NEAR(v[ch], want[ch], 0.02 * want[ch] + 1e-6)
              << "patch " << row * 6 + col << " channel " << ch << " light " << l.transpose();
      }
    }
  }
}

TEST(DrawColorChecker, HiddenBehindANearerSurface) {
  const Camera cam = FrontCamera(160, 120);
  const ColorCheckerTruth chart = FrontChart(cam);
  cv::Mat img = Constant(0.25f, 0.25f, 0.25f, 160, 120);
  DrawColorChecker(chart, cam, Eigen::Vector3d(0, 0, 1), Eigen::Vector3d::Ones(), FlatGBuffer(160, 120, 0.5f), &img);
  EXPECT_EQ(cv::norm(img, Constant(0.25f, 0.25f, 0.25f, 160, 120), cv::NORM_INF), 0.0);
}

TEST(ApplySensorEffects, WithoutEffectsOnlyClips) {
  const Camera cam = FrontCamera(4, 3);
  cv::Mat img(3, 4, CV_32FC3);
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 4; ++x) img.at<cv::Vec3f>(y, x) = cv::Vec3f(-0.5f + 0.4f * x, 0.3f * y, 1.5f);
  const cv::Mat before = img.clone();
  std::mt19937_64 rng(1);
  ApplySensorEffects(Effects{}, cam, &rng, &img);
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 4; ++x)
      for (int c = 0; c < 3; ++c)
        EXPECT_FLOAT_EQ(img.at<cv::Vec3f>(y, x)[c], std::clamp(before.at<cv::Vec3f>(y, x)[c], 0.0f, 1.0f));
}

TEST(ApplySensorEffects, VignettingIsQuadraticInRadius) {
  const Camera cam = FrontCamera(65, 49);
  cv::Mat img = Constant(0.5f, 0.5f, 0.5f, 65, 49);
  Effects fx;
  fx.vignetting = VignettingEffect{0.3};
  std::mt19937_64 rng(1);
  ApplySensorEffects(fx, cam, &rng, &img);
  const double cx = 32, cy = 24, r2c = cx * cx + cy * cy;
  EXPECT_NEAR(img.at<cv::Vec3f>(24, 32)[0], 0.5, 1e-6);              // centre
  EXPECT_NEAR(img.at<cv::Vec3f>(0, 0)[1], 0.5 * (1 - 0.3), 1e-6);    // corners
  EXPECT_NEAR(img.at<cv::Vec3f>(48, 64)[2], 0.5 * (1 - 0.3), 1e-6);
  for (int y = 0; y < 49; y += 7)
    for (int x = 0; x < 65; x += 9) {
      const double r2 = ((x - cx) * (x - cx) + (y - cy) * (y - cy)) / r2c;
      EXPECT_NEAR(img.at<cv::Vec3f>(y, x)[0], 0.5 * (1 - 0.3 * r2), 1e-6) << x << "," << y;
    }
}

TEST(ApplySensorEffects, ColorCastScalesChannels) {
  const Camera cam = FrontCamera(8, 8);
  cv::Mat img = Constant(0.5f, 0.4f, 0.6f, 8, 8);
  Effects fx;
  fx.color_cast = ColorCastEffect{Eigen::Vector3d(1.2, 1.0, 0.5)};
  std::mt19937_64 rng(1);
  ApplySensorEffects(fx, cam, &rng, &img);
  const cv::Vec3f v = img.at<cv::Vec3f>(3, 5);
  EXPECT_NEAR(v[0], 0.6, 1e-6);
  EXPECT_NEAR(v[1], 0.4, 1e-6);
  EXPECT_NEAR(v[2], 0.3, 1e-6);
}

// Mean and standard deviation of one channel minus `base`.
void Stats(const cv::Mat& img, double base, double* mean, double* sd) {
  double s = 0, s2 = 0;
  const int n = img.rows * img.cols;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const double d = img.at<cv::Vec3f>(y, x)[1] - base;
      s += d;
      s2 += d * d;
    }
  *mean = s / n;
  *sd = std::sqrt(s2 / n - *mean * *mean);
}

TEST(ApplySensorEffects, ReadNoiseHasTheStatedSigmaAndIsSeeded) {
  const Camera cam = FrontCamera(kW, kH);
  Effects fx;
  fx.sensor_noise = SensorNoiseEffect{0.02, 0.0};
  cv::Mat a = Constant(0.5f, 0.5f, 0.5f), b = Constant(0.5f, 0.5f, 0.5f), c = Constant(0.5f, 0.5f, 0.5f);
  std::mt19937_64 r1(5), r2(5), r3(6);
  ApplySensorEffects(fx, cam, &r1, &a);
  ApplySensorEffects(fx, cam, &r2, &b);
  ApplySensorEffects(fx, cam, &r3, &c);
  double mean, sd;
  Stats(a, 0.5, &mean, &sd);
  EXPECT_NEAR(sd, 0.02, 0.02 * 0.05);  // 16384 samples: 1% standard error
  EXPECT_NEAR(mean, 0.0, 0.001);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0) << "same seed, same noise";
  EXPECT_GT(cv::norm(a, c, cv::NORM_INF), 0.0) << "another seed, other noise";
}

TEST(ApplySensorEffects, ShotNoiseVarianceGrowsWithSignal) {
  const Camera cam = FrontCamera(kW, kH);
  Effects fx;
  fx.sensor_noise = SensorNoiseEffect{0.0, 0.004};
  for (const double level : {0.1, 0.4}) {
    cv::Mat img = Constant(level, level, level);
    std::mt19937_64 rng(3);
    ApplySensorEffects(fx, cam, &rng, &img);
    double mean, sd;
    Stats(img, level, &mean, &sd);
    EXPECT_NEAR(sd, std::sqrt(0.004 * level), 0.05 * std::sqrt(0.004 * level)) << "level " << level;
  }
}

TEST(EncodeImage, DefaultIsSixteenBitLinearBgr) {
  cv::Mat img = Constant(0, 0, 0, 3, 1);
  img.at<cv::Vec3f>(0, 0) = cv::Vec3f(1.0f, 0.0f, 0.0f);  // red
  img.at<cv::Vec3f>(0, 1) = cv::Vec3f(0.25f, 0.5f, 0.75f);
  img.at<cv::Vec3f>(0, 2) = cv::Vec3f(2.0f, -1.0f, 0.0f);  // out of range: clamped
  const cv::Mat out = EncodeImage(Effects{}, img);
  ASSERT_EQ(out.type(), CV_16UC3);
  EXPECT_EQ(out.at<cv::Vec3w>(0, 0), cv::Vec3w(0, 0, 65535));
  EXPECT_EQ(out.at<cv::Vec3w>(0, 1), cv::Vec3w(static_cast<uint16_t>(std::lround(0.75 * 65535)),
                                                static_cast<uint16_t>(std::lround(0.5 * 65535)),
                                                static_cast<uint16_t>(std::lround(0.25 * 65535))));
  EXPECT_EQ(out.at<cv::Vec3w>(0, 2), cv::Vec3w(0, 0, 65535));
}

cv::Mat Ramp(int n) {
  cv::Mat img(1, n, CV_32FC3);
  for (int i = 0; i < n; ++i) {
    const float v = static_cast<float>(i) / (n - 1);
    img.at<cv::Vec3f>(0, i) = cv::Vec3f(v, v * v, 1.0f - v);
  }
  return img;
}

TEST(EncodeImage, EightBitSrgbAndLinear) {
  const cv::Mat img = Ramp(1000);
  Effects fx;
  fx.quantization = QuantizationEffect{8, true};
  const cv::Mat srgb = EncodeImage(fx, img);
  ASSERT_EQ(srgb.type(), CV_8UC3);
  fx.quantization->srgb = false;
  const cv::Mat lin = EncodeImage(fx, img);
  ASSERT_EQ(lin.type(), CV_8UC3);
  for (int i = 0; i < img.cols; ++i)
    for (int c = 0; c < 3; ++c) {
      const double v = img.at<cv::Vec3f>(0, i)[2 - c];
      EXPECT_EQ(srgb.at<cv::Vec3b>(0, i)[c], std::lround(255 * LinearToSrgb(v))) << i;
      EXPECT_EQ(lin.at<cv::Vec3b>(0, i)[c], std::lround(255 * v)) << i;
    }
}

TEST(EncodeImage, TwelveBitCodesInSixteenBitContainers) {
  const cv::Mat img = Ramp(20000);
  Effects fx;
  fx.quantization = QuantizationEffect{12, true};  // srgb applies to 8 bit only
  const cv::Mat out = EncodeImage(fx, img);
  ASSERT_EQ(out.type(), CV_16UC3);
  std::set<int> codes;
  const double step = 65535.0 / 4095.0;
  for (int i = 0; i < out.cols; ++i)
    for (int c = 0; c < 3; ++c) {
      const int code = out.at<cv::Vec3w>(0, i)[c];
      codes.insert(code);
      const double k = code / step;
      ASSERT_NEAR(k, std::round(k), 0.04) << "code " << code << " is not a 12-bit level";
      // Linear: the level is the nearest to the value.
      const double v = img.at<cv::Vec3f>(0, i)[2 - c];
      ASSERT_NEAR(std::round(k), v * 4095, 0.5 + 1e-3);
    }
  EXPECT_LE(codes.size(), 4096u);
  EXPECT_GT(codes.size(), 4000u);
  // 16 bits keeps every level.
  fx.quantization->bits = 16;
  const cv::Mat full = EncodeImage(fx, img);
  std::set<int> full_codes;
  for (int i = 0; i < full.cols; ++i) full_codes.insert(full.at<cv::Vec3w>(0, i)[0]);
  EXPECT_GT(full_codes.size(), 15000u);
}

}  // namespace
}  // namespace glint
