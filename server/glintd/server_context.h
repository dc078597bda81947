#pragma once
// What glintd's route handlers share (internal to server/glintd): the server's state
// (ServerContext), the error a handler throws (ApiError), and the request and answer
// utilities. The handlers live in routes_*.cc, one small function per route, grouped
// by resource; server.cc registers them (Route) and holds the auth and limit plumbing.
#include <atomic>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/sim/scene.h"
#include "core/sim/simulator.h"
#include "proto/strict_json.h"
#include "server/glintd/request_deadline.h"
#include "server/glintd/align_service.h"
#include "server/glintd/auth.h"
#include "server/glintd/capture_service.h"
#include "server/glintd/decode_queue.h"
#include "server/glintd/metrics.h"
#include "server/glintd/options.h"
#include "server/glintd/server.h"
#include "server/glintd/session.h"
#include "server/glintd/shared_bytes.h"
#include "server/glintd/store.h"
// Last: httplib.h pulls in <resolv.h>, whose _res macro breaks Eigen's headers.
#include <httplib.h>

namespace glint::glintd {

// An error answer decided by a handler: {"error": {"code", "message"}} with `status`.
struct ApiError : std::runtime_error {
  ApiError(int status, std::string code, const std::string& message)
      : std::runtime_error(message), status(status), code(std::move(code)) {}
  int status;
  std::string code;
};

// A JSON answer's body: pretty-printed, as every JSON route answers.
std::string JsonBody(const proto::Json& j);
// A JSON answer (JsonBody).
void SendJson(httplib::Response& res, int status, const proto::Json& j);
// A body shared with other answers (SnapshotBodyCache), sent without a copy.
void SendShared(httplib::Response& res, int status, std::shared_ptr<const std::string> body,
                const std::string& content_type);
void SendError(httplib::Response& res, int status, const std::string& code, const std::string& message);

std::string EncodePng(const cv::Mat& image);
// Linear RGB (CV_32FC3) as an 8-bit sRGB PNG.
std::string SrgbPng(const cv::Mat& rgb_linear);
// A frame for display: 8-bit (16-bit frames scaled by their significant bits, float
// frames' 0..1 times float_gain, saturating).
std::string PreviewPng(const cv::Mat& image, int bit_depth, double float_gain = 1.0);
// A camera frame as a photo to store: 16-bit frames whose significant bits are fewer
// (Mono12 in 16-bit containers) are scaled up by a bit shift (lossless, and the
// saturation test then sees full scale).
cv::Mat NormaliseFrame(const Frame& f);

// ?x= / ?y=: a finite pixel coordinate, required.
double PixelParam(const httplib::Request& req, const char* name);
// The {number} of a photo path (digits, by the route's pattern): a number above any
// photo's (int) names no photo.
int PhotoNumberParam(const httplib::Request& req, const std::string& session_id);
// ?name=: the value of `table` it names (among `only` when not empty; `fallback` when
// absent), else 400 invalid_parameter "name: must be a, b or c (got "x")".
template <typename E, std::size_t N>
E EnumParam(const httplib::Request& req, const char* name, const EnumName<E> (&table)[N], E fallback,
            std::initializer_list<E> only = {}) {
  if (!req.has_param(name)) return fallback;
  return proto::EnumFromName(table, req.get_param_value(name), name, "invalid_parameter", only);
}
// An event id in Last-Event-ID or ?since= (decimal, up to 2^64 - 1).
uint64_t EventIdParam(const std::string& text, const std::string& what);

// httplib's server with a whole-request deadline (request_deadline.h), its request
// processing reachable without a socket (GlintdServer::HandleRawRequest).
using HttpServer = DeadlineHttpServer;

struct ServerContext;
// A route's handler: the server's state, the request, the answer to fill.
using HandlerFn = void (*)(ServerContext&, const httplib::Request&, httplib::Response&);
// A body as RouteWithBody read it: into one shared buffer (a multipart form's parts are
// in the request's files instead), how long that took, and what the route's
// BodyStartFn gave for it before its first byte.
struct RequestBody {
  SharedBytes bytes;
  double read_ms = 0;          // from the end of the request's headers to the body's last byte
  std::shared_ptr<void> hold;  // BodyStartFn's; the handler may drop it early
};
// A route's handler that takes the request's body (RouteWithBody: the request is the
// route's own copy).
using BodyHandlerFn = void (*)(ServerContext&, httplib::Request&, RequestBody&, httplib::Response&);
// Called before a body is read, for a request whose token has the route's role; what it
// returns is kept (RequestBody::hold) while the body is read and the handler runs. It
// must not throw (the handler answers what is wrong with the request).
using BodyStartFn = std::shared_ptr<void> (*)(ServerContext&, const httplib::Request&);

struct ServerContext {
  GlintdOptions options;
  ServerHooks hooks;
  Metrics metrics;
  std::unique_ptr<SessionStore> store;
  std::unique_ptr<Authenticator> auth;
  TicketBook tickets;  // ?ticket= for the event stream (an EventSource sends no header)
  std::unique_ptr<CaptureService> camera;
  std::unique_ptr<AlignService> aligner;
  HttpServer http;
  Scene demo_scene;
  std::string demo_scene_text;
  std::once_flag demo_once;
  std::unique_ptr<SimulatedCapture> demo_base;  // mesh and camera of the demo scene
  SessionConfig session_config;

