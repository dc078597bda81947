// glintd's request path in process (GlintdServer::HandleRawRequest: httplib's parser, the
// routes, auth, every handler), no socket. Two targets from this file:
//   http_multipart (GLINT_FUZZ_MULTIPART): the input is the body of a multipart photo
//     upload (POST .../photos, boundary "glintfuzz"): the form parser, part names, the
//     meta part's JSON, the image part's decoding;
//   http_path_query: the input's first byte picks the method (GET, POST, PUT, DELETE), the
//     rest of its first line is the request target (path and query), the remainder the
//     body: path parameters (session ids, photo numbers), queries, URL decoding.
// A finding is a crash, a sanitizer report, a 5xx answer (insufficient storage, a camera
// or fit timeout aside: not input's fault) or an error answer that is not well-formed
// UTF-8 JSON naming a code. Requests that stream (.../events) or wait (?wait=fit), and
// those that start background work without bound (creating or deleting sessions,
// alignment jobs, captures) are left out: they are tested over HTTP elsewhere.
#include <opencv2/imgcodecs.hpp>

#include <filesystem>
#include <fstream>
#include <memory>

#include "core/sim/simulator.h"
#include "proto/scene_json.h"
#include "proto/strict_json.h"
#include "server/glintd/server.h"
#include "tests/fuzz/fuzz_target.h"

namespace {

namespace fs = std::filesystem;
constexpr const char* kToken = "fuzz-operator-token-0123456789";

const char* kScene = R"({"version": 1, "seed": 3,
  "mesh": {"builtin": "bumpy_sphere", "subdivisions": 1, "radius": 1.0},
  "material": {"type": "patches", "axis": "y", "bands": 1, "materials": [
    {"kd": 0.6, "color": [1.0, 0.6, 0.4], "ks": 0.3, "shininess": 30}]},
  "camera": {"width": 16, "height": 16, "hfov_deg": 30},
  "lights": {"pattern": "spiral", "count": 4, "min_elevation_deg": 20},
  "effects": {"quantization": {"bits": 16}}})";

// One daemon for the process: a session "s1" (the demo scene) with one photo.
glint::glintd::GlintdServer& Daemon() {
  static std::unique_ptr<glint::glintd::GlintdServer> server;
  if (server) return *server;
  const fs::path dir = fs::temp_directory_path() / ("glint-fuzz-http-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  { std::ofstream(dir / "scene.json") << kScene; }
  glint::glintd::GlintdOptions o;
  o.port = 0;
  o.data_dir = (dir / "data").string();
  o.demo_scene_file = (dir / "scene.json").string();
  o.planner_candidates = 8;
  o.http_threads = 4;
  o.min_free_bytes = 0;
  o.max_photo_bytes = 1 << 20;
  o.max_mesh_bytes = 1 << 20;
  o.background_converge = false;
  o.auth.tokens = {{kToken, glint::glintd::Role::kAdmin, "fuzz"}};
  server = std::make_unique<glint::glintd::GlintdServer>(o);
  server->Start();
  const std::string auth = std::string("Authorization: Bearer ") + kToken + "\r\n";
  const std::string create = R"({"source": "demo", "id": "s1"})";
  server->HandleRawRequest("POST /api/v1/sessions HTTP/1.1\r\nHost: f\r\n" + auth +
                           "Content-Type: application/json\r\nContent-Length: " + std::to_string(create.size()) +
                           "\r\n\r\n" + create);
  const glint::Scene scene = glint::proto::SceneFromJson(glint::proto::ParseJson(kScene, "scene"), "", "scene");
  std::vector<uchar> png;
  cv::imencode(".png", glint::CaptureRenderer(scene).Render(Eigen::Vector3d(0, 0, 1), 0).image, png);
  server->HandleRawRequest("POST /api/v1/sessions/s1/photos?light=0,0,1 HTTP/1.1\r\nHost: f\r\n" + auth +
                           "Content-Type: image/png\r\nContent-Length: " + std::to_string(png.size()) + "\r\n\r\n" +
                           std::string(png.begin(), png.end()));
  std::atexit([] { server.reset(); });
  return *server;
}

// What a request may not do here (see the top).
bool LeftOut(const std::string& method, const std::string& target) {
  const std::string path = target.substr(0, target.find('?'));
  if (target.find("events") != std::string::npos || target.find("wait") != std::string::npos) return true;
  if (target.find("align") != std::string::npos || target.find("capture") != std::string::npos) return true;
  if (target.find("preview") != std::string::npos) return true;
  if (method == "POST" && path.find("/sessions/") == std::string::npos) return true;  // new sessions
  if (method == "DELETE" && path.find("/photos/") == std::string::npos) return true;  // session deletes
  return target.find('%') != std::string::npos && method != "GET";  // %-encoded routes: GET only
}

void CheckAnswer(const std::string& answer) {
  if (answer.empty()) return;  // the request did not parse as HTTP: httplib closes the connection
  int status = 0;
  if (std::sscanf(answer.c_str(), "HTTP/1.1 %d", &status) != 1) return;
  const std::size_t head = answer.find("\r\n\r\n");
  const std::string body = head == std::string::npos ? "" : answer.substr(head + 4);
  if (status >= 500 && status != 503 && status != 504 && status != 507) {
    std::fprintf(stderr, "http: answered %d: %s\n", status, body.substr(0, 400).c_str());
    std::abort();
  }
  if (status >= 400 && answer.find("Content-Type: application/json") != std::string::npos) {
    const auto j = glint::proto::Json::parse(body, nullptr, false);
    if (!glint::proto::IsValidUtf8(body) || j.is_discarded() || !j.contains("error") ||
        !j["error"].contains("code")) {
      std::fprintf(stderr, "http: an error answer that is not a JSON error: %s\n", body.substr(0, 400).c_str());
      std::abort();
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string input = glint::fuzz::AsString(data, size);
  const std::string auth = std::string("Authorization: Bearer ") + kToken + "\r\n";
  std::string request;
#ifdef GLINT_FUZZ_MULTIPART
  request = "POST /api/v1/sessions/s1/photos HTTP/1.1\r\nHost: f\r\n" + auth +
            "Content-Type: multipart/form-data; boundary=glintfuzz\r\nContent-Length: " + std::to_string(input.size()) +
            "\r\n\r\n" + input;
#else
  if (input.empty()) return 0;
  static const char* kMethods[] = {"GET", "POST", "PUT", "DELETE"};
  const std::string method = kMethods[static_cast<unsigned char>(input[0]) % 4];
  const std::size_t eol = input.find('\n', 1);
  const std::string target = input.substr(1, eol == std::string::npos ? std::string::npos : eol - 1);
  const std::string body = eol == std::string::npos ? "" : input.substr(eol + 1);
  if (target.empty() || target[0] != '/' || target.find_first_of(" \r\n") != std::string::npos) return 0;
  if (LeftOut(method, target)) return 0;
  request = method + " " + target + " HTTP/1.1\r\nHost: f\r\n" + auth + "Content-Type: application/json\r\n" +
            "Content-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body;
#endif
  glint::fuzz::ExpectOnlyInputErrors("http", [&] { CheckAnswer(Daemon().HandleRawRequest(request)); });
  return 0;
}
