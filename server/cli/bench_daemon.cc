// glint bench-daemon: photo-to-suggestion through glintd as a rig sees it. glintd runs
// as a subprocess on 127.0.0.1 with the simulated camera; each configuration (frame
// size, bit depth, mono or Bayer, mesh size) gets a fresh daemon per path, a demo
// session over a relief mesh, and PHOTOS photos, one at a time:
//   camera: POST .../capture (the sim camera renders the frame: its time is the
//           camera's, reported apart and left out of both figures);
//   raw:    POST .../photos with the frame as application/octet-stream;
//   tiff:   POST .../photos with the frame as an uncompressed TIFF;
//   png:    POST .../photos with the frame as a PNG (OpenCV's default level, encoded here
//           untimed; glintd decodes it on a decode worker).
// Two figures per photo, both from the moment the request is sent:
//   suggestion: until this client reads, on the session's event stream (opened before
//               the first photo), the fit_updated event of stage "incremental" whose
//               num_photos counts this photo: the fit's snapshot with the new suggestion,
//               which GET .../suggestions answers from then on;
//   201:        until the answer (the photo is durable; the store runs beside the fit).
// The next photo is sent once both have come. The upload frames are rendered here from
// the same scene, before each request and untimed (--upload-frames K renders K of them
// and sends them in turn, for runs where rendering 12 MP frames would take longest).
// Where the time went comes from the daemon: the answer's timing_ms (request stages)
// and the event's last_photo_timing_ms (the fit's stages).
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <regex>
#include <sstream>
#include <thread>

#include "core/live/live_fit.h"
#include "core/mesh/mesh_io.h"
#include "core/sim/builtin_meshes.h"
#include "core/sim/simulator.h"
#include "core/util/error.h"
#include "proto/scene_json.h"
#include "proto/strict_json.h"
#include "server/camera/camera_device.h"
#include "server/camera/frame_convert.h"
#include "server/cli/bench_commands.h"
#include "server/cli/commands.h"
#include "server/glintd/photo_file.h"

// After Eigen's headers: httplib.h brings <resolv.h>, whose _res macro breaks them.
#include <httplib.h>

namespace glint::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using proto::Json;

constexpr const char* kToken = "bench-daemon-operator-token-0123456789";

// How a photo reaches glintd (--paths).
enum class UploadPath {
  kCamera,  // POST .../capture: the simulated camera's frame
  kRaw,     // the sensor's raw bytes uploaded
  kTiff,    // a TIFF uploaded
  kPng,     // a PNG uploaded
};
constexpr EnumName<UploadPath> kUploadPathNames[] = {{UploadPath::kCamera, "camera"},
                                                     {UploadPath::kRaw, "raw"},
                                                     {UploadPath::kTiff, "tiff"},
                                                     {UploadPath::kPng, "png"}};

// The sensor's bits per sample (--depths).
enum class SensorDepth { k8 = 8, k16 = 16 };
constexpr EnumName<SensorDepth> kSensorDepthNames[] = {{SensorDepth::k8, "8"}, {SensorDepth::k16, "16"}};

// The sensor's colour layout (--colors).
enum class SensorColor { kMono, kBayer };
constexpr EnumName<SensorColor> kSensorColorNames[] = {{SensorColor::kMono, "mono"}, {SensorColor::kBayer, "bayer"}};

