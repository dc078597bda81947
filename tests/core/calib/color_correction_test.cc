// Colour correction: exact recovery of a known camera matrix, OpenCV's own ccm test
// vector reproduced, and CIEDE2000 after correction on the real SFU chart photos for
// every method (the table in docs/calibration.md).
#include "core/calib/color_correction.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <opencv2/core/persistence.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/calib/color_space.h"
#include "core/util/color.h"
#include "core/util/error.h"
#include "tests/core/test_helpers.h"

namespace glint {
namespace {

// A chart reading whose patches are the reference seen through a camera: camera =
// inverse(M) * (reference linear sRGB - t).
ChartReading SyntheticReading(const Eigen::Matrix3d& camera_from_srgb, const Eigen::Vector3d& offset) {
  ChartReading r;
  r.status = ChartStatus::kOk;
  for (int i = 0; i < 24; ++i) {
    r.patches[i].mean_rgb = camera_from_srgb * LinearSrgbFromLabD50(ColorCheckerReferenceLabD50()[i]) + offset;
    r.patches[i].pixels = 100;
  }
  return r;
}

TEST(ColorCorrection, RecoversAKnownCameraMatrixExactly) {
  Eigen::Matrix3d cam;
  cam << 0.8, 0.15, 0.05, 0.1, 0.7, 0.2, 0.02, 0.18, 0.6;
  const ChartReading r = SyntheticReading(cam, Eigen::Vector3d(0.01, 0.02, 0.005));
  ColorCorrectionOptions o;
  o.method = ColorCorrectionMethod::kAffine3x4;
  const ColorCorrection c = FitColorCorrection(r, PhotoEncoding::kLinear, ColorCheckerReferenceLabD50(), o);
  const ColorResidual res = EvaluateColorCorrection(c, r, PhotoEncoding::kLinear, ColorCheckerReferenceLabD50());
  EXPECT_LT(res.max, 1e-6);
  EXPECT_EQ(res.patches, 24);
  EXPECT_LT((c.srgb_from_camera.leftCols<3>() - cam.inverse()).norm(), 1e-9);
  // Without the offset, a 3x3 matrix is exact too; the per-channel fit cannot undo cross-talk.
  const ChartReading r0 = SyntheticReading(cam, Eigen::Vector3d::Zero());
  o.method = ColorCorrectionMethod::kMatrix3x3;
  const ColorCorrection m = FitColorCorrection(r0, PhotoEncoding::kLinear, ColorCheckerReferenceLabD50(), o);
  EXPECT_LT(EvaluateColorCorrection(m, r0, PhotoEncoding::kLinear, ColorCheckerReferenceLabD50()).max, 1e-6);
  o.method = ColorCorrectionMethod::kPerChannelLinear;
  const ColorCorrection p = FitColorCorrection(r0, PhotoEncoding::kLinear, ColorCheckerReferenceLabD50(), o);
  EXPECT_GT(EvaluateColorCorrection(p, r0, PhotoEncoding::kLinear, ColorCheckerReferenceLabD50()).mean, 1.0);
  EXPECT_EQ(p.srgb_from_camera(0, 1), 0.0);  // no cross-talk terms
}

TEST(ColorCorrection, ExcludedPatchesAreNotFittedAndTooFewAreAnError) {
  Eigen::Matrix3d cam = Eigen::Matrix3d::Identity() * 0.5;
  ChartReading r = SyntheticReading(cam, Eigen::Vector3d::Zero());
  r.patches[18].saturated = true;
  r.patches[18].mean_rgb = Eigen::Vector3d(1, 1, 1);  // clipped: would spoil the fit
  const ColorCorrection c = FitColorCorrection(r, PhotoEncoding::kLinear, ColorCheckerReferenceLabD50());
  const ColorResidual res = EvaluateColorCorrection(c, r, PhotoEncoding::kLinear, ColorCheckerReferenceLabD50());
  EXPECT_EQ(res.patches, 23);
  EXPECT_LT(res.max, 1e-6);
  EXPECT_TRUE(std::isnan(res.delta_e2000[18]));
  for (int i = 3; i < 24; ++i) r.patches[i].hidden = true;
  EXPECT_THROW(FitColorCorrection(r, PhotoEncoding::kLinear, ColorCheckerReferenceLabD50()), InputError);
}

// OpenCV's test vector (opencv_contrib mcc test data): the per-patch means of a real
// chart photo and the 3x3 matrix its ccm model must produce from them.
TEST(ColorCorrection, ReproducesOpenCvsExpectedMatrixFromItsTestVector) {
  GLINT_SHARED_FILE_OR_SKIP(yml, "colorchecker/reference/mcc_ccm_test.yml");
  cv::FileStorage fs(yml, cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  cv::Mat charts, gold;
  fs["chartsRGB"] >> charts;
  fs["ccm"] >> gold;
  ASSERT_EQ(charts.rows, 72);
  ASSERT_EQ(gold.rows, 3);
  std::array<Eigen::Vector3d, 24> code;
  for (int i = 0; i < 24; ++i)
    for (int c = 0; c < 3; ++c) code[i][c] = charts.at<double>(3 * i + c, 1) / 255.0;
  double loss = 0;
  const Eigen::Matrix3d m = OpenCvCcm(code, 2.2, &loss);
  double worst = 0;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(m(r, c) - gold.at<double>(r, c)));
  std::printf("OpenCV ccm test vector: max |ours - expected| = %.3g, loss %.6f\n", worst, loss);
  EXPECT_LT(worst, 1e-6);
  EXPECT_NEAR(loss, 4.6386569120323129, 1e-6);  // OpenCV's expected loss for this vector
}

// The SFU photos are linear sensor data (the set was shot with the camera's gamma at
// 1.0), so they are decoded as linear, not as 8-bit sRGB.
TEST(ColorCorrection, RealChartsPerMethodDeltaE2000) {
  const char* names[] = {"colorchecker/photos/macbeth_solux-4100.tif", "colorchecker/photos/macbeth_syl-50MR16Q.tif"};
  std::printf("| photo | method | mean dE2000 | max dE2000 | before (white-balanced on D02): mean |\n|---|---|---|---|---|\n");
  for (const char* name : names) {
    GLINT_SHARED_FILE_OR_SKIP(path, name);
    const cv::Mat image = cv::imread(path, cv::IMREAD_UNCHANGED);
    PhotoOptions linear;
    linear.encoding = PhotoEncoding::kLinear;
    const Photo photo = LoadPhoto(path, linear);
    const ChartReading chart = ReadColorChart(image, photo);
    ASSERT_EQ(chart.status, ChartStatus::kOk) << chart.message;
    // "Before": only an exposure/white-balance gain from D02 (a grey patch).
    ColorCorrection wb;
    wb.linearization = ColorLinearization::kPhoto;
    wb.srgb_from_camera.setZero();
    const Eigen::Vector3d grey = LinearSrgbFromLabD50(ColorCheckerReferenceLabD50()[19]);
    for (int c = 0; c < 3; ++c) wb.srgb_from_camera(c, c) = grey[c] / chart.patches[19].mean_rgb[c];
    const double before = EvaluateColorCorrection(wb, chart, photo.encoding, ColorCheckerReferenceLabD50()).mean;
    double affine_mean = 0, per_channel_mean = 0;
    for (ColorCorrectionMethod m : {ColorCorrectionMethod::kPerChannelLinear, ColorCorrectionMethod::kMatrix3x3,
                                    ColorCorrectionMethod::kAffine3x4, ColorCorrectionMethod::kOpenCvCcm}) {
      ColorCorrectionOptions o;
      o.method = m;
      const ColorCorrection c = FitColorCorrection(chart, photo.encoding, ColorCheckerReferenceLabD50(), o);
      const ColorResidual r = EvaluateColorCorrection(c, chart, photo.encoding, ColorCheckerReferenceLabD50());
      std::printf("| %s | %s | %.2f | %.2f | %.2f |\n", std::filesystem::path(path).filename().c_str(),
                  ColorCorrectionMethodName(m), r.mean, r.max, before);
      EXPECT_EQ(r.patches, 24);
      if (m == ColorCorrectionMethod::kAffine3x4) affine_mean = r.mean;
      if (m == ColorCorrectionMethod::kPerChannelLinear) {
        // The seed's per-channel fit is no better than a grey-patch white balance
        // here (measured 5.7 against 5.2 / 5.1): the camera's cross-talk is what is off.
        per_channel_mean = r.mean;
        EXPECT_LT(r.mean, 6.5);
        continue;
      }
      // The matrix methods halve the error (measured mean 2.2-2.8, max 4.6-9.9).
      EXPECT_LT(r.mean, 0.6 * before) << ColorCorrectionMethodName(m);
      EXPECT_LT(r.mean, 3.0) << ColorCorrectionMethodName(m);
      EXPECT_LT(r.max, 10.5) << ColorCorrectionMethodName(m);
    }
    EXPECT_LT(affine_mean, per_channel_mean);  // cross-talk terms help on real cameras
  }
}

TEST(ColorCorrection, ALargeResidualSaysSo) {
  ColorResidual good;
  good.delta_e2000.fill(2.0);
  good.mean = 2.0;
  good.max = 2.0;
  good.patches = 24;
  EXPECT_FALSE(ColorResidualWarning(good).has_value());
  ColorResidual one_far = good;
  one_far.delta_e2000[14] = 24.0;  // C03
  one_far.max = 24.0;
  one_far.mean = 2.9;
  const auto w = ColorResidualWarning(one_far);
  ASSERT_TRUE(w.has_value());
  EXPECT_NE(w->find("max dE2000 24"), std::string::npos) << *w;
  EXPECT_NE(w->find("C03"), std::string::npos) << *w;
  EXPECT_EQ(w->find("mean dE2000"), std::string::npos) << *w;
  ColorResidual poor = good;
  poor.mean = 6.5;
  const auto wm = ColorResidualWarning(poor);
  ASSERT_TRUE(wm.has_value());
  EXPECT_NE(wm->find("mean dE2000 6.5"), std::string::npos) << *wm;
  ColorResidual nan = good;
  nan.mean = NAN;
  EXPECT_TRUE(ColorResidualWarning(nan).has_value());
  ColorResidualLimits bad;
  bad.max_mean_de2000 = 0;
  EXPECT_THROW(ColorResidualWarning(good, bad), InputError);
}

TEST(ColorCorrection, ApplyToAPhotoAndGammaLinearisation) {
  Photo p = PhotoFromImage(cv::Mat(2, 2, CV_8UC3, cv::Scalar(64, 128, 192)), PhotoOptions{}, "x");  // BGR
  ColorCorrection c;
  c.linearization = ColorLinearization::kGamma;
  c.gamma = 2.2;
  c.srgb_from_camera.setZero();
  c.srgb_from_camera(0, 0) = c.srgb_from_camera(1, 1) = c.srgb_from_camera(2, 2) = 1.0;
  ApplyColorCorrection(c, &p);
  const cv::Vec3f v = p.rgb.at<cv::Vec3f>(0, 0);
  EXPECT_NEAR(v[0], std::pow(192 / 255.0, 2.2), 1e-5);  // R was 192
  EXPECT_NEAR(v[2], std::pow(64 / 255.0, 2.2), 1e-5);
  // A correction fitted on a linear chart refuses an sRGB-decoded photo.
  ColorCorrection lin = c;
  lin.photo_encoding = PhotoEncoding::kLinear;
  Photo srgb = PhotoFromImage(cv::Mat(2, 2, CV_8UC3, cv::Scalar(64, 128, 192)), PhotoOptions{}, "x");
  try {
    ApplyColorCorrection(lin, &srgb, "photos/0003.png");
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("photos/0003.png"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--encoding"), std::string::npos) << e.what();
  }
  ColorCorrection singular;
  singular.srgb_from_camera.setZero();
  EXPECT_THROW(singular.Check(), InputError);
  ColorCorrectionOptions o;
  o.gamma = 0.1;
  EXPECT_THROW(o.Check(), InputError);
}

}  // namespace
}  // namespace glint
