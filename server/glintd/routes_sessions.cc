// glintd's session routes: list, create, read, delete; the mesh, the session's camera
// and its dome, its exposure bracketing; the event stream and its ticket.
#include <chrono>
#include <filesystem>
#include <random>

#include "core/mesh/mesh_io.h"
#include "core/util/error.h"
#include "proto/api_json.h"
#include "proto/camera_json.h"
#include "proto/glintd_json.h"
#include "server/glintd/events.h"
#include "server/glintd/server_context.h"

namespace glint::glintd {

namespace fs = std::filesystem;
using proto::Json;

namespace {

std::string NewSessionId() {
  std::string stamp = UtcNow();  // 2026-12-13T21:04:05Z
  std::string digits;
  for (char c : stamp)
    if (std::isdigit(static_cast<unsigned char>(c))) digits += c;
  static std::mt19937_64 rng{std::random_device{}()};
  static std::mutex mu;
  std::lock_guard<std::mutex> lock(mu);
  const char* hex = "0123456789abcdef";
  std::string tail;
  for (int i = 0; i < 4; ++i) tail += hex[rng() % 16];
  return "s-" + digits.substr(0, 8) + "-" + digits.substr(8, 6) + "-" + tail;
}

void ListSessions(ServerContext& m, const httplib::Request& req, httplib::Response& res) {
  std::vector<std::shared_ptr<Session>> all;
  {
    std::lock_guard<std::mutex> lock(m.sessions_mu);
    for (auto& [id, s] : m.sessions) all.push_back(s);
  }
  std::vector<Json> list;
  for (auto& s : all) list.push_back(s->ToJson());
  SendJson(res, 200, proto::SessionListToJson(list));
}

void CreateSession(ServerContext& m, const httplib::Request& req, httplib::Response& res) {
  const auto request = proto::CreateSessionRequestFromJson(m.ParseBody(req, "request"), "request");
  proto::SessionRecord rec;
  rec.id = request.id ? *request.id : NewSessionId();
  rec.name = request.name;
  rec.source = request.source;
  rec.created_utc = UtcNow();
  rec.dome = request.dome;
  if (request.hdr) rec.hdr = *request.hdr;
  {
    std::lock_guard<std::mutex> lock(m.sessions_mu);
    if (m.sessions.count(rec.id))
      throw ApiError(409, "session_exists", "id: a session \"" + rec.id + "\" already exists");
  }
  m.store->BeginSession(rec.id);
  if (request.source == proto::SessionSource::kDemo) {
    const SimulatedCapture& base = m.DemoBase();
    m.store->WriteCamera(rec.id, base.camera);
    m.store->WriteSessionFile(rec.id, "scene.json", m.demo_scene_text);
    const std::string tmp = m.store->TmpPath(rec.id + ".ply");
    WritePly(tmp, base.mesh, PlyVertexProperties{});
    const std::string bytes = ReadFileBytes(tmp);
    fs::remove(tmp);
    m.store->WriteSessionFile(rec.id, "mesh.ply", bytes);
    rec.mesh_file = "mesh.ply";
  } else {
    m.store->WriteCamera(rec.id, *request.camera);
  }
  m.store->WriteSessionRecord(rec);  // the commit
  auto s = std::make_shared<Session>(m.store.get(), rec.id, m.session_config, &m.metrics);
  {
    std::lock_guard<std::mutex> lock(m.sessions_mu);
    m.sessions[rec.id] = s;
  }
  res.set_header("Location", "/api/v1/sessions/" + rec.id);
  SendJson(res, 201, s->ToJson());
}

void GetSession(ServerContext& m, const httplib::Request& req, httplib::Response& res) {
  SendShared(res, 200, m.FindSession(req.matches[1])->AnswerBody(), "application/json");
}

void DeleteSession(ServerContext& m, const httplib::Request& req, httplib::Response& res) {
  auto s = m.FindSession(req.matches[1]);
  {
    std::lock_guard<std::mutex> lock(m.sessions_mu);
    m.sessions.erase(s->Id());
  }
  s->Events().Publish("session_deleted", proto::SessionDeletedEventToJson(s->Id()));
  s->Close();
  m.store->DeleteSession(s->Id());
  SendJson(res, 200, proto::SessionDeletedToJson(s->Id()));
}

void PutMesh(ServerContext& m, httplib::Request& req, RequestBody& body, httplib::Response& res) {
  auto s = m.FindSession(req.matches[1]);
  const std::string_view bytes = body.bytes.View();
  if (bytes.size() > m.options.max_mesh_bytes)
    throw ApiError(413, "payload_too_large", "mesh: " + std::to_string(bytes.size()) +
                                                 " bytes, above the limit of " +
                                                 std::to_string(m.options.max_mesh_bytes) + " (max_mesh_mb)");
  if (bytes.empty()) throw ApiError(400, "missing_mesh", "mesh: empty body (upload a PLY or OBJ file)");
  std::string format = req.has_param("format") ? req.get_param_value("format") : "";
  if (format.empty()) format = bytes.substr(0, 3) == "ply" ? "ply" : "obj";
  if (format != "ply" && format != "obj")
    throw ApiError(400, "invalid_parameter", "format: must be ply or obj (got " + proto::Quoted(format) + ")");
  const MeshReport report = s->SetMesh(bytes, format);
  SendJson(res, 200, proto::SessionWithMeshReportToJson(s->ToJson(), report.Messages()));
}

void GetMesh(ServerContext& m, const httplib::Request& req, httplib::Response& res) {
  auto s = m.FindSession(req.matches[1]);
  const auto rec = s->Record();
  if (rec.mesh_file.empty()) throw ApiError(404, "mesh_not_found", "session " + s->Id() + " has no mesh yet");
  res.set_content(ReadFileBytes(m.store->SessionDir(s->Id()) + "/" + rec.mesh_file), "application/octet-stream");
}

void GetSessionCamera(ServerContext& m, const httplib::Request& req, httplib::Response& res) {
  auto s = m.FindSession(req.matches[1]);
  const auto cam = s->GetCamera();
  if (!cam) throw ApiError(404, "camera_not_found", "session " + s->Id() + " has no camera yet");
  SendJson(res, 200, proto::CameraToJson(*cam));
}

void PutSessionCamera(ServerContext& m, const httplib::Request& req, httplib::Response& res) {
  auto s = m.FindSession(req.matches[1]);
  s->SetCamera(proto::CameraFromJson(m.ParseBody(req, "camera"), "camera"));
  SendJson(res, 200, proto::CameraToJson(*s->GetCamera()));
}

// The session's fixed dome: {"dome": {relight .dome}, "origin_world"?, "world_per_dome_unit"?}
// (proto::SessionDome), before the first photo.
void PutDome(ServerContext& m, const httplib::Request& req, httplib::Response& res) {
  auto s = m.FindSession(req.matches[1]);
  s->SetDome(proto::SessionDomeFromJson(m.ParseBody(req, "request"), "request"));
  SendJson(res, 200, proto::DomeAnswerToJson(*s->GetDome()));
}

void GetDome(ServerContext& m, const httplib::Request& req, httplib::Response& res) {
  auto s = m.FindSession(req.matches[1]);
  const auto dome = s->GetDome();
  if (!dome) throw ApiError(404, "no_dome", "session " + s->Id() + " has no dome (PUT .../dome)");
  SendJson(res, 200, proto::DomeAnswerToJson(*dome));
}

// The session's exposure bracketing ({"policy", "stops", ...}: proto::HdrOptionsFromJson;
// PUT replaces it whole, omitted fields take their defaults), for the captures after it.
void PutHdr(ServerContext& m, const httplib::Request& req, httplib::Response& res) {
  auto s = m.FindSession(req.matches[1]);
  s->SetHdr(proto::HdrOptionsFromJson(m.ParseBody(req, "hdr"), "hdr"));
  SendJson(res, 200, proto::HdrOptionsToJson(s->Record().hdr));
}

void GetHdr(ServerContext& m, const httplib::Request& req, httplib::Response& res) {
  SendJson(res, 200, proto::HdrOptionsToJson(m.FindSession(req.matches[1])->Record().hdr));
}

void GetEvents(ServerContext& m, const httplib::Request& req, httplib::Response& res) {
  auto s = m.FindSession(req.matches[1]);
  uint64_t after = s->Events().LastId();
  const std::string last = req.get_header_value("Last-Event-ID");
  if (!last.empty()) after = EventIdParam(last, "Last-Event-ID");
  if (req.has_param("since")) after = EventIdParam(req.get_param_value("since"), "since");
  res.set_header("Cache-Control", "no-cache");
  res.set_header("X-Accel-Buffering", "no");
  auto state = std::make_shared<std::pair<uint64_t, std::chrono::steady_clock::time_point>>(
      after, std::chrono::steady_clock::now() - std::chrono::hours(1));
  const int keepalive = m.options.event_keepalive_ms;
  ServerContext* server = &m;  // outlives every stream (Stop closes them first)
  res.set_chunked_content_provider("text/event-stream", [server, s, state, keepalive](size_t, httplib::DataSink& sink) {
    if (server->stopping || s->Events().Closed()) {
      sink.done();
      return true;
    }
    std::string out;
    const auto now = std::chrono::steady_clock::now();
    if (now - state->second > std::chrono::milliseconds(keepalive)) {
      out = ": keep-alive\nretry: 2000\n\n";
      state->second = now;
    } else {
      for (const Event& e : s->Events().WaitAfter(state->first, std::chrono::milliseconds(250))) {
        out += FormatSse(e);
        state->first = e.id;
      }
    }
    if (!out.empty() && !sink.write(out.data(), out.size())) return false;
    return true;
  });
}

// A ticket for `.../events?ticket=T` (a browser's EventSource cannot send the
// Authorization header): the token's role, for the session in the path only, for a minute.
void PostEventTicket(ServerContext& m, const httplib::Request& req, httplib::Response& res) {
  auto s = m.FindSession(req.matches[1]);
  std::optional<Role> role;
  m.auth->Check(req.get_header_value("Authorization"), Role::kViewer, &role);
  const std::string ticket = m.tickets.Issue(s->Id(), role.value_or(Role::kViewer));
  res.set_header("Cache-Control", "no-store");
  SendJson(res, 201, proto::EventTicketToJson(s->Id(), ticket, m.tickets.Lifetime().count()));
}

}  // namespace

const SimulatedCapture& ServerContext::DemoBase() {
  std::call_once(demo_once, [&] { demo_base = std::make_unique<SimulatedCapture>(CaptureRenderer(demo_scene).Capture()); });
  return *demo_base;
}

void InstallSessionRoutes(ServerContext& m) {
  const std::string S = "/api/v1/sessions/{id}";
  m.Route("GET", "/api/v1/sessions", Role::kViewer, ListSessions);
  m.Route("POST", "/api/v1/sessions", Role::kOperator, CreateSession);
  m.Route("GET", S, Role::kViewer, GetSession);
  m.Route("DELETE", S, Role::kAdmin, DeleteSession);
  m.RouteWithBody("PUT", S + "/mesh", Role::kOperator, PutMesh);
  m.Route("GET", S + "/mesh", Role::kViewer, GetMesh);
  m.Route("GET", S + "/camera", Role::kViewer, GetSessionCamera);
  m.Route("PUT", S + "/camera", Role::kOperator, PutSessionCamera);
  m.Route("PUT", S + "/dome", Role::kOperator, PutDome);
  m.Route("GET", S + "/dome", Role::kViewer, GetDome);
  m.Route("PUT", S + "/hdr", Role::kOperator, PutHdr);
  m.Route("GET", S + "/hdr", Role::kViewer, GetHdr);
  m.Route("GET", S + "/events", Role::kViewer, GetEvents);
  m.Route("POST", S + "/events/ticket", Role::kViewer, PostEventTicket);
}

}  // namespace glint::glintd