std::vector<std::string> SplitList(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

// "5", "12", "20" (MP, 4:3, the usual sensor sizes for those) or "WxH".
struct FrameSize {
  std::string name;
  int width = 0, height = 0;
};
FrameSize ParseFrameSize(const std::string& text) {
  static const std::map<std::string, std::pair<int, int>> known = {
      {"5", {2592, 1944}}, {"12", {4000, 3000}}, {"20", {5472, 3648}}};
  FrameSize f;
  f.name = text;
  if (auto it = known.find(text); it != known.end()) {
    f.width = it->second.first;
    f.height = it->second.second;
    f.name = text + " MP";
    return f;
  }
  const std::smatch m = [&] {
    std::smatch r;
    std::regex_match(text, r, std::regex("([0-9]+)x([0-9]+)"));
    return r;
  }();
  GLINT_CHECK_INPUT(!m.empty(), "--sizes: " << text << " is neither 5, 12, 20 (MP) nor WIDTHxHEIGHT");
  f.width = std::stoi(m[1]);
  f.height = std::stoi(m[2]);
  GLINT_CHECK_INPUT(f.width >= 16 && f.height >= 16 && f.width <= 20000 && f.height <= 20000 && f.width % 2 == 0 &&
                        f.height % 2 == 0,
                    "--sizes: " << text << ": width and height must be even, in [16, 20000]");
  return f;
}

// glintd as a child process: stdout to a file that is read for its port.
class DaemonProcess {
 public:
  DaemonProcess(const std::string& binary, const std::vector<std::string>& args, const std::string& log_dir) {
    out_path_ = log_dir + "/glintd.out";
    err_path_ = log_dir + "/glintd.err";
    pid_ = ::fork();
    GLINT_CHECK_INPUT(pid_ >= 0, "bench-daemon: fork failed");
    if (pid_ == 0) {
      const int out = ::open(out_path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int err = ::open(err_path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (out >= 0) ::dup2(out, 1);
      if (err >= 0) ::dup2(err, 2);
      std::vector<std::string> a = args;
      std::vector<char*> argv;
      std::string b = binary;
      argv.push_back(b.data());
      for (auto& s : a) argv.push_back(s.data());
      argv.push_back(nullptr);
      ::execv(binary.c_str(), argv.data());
      ::_exit(127);
    }
    const std::regex re("listening on http://127\\.0\\.0\\.1:([0-9]+)");
    for (int i = 0; i < 1200; ++i) {  // up to 120 s (the demo scene's mesh is read at start)
      std::ifstream f(out_path_);
      const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
      std::smatch m;
      if (std::regex_search(text, m, re)) {
        port_ = std::stoi(m[1]);
        return;
      }
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        GLINT_THROW_INPUT("bench-daemon: glintd exited at start: " << Tail(err_path_));
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    GLINT_THROW_INPUT("bench-daemon: glintd did not say where it listens: " << Tail(err_path_));
  }
  ~DaemonProcess() {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      int status = 0;
      ::waitpid(pid_, &status, 0);
    }
  }
  int Port() const { return port_; }
  std::string ErrTail() const { return Tail(err_path_); }

 private:
  static std::string Tail(const std::string& path) {
    std::ifstream f(path);
    const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    return text.size() > 2000 ? text.substr(text.size() - 2000) : text;
  }
  pid_t pid_ = -1;
  int port_ = -1;
  std::string out_path_, err_path_;
};

// One photo's figures, ms.
struct PhotoTimes {
  double to_suggestion = 0;  // request sent -> its suggestion's event read, less the camera's own time
  double to_201 = 0;         // request sent -> the 201 read (durable), less the camera's own time
  double camera = 0;         // the sim camera's render (camera path)
  double receive = 0;        // of to_201: outside the handler's stages (body transfer, answer)
  double body_read = 0;      // of receive: glintd's read of an upload's body (timing_ms.receive)
  double decode = 0;         // frame as stored (camera) or body decoded (upload), and the request's parsing
  double prepare = 0, store = 0, encode = 0, sha256 = 0, write = 0, fsync = 0;
  double queued = 0, sample = 0, refine = 0, coverage = 0, plan = 0;
};

double Num(const Json& j, const char* key) { return j.contains(key) && j[key].is_number() ? j[key].get<double>() : 0; }

struct Run {
  std::string path, size, format, stored;
  int width = 0, height = 0, vertices = 0, photos = 0;
  double setup_s = 0;
  std::vector<PhotoTimes> times;
};

struct Config {
  std::string glintd;
  std::string work;
  int photos = 64;
  int upload_frames = 0;  // 0: each upload photo its own render
  bool background = true;  // glintd's background convergence between photos (off: --no-background-converge)
  Backend backend = Backend::kCpu;  // glintd's --backend (its default: the double CPU reference)
};

// The session's event stream on its own connection and thread: when each photo's
// suggestion (fit_updated, stage "incremental", num_photos n) reached this client.
class SuggestionWatcher {
 public:
  struct Seen {
    Clock::time_point at;
    Json fit;  // the event's data (FitJson: last_photo_timing_ms ...)
  };
  SuggestionWatcher(int port, const std::string& path, const httplib::Headers& headers) : http_("127.0.0.1", port) {
    http_.set_read_timeout(600, 0);
    thread_ = std::thread([this, path, headers] {
      http_.Get(path.c_str(), headers, [this](const char* data, size_t n) {
        const Clock::time_point now = Clock::now();
        std::lock_guard<std::mutex> lock(mu_);
        connected_ = true;
        buffer_.append(data, n);
        ParseLocked(now);
        cv_.notify_all();
        return !stop_;
      });
      std::lock_guard<std::mutex> lock(mu_);
      ended_ = true;
      cv_.notify_all();
    });
  }
  ~SuggestionWatcher() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      stop_ = true;
    }
    http_.stop();
    thread_.join();
  }
  // The stream's first bytes (the daemon sends a comment at once): events from now on are seen.
  bool WaitConnected(std::chrono::seconds timeout) {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_for(lock, timeout, [&] { return connected_ || ended_; }) && connected_;
  }
  std::optional<Seen> WaitFor(int num_photos, std::chrono::seconds timeout) {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait_for(lock, timeout, [&] { return seen_.count(num_photos) > 0 || ended_; });
    const auto it = seen_.find(num_photos);
    if (it == seen_.end()) return std::nullopt;
    return it->second;
  }

 private:
  void ParseLocked(Clock::time_point now) {
    for (std::size_t end; (end = buffer_.find("\n\n")) != std::string::npos;) {
      const std::string block = buffer_.substr(0, end);
      buffer_.erase(0, end + 2);
      std::string event, data;
      std::stringstream lines(block);
      for (std::string line; std::getline(lines, line);) {
        if (line.rfind("event: ", 0) == 0) event = line.substr(7);
        if (line.rfind("data: ", 0) == 0) data += line.substr(6);
      }
      if (event != "fit_updated" || data.empty()) continue;
      const Json fit = proto::ParseJson(data, "fit_updated");
      if (!fit.contains("stage") || fit["stage"] != SnapshotStageName(SnapshotStage::kIncremental) || !fit.contains("num_photos")) continue;
      seen_.emplace(fit["num_photos"].get<int>(), Seen{now, fit});  // the first one for that count
    }
  }

  httplib::Client http_;
  std::thread thread_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::string buffer_;
  std::map<int, Seen> seen_;
  bool connected_ = false, ended_ = false, stop_ = false;
};

std::string SceneJson(const FrameSize& size, const std::string& mesh_file, int bits) {
  std::ostringstream s;
  s << R"({"version": 1, "seed": 3, "mesh": {"file": ")" << mesh_file << R"("},
 "material": {"type": "patches", "axis": "y", "bands": 2, "materials": [
   {"kd": 0.7, "color": [1.0, 0.55, 0.35], "ks": 0.4, "shininess": 40},
   {"kd": 0.5, "color": [0.4, 0.7, 1.0], "ks": 0.3, "shininess": 20}]},
 "camera": {"width": )" << size.width << R"(, "height": )" << size.height << R"(, "hfov_deg": 25},
 "lights": {"pattern": "spiral", "count": 12, "min_elevation_deg": 15},
 "effects": {"cast_shadows": {}, "specular": {}, "sensor_noise": {"read_sigma": 0.01},
             "quantization": {"bits": )" << bits << R"(}}})";
  return s.str();
}

