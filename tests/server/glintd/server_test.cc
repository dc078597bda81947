// glintd over real HTTP on 127.0.0.1: the server in-process on an ephemeral port, a
// real client (httplib::Client). A full session with the simulated camera, uploads,
// auth refusals, the catalogue of bad requests, a full disk, a failing disk, events.
#include "server/glintd/server.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cerrno>
#include <filesystem>
#include <thread>

#include "core/fit/model_io.h"
#include "core/mesh/mesh_io.h"
#include "core/sim/simulator.h"
#include "proto/api_json.h"
#include "proto/camera_json.h"
#include "tests/server/glintd/glintd_http_test.h"
#include "tests/server/glintd/glintd_test_util.h"

namespace glint::glintd {
namespace {

using namespace glint::glintd::testing;
using proto::Json;
namespace fs = std::filesystem;

class GlintdServerTest : public GlintdHttpTest<> {
 protected:
  void SetUp() override {
    SetUpDaemon("server", SmallSceneJson());
    options_.http_threads = 8;
    options_.max_photo_bytes = 1 << 20;
    options_.max_mesh_bytes = 2 << 20;
    options_.event_keepalive_ms = 200;
    options_.auth.tokens.push_back({kAdminToken, Role::kAdmin, "lead"});
    read_timeout_s_ = 180;
    write_timeout_s_ = 60;
  }
  // Creates a demo session and returns its JSON.
  Json CreateDemo(const std::string& id) {
    auto c = Client();
    auto r = c.Post("/api/v1/sessions", Bearer(kOperatorToken), Json{{"source", "demo"}, {"id", id}}.dump(),
                    "application/json");
    EXPECT_TRUE(r);
    if (!r) return Json();
    EXPECT_EQ(r->status, 201) << r->body;
    return JsonOf(r);
  }
  // A photo of the small scene under a light, as 16-bit PNG bytes.
  std::string RenderPng(const Eigen::Vector3d& light, int index) {
    static const CaptureRenderer renderer(SmallScene());
    return PngBytes(renderer.Render(light, index).image);
  }
};

std::vector<Eigen::Vector3d> Lights(int n) {
  LightsSpec spec;
  spec.pattern = LightPattern::kSpiral;
  spec.count = n;
  spec.min_elevation_deg = 20;
  return SceneLightDirections(spec, 5);
}

double CoveredFraction(const Json& coverage) {
  return 1.0 - coverage["area_fraction"]["none"].get<double>();
}

TEST_F(GlintdServerTest, FullSessionWithTheSimulatedCamera) {
  StartServer();
  auto c = Client();
  const Json created = CreateDemo("demo-1");
  EXPECT_EQ(created["state"], "ready");
  EXPECT_EQ(created["mesh"]["vertices"], 642);
  EXPECT_EQ(created["camera"]["width"], 96);

  // Listen to the event stream while capturing.
  std::string events;
  std::mutex events_mu;
  std::atomic<bool> stop_events{false};
  std::thread listener([&] {
    httplib::Client ec("127.0.0.1", port_);
    ec.set_read_timeout(5, 0);
    while (!stop_events) {
      ec.Get("/api/v1/sessions/demo-1/events?since=0", [&](const char* data, size_t n) {
        std::lock_guard<std::mutex> lock(events_mu);
        events.append(data, n);
        return !stop_events.load();
      });
    }
  });

  std::vector<double> covered;
  const auto lights = Lights(10);
  for (std::size_t i = 0; i < lights.size(); ++i) {
    const Json body{{"light_dir_rti", {lights[i].x(), lights[i].y(), lights[i].z()}}};
    auto r = c.Post("/api/v1/sessions/demo-1/capture?wait=fit", Bearer(kOperatorToken), body.dump(), "application/json");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 201) << r->body;
    const Json j = JsonOf(r);
    EXPECT_EQ(j["photo"]["number"], static_cast<int>(i));
    EXPECT_EQ(j["photo"]["source"], "camera");
    EXPECT_EQ(j["photo"]["bit_depth"], 16);
    EXPECT_EQ(j["session"]["fit"]["num_photos"], static_cast<int>(i + 1));
    auto cov = c.Get("/api/v1/sessions/demo-1/coverage");
    ASSERT_EQ(cov->status, 200) << cov->body;
    covered.push_back(CoveredFraction(JsonOf(cov)));
  }
  // Coverage rises: from almost nothing after one photo to most of the visible area.
  EXPECT_LT(covered.front(), 0.2);
  EXPECT_GT(covered.back(), 0.8);
  EXPECT_GT(covered.back(), covered[2]);
  const Json session = JsonOf(c.Get("/api/v1/sessions/demo-1"));
  EXPECT_EQ(session["num_photos"], 10);
  EXPECT_GT(session["fit"]["rms_residual"].get<double>(), 0);
  EXPECT_LT(session["fit"]["rms_residual"].get<double>(), 0.05);

  const Json sugg = JsonOf(c.Get("/api/v1/sessions/demo-1/suggestions"));
  ASSERT_FALSE(sugg["suggestions"].empty()) << sugg.dump();
  for (const auto& s : sugg["suggestions"]) {
    EXPECT_GE(s["elevation_deg"].get<double>(), options_.min_elevation_deg - 1e-9);
    EXPECT_NEAR(proto::AsVec3(s["light_dir_rti"], "s").norm(), 1.0, 1e-9);
  }

  const Json lights_json = JsonOf(c.Get("/api/v1/sessions/demo-1/lights"));
  ASSERT_EQ(lights_json["lights"].size(), 10u);
  EXPECT_NEAR(lights_json["lights"][3]["light_dir_rti"][2].get<double>(), lights[3].z(), 1e-9);

