// glintd's server: set-up (options, store, camera, stored sessions), the httplib server's
// configuration, route registration (Route) with the role and body-limit checks, and the
// error answers. The handlers are in routes_*.cc.
#include "server/glintd/server.h"

#include <sys/socket.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <iostream>

#include "core/util/error.h"
#include "proto/api_json.h"
#include "proto/demo_scene.h"
#include "proto/glintd_json.h"
#include "proto/scene_json.h"
#include "server/glintd/server_context.h"

namespace glint::glintd {

namespace fs = std::filesystem;
using proto::Json;

namespace {

// Connections the kernel queues before glintd accepts them (httplib's default: 5).
constexpr int kListenBacklog = 1024;

// How far above its route's limit a body with a Content-Length is still read (and then
// refused with 413) rather than refused before its first byte (the pre-routing handler).
constexpr uint64_t kDrainBytes = 8 << 20;

int StatusForCode(const std::string& code) {
  static const std::map<std::string, int> kStatus = {
      {"session_exists", 409},     {"session_has_photos", 409}, {"session_not_ready", 409},
      {"image_size_mismatch", 422},
      {"no_sphere", 409},          {"sphere_not_found", 422},   {"circle_outside_image", 422},
      {"region_outside_image", 422},
      {"photo_not_found", 404}, {"payload_too_large", 413}, {"unsupported_media_type", 415},
      {"camera_mismatch", 422}};
  auto it = kStatus.find(code);
  return it == kStatus.end() ? 400 : it->second;
}


}  // namespace

void ServerContext::OpenStoredSessions() {
  for (const std::string& id : store->ListSessions()) {
    try {
      auto s = std::make_shared<Session>(store.get(), id, session_config, &metrics);
      std::lock_guard<std::mutex> lock(sessions_mu);
      sessions[id] = s;
      std::cerr << "glintd: session " << id << ": replaying its stored photos\n";
    } catch (const std::exception& e) {
      broken_sessions.push_back(id + ": " + e.what());
      std::cerr << "glintd: session " << id << " cannot be opened (its files are kept): " << e.what() << "\n";
    }
  }
}

void ServerContext::PublishCameraError(const std::string& message) {
  std::vector<std::shared_ptr<Session>> all;
  {
    std::lock_guard<std::mutex> lock(sessions_mu);
    for (auto& [id, s] : sessions) all.push_back(s);
  }
  for (auto& s : all) s->Events().Publish("camera_error", proto::CameraErrorEventToJson(message));
}

uint64_t ServerContext::BodyLimit(const httplib::Request& req) const {
  const std::string name = BodyLimitName(req);
  if (name == "max_photo_mb") return options.max_photo_bytes + (64 << 10);
  if (name == "max_mesh_mb") return options.max_mesh_bytes + (64 << 10);
  return options.max_body_bytes;
}

std::string ServerContext::BodyLimitName(const httplib::Request& req) {
  auto ends_with = [&](const std::string& tail) {
    return req.path.size() >= tail.size() && req.path.compare(req.path.size() - tail.size(), tail.size(), tail) == 0;
  };
  if (req.method == "POST" && ends_with("/photos")) return "max_photo_mb";
  if (req.method == "PUT" && ends_with("/mesh")) return "max_mesh_mb";
  return "max_body_kb";
}

void ServerContext::Route(const std::string& method, const std::string& path, std::optional<Role> needed,
                          HandlerFn h) {
  routes.push_back(RouteInfo{method, path, needed});
  const std::string pattern = RoutePattern(path);
  // The event stream also takes ?ticket= (POST .../events/ticket) instead of the header.
  const bool takes_ticket = path == "/api/v1/sessions/{id}/events";
  auto wrapped = [this, needed, takes_ticket, h](const httplib::Request& req, httplib::Response& res) {
    Serve(req, res, needed, takes_ticket, req.body.size(), [&] { h(*this, req, res); });
  };
  if (method == "GET") http.Get(pattern, wrapped);
  else if (method == "POST") http.Post(pattern, wrapped);
  else if (method == "PUT") http.Put(pattern, wrapped);
  else if (method == "DELETE") http.Delete(pattern, wrapped);
  else GLINT_CHECK(false, "Route: unknown method " << method);
}

std::string ServerContext::RoutePattern(const std::string& path) {
  std::string pattern;
  for (std::size_t i = 0; i < path.size();) {
    if (path.compare(i, 4, "{id}") == 0) {
      pattern += "([^/]+)";
      i += 4;
    } else if (path.compare(i, 8, "{number}") == 0) {
      pattern += "(\\d+)";
      i += 8;
    } else {
      if (path[i] == '.') pattern += '\\';
      pattern += path[i++];
    }
  }
  return pattern;
}

void ServerContext::RouteWithBody(const std::string& method, const std::string& path, std::optional<Role> needed,
                                  BodyHandlerFn h, BodyStartFn start) {
  GLINT_CHECK(method == "POST" || method == "PUT", "RouteWithBody: " << method << " has no body");
  routes.push_back(RouteInfo{method, path, needed});
  // The body is read here, before the checks (as httplib reads it for Route): into one
  // shared buffer of the request's Content-Length, reserved before its first byte, where
  // httplib's own reading grows req.body 4 KiB at a time (a 24 MB photo: two dozen
  // reallocations and as many copies of what came before); a frame read from it shares it.
  auto wrapped = [this, needed, h, start](const httplib::Request& req, httplib::Response& res,
                                          const httplib::ContentReader& reader) {
    httplib::Request full = req;  // its matches point into req's path, which outlives it
    RequestBody body;
    if (start && (!needed || auth->Check(req.get_header_value("Authorization"), *needed, nullptr) == AuthOutcome::kAllowed))
      body.hold = start(*this, req);
    const auto t0 = std::chrono::steady_clock::now();
    bool read = false;
    if (req.is_multipart_form_data()) {
      httplib::MultipartFormDataMap::iterator part = full.files.end();
      read = reader(
          [&](const httplib::MultipartFormData& file) {
            part = full.files.emplace(file.name, file);
            return true;
          },
          [&](const char* data, std::size_t n) {
            part->second.content.append(data, n);
            return true;
          });
    } else {
      body.bytes.Reserve(ReservedBodyBytes(req));
      read = reader([&](const char* data, std::size_t n) {
        body.bytes.Append(data, n);
        return true;
      });
    }
    body.read_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (!read) {
      // As httplib answers a body it cannot read (the error handler words it: 408 past
      // the request deadline, 413 above the payload limit, 400 else); the rest of the
      // body is not read, so the connection closes.
      if (res.status == -1) res.status = 400;
      res.set_header("Connection", "close");
      return;
    }
    Serve(full, res, needed, false, body.bytes.size(), [&] { h(*this, full, body, res); });
  };
  const std::string pattern = RoutePattern(path);
  if (method == "POST") http.Post(pattern, wrapped);
  else http.Put(pattern, wrapped);
}

uint64_t ServerContext::ReservedBodyBytes(const httplib::Request& req) const {
  if (!req.has_header("Content-Length")) return 0;
  const std::string text = req.get_header_value("Content-Length");
  uint64_t length = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), length);
  if (ec != std::errc() || end != text.data() + text.size()) return 0;
  // The pre-routing check refused anything longer than this.
  return std::min<uint64_t>(length, BodyLimit(req) + kDrainBytes);
}

