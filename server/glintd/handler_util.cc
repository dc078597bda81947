// The request and answer utilities of glintd's route handlers (server_context.h).
#include <charconv>
#include <chrono>
#include <cmath>
#include <future>
#include <limits>

#include <opencv2/imgcodecs.hpp>

#include "core/util/color.h"
#include "core/util/error.h"
#include "proto/api_json.h"
#include "server/glintd/server_context.h"

namespace glint::glintd {

using proto::Json;

std::string JsonBody(const Json& j) { return proto::DumpJson(j, 2) + "\n"; }

void SendJson(httplib::Response& res, int status, const Json& j) {
  res.status = status;
  res.set_content(JsonBody(j), "application/json");
}

void SendShared(httplib::Response& res, int status, std::shared_ptr<const std::string> body,
                const std::string& content_type) {
  res.status = status;
  const std::size_t size = body->size();
  res.set_content_provider(size, content_type.c_str(),
                           [body = std::move(body)](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
                             return sink.write(body->data() + offset, length);
                           });
}

void SendError(httplib::Response& res, int status, const std::string& code, const std::string& message) {
  SendJson(res, status, proto::ErrorToJson(code, message));
}

std::string EncodePng(const cv::Mat& image) {
  std::vector<uchar> buf;
  GLINT_CHECK_INPUT(cv::imencode(".png", image, buf, {cv::IMWRITE_PNG_COMPRESSION, 3}), "image: cannot encode as PNG");
  return std::string(buf.begin(), buf.end());
}

std::string SrgbPng(const cv::Mat& rgb_linear) {
  cv::Mat out(rgb_linear.rows, rgb_linear.cols, CV_8UC3);
  for (int y = 0; y < rgb_linear.rows; ++y) {
    const auto* in = rgb_linear.ptr<cv::Vec3f>(y);
    auto* o = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < rgb_linear.cols; ++x)
      for (int c = 0; c < 3; ++c) {
        float v = in[x][2 - c];
        if (!std::isfinite(v)) v = 0;
        o[x][c] = static_cast<uint8_t>(std::lround(255.0 * LinearToSrgb(std::clamp(v, 0.f, 1.f))));
      }
  }
  return EncodePng(out);
}

std::string PreviewPng(const cv::Mat& image, int bit_depth, double float_gain) {
  if (image.depth() == CV_8U) return EncodePng(image);
  cv::Mat out;
  const int bits = image.depth() == CV_16U ? std::clamp(bit_depth, 9, 16) : 0;
  if (bits) image.convertTo(out, CV_8U, 255.0 / ((1 << bits) - 1));
  else image.convertTo(out, CV_8U, 255.0 * float_gain);  // saturates: what the gain lifts past 1 shows white
  return EncodePng(out);
}

cv::Mat NormaliseFrame(const Frame& f) {
  cv::Mat img = f.image;
  if (img.depth() == CV_16U && f.bit_depth > 8 && f.bit_depth < 16) {
    cv::Mat shifted;
    img.convertTo(shifted, CV_16U, double(1 << (16 - f.bit_depth)));
    return shifted;
  }
  return img;
}

double PixelParam(const httplib::Request& req, const char* name) {
  if (!req.has_param(name))
    throw ApiError(400, "invalid_parameter", std::string(name) + ": required (a pixel coordinate)");
  const std::string v = req.get_param_value(name);
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (end == v.c_str() || *end || !std::isfinite(d))
    throw ApiError(400, "invalid_parameter", std::string(name) + ": must be a finite number (got " + proto::Quoted(v) + ")");
  return d;
}

int PhotoNumberParam(const httplib::Request& req, const std::string& session_id) {
  const std::string text = req.matches[2];
  int number = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), number);
  if (ec != std::errc() || end != text.data() + text.size())
    throw ApiError(404, "photo_not_found", "session " + session_id + " has no photo " + proto::Quoted(text) +
                                               " (photo numbers are 0 to " +
                                               std::to_string(std::numeric_limits<int>::max()) + ")");
  return number;
}

uint64_t EventIdParam(const std::string& text, const std::string& what) {
  uint64_t id = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), id);
  if (ec != std::errc() || end != text.data() + text.size())
    throw ApiError(400, "invalid_parameter", what + ": expected an event id (a non-negative integer, got " +
                                                 proto::Quoted(text) + ")");
  return id;
}