  // Export: PLY and JSON.
  auto ply = c.Get("/api/v1/sessions/demo-1/model.ply");
  ASSERT_EQ(ply->status, 200);
  WriteText(dir_->File("model.ply"), ply->body);
  const ModelFile mf = ReadModelPly(dir_->File("model.ply"));
  ASSERT_EQ(mf.model.size(), 642u);
  int well = 0;
  for (const auto& m : mf.model) well += m.coverage == Coverage::kWellDetermined || m.coverage == Coverage::kSpecular ||
                                         m.coverage == Coverage::kDiffuse;
  EXPECT_GT(well, 150);  // of about 300 the camera sees
  const Json model = JsonOf(c.Get("/api/v1/sessions/demo-1/model.json"));
  EXPECT_EQ(model["format"], "glint-model");
  EXPECT_EQ(model["num_vertices"], 642);
  EXPECT_EQ(model["kd"].size(), 642u);
  // The shared model by default: its materials, each vertex's, and display values for
  // every vertex (what the photos leave open inherited and flagged, never black).
  EXPECT_EQ(model["model"], "shared");
  ASSERT_FALSE(model["materials"].empty()) << model["materials"].dump();
  EXPECT_EQ(model["material"].size(), 642u);
  EXPECT_EQ(model["determined_bits"]["albedo_inherited"], 8);
  int black = 0, inherited = 0;
  for (std::size_t v = 0; v < 642; ++v) {
    black += model["display"]["kd"][v].get<double>() <= 0;
    inherited += (model["determined"][v].get<int>() & 8) != 0;
  }
  EXPECT_EQ(black, 0) << "every vertex of the connected mesh gets an albedo to show";
  EXPECT_GT(inherited, 100) << "the far side is inherited, and says so";

  // Images: the coverage map, a relit preview, a stored photo.
  for (const std::string path : {"/api/v1/sessions/demo-1/coverage.png", "/api/v1/sessions/demo-1/coverage.png?kind=uncertainty",
                                 "/api/v1/sessions/demo-1/relight.png?light=0.3,0.3,0.9", "/api/v1/sessions/demo-1/photos/4/image"}) {
    auto r = c.Get(path);
    ASSERT_EQ(r->status, 200) << path << ": " << r->body;
    const cv::Mat img = cv::imdecode(cv::Mat(1, static_cast<int>(r->body.size()), CV_8U, r->body.data()), cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(img.empty()) << path;
    EXPECT_EQ(img.cols, 96) << path;
    EXPECT_EQ(img.rows, 96) << path;
  }
  const Json pervertex = JsonOf(c.Get("/api/v1/sessions/demo-1/coverage/vertices"));
  EXPECT_EQ(pervertex["coverage"].size(), 642u);

  // Mark photo 4 bad: it moves to removed/ and the fit runs without it.
  auto del = c.Delete("/api/v1/sessions/demo-1/photos/4?wait=fit", Bearer(kOperatorToken));
  ASSERT_EQ(del->status, 200) << del->body;
  EXPECT_EQ(JsonOf(del)["session"]["fit"]["num_photos"], 9);
  EXPECT_EQ(c.Get("/api/v1/sessions/demo-1/photos/4")->status, 404);
  EXPECT_TRUE(fs::exists(options_.data_dir + "/sessions/demo-1/removed/0004.tif"));
  EXPECT_EQ(JsonOf(c.Get("/api/v1/sessions/demo-1/photos"))["photos"].size(), 9u);

  // Metrics.
  const std::string metrics = c.Get("/metrics")->body;
  EXPECT_NE(metrics.find("glintd_photos_stored_total 10\n"), std::string::npos) << metrics;
  EXPECT_NE(metrics.find("glintd_camera_frames_total 10\n"), std::string::npos) << metrics;
  EXPECT_NE(metrics.find("glintd_photos_removed_total 1\n"), std::string::npos) << metrics;
  EXPECT_NE(metrics.find("glintd_fit_seconds_count"), std::string::npos);
  EXPECT_NE(metrics.find("glintd_fit_queue_depth"), std::string::npos);

  // The event stream saw photos stored, fit updates with their error, coverage changes.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  for (;;) {
    {
      std::lock_guard<std::mutex> lock(events_mu);
      if (events.find("event: photo_removed") != std::string::npos) break;
    }
    ASSERT_LT(std::chrono::steady_clock::now(), deadline) << events;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  stop_events = true;
  listener.join();
  EXPECT_NE(events.find("event: photo_stored"), std::string::npos);
  EXPECT_NE(events.find("event: fit_updated\ndata: {"), std::string::npos);
  EXPECT_NE(events.find("\"rms_residual\""), std::string::npos);
  EXPECT_NE(events.find("event: coverage_changed"), std::string::npos);
}

// model.json, coverage and suggestions are built once per fit snapshot and shared:
// reads of one snapshot answer the same bytes, and a photo (a new snapshot) gives a
// body of the new fit, never the cached one.
TEST_F(GlintdServerTest, CachedReadBodiesFollowTheFit) {
  StartServer();
  auto c = Client();
  CreateDemo("cache-1");
  const auto lights = Lights(3);
  const auto capture = [&](const Eigen::Vector3d& l) {
    const Json body{{"light_dir_rti", {l.x(), l.y(), l.z()}}};
    auto r = c.Post("/api/v1/sessions/cache-1/capture?wait=fit", Bearer(kOperatorToken), body.dump(), "application/json");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 201) << r->body;
  };
  const auto get = [&](const std::string& route) {
    auto r = c.Get("/api/v1/sessions/cache-1/" + route);
    EXPECT_TRUE(r);
    if (!r) return std::string();
    EXPECT_EQ(r->status, 200) << r->body;
    EXPECT_EQ(r->get_header_value("Content-Type"), "application/json");
    return r->body;
  };
  capture(lights[0]);
  // The session's fit settles (the background convergence publishes snapshots too):
  // the model read is of the session's latest fit version, twice 100 ms apart.
  std::string model, coverage, suggestions;
  for (int i = 0; i < 300; ++i) {
    model = get("model.json");
    const uint64_t version = JsonOf(c.Get("/api/v1/sessions/cache-1")).at("fit").at("version").get<uint64_t>();
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    if (Json::parse(model).at("fit_version").get<uint64_t>() == version && get("model.json") == model &&
        JsonOf(c.Get("/api/v1/sessions/cache-1")).at("fit").at("version").get<uint64_t>() == version)
      break;
  }
  const Json first = Json::parse(model);
  coverage = get("coverage");
  suggestions = get("suggestions");
  EXPECT_EQ(get("model.json"), model);  // one snapshot, one body
  EXPECT_EQ(get("coverage"), coverage);
  EXPECT_EQ(get("suggestions"), suggestions);
  EXPECT_EQ(first["num_photos"], 1);

