// glintd's exposure bracketing over real HTTP on 127.0.0.1, with the simulated camera's
// saturation effect: the session's hdr settings (stored, shown, bad values 400), a
// capture whose fit samples clip takes a shorter bracket under the same light, stores
// every frame and the merged float photo before its 201, lists the bracket in its
// record, and a restart reads it all back into the fit.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <thread>

#include <opencv2/imgcodecs.hpp>

#include "proto/api_json.h"
#include "server/glintd/server.h"
#include "server/glintd/store.h"
#include "tests/server/glintd/glintd_http_test.h"
#include "tests/server/glintd/glintd_test_util.h"

namespace glint::glintd {
namespace {

namespace fs = std::filesystem;
using namespace glint::glintd::testing;
using proto::Json;

// A shiny sphere whose highlights clip at the camera's exposure (the saturation effect).
const char* kShinyScene = R"({
  "version": 1, "seed": 3,
  "mesh": {"builtin": "sphere", "subdivisions": 3},
  "material": {"type": "uniform", "params": {"kd": 0.3, "color": [1.0, 0.8, 0.6], "ks": 0.8, "shininess": 20}},
  "camera": {"width": 128, "height": 128, "hfov_deg": 30},
  "lights": {"pattern": "spiral", "count": 8, "min_elevation_deg": 20},
  "effects": {"specular": {}, "sensor_noise": {"read_sigma": 0.002}, "quantization": {"bits": 16},
              "saturation": {"exposure": 2.0}}
})";

class GlintdHdrTest : public GlintdHttpTest<> {
 protected:
  void SetUp() override {
    SetUpDaemon("hdr", kShinyScene);
    StartServer();
  }
  httplib::Result Post(const std::string& path, const Json& body) {
    return Client().Post(path.c_str(), Bearer(kOperatorToken), body.dump(), "application/json");
  }
  Json Get(const std::string& path) { return JsonOf(Client().Get(path.c_str(), Bearer(kViewerToken))); }
};

TEST_F(GlintdHdrTest, SettingsAreStoredShownAndCheckedWithFourHundreds) {
  auto r = Post("/api/v1/sessions", Json{{"source", "demo"}, {"id", "plain"}});
  ASSERT_EQ(r->status, 201) << r->body;
  EXPECT_EQ(JsonOf(r)["hdr"]["policy"], "off");
  r = Post("/api/v1/sessions",
           Json{{"source", "demo"}, {"id", "hdr"}, {"hdr", {{"policy", "auto"}, {"stops", 3}, {"stop_ev", 1.5}}}});
  ASSERT_EQ(r->status, 201) << r->body;
  EXPECT_EQ(JsonOf(r)["hdr"]["policy"], "auto");
  EXPECT_EQ(JsonOf(r)["hdr"]["stops"], 3);
  EXPECT_EQ(Get("/api/v1/sessions/hdr")["hdr"]["stop_ev"], 1.5);
  const Json stored = proto::ParseJson(ReadFileBytes(options_.data_dir + "/sessions/hdr/session.json"), "session.json");
  EXPECT_EQ(stored["hdr"]["policy"], "auto");
  struct Bad {
    Json hdr;
    std::string says;
  };
  for (const Bad& b : {Bad{{{"policy", "sometimes"}}, "request.hdr.policy"},
                       Bad{{{"policy", "auto"}, {"stops", 0}}, "request.hdr.stops"},
                       Bad{{{"policy", "auto"}, {"stop_ev", 10}}, "request.hdr.stop_ev"},
                       Bad{{{"policy", "auto"}, {"clipped_fraction", 2}}, "request.hdr.clipped_fraction"},
                       Bad{{{"policy", "auto"}, {"brackets", 2}}, "brackets"},
                       Bad{{{"stops", 2}}, "policy"},
                       Bad{"auto", "request.hdr"}}) {
    r = Post("/api/v1/sessions", Json{{"source", "demo"}, {"hdr", b.hdr}});
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 400) << b.hdr.dump() << ": " << r->body;
    EXPECT_NE(ErrorMessage(r).find(b.says), std::string::npos) << b.hdr.dump() << ": " << ErrorMessage(r);
  }
}