void ServerContext::Serve(const httplib::Request& req, httplib::Response& res, std::optional<Role> needed,
                          bool takes_ticket, uint64_t body_bytes, const std::function<void()>& call) {
  std::optional<Role> have;
  const Role role = needed.value_or(Role::kViewer);
  const std::string authorization = req.get_header_value("Authorization");
  AuthOutcome outcome =
      needed ? auth->Check(authorization, role, &have) : AuthOutcome::kAllowed;
  if (takes_ticket && authorization.empty() && req.has_param("ticket")) {
    have = tickets.Check(req.get_param_value("ticket"), req.matches[1]);
    if (!have) {
      return SendError(res, 401, "invalid_ticket",
                       "ticket: unknown or expired (POST .../events/ticket with a token gives one, valid " +
                           std::to_string(tickets.Lifetime().count()) + " s)");
    }
    outcome = static_cast<int>(*have) >= static_cast<int>(role) ? AuthOutcome::kAllowed
                                                                 : AuthOutcome::kInsufficientRole;
  }
  switch (outcome) {
    case AuthOutcome::kAllowed: break;
    case AuthOutcome::kNoToken:
      res.set_header("WWW-Authenticate", "Bearer");
      return SendError(res, 401, "unauthorized",
                       std::string("Authorization: a bearer token with role ") + RoleName(role) +
                           " is needed for " + req.method + " " + req.path);
    case AuthOutcome::kBadToken:
      res.set_header("WWW-Authenticate", "Bearer error=\"invalid_token\"");
      return SendError(res, 401, "invalid_token", "Authorization: the bearer token is not valid");
    case AuthOutcome::kInsufficientRole:
      return SendError(res, 403, "forbidden",
                       std::string("Authorization: role ") + RoleName(*have) + " may not " + req.method + " " +
                           req.path + " (needs " + RoleName(role) + ")");
  }
  if (body_bytes > BodyLimit(req))
    return SendError(res, 413, "payload_too_large",
                     "request body: " + std::to_string(body_bytes) + " bytes, above the limit of " +
                         std::to_string(BodyLimit(req)) + " bytes for " + req.method + " " + req.path + " (" +
                         BodyLimitName(req) + ")");
  try {
    call();
  } catch (const ApiError& e) {
    SendError(res, e.status, e.code, e.what());
  } catch (const StorageFullError& e) {
    ++metrics.storage_full;
    SendError(res, 507, "insufficient_storage", e.what());
  } catch (const CameraError& e) {
    SendError(res, 503, "camera_error", e.what());
  } catch (const proto::CodedInputError& e) {
    SendError(res, StatusForCode(e.code()), e.code(), e.what());
  } catch (const InputError& e) {
    SendError(res, 400, "invalid_input", e.what());
  }
  // Anything else reaches the exception handler: 500 with the message.
}

