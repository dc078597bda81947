// The glintd program as a subprocess: --help, the SIGKILL durability test, and the
// README's scripted-rig example (curl) run exactly as the README shows it.
#include <gtest/gtest.h>

#include <atomic>
#include <csignal>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <regex>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

#include "proto/camera_json.h"
#include "proto/strict_json.h"
#include "server/glintd/store.h"
#include "tests/server/glintd/daemon_process.h"
#include "tests/server/glintd/glintd_test_util.h"

namespace glint::glintd {
namespace {

using namespace glint::glintd::testing;
using proto::Json;
namespace fs = std::filesystem;

std::vector<std::string> DaemonArgs(const TempDir& dir) {
  return {"--port", "0", "--data-dir", dir.File("data"), "--demo-scene", dir.File("scene.json"), "--planner",
          "seed-bins", "--min-free-mb", "0", "--tokens",
          std::string("operator:") + kOperatorToken + ",admin:" + kAdminToken};
}

TEST(GlintdMain, Help) {
  Daemon d({"--help"});
  const std::string text = d.ReadAll();
  EXPECT_EQ(d.Wait(), 0);
  EXPECT_NE(text.find("--data-dir"), std::string::npos) << text;
  EXPECT_NE(text.find("--tokens"), std::string::npos);
  Daemon bad({"--prot", "1"});
  EXPECT_EQ(WEXITSTATUS(bad.Wait()), 2);
}

TEST(GlintdMain, SigkillDuringUploadsLosesNothingAcknowledged) {
  TempDir dir("sigkill");
  WriteText(dir.File("scene.json"), SmallSceneJson());
  // The photos to upload: 16-bit PNGs of the small scene under a spiral of lights.
  const CaptureRenderer renderer(SmallScene());
  LightsSpec spec;
  spec.count = 40;
  spec.min_elevation_deg = 20;
  const auto lights = SceneLightDirections(spec, 3);
  std::vector<std::string> pngs;
  for (std::size_t i = 0; i < lights.size(); ++i) pngs.push_back(PngBytes(renderer.Render(lights[i], int(i)).image));

  std::map<int, std::string> acked;  // photo number -> the bytes the daemon acknowledged
  {
    Daemon d(DaemonArgs(dir));
    const int port = d.Port();
    ASSERT_GT(port, 0);
    httplib::Client c("127.0.0.1", port);
    auto r = c.Post("/api/v1/sessions", Bearer(kOperatorToken), "{\"source\": \"demo\", \"id\": \"dur\"}", "application/json");
    ASSERT_EQ(r->status, 201) << r->body;
    std::mutex mu;
    std::atomic<int> n_acked{0};
    std::atomic<bool> stop{false};
    // Two uploaders, so a request is in flight when the kill comes.
    auto uploader = [&](int start) {
      httplib::Client uc("127.0.0.1", port);
      uc.set_read_timeout(30, 0);
      for (std::size_t i = start; i < pngs.size() && !stop; i += 2) {
        auto res = uc.Post(("/api/v1/sessions/dur/photos?light=" + LightParam(lights[i])).c_str(), Bearer(kOperatorToken),
                           pngs[i], "image/png");
        if (!res) return;  // the daemon died mid-request: not acknowledged
        if (res->status != 201) {
          ADD_FAILURE() << res->status << " " << res->body;
          return;
        }
        std::lock_guard<std::mutex> lock(mu);
        acked[JsonOf(res)["photo"]["number"].get<int>()] = pngs[i];
        ++n_acked;
      }
    };
    std::thread u0(uploader, 0), u1(uploader, 1);
    while (n_acked < 7) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    d.Kill9();
    stop = true;
    u0.join();
    u1.join();
  }
  ASSERT_GE(acked.size(), 7u);
  ASSERT_LT(acked.size(), pngs.size()) << "the kill came after every upload";

  Daemon d(DaemonArgs(dir));
  const int port = d.Port();
  ASSERT_GT(port, 0);
  httplib::Client c("127.0.0.1", port);
  c.set_read_timeout(60, 0);
  // Straight after the restart, before the replay has fitted them: every acknowledged
  // photo is listed, its record and its bytes readable, and the session says how far
  // the replay is.
  std::set<int> present;
  {
    const Json s = JsonOf(c.Get("/api/v1/sessions/dur", Bearer(kOperatorToken)));
    const Json photos = JsonOf(c.Get("/api/v1/sessions/dur/photos", Bearer(kOperatorToken)));
    for (const auto& p : photos["photos"]) present.insert(p["number"].get<int>());
    for (const auto& [number, bytes] : acked) {
      ASSERT_TRUE(present.count(number)) << "acknowledged photo " << number << " is not listed right after the restart";
      auto img = c.Get(("/api/v1/sessions/dur/photos/" + std::to_string(number) + "/image").c_str());
      ASSERT_TRUE(img);
      ASSERT_EQ(img->status, 200) << "photo " << number << " right after the restart: " << img->body;
      EXPECT_EQ(img->body, bytes) << "photo " << number << " is not byte-identical after the restart";
      const Json rec = JsonOf(c.Get(("/api/v1/sessions/dur/photos/" + std::to_string(number)).c_str()));
      EXPECT_EQ(rec["sha256"], Sha256Hex(bytes));
    }
    EXPECT_EQ(s["num_photos"], present.size()) << s.dump();
    EXPECT_EQ(s["replay"]["total"], present.size()) << s.dump();
    EXPECT_LE(s["replay"]["done"].get<std::size_t>(), present.size()) << s.dump();
    std::cerr << "right after the restart: " << present.size() << " photos listed, replay " << s["replay"]["done"]
              << " of " << s["replay"]["total"] << " (state " << s["state"] << ")\n";
  }
  Json s;
  for (int i = 0; i < 1200; ++i) {
    s = JsonOf(c.Get("/api/v1/sessions/dur"));
    if (s.value("state", "") == "ready" && s["fit"].is_object() && s["fit"]["num_photos"] == s["num_photos"]) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_EQ(s["state"], "ready") << s.dump();
  const Json photos = JsonOf(c.Get("/api/v1/sessions/dur/photos"));
  std::set<int> after_replay;
  for (const auto& p : photos["photos"]) after_replay.insert(p["number"].get<int>());
  EXPECT_EQ(after_replay, present) << "the replay changed the photo list";
  for (const auto& [number, bytes] : acked) {
    ASSERT_TRUE(present.count(number)) << "acknowledged photo " << number << " is missing after SIGKILL";
    auto img = c.Get(("/api/v1/sessions/dur/photos/" + std::to_string(number) + "/image").c_str());
    ASSERT_EQ(img->status, 200);
    EXPECT_EQ(img->body, bytes) << "photo " << number << " is not byte-identical after the restart";
    const Json rec = JsonOf(c.Get(("/api/v1/sessions/dur/photos/" + std::to_string(number)).c_str()));
    EXPECT_EQ(rec["sha256"], Sha256Hex(bytes));
  }
  // At most the requests in flight were stored without being acknowledged.
  EXPECT_LE(present.size(), acked.size() + 2);
  // Every stored photo was replayed into the fit, none had a problem.
  EXPECT_EQ(s["fit"]["num_photos"], present.size()) << s.dump();
  EXPECT_EQ(s["replay"]["done"], present.size());
  EXPECT_TRUE(s["replay"]["problems"].empty()) << s.dump();
  // No temporary or half-written file is left in the photo folder.
  for (const auto& e : fs::directory_iterator(dir.File("data/sessions/dur/photos"))) {
    const std::string name = e.path().filename().string();
    EXPECT_TRUE(e.path().extension() == ".png" || e.path().extension() == ".json") << name;
  }
  const auto after = c.Get("/api/v1/sessions/dur/coverage");
  EXPECT_EQ(after->status, 200);
  EXPECT_LT(JsonOf(after)["area_fraction"]["none"].get<double>(), 0.5);
}

// The camera path: a frame enters the fit from memory while it is encoded and stored;
// only durable photos are acknowledged, so a SIGKILL loses none of the acknowledged ones.
TEST(GlintdMain, SigkillDuringCapturesLosesNothingAcknowledged) {
  TempDir dir("sigkill-capture");
  WriteText(dir.File("scene.json"), SmallSceneJson());
  LightsSpec spec;
  spec.count = 40;
  spec.min_elevation_deg = 20;
  const auto lights = SceneLightDirections(spec, 5);
  std::map<int, std::string> acked;  // photo number -> the sha256 the 201 reported
  {
    Daemon d(DaemonArgs(dir));
    const int port = d.Port();
    ASSERT_GT(port, 0);
    httplib::Client c("127.0.0.1", port);
    auto r = c.Post("/api/v1/sessions", Bearer(kOperatorToken), "{\"source\": \"demo\", \"id\": \"cap\"}", "application/json");
    ASSERT_EQ(r->status, 201) << r->body;
    std::mutex mu;
    std::atomic<int> n_acked{0};
    std::atomic<bool> stop{false};
    // Two rigs capturing, so a capture is in flight (fitted, not yet durable) when the kill comes.
    auto rig = [&](int start) {
      httplib::Client rc("127.0.0.1", port);
      rc.set_read_timeout(30, 0);
      for (std::size_t i = start; i < lights.size() && !stop; i += 2) {
        const Json body{{"light_dir_rti", {lights[i].x(), lights[i].y(), lights[i].z()}}};
        auto res = rc.Post("/api/v1/sessions/cap/capture", Bearer(kOperatorToken), body.dump(), "application/json");
        if (!res) return;  // the daemon died mid-request: not acknowledged
        if (res->status != 201) {
          ADD_FAILURE() << res->status << " " << res->body;
          return;
        }
        const Json photo = JsonOf(res)["photo"];
        std::lock_guard<std::mutex> lock(mu);
        acked[photo["number"].get<int>()] = photo["sha256"].get<std::string>();
        ++n_acked;
      }
    };
    std::thread r0(rig, 0), r1(rig, 1);
    while (n_acked < 7) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    d.Kill9();
    stop = true;
    r0.join();
    r1.join();
  }
  ASSERT_GE(acked.size(), 7u);
  ASSERT_LT(acked.size(), lights.size()) << "the kill came after every capture";

  Daemon d(DaemonArgs(dir));
  const int port = d.Port();
  ASSERT_GT(port, 0);
  httplib::Client c("127.0.0.1", port);
  c.set_read_timeout(60, 0);
  Json s;
  for (int i = 0; i < 1200; ++i) {
    s = JsonOf(c.Get("/api/v1/sessions/cap"));
    if (s.value("state", "") == "ready" && s["fit"].is_object() && s["fit"]["num_photos"] == s["num_photos"]) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_EQ(s["state"], "ready") << s.dump();
  std::set<int> present;
  const Json listed = JsonOf(c.Get("/api/v1/sessions/cap/photos"));
  for (const auto& p : listed["photos"]) present.insert(p["number"].get<int>());
  for (const auto& [number, sha] : acked) {
    ASSERT_TRUE(present.count(number)) << "acknowledged capture " << number << " is missing after SIGKILL";
    auto img = c.Get(("/api/v1/sessions/cap/photos/" + std::to_string(number) + "/image").c_str());
    ASSERT_EQ(img->status, 200);
    EXPECT_EQ(img->get_header_value("Content-Type"), "image/tiff");
    EXPECT_EQ(Sha256Hex(img->body), sha) << "capture " << number << " changed after the restart";
    const cv::Mat decoded = cv::imdecode(cv::Mat(1, int(img->body.size()), CV_8U, img->body.data()), cv::IMREAD_UNCHANGED);
    EXPECT_EQ(decoded.cols, 96);
    EXPECT_EQ(decoded.depth(), CV_16U);
  }
  EXPECT_LE(present.size(), acked.size() + 2);
  EXPECT_EQ(s["fit"]["num_photos"], present.size()) << s.dump();
  EXPECT_TRUE(s["replay"]["problems"].empty()) << s.dump();
  for (const auto& e : fs::directory_iterator(dir.File("data/sessions/cap/photos"))) {
    const std::string name = e.path().filename().string();
    EXPECT_TRUE(e.path().extension() == ".tif" || e.path().extension() == ".json") << name;
  }
}

// The README's scripted-rig example, extracted from README.md and run with bash.
TEST(GlintdMain, ReadmeRigExampleRunsAsShown) {
  if (std::system("command -v curl > /dev/null 2>&1") != 0) GTEST_SKIP() << "curl is not installed";
  std::ifstream readme(std::string(GLINT_SOURCE_DIR) + "/README.md");
  ASSERT_TRUE(readme) << "README.md not found";
  std::string text((std::istreambuf_iterator<char>(readme)), std::istreambuf_iterator<char>());
  const std::string begin = "<!-- rig-example:begin -->\n```sh\n", end = "```\n<!-- rig-example:end -->";
  const auto a = text.find(begin), b = text.find(end);
  ASSERT_NE(a, std::string::npos) << "README.md has no rig example block";
  ASSERT_NE(b, std::string::npos);
  const std::string script = text.substr(a + begin.size(), b - a - begin.size());

  TempDir dir("rig");
  WriteText(dir.File("scene.json"), SmallSceneJson());
  // The rig's capture folder: photos and an .lp file, as `glint simulate` writes them.
  Scene scene = SmallScene();
  scene.lights.count = 6;
  const SimulatedCapture cap = Simulate(scene);
  WriteCapture(cap, dir.File("capture"));
  proto::WriteCameraFile(dir.File("capture/camera.json"), cap.camera);
  WriteText(dir.File("rig.sh"), script);
  Daemon d(DaemonArgs(dir));
  const int port = d.Port();
  ASSERT_GT(port, 0);
  const std::string cmd = "cd " + dir.path + " && GLINTD=http://127.0.0.1:" + std::to_string(port) +
                          " TOKEN=" + kOperatorToken + " CAPTURE=capture bash -euo pipefail rig.sh > rig.log 2>&1";
  const int rc = std::system(cmd.c_str());
  std::ifstream log(dir.File("rig.log"));
  const std::string out((std::istreambuf_iterator<char>(log)), std::istreambuf_iterator<char>());
  ASSERT_EQ(rc, 0) << out;
  EXPECT_TRUE(fs::exists(dir.File("rig-model.ply"))) << out;
  EXPECT_GT(fs::file_size(dir.File("rig-model.ply")), 10000u);
  httplib::Client c("127.0.0.1", port);
  const Json photos = JsonOf(c.Get("/api/v1/sessions/rig-1/photos"));
  EXPECT_EQ(photos["photos"].size(), 6u) << out;
  const int status = d.Term();
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "SIGTERM did not stop glintd cleanly: " << status;
}

}  // namespace
}  // namespace glint::glintd