TEST_F(GlintdHdrTest, BracketingTurnedOnMidSessionAppliesToTheCapturesAfterIt) {
  auto r = Post("/api/v1/sessions", Json{{"source", "demo"}, {"id", "mid"}});
  ASSERT_EQ(r->status, 201) << r->body;
  const Json light = Json{{"light_dir_rti", {0.1, 0.1, 1.0}}};  // the highlight clips
  r = Post("/api/v1/sessions/mid/capture?wait=fit", light);
  ASSERT_EQ(r->status, 201) << r->body;
  EXPECT_FALSE(JsonOf(r)["photo"].contains("bracket"));
  auto put = [&](const Json& body, const char* token = kOperatorToken) {
    return Client().Put("/api/v1/sessions/mid/hdr", Bearer(token), body.dump(), "application/json");
  };
  r = put(Json{{"policy", "auto"}, {"stops", 2}});
  ASSERT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(JsonOf(r)["policy"], "auto");
  EXPECT_EQ(Get("/api/v1/sessions/mid/hdr"), JsonOf(r));
  EXPECT_EQ(Get("/api/v1/sessions/mid")["hdr"]["policy"], "auto");
  const Json stored = proto::ParseJson(ReadFileBytes(options_.data_dir + "/sessions/mid/session.json"), "session.json");
  EXPECT_EQ(stored["hdr"]["policy"], "auto");
  r = Post("/api/v1/sessions/mid/capture?wait=fit", light);
  ASSERT_EQ(r->status, 201) << r->body;
  const Json second = JsonOf(r)["photo"];
  ASSERT_TRUE(second.contains("bracket")) << second.dump(2);
  EXPECT_EQ(second["bracket"]["frames"].size(), 3u);
  EXPECT_EQ(JsonOf(r)["session"]["fit"]["num_photos"], 2);
  // Bad settings change nothing; a viewer may not change them; an unknown session is a 404.
  for (const auto& [body, says] : std::vector<std::pair<Json, std::string>>{
           {Json{{"policy", "sometimes"}}, "hdr.policy"}, {Json{{"policy", "auto"}, {"stops", 0}}, "hdr.stops"},
           {Json{{"stops", 2}}, "policy"}, {Json("auto"), "hdr"}, {Json{{"policy", "auto"}, {"brackets", 1}}, "brackets"}}) {
    r = put(body);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 400) << body.dump() << ": " << r->body;
    EXPECT_NE(ErrorMessage(r).find(says), std::string::npos) << body.dump() << ": " << ErrorMessage(r);
  }
  r = Client().Put("/api/v1/sessions/mid/hdr", Bearer(kOperatorToken), "{\"policy\": ", "application/json");
  EXPECT_EQ(r->status, 400) << r->body;
  EXPECT_EQ(put(Json{{"policy", "off"}}, kViewerToken)->status, 403);
  EXPECT_EQ(Get("/api/v1/sessions/mid/hdr")["policy"], "auto");
  r = Client().Put("/api/v1/sessions/nope/hdr", Bearer(kOperatorToken), Json{{"policy", "off"}}.dump(), "application/json");
  EXPECT_EQ(r->status, 404) << r->body;
  // A restart keeps the setting and both photos as they were taken.
  server_.reset();
  StartServer();
  for (int i = 0; i < 600 && Get("/api/v1/sessions/mid")["state"] != "ready"; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(Get("/api/v1/sessions/mid/hdr")["policy"], "auto");
  const Json photos = Get("/api/v1/sessions/mid/photos")["photos"];
  ASSERT_EQ(photos.size(), 2u);
  EXPECT_FALSE(photos[0].contains("bracket"));
  EXPECT_EQ(photos[1]["bracket"], second["bracket"]);
  EXPECT_EQ(Get("/api/v1/sessions/mid")["fit"]["num_photos"], 2);
}