void ServerContext::InstallHandlers() {
  http.new_task_queue = [n = options.http_threads] { return new httplib::ThreadPool(n); };
  http.set_payload_max_length(std::max(options.max_photo_bytes, options.max_mesh_bytes) + (1 << 20));
  http.set_read_timeout(options.read_timeout_s, 0);
  http.set_request_deadline(std::chrono::seconds(options.request_deadline_s));
  http.set_write_timeout(60, 0);
  http.set_keep_alive_max_count(1000);
  // Answers leave at once: without it, Nagle holds a kept-alive connection's body
  // behind its headers until the client's delayed ACK (40 ms on Linux) on every read
  // (scripts/read-bench.sh: p50 45 ms).
  http.set_tcp_nodelay(true);
  // httplib listens with a backlog of 5: 16 clients connecting at once overflow it and
  // the kernel drops their SYNs (resent after 1 s, then 3 s). The socket is kept here
  // and listened on again with kListenBacklog once bound (Start).
  http.set_socket_options([this](socket_t sock) {
    httplib::default_socket_options(sock);
    listen_socket = sock;
  });
  http.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
    // Each route's body limit, from Content-Length, before a byte of the body is read:
    // a body far above it (a 10 GB Content-Length) is answered at once and the
    // connection closed, nothing reserved for it. One at most kDrainBytes above is
    // read and then refused (Route), so that a client that writes its whole body
    // before reading (most do) gets the 413 rather than a reset; so are bodies
    // without a length (chunked).
    if (req.has_header("Content-Length")) {
      const std::string text = req.get_header_value("Content-Length");
      uint64_t length = 0;
      const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), length);
      const uint64_t limit = BodyLimit(req);
      if (ec != std::errc() || end != text.data() + text.size() || length > limit + kDrainBytes) {
        res.set_header("Connection", "close");
        SendError(res, 413, "payload_too_large",
                  "Content-Length: " + proto::Quoted(text.substr(0, 32)) + " bytes, above the limit of " +
                      std::to_string(limit) + " bytes for " + req.method + " " + proto::Quoted(req.path) + " (" +
                      BodyLimitName(req) + ")");
        return httplib::Server::HandlerResponse::Handled;
      }
    }
    // Every session id is checked before any route sees it (req.path is URL-decoded,
    // so %2e%2e%2f arrives as ../).
    static const std::string kPrefix = "/api/v1/sessions/";
    if (req.path.compare(0, kPrefix.size(), kPrefix) == 0) {
      const std::string rest = req.path.substr(kPrefix.size());
      const std::string id = rest.substr(0, rest.find('/'));
      if (!proto::IsValidSessionId(id)) {
        SendError(res, 400, "invalid_session_id",
                  "session id " + proto::Quoted(id) +
                      " is not valid (1-64 of A-Z a-z 0-9 _ -, starting with a letter or digit)");
        return httplib::Server::HandlerResponse::Handled;
      }
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });
  http.set_exception_handler([this](const httplib::Request& req, httplib::Response& res, std::exception_ptr ep) {
    ++metrics.handler_exceptions;
    std::string what = "unknown exception";
    std::string code = "internal_error";
    try {
      std::rethrow_exception(ep);
    } catch (const StorageError& e) {
      what = e.what();
      code = "storage_error";
    } catch (const std::exception& e) {
      what = e.what();
    } catch (...) {
    }
    std::cerr << "glintd: " << req.method << " " << req.path << ": " << code << ": " << what << "\n";
    SendError(res, 500, code, what);
  });
  http.set_error_handler(httplib::Server::HandlerWithResponse([this](const httplib::Request& req,
                                                                      httplib::Response& res) {
    if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
    if (DeadlineHttpServer::DeadlinePassed()) {
      res.set_header("Connection", "close");
      SendError(res, 408, "request_timeout",
                "the request did not arrive in full within " + std::to_string(options.request_deadline_s) +
                    " s of its first byte (limits.request_deadline_s)");
      return httplib::Server::HandlerResponse::Handled;
    }
    switch (res.status) {
      case 404: SendError(res, 404, "not_found", "no route " + req.method + " " + proto::Quoted(req.path)); break;
      case 413:
        if (req.get_header_value("Content-Type") == "application/x-www-form-urlencoded") {
          SendError(res, 413, "payload_too_large",
                    "Content-Type: application/x-www-form-urlencoded bodies are limited to 8 KiB; send files as "
                    "application/octet-stream, image/png or multipart/form-data (curl: -H 'Content-Type: ...')");
          break;
        }
        SendError(res, 413, "payload_too_large",
                  "request body above the limit of " +
                      std::to_string(std::max(options.max_photo_bytes, options.max_mesh_bytes)) + " bytes");
        break;
      case 400: SendError(res, 400, "bad_request", "the HTTP request could not be parsed"); break;
      default:
        SendError(res, res.status, "http_" + std::to_string(res.status), "HTTP error " + std::to_string(res.status));
    }
    return httplib::Server::HandlerResponse::Handled;
  }));
  http.set_logger([this](const httplib::Request& req, const httplib::Response& res) {
    metrics.CountResponse(res.status);
  });
  if (!options.web_dir.empty() && !http.set_mount_point("/", options.web_dir))
    GLINT_THROW_INPUT("web_dir: " << options.web_dir << " is not a folder");
}

