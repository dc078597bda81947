// A session on a fixed dome over real HTTP on 127.0.0.1: the dome given from a .dome
// file (at creation, or PUT .../dome), captures and uploads that name their light by
// lamp number, suggestions that are the dome's lamps, the photos' lights equal to the
// lamps', the same fit as a session given the same photos with explicit lights, a
// restart that keeps the dome and the lamp numbers, and a 400 for every bad lamp number.
#include <gtest/gtest.h>

#include <chrono>
#include <iostream>
#include <fstream>
#include <cmath>
#include <set>
#include <thread>

#include "core/lights/dome.h"
#include "proto/api_json.h"
#include "proto/camera_json.h"
#include "proto/dome_json.h"
#include "proto/scene_json.h"
#include "server/glintd/server.h"
#include "tests/server/glintd/glintd_http_test.h"
#include "tests/server/glintd/glintd_test_util.h"

namespace glint::glintd {
namespace {

using namespace glint::glintd::testing;
using proto::Json;

Eigen::Vector3d Vec3(const Json& j) { return Eigen::Vector3d(j[0].get<double>(), j[1].get<double>(), j[2].get<double>()); }

// 25 lamps: overhead, then rings of 8 at 65, 45 and 25 degrees elevation (relight's
// order: lamp 1 first), each with its own RGB intensity (relight's ledAdjust is its inverse).
Dome TestDome() {
  Dome d;
  d.label = "test dome";
  d.geometry = DomeGeometry::kDirectional;
  auto add = [&](double az_deg, double el_deg) {
    DomeLamp l;
    const double a = az_deg * M_PI / 180, e = el_deg * M_PI / 180;
    l.dir_rti = Eigen::Vector3d(std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e));
    const int k = static_cast<int>(d.lamps.size());
    l.rgb = Eigen::Vector3d(0.8 + 0.017 * k, 1.1 - 0.011 * k, 0.9 + 0.007 * (k % 5));
    d.lamps.push_back(l);
  };
  add(0, 90);
  for (double el : {65.0, 45.0, 25.0})
    for (int i = 0; i < 8; ++i) add(45.0 * i + (el == 45.0 ? 22.5 : 0), el);
  return d;
}

class GlintdDomeTest : public GlintdHttpTest<> {
 protected:
  void SetUp() override {
    SetUpDaemon("dome", SmallSceneJson());
    read_timeout_s_ = 180;
    // The dome as a file, read back as a client would send it.
    dome_path_ = dir_->File("test.dome");
    proto::WriteDomeFile(dome_path_, TestDome());
    dome_json_ = proto::ParseJson(ReadText(dome_path_), dome_path_);
    dome_ = proto::DomeFromJson(dome_json_, dome_path_);
  }
  static std::string ReadText(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }
  httplib::Result Post(const std::string& path, const Json& body) {
    return Client().Post(path.c_str(), Bearer(kOperatorToken), body.dump(), "application/json");
  }
  httplib::Result PostText(const std::string& path, const std::string& body) {
    return Client().Post(path.c_str(), Bearer(kOperatorToken), body, "application/json");
  }
  httplib::Result Put(const std::string& path, const Json& body) {
    return Client().Put(path.c_str(), Bearer(kOperatorToken), body.dump(), "application/json");
  }
  Json Get(const std::string& path) { return JsonOf(Client().Get(path.c_str(), Bearer(kViewerToken))); }
  void Create(const Json& body) {
    auto r = Post("/api/v1/sessions", body);
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 201) << r->body;
  }
  // Waits until the session is ready with `photos` fitted and its fit converged.
  Json WaitConverged(const std::string& S, int photos) {
    Json s;
    for (int i = 0; i < 2400; ++i) {
      s = Get(S);
      if (s["state"] == "ready" && s["fit"].is_object() && s["fit"]["num_photos"] == photos &&
          s["fit"]["stage"] == "converged")
        break;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    EXPECT_EQ(s["fit"]["stage"], "converged") << s.dump();
    return s;
  }
  // The lamp's light as the daemon places it for the demo camera.
  LightSpec LampOf(int number, const Json& camera) const {
    return LampLight(dome_, number - 1, PlaceDome(proto::CameraFromJson(camera, "camera"), Eigen::Vector3d::Zero(), 1.0));
  }

  std::string dome_path_;
  Json dome_json_;
  Dome dome_;
};

// The photos' lights are the dome's lamps, exactly (the record keeps them as placed).
void ExpectLampLight(const Json& photo, int lamp, const LightSpec& l) {
  ASSERT_TRUE(photo.contains("lamp")) << photo.dump();
  EXPECT_EQ(photo["lamp"], lamp);
  EXPECT_LT((Vec3(photo["light_dir_rti"]) - l.dir_rti).norm(), 1e-12) << photo.dump();
  EXPECT_LT((Vec3(photo["color"]) - l.color).norm(), 1e-12) << photo.dump();
  EXPECT_DOUBLE_EQ(photo["intensity"].get<double>(), l.intensity);
  EXPECT_FALSE(photo.contains("light_position_world"));  // a directional dome: distant lights
}

TEST_F(GlintdDomeTest, CapturesByLampNumberFollowTheSuggestionsAndSurviveARestart) {
  StartServer();
  Create(Json{{"source", "demo"}, {"id", "d1"}, {"dome", {{"dome", dome_json_}}}});
  const std::string S = "/api/v1/sessions/d1";
  Json s = Get(S);
  ASSERT_TRUE(s["dome"].is_object()) << s.dump();
  EXPECT_EQ(s["dome"]["num_lamps"], 25);
  EXPECT_EQ(s["dome"]["geometry"], "directional");
  EXPECT_EQ(s["dome"]["near_lamps"], false);
  EXPECT_EQ(s["dome"]["dome"], dome_json_);  // kept as given
  EXPECT_EQ(Get(S + "/dome")["dome"]["num_lamps"], 25);
  const Json camera = Get(S + "/camera");

  // Follow the planner: every suggestion is one of the dome's lamps.
  constexpr int kPhotos = 14;
  std::vector<int> taken;
  int suggested_lamps = 0;
  for (int i = 0; i < kPhotos; ++i) {
    int lamp = 0;
    auto sr = Client().Get((S + "/suggestions").c_str(), Bearer(kViewerToken));
    if (sr && sr->status == 200) {
      const Json plan = JsonOf(sr);
      for (const Json& sg : plan["suggestions"]) {
        ASSERT_TRUE(sg.contains("lamp")) << sg.dump();
        const int k = sg["lamp"].get<int>();
        ASSERT_GE(k, 1);
        ASSERT_LE(k, 25);
        EXPECT_LT((Vec3(sg["light_dir_rti"]) - dome_.lamps[k - 1].dir_rti).norm(), 1e-9) << sg.dump();
        ++suggested_lamps;
        if (!lamp && std::find(taken.begin(), taken.end(), k) == taken.end()) lamp = k;
      }
    }
    for (int k = 1; !lamp; ++k)  // before the first plan, or when the plan repeats a lamp
      if (std::find(taken.begin(), taken.end(), k) == taken.end()) lamp = k;
    auto r = Post(S + "/capture?wait=fit", Json{{"lamp", lamp}});
    ASSERT_EQ(r->status, 201) << r->body;
    ExpectLampLight(JsonOf(r)["photo"], lamp, LampOf(lamp, camera));
    taken.push_back(lamp);
  }
  EXPECT_GE(suggested_lamps, kPhotos - 1);
  EXPECT_EQ(std::set<int>(taken.begin(), taken.end()).size(), taken.size());
  const Json lights = Get(S + "/lights")["lights"];
  ASSERT_EQ(lights.size(), std::size_t(kPhotos));
  for (int i = 0; i < kPhotos; ++i) EXPECT_EQ(lights[i]["lamp"], taken[i]);
  s = WaitConverged(S, kPhotos);
  const Json model = Get(S + "/model.json");

  // The same photos with explicit lights (each lamp's direction and RGB): the same fit.
  Create(Json{{"source", "demo"}, {"id", "e1"}});
  const std::string E = "/api/v1/sessions/e1";
  for (int i = 0; i < kPhotos; ++i) {
    auto img = Client().Get((S + "/photos/" + std::to_string(i) + "/image").c_str(), Bearer(kViewerToken));
    ASSERT_EQ(img->status, 200);
    const LightSpec l = LampOf(taken[i], camera);
    const Json meta{{"light_dir_rti", {l.dir_rti.x(), l.dir_rti.y(), l.dir_rti.z()}},
                    {"intensity", l.intensity},
                    {"color", {l.color.x(), l.color.y(), l.color.z()}}};
    httplib::MultipartFormDataItems form{{"image", img->body, "photo.tif", "image/tiff"},
                                         {"meta", meta.dump(), "", "application/json"}};
    auto r = Client().Post((E + "/photos?wait=fit").c_str(), Bearer(kOperatorToken), form);
    ASSERT_EQ(r->status, 201) << r->body;
    EXPECT_FALSE(JsonOf(r)["photo"].contains("lamp"));
  }
  const Json e = WaitConverged(E, kPhotos);
  const Json explicit_model = Get(E + "/model.json");
  int both = 0, only_one = 0;
  double max_kd_diff = 0;
  for (std::size_t v = 0; v < model["kd"].size(); ++v) {
    const bool a = !model["kd"][v].is_null(), b = !explicit_model["kd"][v].is_null();
    if (a && b) {
      ++both;
      max_kd_diff = std::max(max_kd_diff, std::abs(model["kd"][v].get<double>() - explicit_model["kd"][v].get<double>()));
    } else if (a != b) {
      ++only_one;
    }
  }
  std::cout << "dome session by lamp number vs the same photos with explicit lights: albedo determined at " << both
            << " vertices in both, " << only_one << " in one only; max |kd difference| " << max_kd_diff
            << "; rms residual " << s["fit"]["rms_residual"] << " vs " << e["fit"]["rms_residual"] << "\n";
  EXPECT_GT(both, 100);
  EXPECT_LE(only_one, both / 50) << "vertices determined in one fit only";
  EXPECT_LT(max_kd_diff, 1e-3);
  EXPECT_NEAR(s["fit"]["rms_residual"].get<double>(), e["fit"]["rms_residual"].get<double>(),
              0.02 * e["fit"]["rms_residual"].get<double>());
  EXPECT_GT(s["coverage"]["area_fraction"]["diffuse"].get<double>() +
                s["coverage"]["area_fraction"]["specular"].get<double>() +
                s["coverage"]["area_fraction"]["well_determined"].get<double>(),
            0.5)
      << s["coverage"].dump();

  // A restart keeps the dome, the lamp numbers and the lights; lamps still name lights.
  server_.reset();
  StartServer();
  s = WaitConverged(S, kPhotos);
  EXPECT_EQ(s["dome"]["dome"], dome_json_);
  EXPECT_TRUE(s["replay"]["problems"].empty()) << s.dump();
  EXPECT_EQ(Get(S + "/lights")["lights"], lights);
  for (int i = 0; i < kPhotos; ++i) ExpectLampLight(Get(S + "/photos/" + std::to_string(i)), taken[i], LampOf(taken[i], camera));
  int next = 1;
  while (std::find(taken.begin(), taken.end(), next) != taken.end()) ++next;
  auto r = Post(S + "/capture?wait=fit", Json{{"lamp", next}});
  ASSERT_EQ(r->status, 201) << r->body;
  ExpectLampLight(JsonOf(r)["photo"], next, LampOf(next, camera));
  const Json plan = Get(S + "/suggestions");
  ASSERT_FALSE(plan["suggestions"].empty()) << plan.dump();
  for (const Json& sg : plan["suggestions"]) EXPECT_TRUE(sg.contains("lamp")) << sg.dump();
}

TEST_F(GlintdDomeTest, EveryBadLampNumberIsA400NamingIt) {
  StartServer();
  Create(Json{{"source", "demo"}, {"id", "nd"}});
  // No dome: a lamp number names nothing.
  auto r = Post("/api/v1/sessions/nd/capture", Json{{"lamp", 1}});
  EXPECT_EQ(r->status, 400) << r->body;
  EXPECT_EQ(ErrorCode(r), "no_dome");
  EXPECT_NE(ErrorMessage(r).find("lamp"), std::string::npos) << ErrorMessage(r);
  const std::string png = PngBytes(CaptureRenderer(SmallScene()).Render(Eigen::Vector3d(0, 0, 1), 0).image);
  r = Client().Post("/api/v1/sessions/nd/photos?lamp=1", Bearer(kOperatorToken), png, "image/png");
  EXPECT_EQ(r->status, 400) << r->body;
  EXPECT_EQ(ErrorCode(r), "no_dome");
  EXPECT_EQ(Client().Get("/api/v1/sessions/nd/dome", Bearer(kViewerToken))->status, 404);

  // The dome by PUT (before any photo).
  r = Put("/api/v1/sessions/nd/dome", Json{{"dome", dome_json_}});
  ASSERT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(JsonOf(r)["dome"]["num_lamps"], 25);
  const std::string S = "/api/v1/sessions/nd";

  // Capture bodies: out of range, not an integer, overflow, with another light.
  const std::vector<std::pair<std::string, std::string>> bodies = {
      {R"({"lamp": 0})", "below 1"},
      {R"({"lamp": -3})", "below 1"},
      {R"({"lamp": 26})", "26 is not a lamp of the session's dome (it has 25"},
      {R"({"lamp": 2.5})", "not an integer"},
      {R"({"lamp": "3"})", "expected an integer"},
      {R"({"lamp": null})", "expected an integer"},
      {R"({"lamp": [1]})", "expected an integer"},
      {R"({"lamp": 1e30})", "out of range"},
      {R"({"lamp": 4294967297})", "too large"},
      {R"({"lamp": 99999999999999999999})", "lamp"},
      {R"({"lamp": 2147483648})", "too large"},
      {R"({"lamp": 1, "light_dir_rti": [0, 0, 1]})", "not with \"lamp\""},
      {R"({"lamp": 1, "color": [1, 1, 1]})", "not with \"lamp\""},
      {R"({"lamp": 1, "light_source": "sphere"})", "not with \"light_source\""},
  };
  for (const auto& [body, says] : bodies) {
    r = PostText(S + "/capture", body);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 400) << body << " -> " << r->body;
    EXPECT_EQ(ErrorCode(r), "invalid_lamp") << body << " -> " << r->body;
    EXPECT_NE(ErrorMessage(r).find("lamp"), std::string::npos) << body << " -> " << r->body;
    EXPECT_NE(ErrorMessage(r).find(says), std::string::npos) << body << " -> " << r->body;
  }
  // Uploads: ?lamp= with a raw body, "lamp" in a form's meta.
  for (const char* q : {"lamp=0", "lamp=26", "lamp=abc", "lamp=2.5", "lamp=-1", "lamp=", "lamp=99999999999",
                               "lamp=4294967297", "lamp=1&light=0,0,1"}) {
    r = Client().Post((S + "/photos?" + std::string(q)).c_str(), Bearer(kOperatorToken), png, "image/png");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 400) << q << " -> " << r->body;
    EXPECT_EQ(ErrorCode(r), "invalid_lamp") << q << " -> " << r->body;
    EXPECT_NE(ErrorMessage(r).find("lamp"), std::string::npos) << q << " -> " << r->body;
  }
  httplib::MultipartFormDataItems bad_form{{"image", png, "p.png", "image/png"},
                                           {"meta", R"({"lamp": 40})", "", "application/json"}};
  r = Client().Post((S + "/photos").c_str(), Bearer(kOperatorToken), bad_form);
  EXPECT_EQ(r->status, 400) << r->body;
  EXPECT_EQ(ErrorCode(r), "invalid_lamp");
  EXPECT_EQ(Get(S)["num_photos"], 0);  // nothing was stored

  // Bad domes.
  r = Put(S + "/dome", Json{{"dome", {{"directions", Json::array()}}}});
  EXPECT_EQ(r->status, 400) << r->body;
  EXPECT_EQ(ErrorCode(r), "invalid_dome");
  Json spherical = dome_json_;
  spherical["lightConfiguration"] = "spherical";
  spherical["domeDiameter"] = 80;
  spherical.erase("positionsSphere");
  spherical.erase("positions3d");
  r = Put(S + "/dome", Json{{"dome", spherical}});
  EXPECT_EQ(r->status, 400) << r->body;
  EXPECT_NE(ErrorMessage(r).find("world_per_dome_unit"), std::string::npos) << r->body;
  EXPECT_EQ(Put(S + "/dome", Json{{"dome", dome_json_}, {"world_per_dome_unit", -1}})->status, 400);
  EXPECT_EQ(Put(S + "/dome", Json{{"dome", dome_json_}, {"colour", 1}})->status, 400);

  // Good lamp numbers on the upload paths, then the dome is fixed.
  r = Client().Post((S + "/photos?lamp=2").c_str(), Bearer(kOperatorToken), png, "image/png");
  ASSERT_EQ(r->status, 201) << r->body;
  const Json camera = Get(S + "/camera");
  ExpectLampLight(JsonOf(r)["photo"], 2, LampOf(2, camera));
  httplib::MultipartFormDataItems form{{"image", png, "p.png", "image/png"},
                                       {"meta", R"({"lamp": 25})", "", "application/json"}};
  r = Client().Post((S + "/photos").c_str(), Bearer(kOperatorToken), form);
  ASSERT_EQ(r->status, 201) << r->body;
  ExpectLampLight(JsonOf(r)["photo"], 25, LampOf(25, camera));
  r = Put(S + "/dome", Json{{"dome", dome_json_}});
  EXPECT_EQ(r->status, 409) << r->body;
  EXPECT_EQ(ErrorCode(r), "session_has_photos");
}

