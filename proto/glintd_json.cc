#include "proto/glintd_json.h"

#include <cmath>

#include "core/plan/rig.h"
#include "core/util/error.h"
#include "proto/camera_json.h"
#include "proto/model_json.h"

namespace glint::proto {

namespace {

Json Vec3Json(const Eigen::Vector3d& v) { return Json{v.x(), v.y(), v.z()}; }

}  // namespace

// --- System -------------------------------------------------------------------

Json HealthToJson(const HealthAnswer& h) {
  return Json{{"status", "ok"},
              {"version", h.version},
              {"data_dir", h.data_dir},
              {"data_free_bytes", h.data_free_bytes},
              {"camera", Json{{"driver", h.camera_driver}, {"open", h.camera_open}, {"last_error", h.camera_last_error}}},
              {"auth", Json{{"tokens_configured", h.tokens_configured}, {"read_requires_token", h.read_requires_token}}},
              {"sessions", h.sessions},
              {"broken_sessions", h.broken_sessions}};
}

Json AuthToJson(const AuthAnswer& a) {
  return Json{{"role", a.role ? Json(*a.role) : Json(nullptr)},
              {"tokens_configured", a.tokens_configured},
              {"read_requires_token", a.read_requires_token},
              {"can", Json{{"read", a.can_read}, {"operate", a.can_operate}, {"admin", a.can_admin}}}};
}

// --- Sessions -------------------------------------------------------------------

Json FitProgressToJson(const FitProgress& f) {
  Json j{{"version", f.version},
         {"stage", f.stage},
         {"num_photos", f.num_photos},
         {"rms_residual", f.rms_residual},
         {"last_photo_ms", f.last_photo_ms},
         {"plan_version", f.plan_version},
         {"last_photo_timing_ms", Json{{"queued", f.queued_ms},
                                       {"sample", f.sample_ms},
                                       {"refine", f.refine_ms},
                                       {"coverage", f.coverage_ms},
                                       {"plan", f.plan_ms}}}};
  if (f.queue_depth) j["queue_depth"] = *f.queue_depth;
  if (f.backend) j["backend"] = *f.backend;
  if (f.background_rounds)
    j["background_rounds"] = Json{{"finished", f.background_rounds->finished}, {"interrupted", f.background_rounds->interrupted}};
  return j;
}

Json SessionToJson(const SessionAnswer& s) {
  Json j{{"id", s.record.id},
         {"name", s.record.name},
         {"source", SessionSourceName(s.record.source)},
         {"created_utc", s.record.created_utc},
         {"state", s.state},
         {"num_photos", s.num_photos},
         {"next_photo_number", s.next_photo_number},
         {"num_flagged", s.num_flagged}};
  j["hdr"] = HdrOptionsToJson(s.record.hdr);
  j["camera"] = s.camera ? CameraToJson(*s.camera) : Json();
  j["mesh"] = s.mesh ? Json{{"file", s.mesh->file}, {"vertices", s.mesh->vertices}, {"faces", s.mesh->faces}} : Json();
  j["sphere"] = s.sphere ? SphereRecordToJson(*s.sphere) : Json();
  j["dome"] = s.record.dome ? SessionDomeAnswerToJson(*s.record.dome) : Json();
  j["alignment"] = s.alignment;
  j["replay"] = Json{{"done", s.replay_done}, {"total", s.replay_total}, {"problems", s.replay_problems}};
  j["fit"] = s.fit ? FitProgressToJson(*s.fit) : Json();
  j["coverage"] = s.coverage ? CoverageSummaryToJson(*s.coverage) : Json();
  return j;
}

Json SessionDomeAnswerToJson(const SessionDome& d) {
  Json j = SessionDomeToJson(d);
  j["num_lamps"] = d.dome.NumLamps();
  j["geometry"] = DomeGeometryName(d.dome.geometry);
  j["near_lamps"] = d.HasNearLamps();
  return j;
}

Json DomeAnswerToJson(const SessionDome& d) { return Json{{"dome", SessionDomeAnswerToJson(d)}}; }

Json SessionListToJson(const std::vector<Json>& sessions) {
  Json list = Json::array();
  for (const Json& s : sessions) list.push_back(s);
  return Json{{"sessions", list}};
}

Json SessionDeletedToJson(const std::string& id) { return Json{{"deleted", id}, {"moved_to", "trash/"}}; }

Json SessionWithMeshReportToJson(Json session, const std::vector<std::string>& mesh_report) {
  session["mesh_report"] = mesh_report;
  return session;
}

Json EventTicketToJson(const std::string& session_id, const std::string& ticket, int64_t expires_in_s) {
  return Json{{"ticket", ticket},
              {"expires_in_s", expires_in_s},
              {"events", "/api/v1/sessions/" + session_id + "/events?ticket=" + ticket}};
}

// --- Photos ----------------------------------------------------------------------

namespace {

Json WithSession(Json j, const std::optional<Json>& session) {
  if (session) j["session"] = *session;
  return j;
}

}  // namespace

Json PhotoAddedToJson(const PhotoRecord& photo, const PhotoAddedTimingMs& t, const std::optional<Json>& session) {
  const bool upload = t.path == PhotoAddedTimingMs::Path::kUpload;
  Json timing{{upload ? "parse" : "camera", t.first}, {upload ? "decode" : "frame", t.second},
              {"prepare", t.prepare},                 {"store", t.store},
              {"encode", t.encode},                   {"sha256", t.sha256},
              {"write", t.write},                     {"fsync", t.fsync},
              {"fit_wait", t.fit_wait}};
  if (upload) timing["receive"] = t.receive;
  return WithSession(Json{{"photo", PhotoRecordToJson(photo)}, {"timing_ms", std::move(timing)}}, session);
}

Json PhotoChangedToJson(const PhotoRecord& photo, const std::optional<Json>& session) {
  return WithSession(Json{{"photo", PhotoRecordToJson(photo)}}, session);
}

Json PhotoRemovedToJson(int number, const std::optional<Json>& session) {
  return WithSession(Json{{"removed", number}, {"moved_to", "removed/"}}, session);
}

Json PhotoListToJson(const std::vector<PhotoRecord>& photos) {
  Json list = Json::array();
  for (const auto& p : photos) list.push_back(PhotoRecordToJson(p));
  return Json{{"photos", list}};
}

Json LightsToJson(const std::vector<PhotoRecord>& photos) {
  Json list = Json::array();
  for (const auto& p : photos) {
    const bool ok = p.Fittable();  // a flagged photo has no direction until the user gives it
    const AzEl ae = AzElFromRti(p.light_dir_rti);
    list.push_back(Json{{"number", p.number},
                        {"light_dir_rti", ok ? Vec3Json(p.light_dir_rti) : Json()},
                        {"azimuth_deg", ok ? Json(ae.azimuth_deg) : Json()},
                        {"elevation_deg", ok ? Json(ae.elevation_deg) : Json()},
                        {"intensity", p.intensity},
                        {"source", PhotoSourceName(p.source)},
                        {"light_origin", LightOriginName(p.light_origin)},
                        {"light_flag", p.light_flag}});
    if (p.lamp) list.back()["lamp"] = *p.lamp;
    if (p.light_position_world) {
      list.back()["light_position_world"] = Vec3Json(*p.light_position_world);
      list.back()["reference_distance"] = p.reference_distance;
    }
  }
  return Json{{"lights", list}};
}

Json SphereAnswerToJson(const SphereRecord& sphere) { return Json{{"sphere", SphereRecordToJson(sphere)}}; }

// --- The fit ------------------------------------------------------------------------

Json CoverageAnswerToJson(const CoverageSummary& coverage, uint64_t version, int num_photos) {
  Json j = CoverageSummaryToJson(coverage);
  j["version"] = version;
  j["num_photos"] = num_photos;
  return j;
}

Json VertexCoverageAnswerToJson(const std::vector<VertexModel>& model, const FitOptions& options, uint64_t version) {
  Json j = VertexCoverageToJson(model, options);
  j["version"] = version;
  return j;
}

Json SuggestionsAnswerToJson(const PlanResult& plan, uint64_t version, uint64_t plan_version, int num_photos) {
  Json j = PlanResultToJson(plan);
  j["version"] = version;
  j["plan_version"] = plan_version;
  j["num_photos"] = num_photos;
  return j;
}

Json ModelAnswerToJson(const std::vector<VertexModel>& model, const SharedLobeFit* shared, uint64_t fit_version,
                       int num_photos) {
  Json j = ModelToJson(model, shared);
  j["fit_version"] = fit_version;
  j["num_photos"] = num_photos;
  return j;
}

// --- Alignment -------------------------------------------------------------------------

Json VertexPickToJson(const std::optional<VertexPick>& pick) {
  if (!pick) return Json{{"vertex", nullptr}, {"reason", "no surface of the mesh at this pixel"}};
  return Json{{"vertex", pick->vertex},
              {"position", Vec3Json(pick->point_world)},
              {"pixel", Json{pick->pixel.x(), pick->pixel.y()}},
              {"distance_px", pick->distance_px}};
}

Json AlignStartedToJson(const Json& job) { return Json{{"align", job}}; }

Json AlignStatusToJson(const std::optional<Json>& job, const Json& adopted) {
  return Json{{"align", job ? *job : Json(nullptr)}, {"adopted", adopted}};
}

Json AdoptionProvenanceToJson(const AdoptionProvenance& p) {
  return Json{{"alignment_id", p.alignment_id},
              {"photo", p.photo ? Json(*p.photo) : Json(nullptr)},
              {"pairs", p.pairs},
              {"pairs_used", p.pairs_used},
              {"mutual_information", p.mutual_information},
              {"reprojection_rms_px", std::isfinite(p.reprojection_rms_px) ? Json(p.reprojection_rms_px) : Json(nullptr)},
              {"renderer", p.renderer}};
}

Json AdoptionRecordToJson(const AdoptionProvenance& p, const std::string& adopted_utc,
                          const std::string& previous_camera_file, const Camera& camera) {
  Json j = AdoptionProvenanceToJson(p);
  j["adopted_utc"] = adopted_utc;
  j["previous_camera_file"] = previous_camera_file;
  j["camera"] = CameraToJson(camera);
  return j;
}

Json AlignAdoptedToJson(const Json& adopted, const Json& session) {
  return Json{{"adopted", adopted}, {"session", session}};
}

// --- The camera -------------------------------------------------------------------------

Json CameraStatusToJson(const CameraStatusAnswer& c) {
  Json j{{"driver", c.driver},
         {"open", c.open},
         {"connected", c.connected},
         {"id", c.id},
         {"vendor", c.vendor},
         {"model", c.model},
         {"serial", c.serial},
         {"width", c.width},
         {"height", c.height},
         {"pixel_format", c.pixel_format},
         {"exposure_us", c.exposure_us},
         {"gain_db", c.gain_db},
         {"frames", c.frames},
         {"errors", c.errors},
         {"reconnects", c.reconnects},
         {"last_error", c.last_error}};
  if (c.acquisition) j["acquisition"] = *c.acquisition;
  if (c.address) j["address"] = *c.address;
  if (c.packet_size) j["packet_size"] = *c.packet_size;
  return j;
}

CameraSettingsRequest CameraSettingsRequestFromJson(const Json& j, const std::string& what) {
  ObjectReader r(j, what);
  CameraSettingsRequest s;
  if (r.Has("exposure_us")) s.exposure_us = r.Number("exposure_us");
  if (r.Has("gain_db")) s.gain_db = r.Number("gain_db");
  r.Finish();
  GLINT_CHECK_INPUT(!s.exposure_us || *s.exposure_us > 0, what << ".exposure_us: must be > 0");
  return s;
}

// --- Events --------------------------------------------------------------------------------

Json SessionDeletedEventToJson(const std::string& session_id) { return Json{{"session", session_id}}; }

Json PhotoRemovedEventToJson(const std::string& session_id, int number) {
  return Json{{"session", session_id}, {"number", number}};
}

Json CameraErrorEventToJson(const std::string& message) { return Json{{"message", message}}; }

Json PhotoEventToJson(const PhotoRecord& photo, const std::string& session_id) {
  Json j = PhotoRecordToJson(photo);
  j["session"] = session_id;
  return j;
}

Json CameraAdoptedEventToJson(const Json& record, const std::string& session_id) {
  Json j = record;
  j["session"] = session_id;
  return j;
}

Json AlignProgressEventToJson(int alignment_id, const RefineProgress& p) {
  return Json{{"id", alignment_id},
              {"level", p.level},
              {"levels", p.levels},
              {"evaluations", p.evaluations},
              {"max_evaluations", p.max_evaluations}};
}

}  // namespace glint::proto