void ServerContext::InstallRoutes() {
  InstallSystemRoutes(*this);
  InstallSessionRoutes(*this);
  InstallPhotoRoutes(*this);
  InstallFitRoutes(*this);
  InstallAlignRoutes(*this);
  InstallCameraRoutes(*this);
}

GlintdServer::GlintdServer(GlintdOptions options, ServerHooks hooks) : impl_(std::make_unique<ServerContext>()) {
  options.Check();
  impl_->options = std::move(options);
  impl_->hooks = std::move(hooks);
}

GlintdServer::~GlintdServer() { Stop(); }

int GlintdServer::Start() {
  ServerContext& m = *impl_;
  GlintdOptions& o = m.options;
  m.demo_scene_text = o.demo_scene_file.empty() ? proto::DemoSceneJson() : ReadFileBytes(o.demo_scene_file);
  const std::string base_dir = o.demo_scene_file.empty() ? "" : fs::path(o.demo_scene_file).parent_path().string();
  m.demo_scene = proto::SceneFromJson(proto::ParseJson(m.demo_scene_text, "demo scene"), base_dir,
                                      o.demo_scene_file.empty() ? "demo scene" : o.demo_scene_file);
  if (o.camera.driver == CameraDriver::kSimulated) o.camera.sim_scene = m.demo_scene;

  StoreOptions so;
  so.data_dir = o.data_dir;
  so.min_free_bytes = o.min_free_bytes;
  so.write = m.hooks.write;
  m.store = std::make_unique<SessionStore>(so);
  m.auth = std::make_unique<Authenticator>(o.auth);

  m.session_config.live.planner.method = o.planner;
  m.session_config.live.planner.num_candidates = o.planner_candidates;
  m.session_config.live.planner.limits.min_elevation_deg = o.min_elevation_deg;
  m.session_config.live.planner.limits.max_elevation_deg = o.max_elevation_deg;
  m.session_config.live.background_converge = o.background_converge;
  m.session_config.backend = o.fit_backend;
  m.session_config.live.fitter.model = o.model;
  m.session_config.live.fitter.store.ram_budget_bytes = o.sample_ram_bytes;

  m.aligner = std::make_unique<AlignService>(o.align);
  m.camera = std::make_unique<CaptureService>(o.camera, &m.metrics,
                                              [impl = impl_.get()](const std::string& msg) { impl->PublishCameraError(msg); });
  m.OpenStoredSessions();
  m.InstallHandlers();
  m.InstallRoutes();
  if (o.port == 0) {
    port_ = m.http.bind_to_any_port(o.bind_address);
  } else {
    port_ = m.http.bind_to_port(o.bind_address, o.port) ? o.port : -1;
  }
  if (port_ <= 0)
    throw std::runtime_error("cannot listen on " + o.bind_address + ":" + std::to_string(o.port) +
                             " (address in use, or not an address of this machine)");
  // Linux takes a second listen() on a listening socket as a new backlog (capped by
  // net.core.somaxconn).
  if (m.listen_socket >= 0 && ::listen(m.listen_socket, kListenBacklog) != 0)
    std::cerr << "glintd: cannot raise the listen backlog to " << kListenBacklog << ": " << std::strerror(errno) << "\n";
  return port_;
}