// Near lamps: the small scene rendered by the simulated camera with lamps 2.5 object
// radii from its centre (the simulator's light_falloff effect), and a spherical dome
// whose lamps stand exactly there (in cm, 10 per world unit).
class GlintdNearDomeTest : public GlintdDomeTest {
 protected:
  static constexpr double kDistance = 2.5;  // object radii
  void SetUp() override {
    Json scene = proto::ParseJson(SmallSceneJson(), "scene");
    scene["effects"]["light_falloff"] = Json{{"distance", kDistance}};
    scene_ = proto::SceneFromJson(scene, "", "scene");
    SetUpDaemon("near-dome", scene.dump());
    read_timeout_s_ = 180;
    // Where the simulator puts its lamps: centre + direction * distance (world units).
    const CaptureRenderer renderer(scene_);
    const LightSpec up = renderer.Render(Eigen::Vector3d::UnitZ(), 0).light;
    radius_world_ = up.reference_distance;
    center_world_ = *up.position_world - renderer.Capture().camera.LightDirWorldFromRti(Eigen::Vector3d::UnitZ()) * radius_world_;
    Dome d = TestDome();
    for (auto& l : d.lamps) l.rgb = Eigen::Vector3d::Ones();
    dome_json_ = proto::DomeToJson(d);
    dome_json_["lightConfiguration"] = "spherical";
    dome_json_["domeDiameter"] = 2 * radius_world_ * 10;  // cm
    dome_json_.erase("positionsSphere");  // on the sphere from the directions
    dome_json_.erase("positions3d");
    dome_ = proto::DomeFromJson(dome_json_, "near.dome");
  }
  // Captures kPhotos photos by lamp number (the suggestions' lamps first) into the
  // near-lamp dome session `id`, then fits the same photos as distant lights in
  // `distant_id`: the near-lamp fit explains the falloff the distant one cannot.
  // *near: the converged near-lamp session.
  static constexpr int kPhotos = 16;
  void NearLampsAgainstDistantLights(const std::string& id, const std::string& distant_id, Json* near) {
    const Json origin{center_world_.x(), center_world_.y(), center_world_.z()};
    Create(Json{{"source", "demo"},
                {"id", id},
                {"dome", {{"dome", dome_json_}, {"origin_world", origin}, {"world_per_dome_unit", 0.1}}}});
    const std::string S = "/api/v1/sessions/" + id;
    EXPECT_EQ(Get(S)["dome"]["near_lamps"], true);
    const CaptureRenderer renderer(scene_);
    std::vector<int> taken;
    for (int i = 0; i < kPhotos; ++i) {
      int lamp = 0;
      const Json plan = Get(S + "/suggestions");
      if (i > 0) {
        EXPECT_FALSE(plan["suggestions"].empty()) << plan.dump();
      }
      for (const Json& sg : plan["suggestions"]) {
        ASSERT_TRUE(sg.contains("lamp")) << sg.dump();
        const int k = sg["lamp"].get<int>();
        if (!lamp && std::find(taken.begin(), taken.end(), k) == taken.end()) lamp = k;
      }
      for (int k = 1; !lamp; ++k)
        if (std::find(taken.begin(), taken.end(), k) == taken.end()) lamp = k;
      auto r = Post(S + "/capture?wait=fit", Json{{"lamp", lamp}});
      ASSERT_EQ(r->status, 201) << r->body;
      const Json p = JsonOf(r)["photo"];
      // The lamp where the simulator lit the scene from, at its distance.
      const LightSpec truth = renderer.Render(dome_.lamps[lamp - 1].dir_rti, 0).light;
      ASSERT_TRUE(p.contains("light_position_world")) << p.dump();
      EXPECT_EQ(p["lamp"], lamp);
      EXPECT_LT((Vec3(p["light_position_world"]) - *truth.position_world).norm(), 1e-9) << p.dump();
      EXPECT_NEAR(p["reference_distance"].get<double>(), truth.reference_distance, 1e-9);
      EXPECT_LT((Vec3(p["light_dir_rti"]) - truth.dir_rti).norm(), 1e-9);
      taken.push_back(lamp);
    }
    *near = WaitConverged(S, kPhotos);

    // The same photos as distant lights along each lamp's direction: the falloff across the
    // object is left unexplained.
    Create(Json{{"source", "demo"}, {"id", distant_id}});
    const std::string F = "/api/v1/sessions/" + distant_id;
    for (int i = 0; i < kPhotos; ++i) {
      auto img = Client().Get((S + "/photos/" + std::to_string(i) + "/image").c_str(), Bearer(kViewerToken));
      ASSERT_EQ(img->status, 200);
      const Eigen::Vector3d d = dome_.lamps[taken[i] - 1].dir_rti;
      const Json meta{{"light_dir_rti", {d.x(), d.y(), d.z()}}};
      httplib::MultipartFormDataItems form{{"image", img->body, "photo.tif", "image/tiff"},
                                           {"meta", meta.dump(), "", "application/json"}};
      auto r = Client().Post((F + "/photos?wait=fit").c_str(), Bearer(kOperatorToken), form);
      ASSERT_EQ(r->status, 201) << r->body;
    }
    const Json distant = WaitConverged(F, kPhotos);
    const double near_rms = (*near)["fit"]["rms_residual"].get<double>();
    const double far_rms = distant["fit"]["rms_residual"].get<double>();
    std::cout << "near-lamp dome session (" << BackendName(options_.fit_backend) << "): rms residual " << near_rms
              << " (near lamps) vs " << far_rms << " (the same photos as distant lights)\n";
    EXPECT_LT(near_rms, 0.3 * far_rms);
  }
  Scene scene_;
  double radius_world_ = 0;
  Eigen::Vector3d center_world_;
};