Json Checked(const httplib::Result& r, int want, const std::string& what, const DaemonProcess& d) {
  if (!r) GLINT_THROW_INPUT("bench-daemon: " << what << ": no answer (" << httplib::to_string(r.error()) << "): " << d.ErrTail());
  if (r->status != want)
    GLINT_THROW_INPUT("bench-daemon: " << what << ": HTTP " << r->status << " " << r->body.substr(0, 500));
  return proto::ParseJson(r->body, what);
}

// One configuration on one path, on a fresh daemon.
Run RunPath(const Config& c, UploadPath path, const FrameSize& size, int bits, bool bayer,
            const std::string& mesh_file, int vertices, const std::string& store_format, std::ostream& err) {
  Run run;
  run.path = NameOf(kUploadPathNames, path);
  const bool as_sent = path == UploadPath::kTiff || path == UploadPath::kPng;
  run.stored = as_sent ? "as sent" : store_format;
  run.size = size.name;
  run.width = size.width;
  run.height = size.height;
  run.photos = c.photos;
  run.vertices = vertices;
  const PixelFormat format = bayer ? (bits == 8 ? PixelFormat::kBayerRg8 : PixelFormat::kBayerRg16)
                                   : (bits == 8 ? PixelFormat::kMono8 : PixelFormat::kMono16);
  run.format = PixelFormatName(format);
  const std::string dir = c.work + "/" + run.path + "-" + std::to_string(size.width) + "x" + std::to_string(size.height) +
                          "-" + run.format + "-" + std::to_string(vertices) + "-" + store_format;
  fs::create_directories(dir);
  const std::string scene_text = SceneJson(size, mesh_file, bits);
  {
    std::ofstream(dir + "/scene.json") << scene_text;
    // The simulated camera renders each frame (seconds at 12 MP on a loaded 2-core machine):
    // a real camera's frame timeout would cut it off.
    std::ofstream(dir + "/glintd.json") << R"({"camera": {"frame_timeout_ms": 300000}})";
  }
  std::vector<std::string> daemon_args = {"--config", dir + "/glintd.json", "--port", "0", "--data-dir", dir + "/data", "--demo-scene", dir + "/scene.json", "--min-free-mb",
                        "0", "--camera", "sim", "--pixel-format", run.format, "--store-format", store_format,
                        "--max-photo-mb", "1024", "--tokens", std::string("operator:") + kToken};
  if (!c.background) daemon_args.push_back("--no-background-converge");
  daemon_args.insert(daemon_args.end(), {"--backend", BackendName(c.backend)});
  DaemonProcess daemon(c.glintd, daemon_args, dir);
  httplib::Client http("127.0.0.1", daemon.Port());
  http.set_read_timeout(600, 0);
  http.set_write_timeout(600, 0);
  http.set_connection_timeout(10, 0);
  const httplib::Headers auth = {{"Authorization", std::string("Bearer ") + kToken}};
  const auto s0 = Clock::now();
  Checked(http.Post("/api/v1/sessions", auth, R"({"source": "demo", "id": "bench"})", "application/json"), 201,
          "create the session", daemon);
  // Session set-up (the camera's depth test, the planner's first suggestion) before the first photo.
  for (int i = 0;; ++i) {
    const Json s = Checked(http.Get("/api/v1/sessions/bench", auth), 200, "read the session", daemon);
    if (s.contains("fit") && s["fit"].is_object() && Num(s["fit"], "version") >= 2) break;
    GLINT_CHECK_INPUT(i < 6000, "bench-daemon: the session's fit did not start within 600 s");
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  run.setup_s = std::chrono::duration<double>(Clock::now() - s0).count();

  LightsSpec lights;  // a spiral as the rig's lamp would take
  lights.count = c.photos;
  const std::vector<Eigen::Vector3d> dirs = SceneLightDirections(lights, 1);
  std::unique_ptr<CaptureRenderer> renderer;
  if (path != UploadPath::kCamera) {
    const Scene scene = proto::SceneFromJson(proto::ParseJson(scene_text, "scene"), dir, "scene");
    renderer = std::make_unique<CaptureRenderer>(scene);
  }
  std::map<int, cv::Mat> rendered;  // --upload-frames: the frames sent in turn
  SuggestionWatcher watcher(daemon.Port(), "/api/v1/sessions/bench/events", auth);
  GLINT_CHECK_INPUT(watcher.WaitConnected(std::chrono::seconds(60)),
                    "bench-daemon: the event stream did not open: " << daemon.ErrTail());
  for (int i = 0; i < c.photos; ++i) {
    // With --upload-frames K, photo i sends frame i mod K under that frame's light.
    const int light_index = path != UploadPath::kCamera && c.upload_frames > 0 ? i % c.upload_frames : i;
    char light[128];
    std::snprintf(light, sizeof light, "%.9f,%.9f,%.9f", dirs[light_index].x(), dirs[light_index].y(),
                  dirs[light_index].z());
    std::string url, body, content_type;
    if (path == UploadPath::kCamera) {
      url = "/api/v1/sessions/bench/capture";
      body = std::string("{\"light_dir_rti\": [") + light + "]}";
      content_type = "application/json";
    } else {
      // The frame a sensor of this format reads, as the rig would send it.
      cv::Mat render;
      if (c.upload_frames == 0) {
        render = renderer->Render(dirs[i], i).image;
      } else {
        auto it = rendered.find(light_index);
        if (it == rendered.end())
          it = rendered.emplace(light_index, renderer->Render(dirs[light_index], light_index).image).first;
        render = it->second;
      }
      std::string query = std::string("?light=") + light;
      if (path == UploadPath::kRaw) {
        const cv::Mat frame = bayer ? MosaicBayer(render, format) : ConvertFrameImage(render, format);
        body.assign(reinterpret_cast<const char*>(frame.data), frame.total() * frame.elemSize());
        content_type = "application/octet-stream";
        query += "&width=" + std::to_string(frame.cols) + "&height=" + std::to_string(frame.rows) +
                 "&pixel_format=" + run.format;
      } else {
        // TIFF or PNG: a Bayer rig demosaics before it writes one.
        const bool png = path == UploadPath::kPng;
        cv::Mat frame = ConvertFrameImage(render, format == PixelFormat::kBayerRg8    ? PixelFormat::kRgb8
                                                  : format == PixelFormat::kBayerRg16 ? PixelFormat::kRgb16
                                                                                      : format);
        std::vector<uint8_t> bytes;
        if (png)
          GLINT_CHECK_INPUT(cv::imencode(".png", frame, bytes), "bench-daemon: could not encode a PNG");
        else
          GLINT_CHECK_INPUT(cv::imencode(".tif", frame, bytes, {cv::IMWRITE_TIFF_COMPRESSION, 1}),
                            "bench-daemon: could not encode a TIFF");
        body.assign(bytes.begin(), bytes.end());
        content_type = png ? "image/png" : "image/tiff";
      }
      url = "/api/v1/sessions/bench/photos" + query;
    }
    // The body goes out from this buffer, as a rig sends its frame: httplib's overload
    // for a string body copies it into the request first (24 MB at 12 MP 16-bit, inside
    // the timed interval though it is no part of glintd's work).
    const auto provide = [&body](size_t offset, size_t length, httplib::DataSink& sink) {
      return sink.write(body.data() + offset, length);
    };
    const auto t0 = Clock::now();
    const httplib::Result r = http.Post(url, auth, body.size(), provide, content_type);
    const auto t1 = Clock::now();
    Json j = Checked(r, 201, run.path + " photo " + std::to_string(i), daemon);
    const auto seen = watcher.WaitFor(i + 1, std::chrono::seconds(600));
    GLINT_CHECK_INPUT(seen, "bench-daemon: " << run.path << " photo " << i << ": no suggestion for " << (i + 1)
                                             << " photos on the event stream: " << daemon.ErrTail());
    const Json& t = j["timing_ms"];
    const Json& f = seen->fit["last_photo_timing_ms"];
    PhotoTimes p;
    p.camera = Num(t, "camera");
    p.decode = path == UploadPath::kCamera ? Num(t, "frame") : Num(t, "parse") + Num(t, "decode");
    p.prepare = Num(t, "prepare");
    p.store = Num(t, "store");
    p.encode = Num(t, "encode");
    p.sha256 = Num(t, "sha256");
    p.write = Num(t, "write");
    p.fsync = Num(t, "fsync");
    p.to_201 = std::chrono::duration<double, std::milli>(t1 - t0).count() - p.camera;
    p.to_suggestion = std::chrono::duration<double, std::milli>(seen->at - t0).count() - p.camera;
    p.receive = std::max(0.0, p.to_201 - p.decode - p.prepare - p.store);
    p.body_read = Num(t, "receive");
    p.queued = Num(f, "queued");
    p.sample = Num(f, "sample");
    p.refine = Num(f, "refine");
    p.coverage = Num(f, "coverage");
    p.plan = Num(f, "plan");
    run.times.push_back(p);
    err << "\r" << run.path << " " << size.name << " " << run.format << " " << vertices << " vertices: photo " << (i + 1)
        << "/" << c.photos << std::flush;
  }
  err << "\n";
  return run;
}

}  // namespace

