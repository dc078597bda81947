// A full glintd session with `--camera aravis` against Aravis' fake GigE Vision camera
// on 127.0.0.1 (ArvGvFakeCamera in this process), its frames filled by the simulator:
// the demo scene rendered under the light the test's "rig" last set. Holds the ctest
// resource lock "gige_fake_camera" (the fake binds the fixed GVCP port 3956).
#include <arv.h>
#include <gtest/gtest.h>

#include <cstring>
#include <mutex>

#include "core/sim/simulator.h"
#include "server/camera/aravis_camera.h"
#include "server/glintd/server.h"
#include "tests/server/glintd/glintd_test_util.h"

namespace glint::glintd {
namespace {

using namespace glint::glintd::testing;
using proto::Json;

// The lamp as the rig last reported it; the fake camera's sensor sees the scene under it.
std::mutex g_light_mu;
Eigen::Vector3d g_light = Eigen::Vector3d::UnitZ();
int g_frame = 0;

const CaptureRenderer& Renderer() {
  static const CaptureRenderer r(SmallScene());
  return r;
}

// Fills the fake camera's Mono16 buffer with the simulated photo's green channel.
void FillFromSimulator(ArvBuffer* buffer, void* fake_camera, guint32, guint32, ArvPixelFormat format) {
  const size_t size = arv_fake_camera_get_payload(static_cast<ArvFakeCamera*>(fake_camera));
  auto* data = static_cast<uint8_t*>(const_cast<void*>(arv_buffer_get_data(buffer, nullptr)));
  const int w = arv_buffer_get_image_width(buffer), h = arv_buffer_get_image_height(buffer);
  const int x0 = arv_buffer_get_image_x(buffer), y0 = arv_buffer_get_image_y(buffer);
  if (format != ARV_PIXEL_FORMAT_MONO_16 || static_cast<size_t>(w) * h * 2 > size) return;
  Eigen::Vector3d light;
  int index;
  {
    std::lock_guard<std::mutex> lock(g_light_mu);
    light = g_light;
    index = g_frame++;
  }
  cv::Mat img = Renderer().Render(light, index).image;  // 96x96 BGR, 16 bit
  if (img.depth() != CV_16U) img.convertTo(img, CV_16U, 257.0);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int sx = x0 + x, sy = y0 + y;
      const uint16_t g = sx < img.cols && sy < img.rows ? img.at<cv::Vec3w>(sy, sx)[1] : 0;
      std::memcpy(data + (static_cast<size_t>(y) * w + x) * 2, &g, 2);
    }
}

TEST(AravisSession, FullSessionWithTheFakeGigeCamera) {
  const std::string serial = "GLINTD" + std::to_string(::getpid() % 100000);
  ArvGvFakeCamera* fake = arv_gv_fake_camera_new("127.0.0.1", serial.c_str());
  if (!fake || !arv_gv_fake_camera_is_running(fake)) {
    if (fake) g_object_unref(fake);
    GTEST_SKIP() << "cannot run Aravis' fake GigE camera on 127.0.0.1:3956 (port in use?)";
  }
  ArvFakeCamera* fc = arv_gv_fake_camera_get_fake_camera(fake);
  arv_fake_camera_set_fill_pattern(fc, FillFromSimulator, fc);
  const auto found = DiscoverAravisCameras({"127.0.0.1"});
  if (found.empty() || found[0].serial != serial) {
    g_object_unref(fake);
    GTEST_SKIP() << "the GigE Vision peer on 127.0.0.1 is not this test's fake camera";
  }
  {
    TempDir dir("aravis");
    WriteText(dir.File("scene.json"), SmallSceneJson());
    GlintdOptions o;
    o.port = 0;
    o.data_dir = dir.File("data");
    o.demo_scene_file = dir.File("scene.json");
    o.min_free_bytes = 0;
    o.planner_candidates = 40;
    o.camera.driver = CameraDriver::kAravis;
    o.camera.device_id = "127.0.0.1";
    o.camera.pixel_format = PixelFormat::kMono16;
    o.camera.roi = Roi{0, 0, 96, 96};  // the demo scene's camera
    o.camera.frame_timeout_ms = 3000;
    o.auth.tokens = {{kOperatorToken, Role::kOperator, "rig"}};
    GlintdServer server(o);
    const int port = server.StartInBackground();
    httplib::Client c("127.0.0.1", port);
    c.set_read_timeout(120, 0);
    auto r = c.Post("/api/v1/sessions", Bearer(kOperatorToken), "{\"source\": \"demo\", \"id\": \"gige\"}",
                    "application/json");
    ASSERT_EQ(r->status, 201) << r->body;
    LightsSpec spec;
    spec.count = 8;
    spec.min_elevation_deg = 20;
    std::vector<double> covered;
    for (const auto& l : SceneLightDirections(spec, 9)) {
      {
        std::lock_guard<std::mutex> lock(g_light_mu);
        g_light = l;  // the rig moves the lamp, then asks for a photo
      }
      const std::string body = Json{{"light_dir_rti", {l.x(), l.y(), l.z()}}}.dump();
      auto cap = c.Post("/api/v1/sessions/gige/capture?wait=fit", Bearer(kOperatorToken), body, "application/json");
      // An incomplete frame (UDP packets lost on a loaded machine, even on loopback) is the
      // daemon's 503 camera_error, which a rig retries: so does this one, twice at most.
      for (int retry = 0; retry < 2 && cap && cap->status == 503 &&
                          cap->body.find("incomplete frame") != std::string::npos;
           ++retry)
        cap = c.Post("/api/v1/sessions/gige/capture?wait=fit", Bearer(kOperatorToken), body, "application/json");
      ASSERT_EQ(cap->status, 201) << cap->body;
      const Json photo = JsonOf(cap)["photo"];
      EXPECT_EQ(photo["source"], "camera");
      EXPECT_EQ(photo["channels"], 1);
      EXPECT_EQ(photo["bit_depth"], 16);
      EXPECT_TRUE(photo.contains("frame"));
      covered.push_back(1.0 - JsonOf(c.Get("/api/v1/sessions/gige/coverage"))["area_fraction"]["none"].get<double>());
    }
    EXPECT_GT(covered.back(), 0.7);
    EXPECT_GT(covered.back(), covered.front());
    const Json cam = JsonOf(c.Get("/api/v1/camera"));
    EXPECT_EQ(cam["driver"], "aravis");
    EXPECT_EQ(cam["width"], 96);
    EXPECT_GE(cam["frames"].get<int>(), 8);
    EXPECT_FALSE(JsonOf(c.Get("/api/v1/sessions/gige/suggestions"))["suggestions"].empty());
    auto ply = c.Get("/api/v1/sessions/gige/model.ply");
    EXPECT_EQ(ply->status, 200);
    EXPECT_GT(ply->body.size(), 10000u);
    const std::string metrics = c.Get("/metrics")->body;
    EXPECT_NE(metrics.find("glintd_camera_frames_total 8\n"), std::string::npos) << metrics;
  }
  g_object_unref(fake);
}

}  // namespace
}  // namespace glint::glintd
