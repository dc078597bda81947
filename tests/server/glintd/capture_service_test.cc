#include "server/glintd/capture_service.h"

#include <gtest/gtest.h>

#include <atomic>
#include <mutex>

#include "core/util/error.h"
#include "tests/server/glintd/glintd_test_util.h"

namespace glint::glintd {
namespace {

using namespace glint::glintd::testing;

CameraOptions SimOptions() {
  CameraOptions o;
  o.driver = CameraDriver::kSimulated;
  o.sim_scene = SmallScene();
  return o;
}

TEST(CaptureService, CapturesOnItsOwnThread) {
  Metrics metrics;
  CaptureService service(SimOptions(), &metrics);
  CaptureRequest r;
  r.light_dir_rti = Eigen::Vector3d(0.2, 0.3, 0.9);
  const Frame f = service.Capture(r).get();
  EXPECT_EQ(f.image.cols, 96);
  EXPECT_EQ(f.image.rows, 96);
  EXPECT_EQ(f.image.channels(), 3);
  const Frame g = service.Capture(r).get();
  EXPECT_NE(f.frame_id, g.frame_id);
  const CameraStatus s = service.Status();
  EXPECT_TRUE(s.open);
  EXPECT_EQ(s.info.driver, CameraDriver::kSimulated);
  EXPECT_EQ(s.info.width, 96);
  EXPECT_EQ(s.stats.frames, 2u);
  EXPECT_EQ(metrics.camera_frames.load(), 2u);
  EXPECT_EQ(service.QueueDepth(), 0);
}

TEST(CaptureService, BadRequestsAreInputErrorsNotCameraErrors) {
  Metrics metrics;
  CaptureService service(SimOptions(), &metrics);
  EXPECT_THROW(service.Capture(CaptureRequest{}).get(), InputError);  // the simulated camera needs the light
  EXPECT_EQ(metrics.camera_errors.load(), 0u);
  CameraSettings bad;
  bad.exposure_us = -1;
  EXPECT_THROW(service.Apply(bad).get(), InputError);
  CameraSettings ok;
  ok.exposure_us = 5000;
  ok.gain_db = 3;
  service.Apply(ok).get();
  EXPECT_EQ(service.Status().exposure_us, 5000);
  EXPECT_EQ(service.Status().gain_db, 3);
}

TEST(CaptureService, AMissingCameraIsReportedAndRetried) {
  Metrics metrics;
  CameraOptions o;
  o.driver = CameraDriver::kV4l2;
  o.device_id = "/dev/video-glintd-test-missing";
  std::mutex mu;
  std::vector<std::string> errors;
  CaptureService service(o, &metrics, [&](const std::string& e) {
    std::lock_guard<std::mutex> lock(mu);
    errors.push_back(e);
  });
  EXPECT_THROW(service.Capture(CaptureRequest{}).get(), CameraError);
  EXPECT_THROW(service.Capture(CaptureRequest{}).get(), CameraError);  // tried again, still missing
  const CameraStatus s = service.Status();
  EXPECT_FALSE(s.open);
  EXPECT_NE(s.last_error.find("cannot open the v4l2 camera"), std::string::npos) << s.last_error;
  EXPECT_EQ(metrics.camera_errors.load(), 2u);
  std::lock_guard<std::mutex> lock(mu);
  EXPECT_GE(errors.size(), 3u);  // the open at start, then each capture
}

}  // namespace
}  // namespace glint::glintd
