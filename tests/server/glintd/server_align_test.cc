// glintd's mesh-to-photo alignment over real HTTP on 127.0.0.1 (issue 9): clicked pairs
// on a stored photo give the clicks' camera and per-pair residuals at once, the
// refinement runs as a background job (state and progress by GET and events), the
// overlay, the mesh view and the vertex pick; adopting the aligned camera refits the
// photos already taken, lowers the fit's error, and survives a restart; bad requests
// get 4xx answers with stable codes and nothing stored changes.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <chrono>
#include <random>
#include <thread>

#include "core/align/align.h"
#include "core/sim/simulator.h"
#include "proto/api_json.h"
#include "proto/camera_json.h"
#include "server/glintd/server.h"
#include "tests/server/glintd/glintd_http_test.h"
#include "tests/server/glintd/glintd_test_util.h"

namespace glint::glintd {
namespace {

using namespace glint::glintd::testing;
using proto::Json;

// 160x160 so MI has some pixels to work with, 2562 vertices: an alignment takes seconds.
const char* kAlignScene = R"({
  "version": 1, "seed": 3,
  "mesh": {"builtin": "bumpy_sphere", "subdivisions": 4, "radius": 1.0},
  "material": {"type": "uniform", "params": {"kd": 0.7, "color": [0.9, 0.8, 0.7], "ks": 0.2, "shininess": 30}},
  "camera": {"width": 160, "height": 160, "hfov_deg": 30},
  "lights": {"pattern": "spiral", "count": 8, "min_elevation_deg": 20},
  "effects": {"cast_shadows": {}, "specular": {}, "sensor_noise": {"read_sigma": 0.004}, "quantization": {"bits": 16}}
})";

const std::vector<Eigen::Vector3d> kLights = {
    {0.45, 0.55, 0.70}, {-0.5, 0.3, 0.81}, {0.2, -0.6, 0.77}, {-0.3, -0.4, 0.87}, {0.6, -0.1, 0.79}};

double RotationErrorDeg(const Camera& a, const Camera& b) {
  const Eigen::Matrix3d r = a.RotationCamFromWorld() * b.RotationCamFromWorld().transpose();
  return Eigen::AngleAxisd(r).angle() * 180.0 / M_PI;
}

// The truth rotated about the object's centre (the origin) and with a longer focal length.
Camera Perturbed(const Camera& truth) {
  Camera c = truth;
  Eigen::Matrix4d rot = Eigen::Matrix4d::Identity();
  rot.topLeftCorner<3, 3>() = Eigen::AngleAxisd(4.0 * M_PI / 180.0, Eigen::Vector3d(0.3, 1.0, 0.2).normalized()).matrix();
  c.cam_from_world = truth.cam_from_world * rot;
  c.fx *= 1.06;
  c.fy *= 1.06;
  return c;
}

class GlintdAlignTest : public GlintdHttpTest<::testing::TestWithParam<Backend>> {
 protected:
  void SetUp() override {
    SetUpDaemon("align", kAlignScene);
    options_.align.renderer = GetParam();
    options_.http_threads = 6;
    scene_ = proto::SceneFromJson(proto::ParseJson(kAlignScene, "scene"), "", "scene");
    truth_ = CaptureRenderer(scene_).Capture();
  }
  httplib::Result Post(const std::string& path, const std::string& body, const char* token = kOperatorToken) {
    return Client().Post(path.c_str(), Bearer(token), body, "application/json");
  }
  httplib::Result Post(const std::string& path, const Json& body, const char* token = kOperatorToken) {
    return Post(path, body.dump(), token);
  }
  Json Get(const std::string& path) { return JsonOf(Client().Get(path.c_str(), Bearer(kViewerToken))); }

  // A demo session (the true camera) with `photos` captures.
  void CreateDemo(const std::string& id, int photos) {
    auto r = Post("/api/v1/sessions", Json{{"source", "demo"}, {"id", id}});
    ASSERT_EQ(r->status, 201) << r->body;
    for (int i = 0; i < photos; ++i) {
      const Eigen::Vector3d& l = kLights[i % kLights.size()];
      r = Post("/api/v1/sessions/" + id + "/capture?wait=fit", Json{{"light_dir_rti", {l.x(), l.y(), l.z()}}});
      ASSERT_EQ(r->status, 201) << r->body;
    }
  }