const Command& BenchDaemonCommand() {
  static const Command c{
      "bench-daemon",
      "glintd as a subprocess over HTTP with the simulated camera: photo-to-suggestion median and p95 for captures "
      "and raw/TIFF/PNG uploads, and where the time goes",
      "", 0,
      {Text("sizes", "LIST", "frame sizes: 5, 12, 20 (MP) or WxH").Default("12"),
       ChoiceList("depths", kSensorDepthNames, {SensorDepth::k16}, "bit depths"),
       ChoiceList("colors", kSensorColorNames, {SensorColor::kMono}, "sensor colour layouts"),
       Text("vertices", "LIST", "mesh sizes").Default("250000"), Int("photos", "photos per run (2..10000)").Default(64),
       ChoiceList("paths", kUploadPathNames, {UploadPath::kCamera, UploadPath::kRaw, UploadPath::kTiff},
                  "how the photos reach glintd: the camera, raw uploads, TIFF uploads, PNG uploads (png)"),
       Int("upload-frames", "distinct frames the upload paths cycle through (0: one per photo)").Default(0),
       ChoiceList("store-formats", glintd::kPhotoFileFormatNames, {glintd::PhotoFileFormat::kTiff},
                  "glintd's stored photo formats to compare"),
       Choice("background", kBackgroundRefitNames, BackgroundRefit::kConverge,
              "glintd's background convergence between photos"),
       Choice("backend", kBackendNames, Backend::kCpu, "glintd's fit backend (auto: cpu-simd without a hardware GPU)",
              {Backend::kCpu, Backend::kGl, Backend::kAuto}),
       Text("glintd", "PATH", "the daemon (default: the glintd beside this program)"),
       Text("work-dir", "DIR", "glintd's data folder (default: a temporary one, removed after)"),
       Switch("keep", "keep the temporary data folder")}};
  return c;
}