  capture(lights[1]);
  const Json session = JsonOf(c.Get("/api/v1/sessions/cache-1"));
  const Json second = Json::parse(get("model.json"));
  EXPECT_EQ(second["num_photos"], 2);
  EXPECT_GT(second["fit_version"].get<uint64_t>(), first["fit_version"].get<uint64_t>());
  EXPECT_GE(second["fit_version"].get<uint64_t>(), session["fit"]["version"].get<uint64_t>());
  EXPECT_NE(get("model.json"), model);  // the model of the new fit, not the cached body
  const Json cov = Json::parse(get("coverage"));
  EXPECT_EQ(cov["num_photos"], 2);
  EXPECT_GT(cov["version"].get<uint64_t>(), Json::parse(coverage)["version"].get<uint64_t>());
  EXPECT_EQ(Json::parse(get("suggestions"))["num_photos"], 2);
  // The session answer and the photo list follow the capture at once (read-after-write).
  EXPECT_EQ(session["num_photos"], 2);
  EXPECT_EQ(JsonOf(c.Get("/api/v1/sessions/cache-1/photos"))["photos"].size(), 2u);
  EXPECT_EQ(JsonOf(c.Get("/api/v1/sessions/cache-1/lights"))["lights"].size(), 2u);
  // The coverage maps too: one PNG per snapshot, the same bytes for each read of it.
  auto map_a = c.Get("/api/v1/sessions/cache-1/coverage.png?kind=uncertainty");
  auto map_b = c.Get("/api/v1/sessions/cache-1/coverage.png?kind=uncertainty");
  auto map_class = c.Get("/api/v1/sessions/cache-1/coverage.png");
  ASSERT_TRUE(map_a && map_b && map_class);
  ASSERT_EQ(map_a->status, 200);
  EXPECT_EQ(map_a->get_header_value("Content-Type"), "image/png");
  if (map_a->get_header_value("X-Glint-Fit-Version") == map_b->get_header_value("X-Glint-Fit-Version")) {
    EXPECT_EQ(map_a->body, map_b->body);
  }
  EXPECT_NE(map_a->body, map_class->body);  // the kinds are kept apart
}

TEST_F(GlintdServerTest, UploadSessionKeepsPhotosByteForByte) {
  StartServer();
  auto c = Client();
  const CaptureRenderer renderer(SmallScene());
  const Json cam = proto::CameraToJson(renderer.Capture().camera);
  auto r = c.Post("/api/v1/sessions", Bearer(kOperatorToken),
                  Json{{"source", "upload"}, {"id", "up-1"}, {"name", "bowl"}, {"camera", cam}}.dump(), "application/json");
  ASSERT_EQ(r->status, 201) << r->body;
  EXPECT_EQ(JsonOf(r)["state"], "awaiting_mesh");
  // A photo before the mesh is refused.
  auto early = c.Post("/api/v1/sessions/up-1/photos?light=0,0,1", Bearer(kOperatorToken), RenderPng({0, 0, 1}, 0), "image/png");
  EXPECT_EQ(early->status, 409);
  EXPECT_EQ(ErrorCode(early), "session_not_ready");

  WritePly(dir_->File("mesh.ply"), renderer.Capture().mesh, PlyVertexProperties{});
  std::ifstream in(dir_->File("mesh.ply"), std::ios::binary);
  const std::string mesh_bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto bad_mesh = c.Put("/api/v1/sessions/up-1/mesh", Bearer(kOperatorToken), "ply\nformat garbage\n", "application/octet-stream");
  EXPECT_EQ(bad_mesh->status, 400) << bad_mesh->body;
  auto m = c.Put("/api/v1/sessions/up-1/mesh", Bearer(kOperatorToken), mesh_bytes, "application/octet-stream");
  ASSERT_EQ(m->status, 200) << m->body;
  EXPECT_EQ(JsonOf(m)["state"], "ready");
  EXPECT_EQ(JsonOf(m)["mesh"]["vertices"], 642);

  const auto lights = Lights(4);
  std::vector<std::string> sent;
  for (std::size_t i = 0; i < lights.size(); ++i) {
    sent.push_back(RenderPng(lights[i], static_cast<int>(i)));
    // Even photos as a multipart form (image + meta), odd ones as a raw body with ?light=.
    httplib::MultipartFormDataItems items = {
        {"image", sent[i], "photo.png", "image/png"},
        {"meta", Json{{"light_dir_rti", {lights[i].x(), lights[i].y(), lights[i].z()}}}.dump(), "", "application/json"}};
    httplib::Result up =
        i % 2 == 0 ? c.Post("/api/v1/sessions/up-1/photos", Bearer(kOperatorToken), items)
                   : c.Post(("/api/v1/sessions/up-1/photos?light=" + LightParam(lights[i])).c_str(),
                            Bearer(kOperatorToken), sent[i], "image/png");
    ASSERT_EQ(up->status, 201) << up->body;
    EXPECT_EQ(JsonOf(up)["photo"]["bit_depth"], 16);
    EXPECT_EQ(JsonOf(up)["photo"]["sha256"], Sha256Hex(sent[i]));
  }
  for (std::size_t i = 0; i < lights.size(); ++i) {
    auto img = c.Get(("/api/v1/sessions/up-1/photos/" + std::to_string(i) + "/image").c_str());
    ASSERT_EQ(img->status, 200);
    EXPECT_EQ(img->body, sent[i]) << "photo " << i << " is not byte-identical";
    EXPECT_EQ(img->get_header_value("Content-Type"), "image/png");
  }
  // Mesh and camera are fixed once photos exist.
  auto late = c.Put("/api/v1/sessions/up-1/camera", Bearer(kOperatorToken), cam.dump(), "application/json");
  EXPECT_EQ(late->status, 409);
  EXPECT_EQ(ErrorCode(late), "session_has_photos");
  auto late_mesh = c.Put("/api/v1/sessions/up-1/mesh", Bearer(kOperatorToken), mesh_bytes, "application/octet-stream");
  EXPECT_EQ(late_mesh->status, 409);
  // The files are plain and readable.
  const std::string sdir = options_.data_dir + "/sessions/up-1/";
  EXPECT_TRUE(fs::exists(sdir + "session.json"));
  EXPECT_TRUE(fs::exists(sdir + "camera.json"));
  EXPECT_TRUE(fs::exists(sdir + "mesh.ply"));
  const Json rec = proto::ReadJsonFile(sdir + "photos/0001.json");
  EXPECT_EQ(rec["file"], "0001.png");
  EXPECT_EQ(rec["source"], "upload");
}

TEST_F(GlintdServerTest, AuthRefusals) {
  StartServer();
  auto c = Client();
  const std::string body = Json{{"source", "demo"}, {"id", "a1"}}.dump();
  auto none = c.Post("/api/v1/sessions", body, "application/json");
  EXPECT_EQ(none->status, 401);
  EXPECT_EQ(ErrorCode(none), "unauthorized");
  EXPECT_EQ(none->get_header_value("WWW-Authenticate"), "Bearer");
  auto viewer = c.Post("/api/v1/sessions", Bearer(kViewerToken), body, "application/json");
  EXPECT_EQ(viewer->status, 403);
  EXPECT_EQ(ErrorCode(viewer), "forbidden");
  EXPECT_NE(ErrorMessage(viewer).find("viewer"), std::string::npos);
  auto wrong = c.Post("/api/v1/sessions", Bearer("not-a-token-0123456789"), body, "application/json");
  EXPECT_EQ(wrong->status, 401);
  EXPECT_EQ(ErrorCode(wrong), "invalid_token");
  EXPECT_EQ(c.Get("/api/v1/sessions", Bearer("not-a-token-0123456789"))->status, 401);  // wrong token, even to read
  EXPECT_TRUE(JsonOf(c.Get("/api/v1/sessions"))["sessions"].empty());             // nothing was created
  CreateDemo("a1");
  EXPECT_EQ(c.Get("/api/v1/sessions/a1")->status, 200);  // reads need no token
  EXPECT_EQ(c.Post("/api/v1/sessions/a1/capture", Bearer(kViewerToken), "{\"light_dir_rti\": [0,0,1]}", "application/json")->status,
            403);
  EXPECT_EQ(c.Post("/api/v1/sessions/a1/capture", "{\"light_dir_rti\": [0,0,1]}", "application/json")->status, 401);
  // Deleting a session and camera settings are for admins.
  EXPECT_EQ(c.Delete("/api/v1/sessions/a1", Bearer(kOperatorToken))->status, 403);
  EXPECT_EQ(c.Put("/api/v1/camera/settings", Bearer(kOperatorToken), "{\"gain_db\": 1}", "application/json")->status, 403);
  EXPECT_EQ(c.Put("/api/v1/camera/settings", Bearer(kAdminToken), "{\"gian_db\": 1}", "application/json")->status, 400);
  auto del = c.Delete("/api/v1/sessions/a1", Bearer(kAdminToken));
  EXPECT_EQ(del->status, 200) << del->body;
  EXPECT_EQ(c.Get("/api/v1/sessions/a1")->status, 404);
  EXPECT_EQ(fs::directory_iterator(options_.data_dir + "/trash") != fs::directory_iterator(), true);
}

TEST_F(GlintdServerTest, ReadsCanRequireAToken) {
  options_.auth.read_requires_token = true;
  StartServer();
  auto c = Client();
  EXPECT_EQ(c.Get("/api/v1/sessions")->status, 401);
  EXPECT_EQ(c.Get("/api/v1/sessions", Bearer(kViewerToken))->status, 200);
  EXPECT_EQ(c.Get("/api/v1/health")->status, 200);  // health stays public
}

struct BadRequest {
  std::string what;
  httplib::Result result;
  int status;
  std::string code;
  std::string message_piece;
};

TEST_F(GlintdServerTest, RawFrameUploadsAreStoredAsTiffAndBadLayoutsAre4xx) {
  StartServer();
  auto c = Client();
  CreateDemo("raw");
  const auto op = Bearer(kOperatorToken);
  static const CaptureRenderer renderer(SmallScene());
  // A Mono16 frame as a camera sends it (little-endian rows): the render's green channel.
  cv::Mat green;
  cv::extractChannel(renderer.Render({0.2, 0.3, 0.9}, 0).image, green, 1);
  ASSERT_EQ(green.type(), CV_16UC1);
  const std::string body(reinterpret_cast<const char*>(green.data), green.total() * 2);
  const std::string O = "application/octet-stream";
  auto r = c.Post("/api/v1/sessions/raw/photos?light=0.2,0.3,0.9&width=96&height=96&pixel_format=Mono16&wait=fit", op,
                  body, O);
  ASSERT_EQ(r->status, 201) << r->body;
  EXPECT_EQ(JsonOf(r)["photo"]["file"], "0000.tif");
  EXPECT_EQ(JsonOf(r)["photo"]["channels"], 1);
  EXPECT_EQ(JsonOf(r)["session"]["fit"]["num_photos"], 1);
  // Where the upload's time went, and the fit's stages for it.
  const auto timing = JsonOf(r)["timing_ms"];
  for (const char* k : {"receive", "parse", "decode", "prepare", "store", "fit_wait"})
    EXPECT_TRUE(timing.contains(k) && timing[k].is_number() && timing[k].get<double>() >= 0) << k << ": " << timing;
  EXPECT_GT(timing["store"].get<double>(), 0);
  const auto fit_timing = JsonOf(r)["session"]["fit"]["last_photo_timing_ms"];
  for (const char* k : {"queued", "sample", "refine", "coverage", "plan"})
    EXPECT_TRUE(fit_timing.contains(k) && fit_timing[k].get<double>() >= 0) << k << ": " << fit_timing;
  EXPECT_GT(fit_timing["sample"].get<double>(), 0) << fit_timing;
  EXPECT_GT(fit_timing["plan"].get<double>(), 0) << fit_timing;
  auto img = c.Get("/api/v1/sessions/raw/photos/0/image");
  ASSERT_EQ(img->status, 200);
  EXPECT_EQ(img->get_header_value("Content-Type"), "image/tiff");
  const cv::Mat back = cv::imdecode(cv::Mat(1, int(img->body.size()), CV_8U, img->body.data()), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(back.type(), CV_16UC1);
  EXPECT_EQ(cv::norm(back, green, cv::NORM_INF), 0) << "stored losslessly";
  // For a browser: the TIFF as an 8-bit PNG.
  auto shown = c.Get("/api/v1/sessions/raw/photos/0/image?format=png");
  ASSERT_EQ(shown->status, 200);
  EXPECT_EQ(shown->get_header_value("Content-Type"), "image/png");
  const cv::Mat png = cv::imdecode(cv::Mat(1, int(shown->body.size()), CV_8U, shown->body.data()), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(png.type(), CV_8UC1);
  EXPECT_EQ(png.cols, 96);
  EXPECT_EQ(ErrorCode(c.Get("/api/v1/sessions/raw/photos/0/image?format=gif")), "invalid_parameter");
  // The layout in headers instead of the query; 12 significant bits are scaled to 16.
  cv::Mat twelve = cv::min(green / 16, 4095);  // within 12 bits
  const std::string body12(reinterpret_cast<const char*>(twelve.data), twelve.total() * 2);
  httplib::Headers h = op;
  h.emplace("X-Glint-Width", "96");
  h.emplace("X-Glint-Height", "96");
  h.emplace("X-Glint-Pixel-Format", "Mono16");
  h.emplace("X-Glint-Bit-Depth", "12");
  r = c.Post("/api/v1/sessions/raw/photos?light=0.3,0.2,0.9", h, body12, O);
  ASSERT_EQ(r->status, 201) << r->body;
  EXPECT_EQ(JsonOf(r)["photo"]["bit_depth"], 16);

  struct Bad {
    std::string query, body;
    int status;
    std::string code, piece;
  };
  const std::vector<Bad> bad = {
      {"height=96&pixel_format=Mono16", body, 400, "missing_parameter", "width"},
      {"width=96&height=96", body, 400, "missing_parameter", "pixel_format"},
      {"width=ninety&height=96&pixel_format=Mono16", body, 400, "invalid_parameter", "width"},
      {"width=96&height=-96&pixel_format=Mono16", body, 400, "invalid_parameter", "height"},
      {"width=96&height=4294967392&pixel_format=Mono16", body, 400, "invalid_parameter", "height"},
      {"width=96&height=96&pixel_format=Mono32", body, 400, "invalid_parameter", "pixel_format"},
      {"width=96&height=96&pixel_format=auto", body, 400, "invalid_parameter", "pixel_format"},
      {"width=96&height=96&pixel_format=Mono16&bit_depth=17", body, 400, "invalid_parameter", "bit_depth"},
      {"width=96&height=96&pixel_format=Mono16&bit_depth=8", body, 400, "invalid_parameter", "bit_depth"},
      {"width=96&height=96&pixel_format=Mono16", body.substr(0, body.size() - 2), 400, "raw_size_mismatch", "18430 bytes"},
      {"width=96&height=96&pixel_format=Mono8", body, 400, "raw_size_mismatch", "Mono8"},
      {"width=65535&height=65535&pixel_format=RGB16", body, 422, "image_size_mismatch", "65535x65535"},
      {"width=96&height=96&pixel_format=Mono16", "", 400, "missing_image", "image"},
  };
  for (const Bad& b : bad) {
    SCOPED_TRACE(b.query);
    auto res = c.Post(("/api/v1/sessions/raw/photos?light=0,0,1&" + b.query).c_str(), op, b.body, O);
    ASSERT_TRUE(res);
    EXPECT_EQ(res->status, b.status) << res->body;
    EXPECT_EQ(ErrorCode(res), b.code) << res->body;
    EXPECT_NE(ErrorMessage(res).find(b.piece), std::string::npos) << res->body;
  }
  EXPECT_EQ(JsonOf(c.Get("/api/v1/sessions/raw/photos"))["photos"].size(), 2u) << "nothing of the bad uploads stored";
}

// An uncompressed TIFF body is read where it lies (mono) or copied (RGB) and stored as
// sent; a compressed one goes to a decode worker; a truncated one is a 400.
TEST_F(GlintdServerTest, TiffUploadsAreReadAsSentAndStoredByteForByte) {
  StartServer();
  auto c = Client();
  CreateDemo("tif");
  const auto op = Bearer(kOperatorToken);
  static const CaptureRenderer renderer(SmallScene());
  const cv::Mat rgb = renderer.Render({0.2, 0.3, 0.9}, 0).image;
  cv::Mat mono;
  cv::extractChannel(rgb, mono, 1);
  auto tiff = [](const cv::Mat& image, int compression) {
    std::vector<uchar> buf;
    EXPECT_TRUE(cv::imencode(".tif", image, buf, {cv::IMWRITE_TIFF_COMPRESSION, compression}));
    return std::string(buf.begin(), buf.end());
  };
  const std::vector<std::pair<std::string, cv::Mat>> sent = {
      {tiff(mono, 1), mono}, {tiff(rgb, 1), rgb}, {tiff(mono, 8), mono}};  // uncompressed, uncompressed, deflate
  for (std::size_t i = 0; i < sent.size(); ++i) {
    SCOPED_TRACE("photo " + std::to_string(i));
    auto r = c.Post("/api/v1/sessions/tif/photos?light=0.2,0.3,0.9&wait=fit", op, sent[i].first, "image/tiff");
    ASSERT_EQ(r->status, 201) << r->body;
    const Json j = JsonOf(r);
    EXPECT_EQ(j["photo"]["file"], "000" + std::to_string(i) + ".tif");
    EXPECT_EQ(j["photo"]["sha256"], Sha256Hex(sent[i].first));
    EXPECT_EQ(j["photo"]["channels"], sent[i].second.channels());
    EXPECT_EQ(j["session"]["fit"]["num_photos"], int(i) + 1);
    EXPECT_GE(j["timing_ms"]["receive"].get<double>(), 0) << j["timing_ms"];
    auto img = c.Get(("/api/v1/sessions/tif/photos/" + std::to_string(i) + "/image").c_str());
    ASSERT_EQ(img->status, 200);
    EXPECT_EQ(img->body, sent[i].first) << "stored as sent";
  }
  std::string truncated = sent[0].first;
  truncated.resize(truncated.size() / 2);
  auto bad = c.Post("/api/v1/sessions/tif/photos?light=0,0,1", op, truncated, "image/tiff");
  EXPECT_EQ(bad->status, 400) << bad->body;
  EXPECT_EQ(ErrorCode(bad), "corrupt_image");
  EXPECT_EQ(JsonOf(c.Get("/api/v1/sessions/tif/photos"))["photos"].size(), sent.size());
}

TEST_F(GlintdServerTest, CatalogueOfBadRequests) {
  StartServer();
  auto c = Client();
  CreateDemo("cat");
  const auto op = Bearer(kOperatorToken);
  const std::string png = RenderPng({0, 0, 1}, 0);
  const std::string small = PngBytes(cv::Mat(32, 32, CV_16UC3, cv::Scalar(1000, 1000, 1000)));
  std::string corrupt = png.substr(0, 40) + std::string(400, '\x5a');
  // TIFF and JPEG headers claiming another size, with no pixels after them: refused by
  // their size before anything is decoded.
  const std::string tiff_header = std::string("II*\0\x08\0\0\0\x02\0", 10) +
                                  std::string("\x00\x01\x03\0\x01\0\0\0\xa0\x0f\0\0", 12) +  // ImageWidth 4000
                                  std::string("\x01\x01\x03\0\x01\0\0\0\xb8\x0b\0\0", 12);   // ImageLength 3000
  const std::string jpeg_header = std::string("\xff\xd8\xff\xc0\0\x11\x08\x0b\xb8\x0f\xa0\x03", 12);
  std::string oversized = png + std::string((1 << 20) + 1000, '\0');       // above max_photo_mb, below the HTTP limit
  std::string huge = std::string((4 << 20), 'x');                          // above the HTTP limit too
  const std::string J = "application/json";
  std::vector<BadRequest> cases;
  auto add = [&](std::string what, httplib::Result r, int status, std::string code, std::string piece) {
    cases.push_back(BadRequest{std::move(what), std::move(r), status, std::move(code), std::move(piece)});
  };
  add("malformed JSON", c.Post("/api/v1/sessions", op, "{\"source\": \"demo\"", J), 400, "malformed_json", "malformed JSON");
  add("empty body", c.Post("/api/v1/sessions", op, "", J), 400, "malformed_json", "empty body");
  add("unknown key", c.Post("/api/v1/sessions", op, "{\"source\": \"demo\", \"nmae\": \"x\"}", J), 400, "unknown_key",
      "request.nmae");
  add("wrong type", c.Post("/api/v1/sessions", op, "{\"source\": 3}", J), 400, "invalid_input", "request.source");
  add("taken id", c.Post("/api/v1/sessions", op, "{\"source\": \"demo\", \"id\": \"cat\"}", J), 409, "session_exists", "cat");
  add("bad id in body", c.Post("/api/v1/sessions", op, "{\"source\": \"demo\", \"id\": \"../x\"}", J), 400,
      "invalid_session_id", "request.id");
  add("NaN light (JSON)", c.Post("/api/v1/sessions/cat/capture", op, "{\"light_dir_rti\": [NaN, 0, 1]}", J), 400,
      "malformed_json", "malformed JSON");
  add("null light", c.Post("/api/v1/sessions/cat/capture", op, "{\"light_dir_rti\": [null, 0, 1]}", J), 400,
      "invalid_light_direction", "request.light_dir_rti[0]");
  add("NaN light (query)", c.Post("/api/v1/sessions/cat/photos?light=nan,0,1", op, png, "image/png"), 400,
      "invalid_light_direction", "light");
  add("below-horizon light", c.Post("/api/v1/sessions/cat/capture", op, "{\"light_dir_rti\": [0, 0.5, -0.5]}", J), 400,
      "invalid_light_direction", "below the horizon");
  add("zero light", c.Post("/api/v1/sessions/cat/photos?light=0,0,0", op, png, "image/png"), 400, "invalid_light_direction",
      "light");
  add("no light", c.Post("/api/v1/sessions/cat/capture", op, "{}", J), 400, "missing_light", "light_dir_rti");
  add("wrong image size", c.Post("/api/v1/sessions/cat/photos?light=0,0,1", op, small, "image/png"), 422,
      "image_size_mismatch", "32x32 pixels, but the camera is 96x96");
  add("wrong TIFF size", c.Post("/api/v1/sessions/cat/photos?light=0,0,1", op, tiff_header, "image/tiff"), 422,
      "image_size_mismatch", "4000x3000 pixels, but the camera is 96x96");
  add("wrong JPEG size", c.Post("/api/v1/sessions/cat/photos?light=0,0,1", op, jpeg_header, "image/jpeg"), 422,
      "image_size_mismatch", "4000x3000 pixels, but the camera is 96x96");
  add("corrupt image", c.Post("/api/v1/sessions/cat/photos?light=0,0,1", op, corrupt, "image/png"), 400, "corrupt_image",
      "image");
  add("not an image", c.Post("/api/v1/sessions/cat/photos?light=0,0,1", op, "hello world", "image/png"), 415,
      "unsupported_media_type", "PNG, TIFF or JPEG");
  add("oversized upload", c.Post("/api/v1/sessions/cat/photos?light=0,0,1", op, oversized, "image/png"), 413,
      "payload_too_large", "max_photo_mb");
  add("huge upload", c.Post("/api/v1/sessions/cat/photos?light=0,0,1", op, huge, "image/png"), 413, "payload_too_large",
      "limit");
  httplib::MultipartFormDataItems extra = {{"image", png, "p.png", "image/png"},
                                           {"meta", "{\"light_dir_rti\": [0,0,1]}", "", J},
                                           {"lamp", "7", "", "text/plain"}};
  add("unknown form part", c.Post("/api/v1/sessions/cat/photos", op, extra), 400, "unknown_key", "lamp");
  httplib::MultipartFormDataItems badmeta = {{"image", png, "p.png", "image/png"},
                                             {"meta", "{\"light_dir_rti\": [0,0,1], \"intensty\": 2}", "", J}};
  add("unknown meta key", c.Post("/api/v1/sessions/cat/photos", op, badmeta), 400, "unknown_key", "meta.intensty");
  add("path traversal (encoded)", c.Get("/api/v1/sessions/..%2F..%2Fetc%2Fpasswd"), 400, "invalid_session_id", "..");
  add("path traversal (dots)", c.Get("/api/v1/sessions/%2e%2e/photos"), 400, "invalid_session_id", "..");
  add("path traversal (upload)", c.Post("/api/v1/sessions/..%2Fcat/photos?light=0,0,1", op, png, "image/png"), 400,
      "invalid_session_id", "not valid");
  add("unknown session", c.Get("/api/v1/sessions/nope"), 404, "session_not_found", "nope");
  add("unknown photo", c.Get("/api/v1/sessions/cat/photos/99"), 404, "photo_not_found", "99");
  add("unknown route", c.Get("/api/v1/nothing"), 404, "not_found", "/api/v1/nothing");
  add("bad map kind", c.Get("/api/v1/sessions/cat/coverage.png?kind=heat"), 400, "invalid_parameter", "kind");
  add("relight without light", c.Get("/api/v1/sessions/cat/relight.png"), 400, "missing_light", "light");
  add("bad wait", c.Post("/api/v1/sessions/cat/capture?wait=soon", op, "{\"light_dir_rti\": [0,0,1]}", J), 400,
      "invalid_parameter", "wait");
  add("bad camera", c.Post("/api/v1/sessions", op, "{\"source\": \"upload\", \"camera\": {\"model\": \"fisheye\"}}", J),
      400, "invalid_input", "camera");
  for (const auto& bc : cases) {
    ASSERT_TRUE(bc.result) << bc.what << ": no response";
    EXPECT_EQ(bc.result->status, bc.status) << bc.what << ": " << bc.result->body;
    EXPECT_EQ(ErrorCode(bc.result), bc.code) << bc.what << ": " << bc.result->body;
    EXPECT_NE(ErrorMessage(bc.result).find(bc.message_piece), std::string::npos)
        << bc.what << ": message \"" << ErrorMessage(bc.result) << "\" lacks \"" << bc.message_piece << "\"";
    EXPECT_EQ(bc.result->get_header_value("Content-Type"), "application/json") << bc.what;
  }
  // None of it stored anything, and the daemon still serves.
  EXPECT_TRUE(JsonOf(c.Get("/api/v1/sessions/cat/photos"))["photos"].empty());
  EXPECT_EQ(c.Get("/api/v1/health")->status, 200);
  const std::string metrics = c.Get("/metrics")->body;
  EXPECT_NE(metrics.find("glintd_photos_stored_total 0\n"), std::string::npos);
}

TEST_F(GlintdServerTest, FullDiskIs507AndNothingIsLost) {
  std::atomic<bool> disk_full{false};
  std::atomic<bool> disk_broken{false};
  hooks_.write = [&](int fd, const void* data, size_t n) -> ssize_t {
    if (disk_full) {
      errno = ENOSPC;
      return -1;
    }
    if (disk_broken) {
      errno = EIO;
      return -1;
    }
    return ::write(fd, data, n);
  };
  StartServer();
  auto c = Client();
  CreateDemo("disk");
  const auto op = Bearer(kOperatorToken);
  auto first = c.Post("/api/v1/sessions/disk/photos?light=0,0,1", op, RenderPng({0, 0, 1}, 0), "image/png");
  ASSERT_EQ(first->status, 201) << first->body;
  disk_full = true;
  auto full = c.Post("/api/v1/sessions/disk/photos?light=0,0.6,0.8", op, RenderPng({0, 0.6, 0.8}, 1), "image/png");
  EXPECT_EQ(full->status, 507) << full->body;
  EXPECT_EQ(ErrorCode(full), "insufficient_storage");
  EXPECT_NE(ErrorMessage(full).find("No space left"), std::string::npos) << ErrorMessage(full);
  auto full_capture = c.Post("/api/v1/sessions/disk/capture", op, "{\"light_dir_rti\": [0.6, 0, 0.8]}", "application/json");
  EXPECT_EQ(full_capture->status, 507) << full_capture->body;
  disk_full = false;
  // An I/O error is not the user's fault: 500 with the message, and the daemon goes on.
  disk_broken = true;
  auto broken = c.Post("/api/v1/sessions/disk/photos?light=0,0.6,0.8", op, RenderPng({0, 0.6, 0.8}, 1), "image/png");
  EXPECT_EQ(broken->status, 500) << broken->body;
  EXPECT_EQ(ErrorCode(broken), "storage_error");
  EXPECT_NE(ErrorMessage(broken).find("Input/output error"), std::string::npos) << ErrorMessage(broken);
  disk_broken = false;
  EXPECT_EQ(c.Get("/api/v1/health")->status, 200);
  auto after = c.Post("/api/v1/sessions/disk/photos?light=0,0.6,0.8", op, RenderPng({0, 0.6, 0.8}, 1), "image/png");
  EXPECT_EQ(after->status, 201) << after->body;
  const Json photos = JsonOf(c.Get("/api/v1/sessions/disk/photos"));
  ASSERT_EQ(photos["photos"].size(), 2u);
  EXPECT_EQ(photos["photos"][0]["number"], 0);
  EXPECT_EQ(photos["photos"][1]["number"], 1);  // the refused ones took no number
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(options_.data_dir + "/sessions/disk/photos"))
    names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"0000.json", "0000.png", "0001.json", "0001.png"}));
  const std::string metrics = c.Get("/metrics")->body;
  EXPECT_NE(metrics.find("glintd_storage_full_total 2\n"), std::string::npos) << metrics;
  EXPECT_NE(metrics.find("glintd_handler_exceptions_total 1\n"), std::string::npos) << metrics;
}

