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
#include "tests/server/glintd/glintd_test_util.h"

namespace glint::glintd {
namespace {

using namespace glint::glintd::testing;
using proto::Json;
namespace fs = std::filesystem;

// A glintd child process; its stdout is read until it says where it listens.
class Daemon {
 public:
  explicit Daemon(std::vector<std::string> args, std::vector<std::string> env = {}) {
    int out[2];
    EXPECT_EQ(::pipe(out), 0);
    pid_ = ::fork();
    if (pid_ == 0) {
      ::dup2(out[1], 1);
      ::close(out[0]);
      ::close(out[1]);
      for (const auto& e : env) ::putenv(const_cast<char*>(e.c_str()));
      std::vector<char*> argv;
      static std::string bin = GLINTD_BINARY;
      argv.push_back(bin.data());
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(bin.c_str(), argv.data());
      ::_exit(127);
    }
    ::close(out[1]);
    fd_ = out[0];
  }
  ~Daemon() {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      Wait();
    }
    if (fd_ >= 0) ::close(fd_);
  }
  // The port from "glintd: listening on http://127.0.0.1:PORT"; -1 if it exits first.
  int Port() {
    std::string text;
    char buf[256];
    const std::regex re("listening on http://127\\.0\\.0\\.1:([0-9]+)");
    std::smatch m;
    while (!std::regex_search(text, m, re)) {
      const ssize_t n = ::read(fd_, buf, sizeof buf);
      if (n <= 0) return -1;
      text.append(buf, n);
    }
    return std::stoi(m[1]);
  }
  // SIGTERM: the daemon stops gracefully; returns the exit status.
  int Term() {
    ::kill(pid_, SIGTERM);
    return Wait();
  }
  void Kill9() {
    ::kill(pid_, SIGKILL);
    Wait();
  }
  int Wait() {
    int status = 0;
    if (pid_ > 0) ::waitpid(pid_, &status, 0);
    pid_ = -1;
    return status;
  }
  std::string ReadAll() {
    std::string text;
    char buf[4096];
    ssize_t n;
    while ((n = ::read(fd_, buf, sizeof buf)) > 0) text.append(buf, n);
    return text;
  }

 private:
  pid_t pid_ = -1;
  int fd_ = -1;
};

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
