// glintd's photo routes: upload, capture, list, read, remove; a photo's light; the lights;
// the chrome sphere.
#include <charconv>
#include <chrono>
#include <filesystem>
#include <tuple>
#include <utility>

#include <opencv2/imgcodecs.hpp>

#include "core/util/error.h"
#include "proto/api_json.h"
#include "proto/glintd_json.h"
#include "server/camera/frame_convert.h"
#include "server/glintd/photo_file.h"
#include "server/glintd/server_context.h"

namespace glint::glintd {

namespace fs = std::filesystem;
using proto::Json;

namespace {

std::string ImageExt(std::string_view bytes) {
  auto starts = [&](const char* magic, std::size_t n) { return bytes.size() >= n && bytes.compare(0, n, magic, n) == 0; };
  if (starts("\x89PNG\r\n\x1a\n", 8)) return "png";
  if (starts("II*\0", 4) || starts("MM\0*", 4)) return "tif";
  if (starts("\xff\xd8\xff", 3)) return "jpg";
  return "";
}

// Checks an uploaded image file against the session's camera from its first bytes and
// its header, before anything is decoded (`ext` set; the decode is DecodeUploadPixels).
IncomingPhoto CheckUpload(const ServerContext& m, std::string_view bytes, const Session& s) {
  if (bytes.empty()) throw ApiError(400, "missing_image", "image: empty (upload the photo file)");
  if (bytes.size() > m.options.max_photo_bytes)
    throw ApiError(413, "payload_too_large", "image: " + std::to_string(bytes.size()) + " bytes, above the limit of " +
                                                 std::to_string(m.options.max_photo_bytes) + " (max_photo_mb)");
  IncomingPhoto in;
  in.ext = ImageExt(bytes);
  if (in.ext.empty())
    throw ApiError(415, "unsupported_media_type", "image: not a PNG, TIFF or JPEG file (by its first bytes)");
  const auto cam = s.GetCamera();
  if (!cam) throw ApiError(409, "session_not_ready", "session " + s.Id() + " has no camera yet");
  if (in.ext == "png") {  // a PNG starts with its IHDR
    if (bytes.size() < 33 || bytes.compare(12, 4, "IHDR") != 0)
      throw ApiError(400, "corrupt_image", "image: PNG without an IHDR header (truncated or corrupt)");
  }
  // The size from the header (PNG, TIFF, JPEG), before decoding anything: a photo of
  // the wrong size costs no decode. A header this cannot read goes to the decoder.
  if (const auto size = ImageSizeFromHeader(bytes)) {
    if (int64_t(size->width) != cam->width || int64_t(size->height) != cam->height)
      throw ApiError(422, "image_size_mismatch", "image: " + std::to_string(size->width) + "x" +
                                                     std::to_string(size->height) + " pixels, but the camera is " +
                                                     std::to_string(cam->width) + "x" + std::to_string(cam->height));
  }
  return in;
}

// An uploaded file's pixels and their bit depth (8, 16, 32); 400 corrupt_image when it
// cannot be decoded, 415 for another depth. Runs on a decode worker (DecodeQueue).
std::pair<cv::Mat, int> DecodeUploadPixels(std::string_view bytes, const std::string& ext) {
  cv::Mat decoded;
  try {
    decoded = DecodePhotoFile(bytes);
  } catch (const cv::Exception& e) {
    throw ApiError(400, "corrupt_image", std::string("image: cannot be decoded: ") + e.what());
  }
  if (decoded.empty())
    throw ApiError(400, "corrupt_image", "image: cannot be decoded (truncated or corrupt " + ext + ")");
  switch (decoded.depth()) {
    case CV_8U: return {decoded, 8};
    case CV_16U: return {decoded, 16};
    case CV_32F: return {decoded, 32};
    default: throw ApiError(415, "unsupported_media_type", "image: only 8-bit, 16-bit and float images are accepted");
  }
}

// Checks an uploaded file (CheckUpload) and decodes it; the file moves into the photo
// (stored as sent). An uncompressed TIFF is read here at once, a mono one as its own
// strips (no copy), and the store digests it once the fit has it; any other file is
// decoded on a decode worker while this thread digests it for the store.
IncomingPhoto DecodeUpload(ServerContext& m, SharedBytes file, const Session& s) {
  IncomingPhoto in = CheckUpload(m, file.View(), s);
  if (in.ext == "tif") {
    if (std::optional<cv::Mat> image = ReadUncompressedTiff(file)) {
      in.image = *image;
      in.bit_depth = in.image.depth() == CV_16U ? 16 : 8;
      in.shared_bytes = std::move(file);
      return in;
    }
  }
  auto decoded = m.decoder.Submit([&file, ext = in.ext] { return DecodeUploadPixels(file.View(), ext); });
  try {
    in.sha256 = Sha256Hex(std::vector<std::string_view>{file.View()});
  } catch (...) {
    decoded.wait();  // the worker reads `file`
    throw;
  }
  std::tie(in.image, in.bit_depth) = decoded.get();
  in.shared_bytes = std::move(file);
  return in;
}

// A raw frame's image: a mono frame is the body's own bytes (shared, not copied); RGB is
// reordered to BGR and a Bayer mosaic demosaiced into a new image.
cv::Mat RawFrameImage(PixelFormat format, const SharedBytes& file, int width, int height) {
  if (!PixelFormatIsColor(format))
    if (std::optional<cv::Mat> image = file.ImageAt(0, height, width, PixelFormatIs16Bit(format) ? CV_16UC1 : CV_8UC1))
      return *image;
  const std::string_view bytes = file.View();
  return DecodeRawImage(format, bytes.data(), bytes.size(), width, height, "image");
}

// A raw frame body (Content-Type application/octet-stream): its layout from the query
// (width, height, pixel_format as GenICam names it, bit_depth optional) or the headers
// X-Glint-Width, X-Glint-Height, X-Glint-Pixel-Format, X-Glint-Bit-Depth. Every field
// is checked (400 naming it), the size against the camera (422) and the body's length
// against the layout (400) before anything is decoded; stored as options.store_format.
IncomingPhoto DecodeRawUpload(const ServerContext& m, const httplib::Request& req, const SharedBytes& bytes,
                              const Session& s) {
  if (bytes.empty()) throw ApiError(400, "missing_image", "image: empty (send the raw frame as the body)");
  if (bytes.size() > m.options.max_photo_bytes)
    throw ApiError(413, "payload_too_large", "image: " + std::to_string(bytes.size()) + " bytes, above the limit of " +
                                                 std::to_string(m.options.max_photo_bytes) + " (max_photo_mb)");
  auto field = [&](const char* param, const char* header) -> std::optional<std::string> {
    if (req.has_param(param)) return req.get_param_value(param);
    if (req.has_header(header)) return req.get_header_value(header);
    return std::nullopt;
  };
  auto missing = [](const char* param) {
    return ApiError(400, "missing_parameter", std::string(param) + ": a raw frame (application/octet-stream) needs " +
                                                  "width, height and pixel_format in the query or the X-Glint-* headers");
  };
  auto integer = [&](const char* param, const char* header, int lo, int hi, bool required) -> std::optional<int> {
    const auto text = field(param, header);
    if (!text) {
      if (!required) return std::nullopt;
      throw missing(param);
    }
    int v = 0;
    const auto [end, ec] = std::from_chars(text->data(), text->data() + text->size(), v);
    if (ec != std::errc() || end != text->data() + text->size() || v < lo || v > hi)
      throw ApiError(400, "invalid_parameter", std::string(param) + ": must be an integer in [" + std::to_string(lo) +
                                                   ", " + std::to_string(hi) + "] (got \"" + text->substr(0, 32) + "\")");
    return v;
  };
  const int width = *integer("width", "X-Glint-Width", 1, 65535, true);
  const int height = *integer("height", "X-Glint-Height", 1, 65535, true);
  const auto format_text = field("pixel_format", "X-Glint-Pixel-Format");
  if (!format_text) throw missing("pixel_format");
  const auto format = ParsePixelFormat(*format_text);
  if (!format || *format == PixelFormat::kAuto)
    throw ApiError(400, "invalid_parameter", "pixel_format: must be Mono8, Mono16, RGB8, RGB16 or a Bayer format "
                                             "(BayerRG8, ..., BayerBG16) (got \"" + format_text->substr(0, 32) + "\")");
  const int container = PixelFormatIs16Bit(*format) ? 16 : 8;
  const int bits = integer("bit_depth", "X-Glint-Bit-Depth", 1, container, false).value_or(container);
  const auto cam = s.GetCamera();
  if (!cam) throw ApiError(409, "session_not_ready", "session " + s.Id() + " has no camera yet");
  if (width != cam->width || height != cam->height)
    throw ApiError(422, "image_size_mismatch", "image: " + std::to_string(width) + "x" + std::to_string(height) +
                                                   " pixels, but the camera is " + std::to_string(cam->width) + "x" +
                                                   std::to_string(cam->height));
  const uint64_t expected = uint64_t(width) * uint64_t(height) * uint64_t(PixelFormatBytes(*format));
  if (bytes.size() != expected)
    throw ApiError(400, "raw_size_mismatch", "image: " + std::to_string(bytes.size()) + " bytes, but width " +
                                                 std::to_string(width) + " x height " + std::to_string(height) + " of " +
                                                 PixelFormatName(*format) + " is " + std::to_string(expected) + " bytes");
  Frame frame;
  frame.image = RawFrameImage(*format, bytes, width, height);
  frame.bit_depth = bits;
  if (bits < container) {
    double lo = 0, hi = 0;
    cv::minMaxLoc(frame.image.reshape(1), &lo, &hi);
    if (hi >= double(1 << bits))
      throw ApiError(400, "invalid_parameter", "bit_depth: " + std::to_string(bits) + ", but a pixel is " +
                                                   std::to_string(int64_t(hi)) + " (above " +
                                                   std::to_string((1 << bits) - 1) + ")");
  }
  IncomingPhoto in;
  in.image = NormaliseFrame(frame);
  in.bit_depth = in.image.depth() == CV_16U ? 16 : 8;
  in.encode = m.options.store_format;
  return in;
}

double Ms(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

// The 201 for a photo AddPhoto has just stored: its record, the fit when the client waits
// for it, and where the request's time went (`timing_ms`: the path's own stages before
// AddPhoto, then the store's and the wait for the fit).
void AnswerPhotoAdded(ServerContext& m, Session& s, const proto::PhotoRecord& rec, const AddPhotoTiming& added,
                      bool wait, proto::PhotoAddedTimingMs timing, httplib::Response& res) {
  const auto t3 = std::chrono::steady_clock::now();
  const std::optional<Json> session = m.WaitForFitIfAsked(wait, s);
  timing.prepare = added.prepare_ms;
  timing.store = added.store_ms;
  timing.encode = added.encode_ms;
  timing.sha256 = added.sha256_ms;
  timing.write = added.write_ms;
  timing.fsync = added.fsync_ms;
  timing.fit_wait = Ms(t3, std::chrono::steady_clock::now());
  res.set_header("Location", "/api/v1/sessions/" + s.Id() + "/photos/" + std::to_string(rec.number));
  SendJson(res, 201, proto::PhotoAddedToJson(rec, timing, session));
}

// The path's own stages of a photo added by `path` (proto::PhotoAddedTimingMs).
proto::PhotoAddedTimingMs PathTiming(proto::PhotoAddedTimingMs::Path path, double first_ms, double second_ms) {
  proto::PhotoAddedTimingMs t;
  t.path = path;
  t.first = first_ms;
  t.second = second_ms;
  return t;
}

bool IsRawBody(const httplib::Request& req) {
  const std::string type = req.get_header_value("Content-Type");
  return type.compare(0, 24, "application/octet-stream") == 0;
}

void ListPhotos(ServerContext& m, const httplib::Request& req, httplib::Response& res) {
  auto s = m.FindSession(req.matches[1]);
  SendJson(res, 200, proto::PhotoListToJson(*s->PhotoRecords()));
}

// Before a photo's body is read: the session's background rounds stop and wait until the
// photo is in the fit's queue (IncomingPhoto::on_queued) or the request ends, so that the
// body's read and decode do not share the cores with them.
std::shared_ptr<void> HoldFitForPhoto(ServerContext& m, const httplib::Request& req) {
  try {
    return m.FindSession(req.matches[1])->HoldFitRounds();
  } catch (const ApiError&) {
    return nullptr;  // the handler answers it
  }
}

// The request and its body are RouteWithBody's own: the image moves out of them.
void PostPhoto(ServerContext& m, httplib::Request& req, RequestBody& body, httplib::Response& res) {
  const auto t0 = std::chrono::steady_clock::now();
  auto s = m.FindSession(req.matches[1]);
  const bool wait = m.WantsFitWait(req);
  SharedBytes bytes;
  proto::LightRequest light;
  if (req.is_multipart_form_data()) {
    for (const auto& [name, part] : req.files)
      if (name != "image" && name != "meta")
        throw proto::CodedInputError("unknown_key", "form part " + proto::Quoted(name) + " is not known (image, meta)");
    if (!req.has_file("image")) throw ApiError(400, "missing_image", "image: the form has no \"image\" part");
    const bool sphere = s->Sphere().has_value();  // without a direction, it is detected from the sphere
    if (!req.has_file("meta") && !sphere)
      throw ApiError(400, "missing_light", "meta: the form has no \"meta\" part ({\"light_dir_rti\": [x, y, z]}) "
                                           "and the session has no chrome sphere to detect it from");
    {
      std::string content = std::move(req.files.find("image")->second.content);
      bytes.Reserve(content.size());
      bytes.Append(content.data(), content.size());
    }
    if (req.has_file("meta"))
      light = proto::LightRequestFromJson(proto::ParseJson(req.get_file_value("meta").content, "meta"), "meta",
                                          !sphere);
  } else {
    if (!req.has_param("light") && !req.has_param("lamp") && !s->Sphere())
      throw ApiError(400, "missing_light",
                     "light: give ?light=x,y,z (or ?lamp=K, a lamp of the session's dome) with the raw image body, or "
                     "a multipart form with image and meta (or set the session's chrome sphere to detect it)");
    if (req.has_param("lamp") && req.has_param("light"))
      throw ApiError(400, "invalid_lamp", "lamp: not with ?light= (the dome's lamp gives the light)");
    if (req.has_param("light")) light.light_dir_rti = proto::ParseLightDirText(req.get_param_value("light"), "light");
    if (req.has_param("lamp")) light.lamp = proto::ParseLampNumberText(req.get_param_value("lamp"), "lamp");
    bytes = std::move(body.bytes);
  }
  std::optional<LightSpec> lamp_light;  // the dome's lamp: checked before the image is decoded
  if (light.lamp) lamp_light = s->LampLight(*light.lamp);
  IncomingPhoto in;
  const auto t1 = std::chrono::steady_clock::now();
  try {
    in = !req.is_multipart_form_data() && IsRawBody(req) ? DecodeRawUpload(m, req, bytes, *s)
                                                               : DecodeUpload(m, std::move(bytes), *s);
  } catch (...) {
    ++m.metrics.photos_rejected;
    throw;
  }
  in.light = light;
  in.lamp_light = lamp_light;
  in.source = proto::PhotoSource::kUpload;
  in.on_queued = [&body] { body.hold.reset(); };
  const auto t2 = std::chrono::steady_clock::now();
  AddPhotoTiming added;
  const proto::PhotoRecord rec = s->AddPhoto(in, nullptr, &added);
  // Where this request's time went (the fit runs while the photo is stored).
  proto::PhotoAddedTimingMs timing = PathTiming(proto::PhotoAddedTimingMs::Path::kUpload, Ms(t0, t1), Ms(t1, t2));
  timing.receive = body.read_ms;
  AnswerPhotoAdded(m, *s, rec, added, wait, timing, res);
}

void GetPhoto(ServerContext& m, const httplib::Request& req, httplib::Response& res) {
  auto s = m.FindSession(req.matches[1]);
  const auto p = s->FindPhoto(PhotoNumberParam(req, s->Id()));
  if (!p) throw ApiError(404, "photo_not_found", "session " + s->Id() + " has no photo " + std::string(req.matches[2]));
  SendJson(res, 200, proto::PhotoRecordToJson(p->record));
}

void GetPhotoImage(ServerContext& m, const httplib::Request& req, httplib::Response& res) {
  auto s = m.FindSession(req.matches[1]);
  const auto p = s->FindPhoto(PhotoNumberParam(req, s->Id()));
  if (!p) throw ApiError(404, "photo_not_found", "session " + s->Id() + " has no photo " + std::string(req.matches[2]));
  const std::string ext = fs::path(p->image_path).extension().string();
  // ?format=png: something a browser shows (camera frames are stored as TIFF): the
  // stored file when it is a PNG, else the image as an 8-bit PNG (16 bit scaled; a merged
  // bracket, stored at its shortest frame's scale, shown at its base frame's exposure).
  if (req.has_param("format")) {
    const std::string format = req.get_param_value("format");
    if (format != "png") throw ApiError(400, "invalid_parameter", "format: must be png (got \"" + format.substr(0, 32) + "\")");
    if (ext != ".png") {
      const cv::Mat image = cv::imread(p->image_path, cv::IMREAD_UNCHANGED);
      if (image.empty()) throw ApiError(500, "storage_error", p->image_path + ": cannot be decoded");
      const double gain = p->record.bracket ? 1.0 / p->record.bracket->FitScale() : 1.0;
      res.set_content(PreviewPng(image, p->record.bit_depth, gain), "image/png");
      return;
    }
  }
  res.set_content(ReadFileBytes(p->image_path),
                  ext == ".png" ? "image/png" : ext == ".jpg" ? "image/jpeg" : "image/tiff");
}

void DeletePhoto(ServerContext& m, const httplib::Request& req, httplib::Response& res) {
  auto s = m.FindSession(req.matches[1]);
  const bool wait = m.WantsFitWait(req);
  const int number = PhotoNumberParam(req, s->Id());
  if (!s->RemovePhoto(number))
    throw ApiError(404, "photo_not_found", "session " + s->Id() + " has no photo " + std::to_string(number));
  SendJson(res, 200, proto::PhotoRemovedToJson(number, m.WaitForFitIfAsked(wait, *s)));
}

// A capture with the session's hdr on, as the photo to store: the base frame alone when
// the plan did not bracket, else the frames merged into a linear float photo (float TIFF,
// lossless; full scale at the shortest frame's exposure) with every frame to store in
// brackets/. The record's "bracket" says what was measured and done.
IncomingPhoto BracketedPhoto(const ServerContext& m, const Session& s, const BracketCapture& b, const HdrOptions& hdr,
                             const Session::SamplePixels& px) {
  IncomingPhoto in;
  proto::BracketRecord rec;
  rec.policy = HdrPolicyName(hdr.policy);
  rec.reason = b.plan.reason;
  rec.base_index = b.base_index;
  rec.base_exposure_us = b.frames[b.base_index].exposure_us;
  rec.reference_exposure_us = rec.base_exposure_us;
  for (std::size_t i = 0; i < b.frames.size(); ++i) {
    proto::BracketFrameRecord f;
    f.exposure_us = b.frames[i].exposure_us;
    f.frame_id = b.frames[i].frame_id;
    f.samples = b.clipping[i].samples;
    f.clipped_fraction = b.clipping[i].ClippedFraction();
    f.dark_fraction = b.clipping[i].DarkFraction();
    rec.frames.push_back(f);
  }
  if (!b.Brackets()) {
    in.image = NormaliseFrame(b.frames[0]);
    in.bit_depth = in.image.depth() == CV_16U ? 16 : 8;
    in.encode = m.options.store_format;
    rec.merged_clipped_fraction = rec.frames[0].clipped_fraction;
    in.bracket = rec;
    return in;
  }
  const PhotoEncoding encoding = s.Config().photo.encoding;
  const bool debevec = b.frames[0].image.depth() == CV_8U && encoding != PhotoEncoding::kLinear;
  const MergedPhoto merged = MergeBracketFrames(b.frames, encoding);
  rec.merge = debevec ? "debevec" : "linear";
  rec.reference_exposure_us = merged.reference_exposure_us;
  rec.clipped_pixels = merged.clipped_pixels;
  const Photo as_fit = PhotoFromImage(merged.image, s.Config().photo, "merged bracket");
  rec.merged_clipped_fraction = MeasureClipping(as_fit, px.pixel, px.visible, hdr.dark_level).ClippedFraction();
  std::vector<uchar> tif;
  if (!cv::imencode(".tif", merged.image, tif))
    throw ApiError(500, "storage_error", "the merged bracket could not be encoded as a float TIFF");
  in.bytes.assign(tif.begin(), tif.end());
  in.ext = "tif";
  in.image = merged.image;
  in.bit_depth = 32;
  for (const Frame& f : b.frames) in.bracket_frames.push_back(NormaliseFrame(f));
  in.bracket = rec;
  return in;
}

// Capture. {"light_dir_rti"?, "intensity"?, "color"?, "light_source"?: "given" | "sphere"}
// or {"lamp": K} (lamp K of the session's dome gives the light, "given"):
// "given" (the default with a direction) stores the direction as given; "sphere" (the
// default without one) detects it from the session's chrome sphere, and a direction
// given with it only tells the camera where the rig put the lamp (the simulator renders
// under it).
void PostCapture(ServerContext& m, const httplib::Request& req, httplib::Response& res) {
  auto s = m.FindSession(req.matches[1]);
  const bool wait = m.WantsFitWait(req);
  const proto::CaptureLightRequest capture =
      proto::CaptureLightRequestFromJson(req.body.empty() ? Json::object() : proto::ParseJson(req.body, "request"),
                                         "request");
  const proto::LightRequest& light = capture.light;
  const bool from_sphere = capture.source == proto::CaptureLightSource::kSphere;
  if (!from_sphere && !light.light_dir_rti && !light.lamp)
    throw ApiError(400, "missing_light", "request.light_dir_rti: required with \"light_source\": \"given\"");
  if (from_sphere && !s->Sphere())
    throw ApiError(light.light_dir_rti ? 409 : 400, light.light_dir_rti ? "no_sphere" : "missing_light",
                   "request.light_dir_rti: not given, and session " + s->Id() +
                       " has no chrome sphere to detect it from (PUT .../sphere first)");
  if (!s->GetCamera() || !s->GetMesh())
    throw ApiError(409, "session_not_ready", "session " + s->Id() + " needs a camera and a mesh before capture");
  // A lamp of the session's dome (checked before the camera is asked): the rig lights it,
  // the simulated camera renders under its direction and RGB.
  std::optional<LightSpec> lamp_light;
  if (light.lamp) lamp_light = s->LampLight(*light.lamp);
  CaptureRequest cr;
  cr.light_dir_rti = lamp_light ? std::optional<Eigen::Vector3d>(lamp_light->dir_rti) : light.light_dir_rti;
  if (lamp_light) cr.lamp_rgb = lamp_light->Rgb();
  const auto t0 = std::chrono::steady_clock::now();
  const HdrOptions hdr = s->Record().hdr;
  IncomingPhoto in;
  Frame frame;
  if (hdr.policy == HdrPolicy::kOff) {
    frame = m.CaptureFrame(cr);
    in.image = NormaliseFrame(frame);
    in.bit_depth = in.image.depth() == CV_16U ? 16 : 8;
    in.encode = m.options.store_format;  // encoded and stored while the fit samples the frame
  } else {
    const auto pixels = s->FitSamplePixels();
    if (!pixels) throw ApiError(409, "session_not_ready", "session " + s->Id() + " needs a camera and a mesh before capture");
    const BracketCapture b = m.CaptureBracketFrames(cr, hdr, *pixels);
    frame = b.frames[b.base_index];
    in = BracketedPhoto(m, *s, b, hdr, *pixels);
  }
  const auto t1 = std::chrono::steady_clock::now();
  in.light = light;
  in.lamp_light = lamp_light;
  if (from_sphere) in.light.light_dir_rti.reset();
  in.source = proto::PhotoSource::kCamera;
  in.frame = proto::FrameInfo{frame.frame_id, frame.timestamp_ns, frame.exposure_us, frame.gain_db};
  AddPhotoTiming added;
  const auto t2 = std::chrono::steady_clock::now();
  const proto::PhotoRecord rec = s->AddPhoto(in, nullptr, &added);
  // Where this request's time went (the fit runs while the frame is stored).
  AnswerPhotoAdded(m, *s, rec, added, wait, PathTiming(proto::PhotoAddedTimingMs::Path::kCapture, Ms(t0, t1), Ms(t1, t2)),
                   res);
}

// The user's direction for one photo (one the sphere could not give, or gave wrong).
void PutPhotoLight(ServerContext& m, const httplib::Request& req, httplib::Response& res) {
  auto s = m.FindSession(req.matches[1]);
  const bool wait = m.WantsFitWait(req);
  const int number = PhotoNumberParam(req, s->Id());
  const auto light = proto::LightRequestFromJson(m.ParseBody(req, "request"), "request", true);
  const auto rec = s->OverrideLight(number, *light.light_dir_rti);
  if (!rec) throw ApiError(404, "photo_not_found", "session " + s->Id() + " has no photo " + std::to_string(number));
  SendJson(res, 200, proto::PhotoChangedToJson(*rec, m.WaitForFitIfAsked(wait, *s)));
}

// The chrome sphere, set once: {"circle": {"center_px": [x, y], "radius_px": r}} (by hand),
// {"photo": N} (found in a stored photo) or {"capture": {light request}} (found in a
// fresh frame, not stored), the last two with "region"?: [x, y, width, height].
void PutSphere(ServerContext& m, const httplib::Request& req, httplib::Response& res) {
  auto s = m.FindSession(req.matches[1]);
  const Json body = m.ParseBody(req, "request");
  proto::ObjectReader r(body, "request");
  const int modes = r.Has("circle") + r.Has("photo") + r.Has("capture");
  if (modes != 1)
    throw ApiError(400, "invalid_input", "request: give exactly one of \"circle\", \"photo\" or \"capture\"");
  std::optional<cv::Rect> region;
  if (r.Has("region")) {
    const std::vector<double> v = r.Numbers("region");
    if (v.size() != 4) throw ApiError(400, "invalid_input", "request.region: expected [x, y, width, height] in pixels");
    region = cv::Rect(static_cast<int>(std::lround(v[0])), static_cast<int>(std::lround(v[1])),
                      static_cast<int>(std::lround(v[2])), static_cast<int>(std::lround(v[3])));
  }
  proto::SphereRecord rec;
  if (r.Has("circle")) {
    if (region) throw ApiError(400, "invalid_input", "request.region: only with \"photo\" or \"capture\"");
    proto::ObjectReader c(r.Raw("circle"), r.Path("circle"));
    const std::vector<double> center = c.Numbers("center_px");
    if (center.size() != 2) throw ApiError(400, "invalid_input", "request.circle.center_px: expected [x, y]");
    ImageCircle circle;
    circle.center_px = Eigen::Vector2d(center[0], center[1]);
    circle.radius_px = c.Number("radius_px");
    c.Finish();
    r.Finish();
    rec = s->SetManualSphere(circle);
  } else if (r.Has("photo")) {
    const int number = r.Int("photo");
    r.Finish();
    const auto p = s->FindPhoto(number);
    if (!p) throw ApiError(404, "photo_not_found", "session " + s->Id() + " has no photo " + std::to_string(number));
    const cv::Mat image = cv::imread(p->image_path, cv::IMREAD_UNCHANGED);
    if (image.empty()) throw StorageError(p->image_path + ": cannot be decoded");
    rec = s->DetectSphere(image, region, "photo " + std::to_string(number));
  } else {
    const auto light = proto::LightRequestFromJson(r.Raw("capture"), r.Path("capture"), false);
    r.Finish();
    if (!s->GetCamera()) throw ApiError(409, "session_not_ready", "session " + s->Id() + " has no camera yet");
    CaptureRequest cr;
    cr.light_dir_rti = light.light_dir_rti;
    const Frame frame = m.CaptureFrame(cr);
    rec = s->DetectSphere(NormaliseFrame(frame), region, "the captured frame");
  }
  SendJson(res, 200, proto::SphereAnswerToJson(rec));
}

void GetSphere(ServerContext& m, const httplib::Request& req, httplib::Response& res) {
  auto s = m.FindSession(req.matches[1]);
  const auto rec = s->Sphere();
  if (!rec) throw ApiError(404, "no_sphere", "session " + s->Id() + " has no chrome sphere (PUT .../sphere)");
  SendJson(res, 200, proto::SphereAnswerToJson(*rec));
}

void GetLights(ServerContext& m, const httplib::Request& req, httplib::Response& res) {
  auto s = m.FindSession(req.matches[1]);
  SendJson(res, 200, proto::LightsToJson(*s->PhotoRecords()));
}

}  // namespace

void InstallPhotoRoutes(ServerContext& m) {
  const std::string S = "/api/v1/sessions/{id}";
  m.Route("GET", S + "/photos", Role::kViewer, ListPhotos);
  m.RouteWithBody("POST", S + "/photos", Role::kOperator, PostPhoto, HoldFitForPhoto);
  m.Route("GET", S + "/photos/{number}", Role::kViewer, GetPhoto);
  m.Route("GET", S + "/photos/{number}/image", Role::kViewer, GetPhotoImage);
  m.Route("DELETE", S + "/photos/{number}", Role::kOperator, DeletePhoto);
  m.Route("POST", S + "/capture", Role::kOperator, PostCapture);
  m.Route("PUT", S + "/photos/{number}/light", Role::kOperator, PutPhotoLight);
  m.Route("PUT", S + "/sphere", Role::kOperator, PutSphere);
  m.Route("GET", S + "/sphere", Role::kViewer, GetSphere);
  m.Route("GET", S + "/lights", Role::kViewer, GetLights);
}

}  // namespace glint::glintd