  // Pairs on visible vertices spread over the object: the vertex under each grid pixel
  // of the true view, its true pixel plus `noise_px` of Gaussian error per axis.
  Json Pairs(int count, double noise_px, uint64_t seed) const {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> noise(0.0, noise_px);
    Json pairs = Json::array();
    const Camera& cam = truth_.camera;
    const int side = 4;
    for (int gy = 0; gy < side && static_cast<int>(pairs.size()) < count; ++gy)
      for (int gx = 0; gx < side && static_cast<int>(pairs.size()) < count; ++gx) {
        const Eigen::Vector2d px(cam.width * (0.3 + 0.4 * gx / (side - 1.0)), cam.height * (0.3 + 0.4 * gy / (side - 1.0)));
        const auto pick = PickVertex(truth_.mesh, cam, px);
        if (!pick) continue;
        pairs.push_back(Json{{"vertex", pick->vertex},
                             {"pixel", {pick->pixel.x() + noise(rng), pick->pixel.y() + noise(rng)}}});
      }
    return pairs;
  }

  // Polls GET .../align until the job is finished.
  Json WaitForAlignment(const std::string& session) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(300);
    for (;;) {
      const Json j = Get("/api/v1/sessions/" + session + "/align");
      const std::string state = j["align"].value("state", "");
      if (state != "queued" && state != "running") return j["align"];
      if (std::chrono::steady_clock::now() > deadline) {
        ADD_FAILURE() << "the alignment did not finish: " << j.dump();
        return j["align"];
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }

  // `converged`: also wait for the background refit to finish (the fit's figures, such as
  // its residual, then no longer depend on how far it got).
  bool WaitReady(const std::string& session, int photos, bool converged = false) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    while (std::chrono::steady_clock::now() < deadline) {
      const Json s = Get("/api/v1/sessions/" + session);
      if (s.value("state", "") == "ready" && !s["fit"].is_null() && s["fit"]["num_photos"] == photos &&
          s["fit"]["queue_depth"] == 0 && (!converged || s["fit"].value("stage", "") == "converged"))
        return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return false;
  }

  Scene scene_;
  SimulatedCapture truth_;
};

// The renders on GL (llvmpipe here; the CPU when no context can be made) and on the CPU.
TEST_P(GlintdAlignTest, AlignAdoptRefitAndRestart) {
  StartServer();
  CreateDemo("truth", 4);
  const int n_photos = 4;

  // An upload session of the same object whose camera is off by 4 deg and 6% focal:
  // its photos were taken by the true camera.
  const Camera wrong = Perturbed(truth_.camera);
  auto r = Post("/api/v1/sessions", Json{{"source", "upload"}, {"id", "u1"}, {"camera", proto::CameraToJson(wrong)}});
  ASSERT_EQ(r->status, 201) << r->body;
  const std::string mesh_bytes = Client().Get("/api/v1/sessions/truth/mesh", Bearer(kViewerToken))->body;
  r = Client().Put("/api/v1/sessions/u1/mesh", Bearer(kOperatorToken), mesh_bytes, "application/octet-stream");
  ASSERT_EQ(r->status, 200) << r->body;
  for (int i = 0; i < n_photos; ++i) {
    const std::string png =
        Client().Get(("/api/v1/sessions/truth/photos/" + std::to_string(i) + "/image").c_str(), Bearer(kViewerToken))->body;
    r = Client().Post(("/api/v1/sessions/u1/photos?wait=fit&light=" + LightParam(kLights[i])).c_str(),
                      Bearer(kOperatorToken), png, "image/png");
    ASSERT_EQ(r->status, 201) << r->body;
  }
  ASSERT_TRUE(WaitReady("u1", n_photos, /*converged=*/true));
  const double rms_wrong = Get("/api/v1/sessions/u1")["fit"]["rms_residual"].get<double>();
  EXPECT_TRUE(Get("/api/v1/sessions/u1/align")["align"].is_null());  // none yet: a state, not a 404

  // The mesh view from the session's camera and a vertex picked on it.
  auto view = Client().Get("/api/v1/sessions/u1/align/view.png", Bearer(kViewerToken));
  ASSERT_EQ(view->status, 200);
  const cv::Mat view_img = cv::imdecode(cv::Mat(1, int(view->body.size()), CV_8U, view->body.data()), cv::IMREAD_COLOR);
  ASSERT_EQ(view_img.cols, 160);
  EXPECT_GT(view_img.at<cv::Vec3b>(80, 80)[0], 60);  // the object, lit, in the middle
  const Json pick = Get("/api/v1/sessions/u1/align/pick?x=80&y=70");
  ASSERT_TRUE(pick["vertex"].is_number_integer()) << pick.dump();
  EXPECT_LT(pick["distance_px"].get<double>(), 4.0);
  {
    const Eigen::Vector3d p = truth_.mesh.positions[pick["vertex"].get<int>()].cast<double>();
    const auto px = wrong.ImgFromCam(wrong.CamFromWorld(p));
    ASSERT_TRUE(px);
    EXPECT_NEAR(px->x(), pick["pixel"][0].get<double>(), 1e-6);
  }
  EXPECT_TRUE(Get("/api/v1/sessions/u1/align/pick?x=1&y=1")["vertex"].is_null());  // background

  // Align photo 0 from 8 clicks with 0.7 px of noise and one wrong click.
  Json pairs = Pairs(9, 0.7, 5);
  ASSERT_EQ(pairs.size(), 9u);
  pairs[4]["pixel"][0] = pairs[4]["pixel"][0].get<double>() + 18.0;
  pairs[4]["pixel"][1] = pairs[4]["pixel"][1].get<double>() - 14.0;
  EXPECT_EQ(Post("/api/v1/sessions/u1/align", Json{{"pairs", pairs}, {"photo", 0}}, kViewerToken)->status, 403);
  r = Post("/api/v1/sessions/u1/align", Json{{"pairs", pairs}, {"photo", 0}});
  ASSERT_EQ(r->status, 202) << r->body;
  Json job = JsonOf(r)["align"];
  EXPECT_EQ(job["id"], 1);
  EXPECT_TRUE(job["state"] == "queued" || job["state"] == "running") << job["state"];
  ASSERT_EQ(job["pairs"].size(), 9u);
  // The clicks' camera and residuals come at once; the wrong click stands out.
  EXPECT_TRUE(job["pairs"][4]["outlier"].get<bool>()) << job["pairs"].dump();
  for (int i = 0; i < 9; ++i)
    if (i != 4) EXPECT_FALSE(job["pairs"][i]["outlier"].get<bool>()) << i;
  EXPECT_GT(job["pairs"][4]["loo_residual_px"].get<double>(), 15.0);
  EXPECT_EQ(job["pairs_used"], 8);
  EXPECT_LT(job["reprojection_rms_px"]["clicks"].get<double>(), 2.0);
  EXPECT_LT(job["held_out_rms_px"].get<double>(), 3.0);

  // Other requests are answered while it runs.
  EXPECT_EQ(Client().Get("/api/v1/sessions/u1/coverage", Bearer(kViewerToken))->status, 200);

  job = WaitForAlignment("u1");
  ASSERT_EQ(job["state"], "done") << job.dump();
  const Camera aligned = proto::CameraFromJson(job["camera"], "camera");
  const Camera from_clicks = proto::CameraFromJson(job["camera_from_clicks"], "camera");
  const double rot_clicks = RotationErrorDeg(from_clicks, truth_.camera);
  const double rot_final = RotationErrorDeg(aligned, truth_.camera);
  // From 4 deg off (the session's camera): about 1.8 deg from the clicks, below 1 deg refined.
  EXPECT_LT(rot_final, 1.5) << "clicks " << rot_clicks;
  EXPECT_LT(rot_final, rot_clicks);
  EXPECT_LT(job["reprojection_rms_px"]["final"].get<double>(), 1.5);
  for (int i = 0; i < 9; ++i) {
    if (i == 4) EXPECT_GT(job["pairs"][i]["residual_final_px"].get<double>(), 15.0);  // still off: it was wrong
    else EXPECT_LT(job["pairs"][i]["residual_final_px"].get<double>(), 2.5) << i;
  }
  EXPECT_GE(job["mutual_information"]["final"].get<double>(), job["mutual_information"]["clicks"].get<double>() - 1e-9);
  EXPECT_GT(job["evaluations"].get<int>(), 20);
  EXPECT_FALSE(job["renderer"].get<std::string>().empty());
  if (GetParam() == Backend::kCpu) EXPECT_EQ(job["renderer"], "cpu");
  std::cerr << "aligned: rotation " << rot_clicks << " deg (clicks) -> " << rot_final << " deg, renderer "
            << job["renderer"] << ", " << job["seconds"] << " s\n";

  // The overlay: the photo with the mesh's edges in green.
  auto ov = Client().Get("/api/v1/sessions/u1/align/overlay.png", Bearer(kViewerToken));
  ASSERT_EQ(ov->status, 200);
  EXPECT_EQ(ov->get_header_value("X-Glint-Align-State"), "done");
  const cv::Mat ov_img = cv::imdecode(cv::Mat(1, int(ov->body.size()), CV_8U, ov->body.data()), cv::IMREAD_COLOR);
  ASSERT_EQ(ov_img.cols, 160);
  int green = 0;
  for (int y = 0; y < ov_img.rows; ++y)
    for (int x = 0; x < ov_img.cols; ++x) green += ov_img.at<cv::Vec3b>(y, x) == cv::Vec3b(0, 255, 0);
  EXPECT_GT(green, 150);  // at least the silhouette

  // The events: started, progress, done.
  {
    std::string events;
    Client().Get("/api/v1/sessions/u1/events?since=0", [&](const char* data, size_t n) {
      events.append(data, n);
      return events.find("event: align_done") == std::string::npos;
    });
    EXPECT_NE(events.find("event: align_started"), std::string::npos);
    EXPECT_NE(events.find("event: align_progress"), std::string::npos);
    EXPECT_NE(events.find("event: align_done"), std::string::npos);
  }

  // Adopt: refused to viewers and for another alignment id; then the camera is the
  // aligned one, durably, and the photos are refitted with it (the fit's error drops).
  EXPECT_EQ(Post("/api/v1/sessions/u1/align/adopt", Json::object(), kViewerToken)->status, 403);
  r = Post("/api/v1/sessions/u1/align/adopt", Json{{"id", 7}});
  EXPECT_EQ(r->status, 409);
  EXPECT_EQ(ErrorCode(r), "alignment_replaced");
  r = Post("/api/v1/sessions/u1/align/adopt?wait=fit", Json{{"id", 1}});
  ASSERT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(JsonOf(r)["adopted"]["alignment_id"], 1);
  ASSERT_TRUE(WaitReady("u1", n_photos, /*converged=*/true));
  const Json cam_json = Get("/api/v1/sessions/u1/camera");
  EXPECT_EQ(cam_json, job["camera"]);
  const double rms_aligned = Get("/api/v1/sessions/u1")["fit"]["rms_residual"].get<double>();
  EXPECT_LT(rms_aligned, 0.7 * rms_wrong) << "before " << rms_wrong << ", after " << rms_aligned;
  EXPECT_TRUE(std::filesystem::exists(options_.data_dir + "/sessions/u1/camera.before-align-1.json"));
  EXPECT_EQ(proto::CameraToJson(proto::ReadCameraFile(options_.data_dir + "/sessions/u1/camera.before-align-1.json")),
            proto::CameraToJson(wrong));
  EXPECT_EQ(Get("/api/v1/sessions/u1/photos")["photos"].size(), static_cast<std::size_t>(n_photos));

  // A restart keeps the adopted camera and refits the photos with it.
  server_.reset();
  StartServer();
  ASSERT_TRUE(WaitReady("u1", n_photos, /*converged=*/true));
  const Json s = Get("/api/v1/sessions/u1");
  EXPECT_EQ(s["camera"], job["camera"]);
  EXPECT_EQ(s["alignment"]["alignment_id"], 1);
  EXPECT_EQ(s["num_photos"], n_photos);
  EXPECT_NEAR(s["fit"]["rms_residual"].get<double>(), rms_aligned, 0.1 * rms_aligned);
}

TEST_P(GlintdAlignTest, BadRequestsAreClearAndChangeNothing) {
  StartServer();
  CreateDemo("d", 1);
  const std::string A = "/api/v1/sessions/d/align";
  const Json before = Get("/api/v1/sessions/d");
  auto expect = [&](const httplib::Result& r, int status, const std::string& code, const std::string& needle) {
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, status) << r->body;
    EXPECT_EQ(ErrorCode(r), code) << r->body;
    EXPECT_NE(ErrorMessage(r).find(needle), std::string::npos) << ErrorMessage(r);
  };
  const Json good = Pairs(8, 0.5, 3);
  ASSERT_EQ(good.size(), 8u);
  auto first = [&](int n) {
    Json p = Json::array();
    for (int i = 0; i < n; ++i) p.push_back(good[i]);
    return p;
  };

