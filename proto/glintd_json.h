#pragma once
// The answer bodies of glintd's routes (proto/openapi.json gives their schemas), grouped
// by resource as the routes are (server/glintd/routes_*.cc): each handler fills one of
// these messages from Session / CaptureService / fit-snapshot state and sends what the
// function here makes of it. Request bodies and stored records are in api_json.h.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/align/align.h"
#include "core/align/refine.h"
#include "core/camera/camera.h"
#include "core/fit/shared_lobes.h"
#include "core/fit/vertex_model.h"
#include "core/plan/coverage.h"
#include "core/plan/next_light.h"
#include "proto/api_json.h"
#include "proto/strict_json.h"

namespace glint::proto {

// --- System -------------------------------------------------------------------

// GET /api/v1/health.
struct HealthAnswer {
  std::string version;             // "glintd 0.1 (api v1)"
  std::string data_dir;
  uint64_t data_free_bytes = 0;
  std::string camera_driver;       // CameraDriverName of the configured driver
  bool camera_open = false;
  std::string camera_last_error;   // empty when none
  bool tokens_configured = false;
  bool read_requires_token = false;
  std::size_t sessions = 0;        // open sessions
  std::vector<std::string> broken_sessions;  // "id: why", stored sessions that could not be opened
};
Json HealthToJson(const HealthAnswer& h);

// GET /api/v1/auth: what the request's token may do.
struct AuthAnswer {
  std::optional<std::string> role;  // RoleName of the token's role; nullopt: no token (JSON null)
  bool tokens_configured = false;
  bool read_requires_token = false;
  bool can_read = false, can_operate = false, can_admin = false;
};
Json AuthToJson(const AuthAnswer& a);

// --- Sessions -------------------------------------------------------------------

// Background convergence rounds of the live fit: run to their end, and stopped for a photo.
struct BackgroundRounds {
  uint64_t finished = 0;
  uint64_t interrupted = 0;
};

// The fit's progress in a session answer and in the fit_updated event.
struct FitProgress {
  uint64_t version = 0;
  std::string stage;               // "empty", "incremental", "converging", "converged"
  int num_photos = 0;
  double rms_residual = 0;
  double last_photo_ms = 0;
  uint64_t plan_version = 0;
  double queued_ms = 0, sample_ms = 0, refine_ms = 0, coverage_ms = 0, plan_ms = 0;  // last_photo_timing_ms
  std::optional<int> queue_depth;        // in the session answer only
  std::optional<std::string> backend;    // in the session answer only
  std::optional<BackgroundRounds> background_rounds;  // in the session answer only
};
Json FitProgressToJson(const FitProgress& f);

// The session object of the API (GET .../sessions/{id} and wherever a session is returned).
struct SessionAnswer {
  SessionRecord record;
  std::string state;               // SessionStateName
  std::size_t num_photos = 0;
  int next_photo_number = 0;
  int num_flagged = 0;             // photos stored without a usable light
  std::optional<Camera> camera;
  struct MeshSummary {
    std::string file;
    int vertices = 0, faces = 0;
  };
  std::optional<MeshSummary> mesh;
  std::optional<SphereRecord> sphere;
  Json alignment;                  // the last adoption record (alignment.json); null when none
  int replay_done = 0, replay_total = 0;
  std::vector<std::string> replay_problems;
  std::optional<FitProgress> fit;          // with queue_depth and backend
  std::optional<CoverageSummary> coverage; // set with fit
};
Json SessionToJson(const SessionAnswer& s);
// The session answer's "dome": SessionDomeToJson with "num_lamps", "geometry" and
// "near_lamps" (its lamps have positions); null without a dome.
Json SessionDomeAnswerToJson(const SessionDome& d);
// GET and PUT .../dome: {"dome": SessionDomeAnswerToJson}.
Json DomeAnswerToJson(const SessionDome& d);

// GET /api/v1/sessions: {"sessions": [session, ...]} (each from SessionToJson).
Json SessionListToJson(const std::vector<Json>& sessions);
// DELETE /api/v1/sessions/{id}: {"deleted": id, "moved_to": "trash/"}.
Json SessionDeletedToJson(const std::string& id);
// PUT .../mesh: the session with "mesh_report" (what cleaning found and did).
Json SessionWithMeshReportToJson(Json session, const std::vector<std::string>& mesh_report);
// POST .../events/ticket: {"ticket", "expires_in_s", "events": the stream's URL with it}.
Json EventTicketToJson(const std::string& session_id, const std::string& ticket, int64_t expires_in_s);

// --- Photos ----------------------------------------------------------------------

// Where a request that added a photo spent its time, in ms (the fit runs while the photo
// is stored): an upload's "receive" (its body read, from the end of its headers to the
// last byte), the path's own stages before the store (an upload: "parse", "decode"; a
// capture: "camera", "frame"), then the store's (Session::AddPhoto) and the wait for the
// fit (0 without ?wait=fit).
struct PhotoAddedTimingMs {
  enum class Path { kUpload, kCapture };
  Path path = Path::kUpload;
  double receive = 0;            // upload only
  double first = 0, second = 0;  // upload: parse, decode; capture: camera, frame
  double prepare = 0, store = 0, encode = 0, sha256 = 0, write = 0, fsync = 0, fit_wait = 0;
};
// POST .../photos and POST .../capture: {"photo", "timing_ms", "session"? (with ?wait=fit)}.
Json PhotoAddedToJson(const PhotoRecord& photo, const PhotoAddedTimingMs& timing, const std::optional<Json>& session);
// PUT .../photos/{number}/light: {"photo", "session"?}.
Json PhotoChangedToJson(const PhotoRecord& photo, const std::optional<Json>& session);
// DELETE .../photos/{number}: {"removed": number, "moved_to": "removed/", "session"?}.
Json PhotoRemovedToJson(int number, const std::optional<Json>& session);
// GET .../photos: {"photos": [photo, ...]}.
Json PhotoListToJson(const std::vector<PhotoRecord>& photos);
// GET .../lights: {"lights": [{"number", "light_dir_rti", "azimuth_deg", "elevation_deg",
// "intensity", "source", "light_origin", "light_flag", "lamp"?, "light_position_world"?,
// "reference_distance"?}]}; a flagged photo's direction and angles are null.
Json LightsToJson(const std::vector<PhotoRecord>& photos);
// GET and PUT .../sphere: {"sphere": {...}}.
Json SphereAnswerToJson(const SphereRecord& sphere);

// --- The fit (read from one snapshot) -------------------------------------------

// GET .../coverage: the summary with "version" and "num_photos".
Json CoverageAnswerToJson(const CoverageSummary& coverage, uint64_t version, int num_photos);
// GET .../coverage/vertices: per-vertex coverage with "version".
Json VertexCoverageAnswerToJson(const std::vector<VertexModel>& model, const FitOptions& options, uint64_t version);
// GET .../suggestions: the plan with "version", "plan_version" and "num_photos".
Json SuggestionsAnswerToJson(const PlanResult& plan, uint64_t version, uint64_t plan_version, int num_photos);
// GET .../model.json: the model with "fit_version" and "num_photos".
Json ModelAnswerToJson(const std::vector<VertexModel>& model, const SharedLobeFit* shared, uint64_t fit_version,
                       int num_photos);

// --- Alignment -------------------------------------------------------------------

// GET .../align/pick: {"vertex", "position", "pixel", "distance_px"}, or {"vertex": null,
// "reason"} when no surface of the mesh is at the pixel.
Json VertexPickToJson(const std::optional<VertexPick>& pick);
// POST .../align: {"align": job}; GET .../align: {"align": job or null, "adopted": record or null}.
Json AlignStartedToJson(const Json& job);
Json AlignStatusToJson(const std::optional<Json>& job, const Json& adopted);
// What an adoption records of the alignment it adopted (alignment.json's provenance).
struct AdoptionProvenance {
  int alignment_id = 0;
  std::optional<int> photo;        // nullopt: a fresh capture
  std::size_t pairs = 0;
  int pairs_used = 0;
  double mutual_information = 0;
  double reprojection_rms_px = 0;  // null when not finite
  std::string renderer;
};
Json AdoptionProvenanceToJson(const AdoptionProvenance& p);
// alignment.json (and "adopted" in the answers): the provenance with "adopted_utc",
// "previous_camera_file" (the camera it replaced, kept under that name) and "camera".
Json AdoptionRecordToJson(const AdoptionProvenance& p, const std::string& adopted_utc,
                          const std::string& previous_camera_file, const Camera& camera);
// POST .../align/adopt: {"adopted": record, "session": session}.
Json AlignAdoptedToJson(const Json& adopted, const Json& session);

// --- The camera ----------------------------------------------------------------------

// GET /api/v1/camera and PUT /api/v1/camera/settings.
struct CameraStatusAnswer {
  std::string driver;              // CameraDriverName
  bool open = false, connected = false;
  std::string id, vendor, model, serial;
  int width = 0, height = 0;
  std::string pixel_format;        // PixelFormatName
  double exposure_us = 0, gain_db = 0;
  uint64_t frames = 0, errors = 0, reconnects = 0;
  std::string last_error;
  std::optional<std::string> acquisition;  // Aravis only
  std::optional<std::string> address;      // GigE only
  std::optional<int> packet_size;          // GigE only
};
Json CameraStatusToJson(const CameraStatusAnswer& c);

// PUT /api/v1/camera/settings: {"exposure_us"?: > 0, "gain_db"?}; unknown keys refused.
struct CameraSettingsRequest {
  std::optional<double> exposure_us;
  std::optional<double> gain_db;
};
CameraSettingsRequest CameraSettingsRequestFromJson(const Json& j, const std::string& what = "settings");

// --- Events published by the server (the session's stream) ---------------------------

// session_deleted {"session"}, photo_removed {"session", "number"}, camera_error {"message"}.
Json SessionDeletedEventToJson(const std::string& session_id);
Json PhotoRemovedEventToJson(const std::string& session_id, int number);
Json CameraErrorEventToJson(const std::string& message);
// photo_stored and photo_light_set: the photo's record with "session".
Json PhotoEventToJson(const PhotoRecord& photo, const std::string& session_id);
// camera_adopted: the adoption record with "session".
Json CameraAdoptedEventToJson(const Json& record, const std::string& session_id);
// align_progress: {"id", "level", "levels", "evaluations", "max_evaluations"}.
Json AlignProgressEventToJson(int alignment_id, const RefineProgress& p);

}  // namespace glint::proto