void GlintdServer::Run() { impl_->http.listen_after_bind(); }

int GlintdServer::StartInBackground() {
  const int port = Start();
  thread_ = std::thread([this] { Run(); });
  // The socket listens since Start(); connections queue until the accept loop runs.
  for (int i = 0; i < 2000 && !impl_->http.is_running(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  return port;
}

void GlintdServer::Interrupt() {
  if (!impl_) return;
  impl_->stopping = true;
  {
    std::lock_guard<std::mutex> lock(impl_->sessions_mu);
    for (auto& [id, s] : impl_->sessions) s->Close();
  }
  impl_->http.stop();
}

void GlintdServer::Stop() {
  if (!impl_) return;
  Interrupt();
  if (thread_.joinable()) thread_.join();
  impl_->aligner.reset();  // cancels and joins the alignment worker
  std::map<std::string, std::shared_ptr<Session>> sessions;
  {
    std::lock_guard<std::mutex> lock(impl_->sessions_mu);
    sessions.swap(impl_->sessions);
  }
  sessions.clear();  // joins every session's replay and fit threads
  impl_->camera.reset();
}

std::vector<RouteInfo> GlintdServer::Routes() const { return impl_->routes; }

std::string GlintdServer::HandleRawRequest(const std::string& request) {
  httplib::detail::BufferStream stream;
  stream.write(request.data(), request.size());
  bool connection_closed = false;
  impl_->http.process_request(stream, /*close_connection=*/true, connection_closed, nullptr);
  return stream.get_buffer().substr(request.size());
}

}  // namespace glint::glintd