TEST_F(GlintdNearDomeTest, NearLampsByNumberAreWhereTheSimulatorPutThem) {
  StartServer();
  Json near;
  NearLampsAgainstDistantLights("n1", "f1", &near);
  const std::string S = "/api/v1/sessions/n1";
  const double near_rms = near["fit"]["rms_residual"].get<double>();

  // A restart replays the same near lamps.
  const Json lights = Get(S + "/lights")["lights"];
  server_.reset();
  StartServer();
  const Json again = WaitConverged(S, kPhotos);
  EXPECT_EQ(Get(S + "/lights")["lights"], lights);
  EXPECT_NEAR(again["fit"]["rms_residual"].get<double>(), near_rms, 0.05 * near_rms);
}

// Every backend fits near lamps: on cpu-simd the near-lamp dome session is created
// and fitted as on the cpu reference (each vertex's own direction and falloff).
TEST_F(GlintdNearDomeTest, NearLampDomesFitOnTheFloatBackend) {
  options_.fit_backend = Backend::kCpuSimd;
  StartServer();
  Json near;
  NearLampsAgainstDistantLights("n2", "f2", &near);
  EXPECT_EQ(Get("/api/v1/sessions/n2")["dome"]["near_lamps"], true);
  // PUT of a near-lamp dome on a session there is accepted too.
  Create(Json{{"source", "demo"}, {"id", "n3"}});
  auto r = Put("/api/v1/sessions/n3/dome", Json{{"dome", dome_json_}, {"world_per_dome_unit", 0.1}});
  EXPECT_EQ(r->status, 200) << r->body;
}

}  // namespace
}  // namespace glint::glintd
