// glintd against Aravis' standalone fake GigE Vision camera (arv-fake-gv-camera-0.8 -i
// 127.0.0.1, its own process speaking GVCP/GVSP over UDP, as a real camera would), both
// as subprocesses: the camera opened by its device id with its defaults at full sensor
// size (2048 x 2048 Mono16), a session captured in each acquisition mode (the daemon
// restarted per mode on the same data folder). Holds the ctest resource lock
// "gige_fake_camera" (the fake binds the fixed GVCP port 3956).
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <sys/wait.h>
#include <thread>

#include <opencv2/imgcodecs.hpp>

#include "server/camera/aravis_camera.h"
#include "tests/server/glintd/daemon_process.h"
#include "tests/server/glintd/glintd_test_util.h"

namespace glint::glintd {
namespace {

using namespace glint::glintd::testing;
using proto::Json;

constexpr int kSensor = 2048;  // the fake's sensor: 2048 x 2048

// The small demo scene seen by the fake's full sensor (its frames are Aravis' own
// pattern, not a render: the session runs, the fit is not judged here).
std::string FullSensorSceneJson() {
  std::string s = SmallSceneJson();
  const std::string from = "\"width\": 96, \"height\": 96";
  s.replace(s.find(from), from.size(), "\"width\": 2048, \"height\": 2048");
  return s;
}

bool PeerAnswers(const std::string& serial) {
  const auto found = DiscoverAravisCameras({"127.0.0.1"});
  return !found.empty() && found[0].serial == serial;
}

// Waits for the reopened session to finish replaying its stored photos.
Json WaitReady(httplib::Client& c, const std::string& path) {
  Json s;
  for (int i = 0; i < 1200; ++i) {
    s = JsonOf(c.Get(path.c_str()));
    if (s.value("state", "") == "ready") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return s;
}

TEST(StandaloneGige, SessionThroughGlintdInEveryAcquisitionMode) {
  if (!std::filesystem::exists(ARV_FAKE_GV_CAMERA)) GTEST_SKIP() << ARV_FAKE_GV_CAMERA << " is not installed";
  if (!DiscoverAravisCameras({"127.0.0.1"}).empty()) GTEST_SKIP() << "another GigE Vision peer answers on 127.0.0.1";
  const std::string serial = "SA" + std::to_string(::getpid() % 100000);
  Daemon fake({"-i", "127.0.0.1", "-s", serial}, {}, ARV_FAKE_GV_CAMERA);
  bool up = false;
  for (int i = 0; i < 100 && !(up = PeerAnswers(serial)); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  if (!up) GTEST_SKIP() << "the standalone fake camera did not answer on 127.0.0.1:3956 (port in use?)";

  TempDir dir("standalone-gige");
  WriteText(dir.File("scene.json"), FullSensorSceneJson());
  // Streaming at full size sends 200 MB/s of UDP that a loaded machine partly drops: a
  // little more time to find a complete frame.
  WriteText(dir.File("glintd.json"), R"({"camera": {"frame_timeout_ms": 6000}})");
  const std::string id = "Aravis-Fake-" + serial;  // by device id, as an operator names it
  int photos = 0;
  for (const std::string mode : {"triggered", "single-frame", "streaming"}) {
    SCOPED_TRACE(mode);
    Daemon d({"--config", dir.File("glintd.json"), "--port", "0", "--data-dir", dir.File("data"), "--demo-scene",
              dir.File("scene.json"), "--planner-candidates", "40", "--min-free-mb", "0", "--camera", "aravis",
              "--camera-id", id, "--acquisition", mode, "--tokens", std::string("operator:") + kOperatorToken});
    const int port = d.Port();
    ASSERT_GT(port, 0);
    httplib::Client c("127.0.0.1", port);
    c.set_read_timeout(120, 0);
    if (photos == 0) {
      auto r = c.Post("/api/v1/sessions", Bearer(kOperatorToken), R"({"source": "demo", "id": "gige"})", "application/json");
      ASSERT_EQ(r->status, 201) << r->body;
    }
    ASSERT_EQ(WaitReady(c, "/api/v1/sessions/gige")["state"], "ready");
    for (int shot = 0; shot < 2; ++shot) {
      const double a = 0.7 * (photos + 1);
      const std::string body =
          Json{{"light_dir_rti", {0.5 * std::cos(a), 0.5 * std::sin(a), std::sqrt(0.75)}}}.dump();
      auto cap = c.Post("/api/v1/sessions/gige/capture?wait=fit", Bearer(kOperatorToken), body, "application/json");
      // A frame whose packets a loaded machine dropped is the daemon's 503 camera_error,
      // which a rig retries: so does this test, twice at most.
      for (int retry = 0; retry < 2 && cap && cap->status == 503; ++retry)
        cap = c.Post("/api/v1/sessions/gige/capture?wait=fit", Bearer(kOperatorToken), body, "application/json");
      ASSERT_TRUE(cap);
      ASSERT_EQ(cap->status, 201) << cap->body;
      const Json photo = JsonOf(cap)["photo"];
      EXPECT_EQ(photo["number"], photos);
      EXPECT_EQ(photo["source"], "camera");
      EXPECT_EQ(photo["width"], kSensor);
      EXPECT_EQ(photo["height"], kSensor);
      EXPECT_EQ(photo["channels"], 1);
      EXPECT_EQ(photo["bit_depth"], 16);
      EXPECT_TRUE(photo.contains("frame"));
      EXPECT_EQ(photo["file"], std::string(photos < 10 ? "000" : "00") + std::to_string(photos) + ".tif");
      const Json timing = JsonOf(cap)["timing_ms"];
      for (const char* part : {"camera", "frame", "prepare", "store", "fit_wait"})
        EXPECT_GE(timing.value(part, -1.0), 0.0) << part << " in " << timing.dump();
      ++photos;
    }
    const Json cam = JsonOf(c.Get("/api/v1/camera"));
    EXPECT_EQ(cam["connected"], true) << cam.dump();
    EXPECT_EQ(cam["id"], id);
    EXPECT_EQ(cam["width"], kSensor);
    EXPECT_EQ(cam["height"], kSensor);
    EXPECT_EQ(cam["pixel_format"], "Mono16");
    EXPECT_EQ(cam["acquisition"], mode);
    EXPECT_EQ(cam["address"], "127.0.0.1");
    // Negotiated for the loopback (MTU 65536): the fake's largest packet, not 1400.
    EXPECT_GT(cam.value("packet_size", 0), 8000) << cam.dump();
    // The stored file is a standard image: the frame as it came, full size, 16 bit.
    auto img = c.Get(("/api/v1/sessions/gige/photos/" + std::to_string(photos - 1) + "/image").c_str());
    ASSERT_EQ(img->status, 200);
    const cv::Mat stored = cv::imdecode(cv::Mat(1, int(img->body.size()), CV_8U, img->body.data()), cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(stored.empty());
    EXPECT_EQ(stored.cols, kSensor);
    EXPECT_EQ(stored.type(), CV_16UC1);
    double lo = 0, hi = 0;
    cv::minMaxLoc(stored, &lo, &hi);
    EXPECT_LT(lo, hi) << "the fake's pattern is not constant";
    const Json s = JsonOf(c.Get("/api/v1/sessions/gige"));
    EXPECT_EQ(s["num_photos"], photos);
    EXPECT_EQ(s["fit"]["num_photos"], photos) << s.dump();
    EXPECT_FALSE(JsonOf(c.Get("/api/v1/sessions/gige/suggestions"))["suggestions"].empty());
    EXPECT_EQ(d.Term(), 0);
  }
  EXPECT_EQ(photos, 6);
}

}  // namespace
}  // namespace glint::glintd
