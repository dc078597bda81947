// glintd's chrome sphere over real HTTP on 127.0.0.1: the sphere set once (detected in
// a capture, or by hand), captures and uploads without a light direction get theirs
// from the sphere's highlight, a photo whose highlight cannot be found is stored,
// flagged and kept out of the fit until the user gives its direction, a restart keeps
// the sphere and the flags, and bad requests get clear 4xx answers.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include <opencv2/imgproc.hpp>

#include "core/calib/light_direction.h"
#include "core/sim/simulator.h"
#include "proto/api_json.h"
#include "server/glintd/server.h"
#include "tests/server/glintd/glintd_http_test.h"
#include "tests/server/glintd/glintd_test_util.h"

namespace glint::glintd {
namespace {

using namespace glint::glintd::testing;
using proto::Json;

// 320x240 (the sphere's radius is then about 22 px), the simulator's chrome sphere in
// the lower-left corner, 16-bit photos: small enough for a session in seconds.
const char* kSphereScene = R"({
  "version": 1, "seed": 7,
  "mesh": {"builtin": "concave", "subdivisions": 3},
  "material": {"type": "uniform", "params": {"kd": 0.6, "color": [0.9, 0.6, 0.3], "ks": 0.3, "shininess": 30}},
  "camera": {"width": 320, "height": 240, "hfov_deg": 30},
  "lights": {"pattern": "spiral", "count": 8, "min_elevation_deg": 20},
  "effects": {"chrome_sphere": {"light_angular_radius_deg": 3.0}, "specular": {},
              "sensor_noise": {"read_sigma": 0.002}, "quantization": {"bits": 16}}
})";

// Detected directions agree with the true ones within this (the core test at 640x480
// measures 0.75 deg worst; this sphere is about half the size).
constexpr double kToleranceDeg = 2.0;

Eigen::Vector3d Dir(double az_deg, double el_deg) {
  const double a = az_deg * M_PI / 180, e = el_deg * M_PI / 180;
  return Eigen::Vector3d(std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e));
}

Eigen::Vector3d Vec3(const Json& j) { return Eigen::Vector3d(j[0].get<double>(), j[1].get<double>(), j[2].get<double>()); }

class GlintdSphereTest : public GlintdHttpTest<> {
 protected:
  void SetUp() override { SetUpDaemon("sphere", kSphereScene); }
  httplib::Result Put(const std::string& path, const Json& body, const char* token = kOperatorToken) {
    return Client().Put(path.c_str(), Bearer(token), body.dump(), "application/json");
  }
  httplib::Result Post(const std::string& path, const Json& body) {
    return Client().Post(path.c_str(), Bearer(kOperatorToken), body.dump(), "application/json");
  }
  Json Get(const std::string& path) { return JsonOf(Client().Get(path.c_str(), Bearer(kViewerToken))); }
  void CreateDemo(const std::string& id) {
    auto r = Post("/api/v1/sessions", Json{{"source", "demo"}, {"id", id}});
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 201) << r->body;
  }
};