TEST_F(GlintdHdrTest, AClippedCaptureIsBracketedStoredWholeAndReadBackAfterARestart) {
  auto r = Post("/api/v1/sessions", Json{{"source", "demo"}, {"id", "s"}, {"hdr", {{"policy", "auto"}}}});
  ASSERT_EQ(r->status, 201) << r->body;
  // A light near the camera: the highlight is in view and clips.
  r = Post("/api/v1/sessions/s/capture?wait=fit", Json{{"light_dir_rti", {0.1, 0.1, 1.0}}});
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  const Json photo = JsonOf(r)["photo"];
  ASSERT_TRUE(photo.contains("bracket")) << photo.dump(2);
  const Json& b = photo["bracket"];
  EXPECT_EQ(b["policy"], "auto");
  EXPECT_EQ(b["merge"], "linear");
  ASSERT_EQ(b["frames"].size(), 3u) << b.dump(2);
  EXPECT_EQ(b["base_index"], 2);
  const double base_us = b["base_exposure_us"];
  EXPECT_DOUBLE_EQ(b["frames"][0]["exposure_us"].get<double>(), base_us / 16);
  EXPECT_DOUBLE_EQ(b["reference_exposure_us"].get<double>(), base_us / 16);
  EXPECT_GT(b["frames"][2]["clipped_fraction"].get<double>(), 0.01);
  EXPECT_EQ(b["frames"][0]["clipped_fraction"].get<double>(), 0.0);
  EXPECT_EQ(b["merged_clipped_fraction"].get<double>(), 0.0);
  EXPECT_EQ(photo["bit_depth"], 32);
  EXPECT_EQ(photo["frame"]["exposure_us"].get<double>(), base_us);
  // Every frame is on disk, as its record says, and the photo is the float merge.
  const std::string dir = options_.data_dir + "/sessions/s/";
  for (const Json& f : b["frames"]) {
    const std::string path = dir + f["file"].get<std::string>();
    ASSERT_TRUE(fs::exists(path)) << path;
    EXPECT_EQ(fs::file_size(path), f["bytes"].get<uint64_t>());
    EXPECT_EQ(Sha256Hex(ReadFileBytes(path)), f["sha256"]);
    const cv::Mat frame = cv::imread(path, cv::IMREAD_UNCHANGED);
    EXPECT_EQ(frame.type(), CV_16UC3);
  }
  const cv::Mat merged = cv::imread(dir + "photos/" + photo["file"].get<std::string>(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(merged.type(), CV_32FC3);
  double hi = 0;
  cv::minMaxLoc(merged.reshape(1), nullptr, &hi);
  EXPECT_GT(hi, 0.1);
  EXPECT_LT(hi, 0.995);  // nothing clipped in the shortest frame
  // The browser's PNG of the merged photo looks like the base frame (the merge is stored at
  // the shortest frame's scale; shown at the base's exposure, its clipped parts white).
  {
    auto png = Client().Get(("/api/v1/sessions/s/photos/" + std::to_string(photo["number"].get<int>()) +
                             "/image?format=png").c_str(), Bearer(kViewerToken));
    ASSERT_TRUE(png);
    ASSERT_EQ(png->status, 200);
    const cv::Mat shown = cv::imdecode(std::vector<uchar>(png->body.begin(), png->body.end()), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(shown.type(), CV_8UC3);
    const cv::Mat base16 = cv::imread(dir + b["frames"][2]["file"].get<std::string>(), cv::IMREAD_UNCHANGED);
    cv::Mat base8;
    base16.convertTo(base8, CV_8U, 255.0 / 65535.0);
    ASSERT_EQ(shown.size(), base8.size());
    cv::Mat diff;
    cv::absdiff(shown, base8, diff);
    EXPECT_LT(cv::mean(diff.reshape(1))[0], 1.5);
    EXPECT_GT(cv::mean(shown.reshape(1))[0], 0.5 * cv::mean(base8.reshape(1))[0]);
  }
  // GET shows the same bracket.
  EXPECT_EQ(Get("/api/v1/sessions/s/photos/" + std::to_string(photo["number"].get<int>()))["bracket"], b);
  // A second light: bracketed again, and the fit has both.
  r = Post("/api/v1/sessions/s/capture?wait=fit", Json{{"light_dir_rti", {0.5, 0.3, 0.8}}});
  ASSERT_EQ(r->status, 201) << r->body;
  EXPECT_EQ(JsonOf(r)["session"]["fit"]["num_photos"], 2);
  // Where the clipping stays under the session's limit: the base frame alone, saying why.
  r = Post("/api/v1/sessions",
           Json{{"source", "demo"}, {"id", "lenient"}, {"hdr", {{"policy", "auto"}, {"clipped_fraction", 0.5}}}});
  ASSERT_EQ(r->status, 201) << r->body;
  r = Post("/api/v1/sessions/lenient/capture", Json{{"light_dir_rti", {0.1, 0.1, 1.0}}});
  ASSERT_EQ(r->status, 201) << r->body;
  const Json one = JsonOf(r)["photo"];
  ASSERT_EQ(one["bracket"]["frames"].size(), 1u) << one.dump(2);
  EXPECT_NE(one["bracket"]["reason"].get<std::string>().find("no bracket"), std::string::npos);
  EXPECT_GT(one["bracket"]["merged_clipped_fraction"].get<double>(), 0.01);
  EXPECT_EQ(one["bracket"]["frames"][0]["file"], "");
  EXPECT_EQ(one["bit_depth"], 16);
  // A restart reads both back, brackets included, into the fit.
  server_.reset();
  StartServer();
  for (int i = 0; i < 600 && Get("/api/v1/sessions/s")["state"] != "ready"; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const Json s = Get("/api/v1/sessions/s");
  EXPECT_EQ(s["state"], "ready");
  EXPECT_EQ(s["hdr"]["policy"], "auto");
  EXPECT_TRUE(s["replay"]["problems"].empty()) << s["replay"].dump();
  const Json photos = Get("/api/v1/sessions/s/photos")["photos"];
  ASSERT_EQ(photos.size(), 2u);
  EXPECT_EQ(photos[0]["bracket"], b);
}

TEST_F(GlintdHdrTest, HdrOffCapturesOneFrameWithoutABracket) {
  auto r = Post("/api/v1/sessions", Json{{"source", "demo"}, {"id", "off"}});
  ASSERT_EQ(r->status, 201) << r->body;
  r = Post("/api/v1/sessions/off/capture", Json{{"light_dir_rti", {0.1, 0.1, 1.0}}});
  ASSERT_EQ(r->status, 201) << r->body;
  EXPECT_FALSE(JsonOf(r)["photo"].contains("bracket"));
  EXPECT_FALSE(fs::exists(options_.data_dir + "/sessions/off/brackets"));
}

}  // namespace
}  // namespace glint::glintd