std::shared_ptr<Session> ServerContext::FindSession(const std::string& id) {
  if (!proto::IsValidSessionId(id))
    throw ApiError(400, "invalid_session_id", "session id " + proto::Quoted(id) + " is not valid");
  std::lock_guard<std::mutex> lock(sessions_mu);
  auto it = sessions.find(id);
  if (it == sessions.end()) throw ApiError(404, "session_not_found", "no session " + proto::Quoted(id));
  return it->second;
}

std::shared_ptr<const FitSnapshot> ServerContext::RequireSnapshot(const Session& s) {
  auto snap = s.Snapshot();
  if (!snap)
    throw ApiError(409, "session_not_ready",
                   "session " + s.Id() + " has no fit yet (state " + SessionStateName(s.State()) + ")");
  return snap;
}

std::shared_ptr<AlignJob> ServerContext::RequireAlignment(const Session& s) {
  auto job = s.Alignment();
  if (!job)
    throw ApiError(404, "no_alignment", "session " + s.Id() + " has no alignment yet (POST .../align with clicked pairs)");
  return job;
}

Camera ServerContext::CameraParam(const httplib::Request& req, const Session& s, AlignViewCamera fallback) {
  const AlignViewCamera which = EnumParam(req, "camera", kAlignViewCameraNames, fallback);
  if (which == AlignViewCamera::kSession) {
    const auto cam = s.GetCamera();
    if (!cam) throw ApiError(409, "session_not_ready", "session " + s.Id() + " has no camera yet");
    return *cam;
  }
  if (which == AlignViewCamera::kClicks) return RequireAlignment(s)->start.init.camera;
  return RequireAlignment(s)->CurrentCamera();  // kFinal
}

Json ServerContext::ParseBody(const httplib::Request& req, const std::string& what) {
  if (req.body.empty()) throw ApiError(400, "malformed_json", what + ": empty body (expected a JSON object)");
  return proto::ParseJson(req.body, what);
}

bool ServerContext::WantsFitWait(const httplib::Request& req) {
  if (!req.has_param("wait")) return false;
  const std::string w = req.get_param_value("wait");
  if (w != "fit") throw ApiError(400, "invalid_parameter", "wait: the only value is \"fit\" (got " + proto::Quoted(w) + ")");
  return true;
}

std::optional<Json> ServerContext::WaitForFitIfAsked(bool wait, Session& s) {
  if (!wait) return std::nullopt;
  if (!s.WaitForFit(std::chrono::seconds(120)))
    throw ApiError(504, "fit_timeout", "the change is stored, but the fit did not take it within 120 s");
  return s.ToJson();
}

Frame ServerContext::CaptureFrame(const CaptureRequest& cr) {
  auto future = camera->Capture(cr);
  const int wait_ms = options.camera.frame_timeout_ms * (1 + std::max(0, options.camera.reconnect_attempts)) + 10000;
  if (future.wait_for(std::chrono::milliseconds(wait_ms)) != std::future_status::ready)
    throw ApiError(504, "camera_timeout", "the camera did not deliver a frame within " + std::to_string(wait_ms) + " ms");
  try {
    return future.get();
  } catch (const std::future_error&) {
    throw ApiError(503, "camera_error", "the camera thread stopped before the capture");
  }
}

BracketCapture ServerContext::CaptureBracketFrames(const CaptureRequest& cr, const HdrOptions& hdr,
                                                  const Session::SamplePixels& px) {
  auto future = camera->CaptureBracketed(cr, hdr, px.pixel, px.visible);
  const int frames = 1 + 2 * hdr.stops;
  const int wait_ms =
      frames * options.camera.frame_timeout_ms * (1 + std::max(0, options.camera.reconnect_attempts)) + 10000;
  if (future.wait_for(std::chrono::milliseconds(wait_ms)) != std::future_status::ready)
    throw ApiError(504, "camera_timeout", "the camera did not deliver the bracket within " + std::to_string(wait_ms) + " ms");
  try {
    return future.get();
  } catch (const std::future_error&) {
    throw ApiError(503, "camera_error", "the camera thread stopped before the capture");
  }
}

}  // namespace glint::glintd
