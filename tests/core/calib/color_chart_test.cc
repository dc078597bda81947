// ColorChecker detection and patch statistics on the real SFU photos, and the
// expected failures: no chart, a covered chart, a saturated chart.
#include "core/calib/color_chart.h"

#include <gtest/gtest.h>

#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/calib/color_reference.h"
#include "core/util/error.h"
#include "tests/core/test_helpers.h"

namespace glint {
namespace {

struct Chart {
  cv::Mat image;
  Photo photo;
};

Chart Load(const std::string& path) {
  Chart c;
  c.image = cv::imread(path, cv::IMREAD_UNCHANGED);
  c.photo = LoadPhoto(path);
  return c;
}

Chart FromImage(const cv::Mat& image) { return {image, PhotoFromImage(image, PhotoOptions{}, "edited chart")}; }

TEST(ColorChart, FindsTheRealChartsInOrder) {
  for (const char* name : {"colorchecker/photos/macbeth_solux-4100.tif", "colorchecker/photos/macbeth_syl-50MR16Q.tif"}) {
    GLINT_SHARED_FILE_OR_SKIP(path, name);
    const Chart c = Load(path);
    const ChartReading r = ReadColorChart(c.image, c.photo);
    ASSERT_EQ(r.status, ChartStatus::kOk) << name << ": " << r.message;
    EXPECT_EQ(r.usable_patches(), 24);
    // A01 (dark skin) at the top-left of the photo, D06 (black) at the bottom-right.
    EXPECT_LT(r.corners_px[0].x(), 150);
    EXPECT_LT(r.corners_px[0].y(), 150);
    EXPECT_GT(r.corners_px[2].x(), 450);
    EXPECT_GT(r.corners_px[2].y(), 300);
    // The grey row darkens from D01 to D06; A03 (blue sky) is bluer than red.
    for (int i = 18; i < 23; ++i) EXPECT_GT(r.patches[i].mean_rgb.sum(), r.patches[i + 1].mean_rgb.sum()) << i;
    EXPECT_GT(r.patches[2].mean_rgb.z(), r.patches[2].mean_rgb.x());
    EXPECT_GT(r.patches[14].mean_rgb.x(), r.patches[14].mean_rgb.z());  // C03 red
    for (const auto& p : r.patches) EXPECT_GT(p.pixels, 200);
  }
}

// A channel-scaled copy of a chart photo (BGR order of OpenCV), at `depth`: a darker or
// brighter exposure, or a lamp with a strong colour cast, photographed linearly.
cv::Mat Scaled(const cv::Mat& image, double r, double g, double b, int depth) {
  cv::Mat f;
  image.convertTo(f, CV_32F);
  std::vector<cv::Mat> ch;
  cv::split(f, ch);
  ch[2] *= r;
  ch[1] *= g;
  ch[0] *= b;
  cv::merge(ch, f);
  cv::Mat out;
  f.convertTo(out, depth);  // saturating
  return out;
}

// Charts as photographed: dark, bright and colour-cast linear photos of the two real charts are
// found (the detector sees an exposure-normalised or channel-balanced copy where it needs to),
// in the same place as in the original, and their patches are measured on the photo as decoded.
TEST(ColorChart, FoundAsPhotographedDarkBrightOrColourCast) {
  struct Variant {
    const char* name;
    double r, g, b;
    int depth;
  };
  // The photos are 8-bit linear (maxima about 176): "16-bit" stores the same codes in a 16-bit
  // file, i.e. a photo at 1/257 of the range.
  const Variant variants[] = {{"dark", 0.4, 0.4, 0.4, CV_8U},           {"very dark", 0.2, 0.2, 0.2, CV_8U},
                              {"16-bit at 1/257 of the range", 1, 1, 1, CV_16U},
                              {"dark, strong blue cast", 0.15, 0.3, 0.7, CV_8U},
                              {"bright", 1.4, 1.4, 1.4, CV_8U},          {"orange cast", 1.4, 0.8, 0.3, CV_8U}};
  PhotoOptions linear;
  linear.encoding = PhotoEncoding::kLinear;
  for (const char* name : {"colorchecker/photos/macbeth_solux-4100.tif", "colorchecker/photos/macbeth_syl-50MR16Q.tif"}) {
    GLINT_SHARED_FILE_OR_SKIP(path, name);
    const cv::Mat original = cv::imread(path, cv::IMREAD_UNCHANGED);
    const Photo original_photo = PhotoFromImage(original, linear, name);
    const ChartReading ref = ReadColorChart(original, original_photo);
    ASSERT_EQ(ref.status, ChartStatus::kOk) << name << ": " << ref.message;
    for (const Variant& v : variants) {
      const cv::Mat image = Scaled(original, v.r, v.g, v.b, v.depth);
      const Photo photo = PhotoFromImage(image, linear, v.name);
      const ChartReading r = ReadColorChart(image, photo);
      ASSERT_EQ(r.status, ChartStatus::kOk) << name << ", " << v.name << ": " << r.message;
      std::cout << name << ", " << v.name << ": found " << r.detection_image << ", " << r.usable_patches()
                << " usable patches\n";
      EXPECT_TRUE(r.detection_image == "as decoded" || r.detection_image == "exposure-normalised" ||
                  r.detection_image == "channel-balanced")
          << r.detection_image;
      // The outline where the original's is: mcc's own outline moves by a few pixels between
      // exposures (as decoded too); within 15% of a patch the sampled centres stay inside it.
      const double pitch = (ref.corners_px[1] - ref.corners_px[0]).norm() / 6;
      for (int k = 0; k < 4; ++k)
        EXPECT_LT((r.corners_px[k] - ref.corners_px[k]).norm(), 0.15 * pitch)
            << name << ", " << v.name << ", corner " << k << " (patch pitch " << pitch << " px)";
      // Measured on the decoded photo: an unclipped mid-grey patch (D03) scales with each channel.
      const double scale = v.depth == CV_16U ? 1.0 / 257 : 1.0;
      const Eigen::Vector3d gain(v.r * scale, v.g * scale, v.b * scale);
      const PatchStats& grey = r.patches[20];
      ASSERT_TRUE(grey.usable()) << name << ", " << v.name;
      for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(grey.mean_rgb[c] / (gain[c] * ref.patches[20].mean_rgb[c]), 1.0, 0.08)
            << name << ", " << v.name << ", channel " << c;
    }
  }
}

TEST(ColorChart, NoChartIsTold) {
  const cv::Mat blank(400, 600, CV_8UC3, cv::Scalar(90, 90, 90));
  const Chart c = FromImage(blank);
  const ChartReading r = ReadColorChart(c.image, c.photo);
  EXPECT_EQ(r.status, ChartStatus::kNotFound);
  EXPECT_NE(r.message.find("no 24-patch ColorChecker"), std::string::npos) << r.message;
}

TEST(ColorChart, CoveredPatchesAreNamed) {
  GLINT_SHARED_FILE_OR_SKIP(path, "colorchecker/photos/macbeth_solux-4100.tif");
  const Chart real = Load(path);
  const ChartReading ok = ReadColorChart(real.image, real.photo);
  ASSERT_EQ(ok.status, ChartStatus::kOk);
  // A finger over part of B02 and B03: a bright blob across the two patches' middles.
  cv::Mat edited = real.image.clone();
  const Eigen::Vector2d a = 0.5 * (ok.corners_px[0] + ok.corners_px[3]), b = 0.5 * (ok.corners_px[1] + ok.corners_px[2]);
  const Eigen::Vector2d p = a + (b - a) * (2.0 / 6.0) + (ok.corners_px[3] - ok.corners_px[0]) * (-0.125);
  cv::ellipse(edited, cv::Point(cvRound(p.x()), cvRound(p.y())), cv::Size(40, 14), 0, 0, 360, cv::Scalar(120, 150, 190),
              cv::FILLED);
  const Chart c = FromImage(edited);
  const ChartReading r = ReadColorChart(c.image, c.photo);
  ASSERT_NE(r.status, ChartStatus::kOk) << "a covered chart was accepted";
  std::cout << ChartStatusName(r.status) << ": " << r.message << "\n";
  if (r.status == ChartStatus::kPartlyHidden) {
    EXPECT_NE(r.message.find("B02"), std::string::npos) << r.message;
    EXPECT_NE(r.message.find("B03"), std::string::npos) << r.message;
    EXPECT_NE(r.message.find("partly hidden"), std::string::npos) << r.message;
  } else {
    EXPECT_EQ(r.status, ChartStatus::kNotFound);
  }
  // Half of the chart outside the photo: the detector cannot place it, or its patches are outside.
  const cv::Mat cropped = real.image(cv::Rect(0, 0, 330, real.image.rows)).clone();
  const Chart h = FromImage(cropped);
  const ChartReading rh = ReadColorChart(h.image, h.photo);
  EXPECT_NE(rh.status, ChartStatus::kOk) << rh.message;
  EXPECT_FALSE(rh.message.empty());
}

TEST(ColorChart, ManualCornersAndCoveredPatchesOutsideThePhoto) {
  GLINT_SHARED_FILE_OR_SKIP(path, "colorchecker/photos/macbeth_solux-4100.tif");
  const Chart real = Load(path);
  const ChartReading ok = ReadColorChart(real.image, real.photo);
  ASSERT_EQ(ok.status, ChartStatus::kOk);
  ColorChartOptions o;
  o.corners_px = ok.corners_px;
  const ChartReading manual = ReadColorChart(real.image, real.photo, o);
  ASSERT_EQ(manual.status, ChartStatus::kOk);
  for (int i = 0; i < 24; ++i) EXPECT_LT((manual.patches[i].mean_rgb - ok.patches[i].mean_rgb).norm(), 1e-9);
  auto shifted = ok.corners_px;
  for (auto& c : shifted) c.x() += 300;  // the right columns fall outside the photo
  o.corners_px = shifted;
  const ChartReading out = ReadColorChart(real.image, real.photo, o);
  EXPECT_EQ(out.status, ChartStatus::kPartlyHidden);
  EXPECT_NE(out.message.find("D06"), std::string::npos) << out.message;
}

TEST(ColorChart, SaturatedChartIsToldAndFewSaturatedPatchesExcluded) {
  GLINT_SHARED_FILE_OR_SKIP(path, "colorchecker/photos/macbeth_solux-4100.tif");
  const Chart real = Load(path);
  const ChartReading ok = ReadColorChart(real.image, real.photo);
  ASSERT_EQ(ok.status, ChartStatus::kOk);
  ColorChartOptions o;
  o.corners_px = ok.corners_px;  // the same outline: only the exposure changes
  for (double gain : {2.0, 6.0}) {
    cv::Mat bright;
    real.image.convertTo(bright, -1, gain);  // 8-bit: clips at 255
    const Chart c = FromImage(bright);
    const ChartReading r = ReadColorChart(c.image, c.photo, o);
    int saturated = 0;
    for (const auto& p : r.patches) saturated += p.saturated;
    std::cout << "gain " << gain << ": " << ChartStatusName(r.status) << ", " << saturated << " saturated; " << r.message
              << "\n";
    if (gain < 3) {
      EXPECT_EQ(r.status, ChartStatus::kOk);
      EXPECT_GE(saturated, 1);
      EXPECT_NE(r.message.find("excluded as saturated"), std::string::npos) << r.message;
      EXPECT_FALSE(r.patches[18].usable());  // D01, white
    } else {
      EXPECT_EQ(r.status, ChartStatus::kSaturated);
      EXPECT_NE(r.message.find("lower the exposure"), std::string::npos) << r.message;
    }
  }
}

TEST(ColorChart, BadInputThrows) {
  const Photo p = PhotoFromImage(cv::Mat(10, 10, CV_8UC3, cv::Scalar(0, 0, 0)), PhotoOptions{}, "x");
  EXPECT_THROW(ReadColorChart(cv::Mat(), p), InputError);
  EXPECT_THROW(ReadColorChart(cv::Mat(12, 10, CV_8UC3), p), InputError);
  ColorChartOptions o;
  o.trim_fraction = 0.5;
  EXPECT_THROW(o.Check(), InputError);
}

}  // namespace
}  // namespace glint