  std::mutex sessions_mu;
  std::map<std::string, std::shared_ptr<Session>> sessions;
  std::vector<std::string> broken_sessions;  // stored sessions that could not be opened, with why
  std::atomic<bool> stopping{false};
  std::vector<RouteInfo> routes;
  int listen_socket = -1;  // the socket httplib listens on (set by its socket options), for the backlog
  // Compressed photo bodies are decoded here, off the request threads (two: one a core here).
  DecodeQueue decoder{2};

  // --- for the handlers (handler_util.cc) -----------------------------------

  // 400 invalid_session_id, 404 session_not_found.
  std::shared_ptr<Session> FindSession(const std::string& id);
  // 409 session_not_ready before the first fit.
  std::shared_ptr<const FitSnapshot> RequireSnapshot(const Session& s);
  // 404 no_alignment.
  std::shared_ptr<AlignJob> RequireAlignment(const Session& s);
  // ?camera=session|clicks|final: the camera a view, a pick or an overlay uses.
  Camera CameraParam(const httplib::Request& req, const Session& s, AlignViewCamera fallback);
  // The body as JSON (400 malformed_json, empty included).
  proto::Json ParseBody(const httplib::Request& req, const std::string& what);
  // ?wait=fit, checked before anything is done.
  bool WantsFitWait(const httplib::Request& req);
  // With ?wait=fit: waits for the fit (504 fit_timeout after 120 s) and gives the
  // session answer; without: nullopt.
  std::optional<proto::Json> WaitForFitIfAsked(bool wait, Session& s);
  // One frame from the camera's owner thread, with the capture's time limit.
  Frame CaptureFrame(const CaptureRequest& cr);
  // The base frame and, when the session's hdr plans one, its exposure bracket, with
  // the capture's time limit for every frame the bracket may take.
  BracketCapture CaptureBracketFrames(const CaptureRequest& cr, const HdrOptions& hdr, const Session::SamplePixels& px);
  // The demo scene's mesh and camera, rendered once (routes_sessions.cc).
  const SimulatedCapture& DemoBase();

  // --- set-up and plumbing (server.cc) --------------------------------------

  void OpenStoredSessions();
  void PublishCameraError(const std::string& message);
  // The largest body a route takes: photo uploads max_photo_bytes (and a multipart
  // form's framing), a mesh max_mesh_bytes, every other route max_body_bytes.
  uint64_t BodyLimit(const httplib::Request& req) const;
  static std::string BodyLimitName(const httplib::Request& req);
  // `path` in OpenAPI form (/api/v1/sessions/{id}/photos/{number}); `needed` nullopt:
  // public. The handler runs after the role and body-limit checks; the errors it
  // throws become their answers.
  void Route(const std::string& method, const std::string& path, std::optional<Role> needed, HandlerFn h);
  // The same for a route with a large body (a photo, a mesh): glintd reads the body itself
  // into one shared buffer of its Content-Length (RequestBody), after `start` (optional).
  void RouteWithBody(const std::string& method, const std::string& path, std::optional<Role> needed,
                     BodyHandlerFn h, BodyStartFn start = nullptr);
  // Route's checks (role or ticket, the body's `body_bytes` against its limit) and then
  // `call`, its errors answered.
  void Serve(const httplib::Request& req, httplib::Response& res, std::optional<Role> needed, bool takes_ticket,
             uint64_t body_bytes, const std::function<void()>& call);
  // The route pattern (a regex) of an OpenAPI path.
  static std::string RoutePattern(const std::string& path);
  // The body bytes to reserve for a request: its Content-Length, at most what the
  // pre-routing check lets through.
  uint64_t ReservedBodyBytes(const httplib::Request& req) const;
  void InstallHandlers();
  void InstallRoutes();
};

// Each resource's routes (routes_*.cc).
void InstallSystemRoutes(ServerContext& m);    // health, openapi.json, auth, metrics
void InstallSessionRoutes(ServerContext& m);   // sessions, mesh, session camera, events
void InstallPhotoRoutes(ServerContext& m);     // photos, capture, lights, chrome sphere
void InstallFitRoutes(ServerContext& m);       // coverage, suggestions, model, maps
void InstallAlignRoutes(ServerContext& m);     // align, overlay, view, pick, adopt
void InstallCameraRoutes(ServerContext& m);    // the camera: status, settings, frames

}  // namespace glint::glintd