TEST_F(GlintdSphereTest, DetectedLightsFlaggedPhotoOverrideAndRestart) {
  StartServer();
  CreateDemo("s1");
  const std::string S = "/api/v1/sessions/s1";

  // Without a sphere a capture must give its direction.
  auto r = Post(S + "/capture", Json::object());
  EXPECT_EQ(r->status, 400) << r->body;
  EXPECT_EQ(ErrorCode(r), "missing_light");
  EXPECT_EQ(Client().Get((S + "/sphere").c_str(), Bearer(kViewerToken))->status, 404);

  // The sphere, found in a capture (the frame is not stored as a photo). Viewers may not set it.
  EXPECT_EQ(Put(S + "/sphere", Json{{"capture", {{"light_dir_rti", {0, 0, 1}}}}}, kViewerToken)->status, 403);
  r = Put(S + "/sphere", Json{{"capture", {{"light_dir_rti", {0.3, 0.2, 0.93}}}}});
  ASSERT_EQ(r->status, 200) << r->body;
  const Json sphere = JsonOf(r)["sphere"];
  EXPECT_FALSE(sphere["manual"].get<bool>());
  EXPECT_EQ(sphere["detected_from"], "the captured frame");
  const SimulatedCapture& cap = CaptureRenderer(proto::SceneFromJson(proto::ParseJson(kSphereScene, "scene"), "", "scene")).Capture();
  ASSERT_TRUE(cap.chrome_sphere);
  const Eigen::Vector2d true_center = cap.chrome_sphere->center_px;
  EXPECT_LT((Eigen::Vector2d(sphere["center_px"][0], sphere["center_px"][1]) - true_center).norm(), 1.5) << sphere.dump();
  EXPECT_NEAR(sphere["radius_px"].get<double>(), cap.chrome_sphere->radius_px, 1.5);
  EXPECT_EQ(Get(S + "/photos")["photos"].size(), 0u);

  // Captures without a direction: the rig tells the (simulated) camera where the lamp
  // is, the stored direction is the one the sphere gives.
  const std::vector<Eigen::Vector3d> truth = {Dir(0, 60), Dir(72, 45), Dir(144, 30), Dir(216, 50), Dir(288, 25)};
  double worst = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    r = Post(S + "/capture?wait=fit",
             Json{{"light_source", "sphere"}, {"light_dir_rti", {truth[i].x(), truth[i].y(), truth[i].z()}}});
    ASSERT_EQ(r->status, 201) << r->body;
    const Json p = JsonOf(r)["photo"];
    EXPECT_EQ(p["light_origin"], "detected") << p.dump();
    EXPECT_EQ(p["light_flag"], "") << p.dump();
    EXPECT_EQ(p["detection"]["status"], "ok");
    ASSERT_TRUE(p["light_dir_rti"].is_array()) << p.dump();
    const double err = AngleDeg(Vec3(p["light_dir_rti"]), truth[i]);
    EXPECT_LT(err, kToleranceDeg) << "light " << i << ": " << p.dump();
    worst = std::max(worst, err);
    EXPECT_EQ(JsonOf(r)["session"]["fit"]["num_photos"], static_cast<int>(i + 1));
  }
  std::cout << "worst detected-light error over " << truth.size() << " captures: " << worst << " deg\n";
  Json s = Get(S);
  const double covered = s["coverage"]["area_fraction"]["diffuse"].get<double>() +
                         s["coverage"]["area_fraction"]["specular"].get<double>() +
                         s["coverage"]["area_fraction"]["well_determined"].get<double>();
  EXPECT_GT(covered, 0.05) << s["coverage"].dump();  // the fit and coverage advanced on the detected lights
  const Json sugg = Get(S + "/suggestions");
  EXPECT_FALSE(sugg["suggestions"].empty()) << sugg.dump();

  // A photo whose highlight cannot be found (the lamp hidden behind the sphere: its
  // disc shows only the dark room), uploaded without a direction: stored, flagged, not fitted.
  const CaptureRenderer renderer(proto::SceneFromJson(proto::ParseJson(kSphereScene, "scene"), "", "scene"));
  cv::Mat hidden = renderer.Render(Dir(30, 40), 99).image.clone();
  cv::circle(hidden, cv::Point(cvRound(true_center.x()), cvRound(true_center.y())),
             cvRound(cap.chrome_sphere->radius_px * 0.98), cv::Scalar::all(400), cv::FILLED);
  r = Client().Post((S + "/photos?wait=fit").c_str(), Bearer(kOperatorToken), PngBytes(hidden), "image/png");
  ASSERT_EQ(r->status, 201) << r->body;
  const Json flagged = JsonOf(r)["photo"];
  const int flagged_number = flagged["number"];
  std::cout << "flagged: " << flagged["light_flag"].get<std::string>() << "\n";
  EXPECT_NE(flagged["light_flag"], "") << flagged.dump();
  EXPECT_TRUE(flagged["light_dir_rti"].is_null());
  EXPECT_NE(flagged["detection"]["status"], "ok");
  EXPECT_EQ(JsonOf(r)["session"]["fit"]["num_photos"], 5);
  EXPECT_EQ(JsonOf(r)["session"]["num_photos"], 6);
  EXPECT_EQ(JsonOf(r)["session"]["num_flagged"], 1);
  const Json lights = Get(S + "/lights")["lights"];
  ASSERT_EQ(lights.size(), 6u);
  EXPECT_TRUE(lights[5]["light_dir_rti"].is_null());

  // Restart: sphere and flag survive, the flagged photo stays out of the fit.
  server_.reset();
  StartServer();
  for (int i = 0; i < 400; ++i) {
    s = Get(S);
    if (s["state"] == "ready" && s["fit"]["num_photos"] == 5) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_EQ(s["state"], "ready") << s.dump();
  EXPECT_EQ(s["fit"]["num_photos"], 5);
  EXPECT_EQ(s["num_flagged"], 1);
  EXPECT_TRUE(s["replay"]["problems"].empty()) << s.dump();
  EXPECT_EQ(Get(S + "/sphere")["sphere"], sphere);
  EXPECT_EQ(Get(S + "/photos/" + std::to_string(flagged_number))["light_flag"], flagged["light_flag"]);

  // The user gives its direction: it enters the fit, durably.
  r = Put(S + "/photos/" + std::to_string(flagged_number) + "/light", Json{{"light_dir_rti", {0.1, 0.2, -0.5}}});
  EXPECT_EQ(r->status, 400) << r->body;  // below the horizon
  EXPECT_EQ(ErrorCode(r), "invalid_light_direction");
  EXPECT_EQ(Put(S + "/photos/77/light", Json{{"light_dir_rti", {0, 0, 1}}})->status, 404);
  const Eigen::Vector3d given = Dir(30, 40);
  r = Put(S + "/photos/" + std::to_string(flagged_number) + "/light?wait=fit",
          Json{{"light_dir_rti", {given.x(), given.y(), given.z()}}});
  ASSERT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(JsonOf(r)["photo"]["light_origin"], "override");
  EXPECT_EQ(JsonOf(r)["photo"]["light_flag"], "");
  EXPECT_EQ(JsonOf(r)["session"]["fit"]["num_photos"], 6);
  EXPECT_EQ(JsonOf(r)["session"]["num_flagged"], 0);
  EXPECT_LT(AngleDeg(Vec3(Get(S + "/lights")["lights"][5]["light_dir_rti"]), given), 1e-6);
  server_.reset();
  StartServer();
  for (int i = 0; i < 400; ++i) {
    s = Get(S);
    if (s["state"] == "ready" && s["fit"]["num_photos"] == 6) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_EQ(s["fit"]["num_photos"], 6) << s.dump();
  EXPECT_EQ(Get(S + "/photos/" + std::to_string(flagged_number))["light_origin"], "override");
}

TEST_F(GlintdSphereTest, ManualCircleAndBadRequests) {
  StartServer();
  CreateDemo("s2");
  const std::string S = "/api/v1/sessions/s2";
  // A circle outside the image, too small, or malformed.
  auto r = Put(S + "/sphere", Json{{"circle", {{"center_px", {310, 120}}, {"radius_px", 30}}}});
  EXPECT_EQ(r->status, 422) << r->body;
  EXPECT_EQ(ErrorCode(r), "circle_outside_image");
  EXPECT_NE(ErrorMessage(r).find("320x240"), std::string::npos) << ErrorMessage(r);
  EXPECT_EQ(Put(S + "/sphere", Json{{"circle", {{"center_px", {100, 100}}, {"radius_px", 1}}}})->status, 422);
  r = Put(S + "/sphere", Json{{"circle", {{"center_px", {100}}, {"radius_px", 20}}}});
  EXPECT_EQ(r->status, 400) << r->body;
  r = Put(S + "/sphere", Json{{"photo", 0}, {"circle", {{"center_px", {100, 100}}, {"radius_px", 20}}}});
  EXPECT_EQ(r->status, 400) << r->body;
  EXPECT_NE(ErrorMessage(r).find("exactly one"), std::string::npos);
  EXPECT_EQ(ErrorCode(Put(S + "/sphere", Json{{"circel", 1}})), "invalid_input");
  EXPECT_EQ(Put(S + "/sphere", Json{{"photo", 3}})->status, 404);
  // No sphere inside a region that holds none (the upper-right corner), or a region off the image.
  r = Put(S + "/sphere", Json{{"capture", {{"light_dir_rti", {0, 0, 1}}}}, {"region", {270, 0, 50, 40}}});
  EXPECT_EQ(r->status, 422) << r->body;
  EXPECT_EQ(ErrorCode(r), "sphere_not_found");
  EXPECT_NE(ErrorMessage(r).find("no chrome sphere found"), std::string::npos) << ErrorMessage(r);
  r = Put(S + "/sphere", Json{{"capture", {{"light_dir_rti", {0, 0, 1}}}}, {"region", {300, 0, 120, 80}}});
  EXPECT_EQ(r->status, 422) << r->body;
  EXPECT_EQ(ErrorCode(r), "region_outside_image");
  EXPECT_EQ(Client().Get((S + "/sphere").c_str(), Bearer(kViewerToken))->status, 404);
  // An explicit sphere capture without a sphere.
  r = Post(S + "/capture", Json{{"light_source", "sphere"}, {"light_dir_rti", {0, 0, 1}}});
  EXPECT_EQ(r->status, 409) << r->body;
  EXPECT_EQ(ErrorCode(r), "no_sphere");
  EXPECT_EQ(ErrorCode(Post(S + "/capture", Json{{"light_source", "lamp"}})), "invalid_input");

  // A manual circle where the simulator put the sphere: directions come from it too.
  const SimulatedCapture& cap =
      CaptureRenderer(proto::SceneFromJson(proto::ParseJson(kSphereScene, "scene"), "", "scene")).Capture();
  ASSERT_TRUE(cap.chrome_sphere);
  r = Put(S + "/sphere", Json{{"circle",
                               {{"center_px", {cap.chrome_sphere->center_px.x(), cap.chrome_sphere->center_px.y()}},
                                {"radius_px", cap.chrome_sphere->radius_px}}}});
  ASSERT_EQ(r->status, 200) << r->body;
  EXPECT_TRUE(JsonOf(r)["sphere"]["manual"].get<bool>());
  const Eigen::Vector3d truth = Dir(100, 50);
  r = Post(S + "/capture", Json{{"light_source", "sphere"}, {"light_dir_rti", {truth.x(), truth.y(), truth.z()}}});
  ASSERT_EQ(r->status, 201) << r->body;
  const Json p = JsonOf(r)["photo"];
  ASSERT_TRUE(p["light_dir_rti"].is_array()) << p.dump();
  // The simulator's radius is the pinhole approximation at the centre's depth, so the
  // hand-given circle is slightly off the true outline: a looser bound than detection.
  EXPECT_LT(AngleDeg(Vec3(p["light_dir_rti"]), truth), 4.0) << p.dump();
}

}  // namespace
}  // namespace glint::glintd