  // Nothing to read or adopt before an alignment: the state reads "align": null (a page
  // asking is not an error), what needs one is a 404.
  {
    auto r = Client().Get(A.c_str());
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 200) << r->body;
    const Json j = JsonOf(r);
    EXPECT_TRUE(j.contains("align") && j["align"].is_null()) << r->body;
  }
  expect(Client().Get((A + "/overlay.png").c_str()), 404, "no_alignment", "no alignment");
  expect(Post(A + "/adopt", Json::object()), 404, "no_alignment", "no alignment");
  expect(Client().Get((A + "/view.png?camera=final").c_str()), 404, "no_alignment", "no alignment");

  // Malformed and strict bodies.
  expect(Post(A, std::string("{\"pairs\": [")), 400, "malformed_json", "request");
  expect(Post(A, std::string("")), 400, "malformed_json", "empty body");
  expect(Post(A, Json{{"pairs", good}, {"photo", 0}, {"colour", 1}}), 400, "unknown_key", "colour");
  expect(Post(A, Json{{"photo", 0}}), 400, "invalid_input", "request.pairs");
  expect(Post(A, Json{{"pairs", good}}), 400, "invalid_input", "exactly one of");
  expect(Post(A, Json{{"pairs", good}, {"photo", 0}, {"capture", {{"light_dir_rti", {0, 0, 1}}}}}), 400, "invalid_input",
         "exactly one of");
  expect(Post(A, Json{{"pairs", good}, {"photo", -1}}), 400, "invalid_input", "request.photo");
  expect(Post(A, Json{{"pairs", good}, {"photo", 0}, {"refine", "best"}}), 400, "invalid_input", "request.refine");
  expect(Post(A, Json{{"pairs", good}, {"photo", 0}, {"focal", "fixed"}, {"initial_camera", "none"}}), 400,
         "invalid_input", "initial camera");
  expect(Post(A, Json{{"pairs", Json::array({Json{{"vertex", 3}}})}, {"photo", 0}}), 400, "invalid_input", "pixel");
  expect(Post(A, Json{{"pairs", Json::array({Json{{"vertex", 3}, {"point", {0, 0, 0}}, {"pixel", {1, 1}}}})}, {"photo", 0}}),
         400, "invalid_input", "exactly one of");

  // Bad pairs.
  expect(Post(A, Json{{"pairs", first(3)}, {"photo", 0}}), 400, "too_few_pairs", "too few pairs");
  expect(Post(A, Json{{"pairs", first(5)}, {"photo", 0}, {"initial_camera", "none"}}), 400, "too_few_pairs", "6 needed");
  Json out_of_range = good;
  out_of_range[2]["vertex"] = 1000000;
  expect(Post(A, Json{{"pairs", out_of_range}, {"photo", 0}}), 400, "vertex_out_of_range", "pair 2: vertex 1000000");
  Json outside = good;
  outside[5]["pixel"] = {170.0, 40.0};
  expect(Post(A, Json{{"pairs", outside}, {"photo", 0}}), 400, "pixel_outside_image", "pair 5");
  Json collinear = Json::array();
  for (int i = 0; i < 7; ++i)
    collinear.push_back(Json{{"point", {-0.6 + 0.2 * i, 0.1, 0.9}}, {"pixel", {30.0 + 15 * i, 50.0 + 9 * (i % 3)}}});
  expect(Post(A, Json{{"pairs", collinear}, {"photo", 0}}), 422, "collinear_pairs", "collinear");
  Json repeated = good;
  repeated[6] = Json{{"vertex", good[1]["vertex"]}, {"pixel", {20.0, 20.0}}};
  expect(Post(A, Json{{"pairs", repeated}, {"photo", 0}}), 422, "repeated_point", "same 3-D point");
  // Points 40 units beside the mesh, clicked where the mesh's vertices are: the camera
  // fits them, and the mesh then lies far outside the photo.
  Json shifted = Json::array();
  for (const auto& p : good) {
    const Eigen::Vector3f x = truth_.mesh.positions[p["vertex"].get<int>()];
    shifted.push_back(Json{{"point", {x.x() + 40.0, x.y(), x.z()}}, {"pixel", p["pixel"]}});
  }
  expect(Post(A, Json{{"pairs", shifted}, {"photo", 0}, {"initial_camera", "none"}}), 422, "mesh_not_in_photo",
         "does not project into the photo");
  expect(Post(A, Json{{"pairs", good}, {"photo", 99}}), 404, "photo_not_found", "no photo 99");
  Json wrong_size = proto::CameraToJson(truth_.camera);
  wrong_size["width"] = 200;
  wrong_size["cx"] = 99.5;
  expect(Post(A, Json{{"pairs", good}, {"photo", 0}, {"initial_camera", wrong_size}}), 422, "camera_mismatch", "200x160");

  // Roles.
  EXPECT_EQ(Client().Post(A.c_str(), Json{{"pairs", good}, {"photo", 0}}.dump(), "application/json")->status, 401);
  EXPECT_EQ(Post(A, Json{{"pairs", good}, {"photo", 0}}, kViewerToken)->status, 403);

  // Picks: bad coordinates.
  expect(Client().Get((A + "/pick?x=abc&y=3").c_str()), 400, "invalid_parameter", "x:");
  expect(Client().Get((A + "/pick?x=3").c_str()), 400, "invalid_parameter", "y:");
  expect(Client().Get((A + "/pick?x=500&y=3").c_str()), 400, "pixel_outside_image", "outside");
  expect(Client().Get((A + "/view.png?camera=left").c_str()), 400, "invalid_parameter", "camera");

  // A good request still works after all that (from a fresh capture, pose only at the
  // session's focal length); adopt bodies are strict.
  auto r = Post(A, Json{{"pairs", good}, {"capture", {{"light_dir_rti", {0.45, 0.55, 0.7}}}}, {"focal", "fixed"},
                       {"refine", "none"}});
  ASSERT_EQ(r->status, 202) << r->body;
  EXPECT_TRUE(JsonOf(r)["align"]["photo"].is_null());
  EXPECT_EQ(JsonOf(r)["align"]["photo_source"], "capture");
  expect(Post(A + "/adopt", std::string("{\"id\": 1, \"now\": true}")), 400, "unknown_key", "now");
  const Json job = WaitForAlignment("d");
  EXPECT_EQ(job["state"], "done") << job.dump();
  EXPECT_EQ(Client().Get((A + "/overlay.png?camera=clicks").c_str())->status, 200);
  expect(Client().Get((A + "/overlay.png?camera=session").c_str()), 400, "invalid_parameter", "camera");

  // Nothing stored changed: the same photos, the same camera.
  const Json after = Get("/api/v1/sessions/d");
  EXPECT_EQ(after["camera"], before["camera"]);
  EXPECT_EQ(after["num_photos"], before["num_photos"]);
  EXPECT_EQ(Get("/api/v1/sessions/d/photos")["photos"].size(), 1u);
}

INSTANTIATE_TEST_SUITE_P(Renderers, GlintdAlignTest, ::testing::Values(Backend::kGl, Backend::kCpu),
                         [](const ::testing::TestParamInfo<Backend>& info) {
                           return info.param == Backend::kGl ? std::string("gl") : std::string("cpu");
                         });

}  // namespace
}  // namespace glint::glintd