TEST_F(GlintdServerTest, RestartReplaysEverySession) {
  StartServer();
  {
    auto c = Client();
    CreateDemo("r1");
    for (int i = 0; i < 3; ++i) {
      const auto l = Lights(3)[i];
      auto r = c.Post(("/api/v1/sessions/r1/photos?light=" + LightParam(l)).c_str(), Bearer(kOperatorToken),
                      RenderPng(l, i), "image/png");
      ASSERT_EQ(r->status, 201) << r->body;
    }
  }
  server_.reset();
  StartServer();
  auto c = Client();
  Json s;
  for (int i = 0; i < 600; ++i) {
    s = JsonOf(c.Get("/api/v1/sessions/r1"));
    if (s["state"] == "ready" && s["fit"]["num_photos"] == 3) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_EQ(s["state"], "ready") << s.dump();
  EXPECT_EQ(s["fit"]["num_photos"], 3) << s.dump();
  EXPECT_EQ(s["replay"]["done"], 3);
  EXPECT_TRUE(s["replay"]["problems"].empty());
  EXPECT_EQ(s["next_photo_number"], 3);
}

TEST_F(GlintdServerTest, HealthCameraAndOpenApiCoverEveryRoute) {
  StartServer();
  auto c = Client();
  const Json health = JsonOf(c.Get("/api/v1/health"));
  EXPECT_EQ(health["status"], "ok");
  EXPECT_EQ(health["auth"]["tokens_configured"], true);
  const Json cam = JsonOf(c.Get("/api/v1/camera"));
  EXPECT_EQ(cam["driver"], "sim");
  auto set = c.Put("/api/v1/camera/settings", Bearer(kAdminToken), "{\"exposure_us\": 12000}", "application/json");
  EXPECT_EQ(set->status, 200) << set->body;
  EXPECT_EQ(JsonOf(set)["exposure_us"], 12000);
  auto bad = c.Put("/api/v1/camera/settings", Bearer(kAdminToken), "{\"exposure_us\": -5}", "application/json");
  EXPECT_EQ(bad->status, 400);
  EXPECT_NE(ErrorMessage(bad).find("exposure_us"), std::string::npos);

  // The live view: no frame yet, then a preview (never stored), then the last frame.
  EXPECT_EQ(ErrorCode(c.Get("/api/v1/camera/frame.png")), "no_frame");
  EXPECT_EQ(c.Post("/api/v1/camera/preview", Bearer(kViewerToken), "{}", "application/json")->status, 403);
  auto preview = c.Post("/api/v1/camera/preview", Bearer(kOperatorToken), "{\"light_dir_rti\": [0, 0.5, 0.8]}",
                        "application/json");
  ASSERT_EQ(preview->status, 200) << preview->body;
  auto frame = c.Get("/api/v1/camera/frame.png");
  ASSERT_EQ(frame->status, 200) << frame->body;
  EXPECT_EQ(frame->body, preview->body);
  const cv::Mat live = cv::imdecode(cv::Mat(1, int(frame->body.size()), CV_8U, frame->body.data()), cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(live.empty());
  EXPECT_EQ(live.depth(), CV_8U);
  EXPECT_EQ(live.cols, 96);
  EXPECT_EQ(ErrorCode(c.Post("/api/v1/camera/preview", Bearer(kOperatorToken), "{\"light_dir_rti\": [0, 0, -1]}",
                             "application/json")),
            "invalid_light_direction");

  const Json doc = JsonOf(c.Get("/api/v1/openapi.json"));
  ASSERT_TRUE(doc.contains("paths"));
  std::set<std::pair<std::string, std::string>> registered, documented;
  for (const auto& r : server_->Routes()) {
    std::string m = r.method;
    std::transform(m.begin(), m.end(), m.begin(), ::tolower);
    registered.insert({m, r.path});
    ASSERT_TRUE(doc["paths"].contains(r.path)) << r.path << " is not documented";
    ASSERT_TRUE(doc["paths"][r.path].contains(m)) << r.method << " " << r.path << " is not documented";
    const Json& opdoc = doc["paths"][r.path][m];
    if (r.role) {
      EXPECT_EQ(opdoc.value("x-glint-role", ""), RoleName(*r.role)) << r.method << " " << r.path;
    }
  }
  for (auto it = doc["paths"].begin(); it != doc["paths"].end(); ++it)
    for (auto op = it.value().begin(); op != it.value().end(); ++op) documented.insert({op.key(), it.key()});
  EXPECT_EQ(registered, documented);
}

}  // namespace
}  // namespace glint::glintd
