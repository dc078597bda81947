// Tests of server/camera/sim_camera.h: the simulated camera renders the scene under
// the requested light (pixel-equal to the core simulator), refuses captures without
// one, honours exposure and gain as radiance scales (with clipping), the ROI and the
// pixel format, numbers its frames, and fails and recovers like an unplugged camera.
#include "server/camera/sim_camera.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/sim/simulator.h"
#include "core/util/error.h"

namespace glint {
namespace {

const Eigen::Vector3d kLight = Eigen::Vector3d(0.3, 0.2, 0.93).normalized();

Scene SmallScene() {
  Scene s;
  s.mesh.subdivisions = 3;
  s.camera.width = 96;
  s.camera.height = 80;
  return s;
}

CameraOptions SimOptions(const Scene& scene = SmallScene()) {
  CameraOptions o;
  o.sim_scene = scene;
  return o;
}

CaptureRequest Lit(const Eigen::Vector3d& light = kLight) {
  CaptureRequest r;
  r.light_dir_rti = light;
  return r;
}

double MaxAbsDiff(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat d;
  cv::absdiff(a, b, d);
  double mx = 0;
  cv::minMaxLoc(d.reshape(1), nullptr, &mx);
  return mx;
}

TEST(SimCamera, RendersTheSceneUnderTheRequestedLight) {
  const Scene scene = SmallScene();
  SimCamera cam(SimOptions(scene));
  const Frame f = cam.Capture(Lit());
  const SimulatedPhoto truth = CaptureRenderer(scene).Render(kLight, static_cast<int>(f.frame_id));
  ASSERT_EQ(f.image.type(), CV_16UC3);
  ASSERT_EQ(f.image.size(), truth.image.size());
  EXPECT_EQ(MaxAbsDiff(f.image, truth.image), 0.0);
  EXPECT_EQ(f.bit_depth, 16);
  EXPECT_EQ(cam.Info().pixel_format, PixelFormat::kRgb16);
  // Another light gives another picture.
  const Frame g = cam.Capture(Lit(Eigen::Vector3d(-0.6, 0.1, 0.79).normalized()));
  EXPECT_GT(MaxAbsDiff(f.image, g.image), 1000.0);
}

TEST(SimCamera, NoOrBadLightIsAnInputErrorNotACameraError) {
  SimCamera cam(SimOptions());
  EXPECT_THROW(cam.Capture(CaptureRequest{}), InputError);
  EXPECT_THROW(cam.Capture(Lit(Eigen::Vector3d(NAN, 0, 1))), InputError);
  EXPECT_THROW(cam.Capture(Lit(Eigen::Vector3d::Zero())), InputError);
  EXPECT_THROW(cam.Capture(Lit(Eigen::Vector3d(0, 0.2, -1))), InputError);
  EXPECT_EQ(cam.Stats().errors, 0u);
  EXPECT_EQ(cam.Stats().frames, 0u);
}

TEST(SimCamera, FramesAreNumberedAndCounted) {
  SimCamera cam(SimOptions());
  for (uint64_t i = 1; i <= 3; ++i) {
    const Frame f = cam.Capture(Lit());
    EXPECT_EQ(f.frame_id, i);
    EXPECT_GT(f.timestamp_ns, 0);
  }
  EXPECT_EQ(cam.Stats().frames, 3u);
}

// The brightest pixel of a frame, over all channels.
double MaxValue(const cv::Mat& m) {
  double mx = 0;
  cv::minMaxLoc(m.reshape(1), nullptr, &mx);
  return mx;
}

TEST(SimCamera, ExposureAndGainScaleTheRadianceAndClip) {
  Scene scene = SmallScene();  // no noise: the scale is exact up to rounding
  SimCamera cam(SimOptions(scene));
  cam.Apply({kSimReferenceExposureUs / 4, 0.0});
  const Frame quarter = cam.Capture(Lit());
  EXPECT_DOUBLE_EQ(quarter.exposure_us, kSimReferenceExposureUs / 4);
  cam.Apply({kSimReferenceExposureUs / 2, std::nullopt});
  const Frame half = cam.Capture(Lit());
  cam.Apply({std::nullopt, 20 * std::log10(2.0)});  // +6.02 dB doubles the signal
  const Frame half_gain = cam.Capture(Lit());
  EXPECT_DOUBLE_EQ(half_gain.exposure_us, kSimReferenceExposureUs / 2);
  EXPECT_NEAR(half_gain.gain_db, 6.0206, 1e-3);
  ASSERT_LT(MaxValue(half.image), 65535 * 0.9) << "the test needs unclipped frames";
  cv::Mat q, h, hg;
  quarter.image.convertTo(q, CV_64FC3);
  half.image.convertTo(h, CV_64FC3);
  half_gain.image.convertTo(hg, CV_64FC3);
  EXPECT_LE(MaxAbsDiff(h, 2 * q), 2.0);   // twice the exposure, twice the code (+-rounding)
  EXPECT_LE(MaxAbsDiff(hg, 2 * h), 2.0);  // +6 dB, twice again
  EXPECT_GT(MaxValue(h), 5000.0);
  cam.Apply({kSimMaxExposureUs, 0.0});
  EXPECT_EQ(MaxValue(cam.Capture(Lit()).image), 65535.0);  // clipped at full scale
}

TEST(SimCamera, OutOfRangeSettingsAreRefusedAndChangeNothing) {
  SimCamera cam(SimOptions());
  EXPECT_THROW(cam.Apply({-1.0, std::nullopt}), InputError);
  EXPECT_THROW(cam.Apply({kSimMaxExposureUs * 2, std::nullopt}), InputError);
  EXPECT_THROW(cam.Apply({1000.0, 200.0}), InputError);  // the good exposure is not applied either
  EXPECT_THROW(cam.Apply({std::nullopt, NAN}), InputError);
  const Frame f = cam.Capture(Lit());
  EXPECT_DOUBLE_EQ(f.exposure_us, CameraOptions{}.exposure_us);
  EXPECT_DOUBLE_EQ(f.gain_db, 0.0);
}

TEST(SimCamera, RoiCropsTheSensor) {
  const Scene scene = SmallScene();
  SimCamera full(SimOptions(scene));
  CameraOptions o = SimOptions(scene);
  o.roi = {10, 20, 40, 30};
  SimCamera cropped(o);
  EXPECT_EQ(cropped.Info().width, 40);
  EXPECT_EQ(cropped.Info().height, 30);
  const Frame a = full.Capture(Lit());
  const Frame b = cropped.Capture(Lit());
  EXPECT_EQ(MaxAbsDiff(a.image(cv::Rect(10, 20, 40, 30)), b.image), 0.0);
  o.roi = {60, 0, 40, 0};  // 60 + 40 > 96
  EXPECT_THROW(SimCamera{o}, InputError);
}

TEST(SimCamera, PixelFormats) {
  CameraOptions o = SimOptions();
  o.pixel_format = PixelFormat::kMono8;
  EXPECT_EQ(SimCamera(o).Capture(Lit()).image.type(), CV_8UC1);
  o.pixel_format = PixelFormat::kMono16;
  EXPECT_EQ(SimCamera(o).Capture(Lit()).image.type(), CV_16UC1);
  o.pixel_format = PixelFormat::kRgb8;
  const Frame f = SimCamera(o).Capture(Lit());
  EXPECT_EQ(f.image.type(), CV_8UC3);
  EXPECT_EQ(f.bit_depth, 8);
  // A Bayer sensor: the render through its mosaic and a demosaic, close to the RGB frame.
  o.pixel_format = PixelFormat::kBayerRg16;
  const Frame bayer = SimCamera(o).Capture(Lit());
  ASSERT_EQ(bayer.image.type(), CV_16UC3);
  o.pixel_format = PixelFormat::kRgb16;
  const Frame rgb = SimCamera(o).Capture(Lit());
  const cv::Rect inner(2, 2, rgb.image.cols - 4, rgb.image.rows - 4);
  EXPECT_LT(cv::norm(bayer.image(inner), rgb.image(inner), cv::NORM_L1) / (inner.area() * 3.0), 0.02 * 65535);
  EXPECT_GT(cv::norm(bayer.image(inner), cv::NORM_L1), 0);
  Scene twelve = SmallScene();
  twelve.effects.quantization = QuantizationEffect{12, false};
  const Frame t = SimCamera(SimOptions(twelve)).Capture(Lit());
  EXPECT_EQ(t.image.type(), CV_16UC3);
  EXPECT_EQ(t.bit_depth, 12);
  Scene eight = SmallScene();
  eight.effects.quantization = QuantizationEffect{8, true};
  SimCamera e(SimOptions(eight));
  EXPECT_EQ(e.Capture(Lit()).image.type(), CV_8UC3);
  EXPECT_EQ(e.Info().pixel_format, PixelFormat::kRgb8);
}

TEST(SimCamera, UnpluggedFailsCountsAndRecovers) {
  SimCamera cam(SimOptions());
  cam.Capture(Lit());
  cam.Unplug();
  EXPECT_FALSE(cam.Info().connected);
  EXPECT_THROW(cam.Capture(Lit()), CameraError);
  EXPECT_THROW(cam.Reconnect(), CameraError);
  EXPECT_EQ(cam.Stats().errors, 2u);
  EXPECT_NE(cam.Stats().last_error.find("unplugged"), std::string::npos);
  cam.Plug();
  cam.Reconnect();
  EXPECT_TRUE(cam.Info().connected);
  EXPECT_EQ(cam.Stats().reconnects, 1u);
  EXPECT_EQ(cam.Capture(Lit()).frame_id, 2u);
  // Capture itself re-opens a camera that came back.
  cam.Unplug();
  cam.Plug();
  EXPECT_NO_THROW(cam.Capture(Lit()));
  EXPECT_EQ(cam.Stats().reconnects, 2u);
  EXPECT_EQ(cam.Stats().frames, 3u);
}

}  // namespace
}  // namespace glint