int RunBenchDaemon(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  const Args args(BenchDaemonCommand(), argv);
  Config c;
  c.photos = args.GetInt("photos", 64);
  GLINT_CHECK_INPUT(c.photos >= 2 && c.photos <= 10000, "--photos must be in [2, 10000]");
  c.upload_frames = args.GetInt("upload-frames", 0);
  c.background = args.GetEnum(kBackgroundRefitNames, "background") == BackgroundRefit::kConverge;
  c.backend = args.GetEnum(kBackendNames, "backend");
  GLINT_CHECK_INPUT(c.upload_frames >= 0 && c.upload_frames <= c.photos, "--upload-frames must be in [0, --photos]");
  const std::vector<std::string> sizes = SplitList(args.Get("sizes", "12"));
  const std::vector<SensorDepth> depths = args.GetEnumList(kSensorDepthNames, "depths");
  const std::vector<SensorColor> colors = args.GetEnumList(kSensorColorNames, "colors");
  const std::vector<std::string> vertex_list = SplitList(args.Get("vertices", "250000"));
  const std::vector<UploadPath> paths = args.GetEnumList(kUploadPathNames, "paths");
  const std::vector<glintd::PhotoFileFormat> store_formats =
      args.GetEnumList(glintd::kPhotoFileFormatNames, "store-formats");
  GLINT_CHECK_INPUT(!depths.empty() && !colors.empty() && !paths.empty() && !store_formats.empty(),
                    "--depths, --colors, --paths and --store-formats each need a value");
  std::vector<FrameSize> frame_sizes;
  for (const auto& s : sizes) frame_sizes.push_back(ParseFrameSize(s));
  std::vector<int> resolutions;
  for (const auto& v : vertex_list) {
    const long n = std::stol(v);
    GLINT_CHECK_INPUT(n >= 64 && n <= 4'000'000, "--vertices: " << v << " is not in [64, 4000000]");
    resolutions.push_back(static_cast<int>(std::lround(std::sqrt(static_cast<double>(n)))));
  }
  // glintd beside this binary unless given.
  std::string glintd = args.Get("glintd", "");
  if (glintd.empty()) {
    std::error_code ec;
    const fs::path self = fs::read_symlink("/proc/self/exe", ec);
    glintd = (self.parent_path() / "glintd").string();
  }
  GLINT_CHECK_INPUT(fs::exists(glintd), "bench-daemon: no glintd at " << glintd << " (give --glintd PATH)");
  c.glintd = glintd;
  const bool own_work = !args.Has("work-dir");
  c.work = own_work ? (fs::temp_directory_path() / ("glint-bench-daemon-" + std::to_string(::getpid()))).string()
                    : args.Get("work-dir");
  fs::create_directories(c.work);

  std::vector<Run> runs;
  try {
    for (const int res : resolutions) {
      const Mesh mesh = MakeConcaveRelief(res, 1.0);
      const std::string mesh_file = c.work + "/relief-" + std::to_string(res) + ".ply";
      WritePly(mesh_file, mesh, PlyVertexProperties{});
      for (const FrameSize& size : frame_sizes)
        for (const SensorDepth d : depths)
          for (const SensorColor k : colors)
            for (const UploadPath p : paths)
              for (const glintd::PhotoFileFormat f : store_formats) {
                if ((p == UploadPath::kTiff || p == UploadPath::kPng) && f != store_formats.front())
                  continue;  // an upload is stored as sent
                runs.push_back(RunPath(c, p, size, static_cast<int>(d), k == SensorColor::kBayer, mesh_file,
                                       mesh.NumVertices(), NameOf(glintd::kPhotoFileFormatNames, f), err));
              }
    }
  } catch (...) {
    if (own_work && !args.Has("keep")) fs::remove_all(c.work);
    throw;
  }
  if (own_work && !args.Has("keep")) fs::remove_all(c.work);

  out << "glint bench-daemon";
  for (const auto& a : argv) out << " " << a;
  out << "\n\nthrough glintd (a subprocess, HTTP on 127.0.0.1; background convergence between photos "
      << (c.background ? "on, glintd's default" : "off: --no-background-converge") << "; --backend "
      << BackendName(c.backend) << "), one photo at a time, ms from the moment the request "
         "is sent: suggestion = until this client reads the photo's fit_updated event (the fit's snapshot with the new "
         "suggestion) on the session's event stream; 201 = until the answer (the photo durable). Both less the "
         "simulated camera's render (camera). The stage columns are medians: receive (of 201: the request's time "
         "outside the handler's stages, mostly the body's transfer and the answer), body read (of receive: glintd's "
         "read of an upload's body, from the end of its headers to its last byte), decode (the frame as stored "
         "(camera) or the body decoded), prepare (the fit's photo and light), store (encode, SHA-256, write, fsync; "
         "beside the fit), encode / sha256 / write / fsync (of store), queued ... plan (the fit's own stages, from "
         "the event)\n\n";
  out << "| path | frame | pixel format | stored as | vertices | photos | suggestion median | suggestion p95 | suggestion max | "
         "201 median | 201 p95 | receive | body read | decode | prepare | store | encode | sha256 | write | fsync | "
         "queued | sample | refine | coverage | plan | camera | session setup s |\n"
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  char buf[768];
  for (const Run& r : runs) {
    auto col = [&](double PhotoTimes::*m) {
      std::vector<double> v;
      for (const auto& t : r.times) v.push_back(t.*m);
      return v;
    };
    const std::vector<double> total = col(&PhotoTimes::to_suggestion);
    const std::vector<double> to_201 = col(&PhotoTimes::to_201);
    auto med = [&](double PhotoTimes::*m) { return Percentile(col(m), 0.5); };
    std::snprintf(buf, sizeof buf,
                  "| %s | %s (%dx%d) | %s | %s | %d | %d | %.0f | %.0f | %.0f | %.0f | %.0f | %.1f | %.1f | %.1f | %.1f | %.1f | "
                  "%.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f |\n",
                  r.path.c_str(), r.size.c_str(), r.width, r.height, r.format.c_str(), r.stored.c_str(), r.vertices, r.photos,
                  Percentile(total, 0.5), Percentile(total, 0.95), *std::max_element(total.begin(), total.end()),
                  Percentile(to_201, 0.5), Percentile(to_201, 0.95), med(&PhotoTimes::receive),
                  med(&PhotoTimes::body_read), med(&PhotoTimes::decode), med(&PhotoTimes::prepare), med(&PhotoTimes::store),
                  med(&PhotoTimes::encode), med(&PhotoTimes::sha256), med(&PhotoTimes::write),
                  med(&PhotoTimes::fsync), med(&PhotoTimes::queued), med(&PhotoTimes::sample),
                  med(&PhotoTimes::refine), med(&PhotoTimes::coverage), med(&PhotoTimes::plan),
                  med(&PhotoTimes::camera), r.setup_s);
    out << buf;
  }
  // What makes the slow photos slow: each run's slowest (by suggestion), every stage.
  out << "\nslowest photos (by suggestion; # counts from 1), ms:\n\n"
         "| path | vertices | # | suggestion | 201 | receive | body read | decode | store | queued | sample | refine | "
         "coverage | plan |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const Run& r : runs) {
    std::vector<int> order(r.times.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
    std::sort(order.begin(), order.end(),
              [&](int a, int b) { return r.times[a].to_suggestion > r.times[b].to_suggestion; });
    const int shown = std::min<int>(static_cast<int>(order.size()), std::max(3, static_cast<int>(order.size()) / 10));
    for (int k = 0; k < shown; ++k) {
      const PhotoTimes& t = r.times[order[k]];
      std::snprintf(buf, sizeof buf,
                    "| %s | %d | %d | %.0f | %.0f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f | %.1f |\n",
                    r.path.c_str(), r.vertices, order[k] + 1, t.to_suggestion, t.to_201, t.receive, t.body_read, t.decode, t.store,
                    t.queued, t.sample, t.refine, t.coverage, t.plan);
      out << buf;
    }
  }
  return 0;
}

}  // namespace glint::cli
