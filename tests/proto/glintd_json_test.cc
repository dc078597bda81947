#include "proto/glintd_json.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "tests/proto/proto_test_util.h"

namespace glint::proto {
namespace {

// The keys of an object.
std::set<std::string> Keys(const Json& j) {
  std::set<std::string> k;
  for (auto it = j.begin(); it != j.end(); ++it) k.insert(it.key());
  return k;
}

// A component schema of the compiled-in OpenAPI document.
const Json& Schema(const std::string& name) {
  static const Json doc = Json::parse(OpenApiDocument());
  return doc.at("components").at("schemas").at(name);
}

// Every key the answer has is a property of the schema, every required one is there.
::testing::AssertionResult MatchesSchemaKeys(const Json& answer, const std::string& schema) {
  const Json& s = Schema(schema);
  std::set<std::string> props;
  for (auto it = s.at("properties").begin(); it != s.at("properties").end(); ++it) props.insert(it.key());
  for (const auto& k : Keys(answer))
    if (!props.count(k)) return ::testing::AssertionFailure() << schema << ": undocumented key " << k;
  if (s.contains("required"))
    for (const auto& r : s.at("required"))
      if (!answer.contains(r.get<std::string>()))
        return ::testing::AssertionFailure() << schema << ": required key " << r << " missing";
  return ::testing::AssertionSuccess();
}

PhotoRecord SomePhoto(int number) {
  PhotoRecord p;
  p.number = number;
  p.file = "0007.png";
  p.light_dir_rti = Eigen::Vector3d(0, 0.6, 0.8);
  p.width = 64;
  p.height = 48;
  p.channels = 3;
  p.bit_depth = 8;
  p.bytes = 1234;
  p.sha256 = std::string(64, 'a');
  p.received_utc = "2026-12-21T10:00:00Z";
  return p;
}

TEST(GlintdJson, HealthHasEveryDocumentedKey) {
  HealthAnswer h;
  h.version = "glintd 0.1 (api v1)";
  h.data_dir = "/var/lib/glint";
  h.data_free_bytes = 5ull << 40;  // above 2^32: kept exactly
  h.camera_driver = "sim";
  h.camera_open = true;
  h.sessions = 3;
  h.broken_sessions = {"s-1: bad camera.json"};
  const Json j = HealthToJson(h);
  EXPECT_TRUE(MatchesSchemaKeys(j, "Health"));
  EXPECT_EQ(j["status"], "ok");
  EXPECT_EQ(j["data_free_bytes"].get<uint64_t>(), 5ull << 40);
  EXPECT_EQ(j["camera"]["driver"], "sim");
  EXPECT_TRUE(j["camera"]["open"].get<bool>());
  EXPECT_EQ(j["sessions"], 3);
  ASSERT_EQ(j["broken_sessions"].size(), 1u);
  EXPECT_FALSE(j["auth"]["tokens_configured"].get<bool>());
}

TEST(GlintdJson, AuthRoleIsNullWithoutAToken) {
  AuthAnswer a;
  a.can_read = true;
  Json j = AuthToJson(a);
  EXPECT_TRUE(MatchesSchemaKeys(j, "Auth"));
  EXPECT_TRUE(j["role"].is_null());
  EXPECT_TRUE(j["can"]["read"].get<bool>());
  EXPECT_FALSE(j["can"]["operate"].get<bool>());
  a.role = "operator";
  a.can_operate = true;
  j = AuthToJson(a);
  EXPECT_EQ(j["role"], "operator");
  EXPECT_TRUE(j["can"]["operate"].get<bool>());
  EXPECT_FALSE(j["can"]["admin"].get<bool>());
}

TEST(GlintdJson, SessionBeforeAndAfterItsFit) {
  SessionAnswer s;
  s.record.id = "vase";
  s.record.name = "a vase";
  s.record.source = SessionSource::kUpload;
  s.record.created_utc = "2026-12-21T10:00:00Z";
  s.state = "awaiting_camera";
  Json j = SessionToJson(s);
  EXPECT_TRUE(MatchesSchemaKeys(j, "Session"));
  EXPECT_EQ(j["source"], "upload");
  for (const char* k : {"camera", "mesh", "sphere", "alignment", "fit", "coverage"}) EXPECT_TRUE(j[k].is_null()) << k;
  EXPECT_EQ(j["replay"]["problems"].size(), 0u);

  s.state = "ready";
  s.num_photos = 4;
  s.next_photo_number = 5;
  s.num_flagged = 1;
  s.mesh = SessionAnswer::MeshSummary{"mesh.ply", 642, 1280};
  FitProgress f;
  f.version = 9;
  f.stage = "converged";
  f.num_photos = 3;
  f.refine_ms = 2.5;
  f.queue_depth = 0;
  f.backend = "cpu";
  s.fit = f;
  s.coverage = CoverageSummary{};
  j = SessionToJson(s);
  EXPECT_TRUE(MatchesSchemaKeys(j, "Session"));
  EXPECT_EQ(j["mesh"]["vertices"], 642);
  EXPECT_EQ(j["num_flagged"], 1);
  EXPECT_TRUE(MatchesSchemaKeys(j["fit"], "Fit"));
  EXPECT_EQ(j["fit"]["version"], 9);
  EXPECT_EQ(j["fit"]["backend"], "cpu");
  EXPECT_DOUBLE_EQ(j["fit"]["last_photo_timing_ms"]["refine"].get<double>(), 2.5);
  EXPECT_TRUE(j["coverage"].is_object());
}

TEST(GlintdJson, FitProgressOfAnEventHasNoQueueOrBackend) {
  FitProgress f;
  f.version = 2;
  f.stage = "incremental";
  const Json j = FitProgressToJson(f);
  EXPECT_FALSE(j.contains("queue_depth"));
  EXPECT_FALSE(j.contains("backend"));
  EXPECT_EQ(j["stage"], "incremental");
}

TEST(GlintdJson, SessionListDeletedTicketAndMeshReport) {
  const Json list = SessionListToJson({Json{{"id", "a"}}, Json{{"id", "b"}}});
  ASSERT_EQ(list["sessions"].size(), 2u);
  EXPECT_EQ(list["sessions"][1]["id"], "b");
  EXPECT_TRUE(SessionListToJson({})["sessions"].is_array());
  EXPECT_EQ(SessionDeletedToJson("a"), (Json{{"deleted", "a"}, {"moved_to", "trash/"}}));
  const Json t = EventTicketToJson("vase", "T123", 60);
  EXPECT_EQ(t["events"], "/api/v1/sessions/vase/events?ticket=T123");
  EXPECT_EQ(t["expires_in_s"], 60);
  const Json m = SessionWithMeshReportToJson(Json{{"id", "a"}}, {"removed 2 duplicate vertices"});
  EXPECT_EQ(m["id"], "a");
  EXPECT_EQ(m["mesh_report"][0], "removed 2 duplicate vertices");
}

TEST(GlintdJson, PhotoAnswersCarryTheSessionOnlyWhenWaitedFor) {
  const PhotoRecord p = SomePhoto(7);
  PhotoAddedTimingMs up;
  up.receive = 30;
  up.second = 1.5;
  up.fsync = 0.25;
  Json j = PhotoAddedToJson(p, up, std::nullopt);
  EXPECT_FALSE(j.contains("session"));
  EXPECT_EQ(j["photo"]["number"], 7);
  EXPECT_DOUBLE_EQ(j["timing_ms"]["receive"].get<double>(), 30);
  EXPECT_DOUBLE_EQ(j["timing_ms"]["decode"].get<double>(), 1.5);
  EXPECT_DOUBLE_EQ(j["timing_ms"]["fsync"].get<double>(), 0.25);
  EXPECT_EQ(Keys(j["timing_ms"]), (std::set<std::string>{"receive", "parse", "decode", "prepare", "store", "encode",
                                                         "sha256", "write", "fsync", "fit_wait"}));
  PhotoAddedTimingMs cap;
  cap.path = PhotoAddedTimingMs::Path::kCapture;
  cap.first = 12;
  j = PhotoAddedToJson(p, cap, Json{{"id", "s"}});
  EXPECT_EQ(j["session"]["id"], "s");
  EXPECT_DOUBLE_EQ(j["timing_ms"]["camera"].get<double>(), 12);
  EXPECT_EQ(Keys(j["timing_ms"]), (std::set<std::string>{"camera", "frame", "prepare", "store", "encode", "sha256",
                                                         "write", "fsync", "fit_wait"}));
  const Json ev = PhotoEventToJson(p, "s");
  EXPECT_EQ(ev["session"], "s");
  EXPECT_EQ(ev["number"], 7);
  EXPECT_EQ(PhotoChangedToJson(p, std::nullopt), (Json{{"photo", PhotoRecordToJson(p)}}));
  EXPECT_EQ(PhotoRemovedToJson(3, std::nullopt), (Json{{"removed", 3}, {"moved_to", "removed/"}}));
  EXPECT_EQ(PhotoRemovedToJson(3, Json{{"id", "s"}})["session"]["id"], "s");
  const Json list = PhotoListToJson({p, SomePhoto(8)});
  ASSERT_EQ(list["photos"].size(), 2u);
  EXPECT_EQ(list["photos"][1]["number"], 8);
}

TEST(GlintdJson, LightsOfAFlaggedPhotoAreNull) {
  PhotoRecord ok = SomePhoto(0);
  PhotoRecord flagged = SomePhoto(1);
  flagged.light_flag = "no_highlight";
  const Json j = LightsToJson({ok, flagged});
  ASSERT_EQ(j["lights"].size(), 2u);
  const Json& a = j["lights"][0];
  EXPECT_NEAR(a["elevation_deg"].get<double>(), std::asin(0.8) * 180 / M_PI, 1e-9);
  EXPECT_NEAR(a["light_dir_rti"][1].get<double>(), 0.6, 1e-12);
  const Json& b = j["lights"][1];
  EXPECT_TRUE(b["light_dir_rti"].is_null());
  EXPECT_TRUE(b["azimuth_deg"].is_null());
  EXPECT_TRUE(b["elevation_deg"].is_null());
  EXPECT_EQ(b["light_flag"], "no_highlight");
}

TEST(GlintdJson, FitAnswersAddTheirVersions) {
  const Json c = CoverageAnswerToJson(CoverageSummary{}, 12, 5);
  EXPECT_TRUE(MatchesSchemaKeys(c, "Coverage"));
  EXPECT_EQ(c["version"], 12);
  EXPECT_EQ(c["num_photos"], 5);
  PlanResult plan;
  plan.stop = true;
  plan.reason = "every vertex well determined";
  const Json s = SuggestionsAnswerToJson(plan, 12, 11, 5);
  EXPECT_TRUE(MatchesSchemaKeys(s, "Suggestions"));
  EXPECT_EQ(s["plan_version"], 11);
  EXPECT_TRUE(s["stop"].get<bool>());
  std::vector<VertexModel> model(3);
  const Json m = ModelAnswerToJson(model, nullptr, 12, 5);
  EXPECT_EQ(m["fit_version"], 12);
  EXPECT_EQ(m["num_vertices"], 3);
  const Json v = VertexCoverageAnswerToJson(model, FitOptions{}, 12);
  EXPECT_EQ(v["version"], 12);
  EXPECT_EQ(v["num_vertices"], 3);
}

TEST(GlintdJson, PickAndAlignmentAnswers) {
  EXPECT_TRUE(VertexPickToJson(std::nullopt)["vertex"].is_null());
  VertexPick p;
  p.vertex = 41;
  p.point_world = Eigen::Vector3d(0.1, 0.2, 0.3);
  p.pixel = Eigen::Vector2d(10.5, 20.5);
  p.distance_px = 0.7;
  const Json j = VertexPickToJson(p);
  EXPECT_EQ(j["vertex"], 41);
  EXPECT_DOUBLE_EQ(j["position"][2].get<double>(), 0.3);
  EXPECT_DOUBLE_EQ(j["pixel"][0].get<double>(), 10.5);
  EXPECT_FALSE(j.contains("reason"));
  EXPECT_TRUE(AlignStatusToJson(std::nullopt, Json())["align"].is_null());
  EXPECT_EQ(AlignStatusToJson(Json{{"id", 2}}, Json())["align"]["id"], 2);
  EXPECT_EQ(AlignStartedToJson(Json{{"id", 2}})["align"]["id"], 2);
  AdoptionProvenance prov;
  prov.alignment_id = 2;
  prov.pairs = 6;
  prov.reprojection_rms_px = std::nan("");
  const Json pj = AdoptionProvenanceToJson(prov);
  EXPECT_TRUE(pj["photo"].is_null());
  EXPECT_TRUE(pj["reprojection_rms_px"].is_null());  // not finite: null, never NaN in JSON
  prov.photo = 3;
  prov.reprojection_rms_px = 1.25;
  EXPECT_EQ(AdoptionProvenanceToJson(prov)["photo"], 3);
  EXPECT_DOUBLE_EQ(AdoptionProvenanceToJson(prov)["reprojection_rms_px"].get<double>(), 1.25);
  EXPECT_EQ(AlignAdoptedToJson(pj, Json{{"id", "s"}})["session"]["id"], "s");
  Camera cam;
  cam.width = 64;
  cam.height = 48;
  const Json rec = AdoptionRecordToJson(prov, "2026-12-21T10:00:00Z", "camera.before-align-1.json", cam);
  EXPECT_EQ(rec["alignment_id"], 2);
  EXPECT_EQ(rec["previous_camera_file"], "camera.before-align-1.json");
  EXPECT_EQ(rec["camera"]["width"], 64);
  EXPECT_EQ(CameraAdoptedEventToJson(rec, "s")["session"], "s");
  EXPECT_EQ(CameraAdoptedEventToJson(rec, "s")["adopted_utc"], "2026-12-21T10:00:00Z");
}

TEST(GlintdJson, CameraStatusOptionalFieldsOnlyWhenSet) {
  CameraStatusAnswer c;
  c.driver = "sim";
  c.frames = 4;
  Json j = CameraStatusToJson(c);
  EXPECT_TRUE(MatchesSchemaKeys(j, "CameraStatus"));
  EXPECT_FALSE(j.contains("acquisition"));
  EXPECT_FALSE(j.contains("address"));
  EXPECT_FALSE(j.contains("packet_size"));
  c.driver = "aravis";
  c.acquisition = "triggered";
  c.address = "192.168.1.20";
  c.packet_size = 8192;
  j = CameraStatusToJson(c);
  EXPECT_TRUE(MatchesSchemaKeys(j, "CameraStatus"));
  EXPECT_EQ(j["packet_size"], 8192);
  EXPECT_EQ(j["acquisition"], "triggered");
}

TEST(GlintdJson, CameraSettingsRequestIsStrict) {
  const auto s = CameraSettingsRequestFromJson(Json{{"exposure_us", 1200}});
  ASSERT_TRUE(s.exposure_us);
  EXPECT_DOUBLE_EQ(*s.exposure_us, 1200);
  EXPECT_FALSE(s.gain_db);
  EXPECT_TRUE(ThrowsInputError([] { CameraSettingsRequestFromJson(Json{{"exposure_us", -1}}); },
                               {"settings.exposure_us", "> 0"}));
  EXPECT_TRUE(ThrowsInputError([] { CameraSettingsRequestFromJson(Json{{"exposure", 10}}); }, {"settings.exposure"}));
}

TEST(GlintdJson, Events) {
  EXPECT_EQ(SessionDeletedEventToJson("a"), (Json{{"session", "a"}}));
  EXPECT_EQ(PhotoRemovedEventToJson("a", 3), (Json{{"session", "a"}, {"number", 3}}));
  EXPECT_EQ(CameraErrorEventToJson("gone"), (Json{{"message", "gone"}}));
  RefineProgress p;
  p.level = 1;
  p.levels = 3;
  p.evaluations = 40;
  p.max_evaluations = 450;
  const Json j = AlignProgressEventToJson(5, p);
  EXPECT_EQ(j, (Json{{"id", 5}, {"level", 1}, {"levels", 3}, {"evaluations", 40}, {"max_evaluations", 450}}));
}

}  // namespace
}  // namespace glint::proto
