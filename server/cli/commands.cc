#include "server/cli/commands.h"

#include <chrono>
#include <filesystem>
#include <iomanip>
#include <mutex>
#include <sstream>

#include "core/eval/compare.h"
#include "core/fit/fitter.h"
#include "core/fit/model_io.h"
#include "core/mesh/mesh_io.h"
#include "core/photo/photo.h"
#include "core/render/renderer.h"
#include "core/sim/simulator.h"
#include "core/util/error.h"
#include "proto/camera_json.h"
#include "proto/lights_json.h"
#include "proto/model_json.h"
#include "proto/scene_json.h"
#include "server/cli/args.h"

namespace glint::cli {

namespace fs = std::filesystem;

const char* DemoSceneJson() {
  return R"({
  "version": 1,
  "seed": 7,
  "mesh": {"builtin": "bumpy_sphere", "subdivisions": 5, "radius": 1.0},
  "material": {"type": "patches", "axis": "y", "bands": 3, "materials": [
    {"kd": 0.7, "color": [1.0, 0.55, 0.35], "ks": 0.35, "shininess": 60},
    {"kd": 0.5, "color": [0.4, 0.7, 1.0], "ks": 0.15, "shininess": 15},
    {"kd": 0.6, "color": [0.9, 0.9, 0.85], "ks": 0.5, "shininess": 200}]},
  "camera": {"width": 480, "height": 480, "hfov_deg": 30},
  "lights": {"pattern": "spiral", "count": 32, "min_elevation_deg": 15},
  "effects": {"cast_shadows": {}, "specular": {}, "sensor_noise": {"read_sigma": 0.01}}
})";
}

namespace {

PhotoEncoding ParseEncoding(const std::string& s) {
  if (s == "auto") return PhotoEncoding::kAuto;
  if (s == "linear") return PhotoEncoding::kLinear;
  if (s == "srgb") return PhotoEncoding::kSrgb;
  GLINT_THROW_INPUT("--encoding must be auto, linear or srgb (got '" << s << "')");
}

FitMethod ParseMethod(const std::string& s) {
  if (s == "robust") return FitMethod::kRobust;
  if (s == "seed") return FitMethod::kSeed;
  GLINT_THROW_INPUT("--method must be seed or robust (got '" << s << "')");
}

RobustLoss ParseLoss(const std::string& s) {
  if (s == "cauchy") return RobustLoss::kCauchy;
  if (s == "huber") return RobustLoss::kHuber;
  if (s == "none") return RobustLoss::kNone;
  GLINT_THROW_INPUT("--loss must be cauchy, huber or none (got '" << s << "')");
}

Eigen::Vector3d ParseVec3(const std::string& s, const std::string& what) {
  std::stringstream ss(s);
  std::string part;
  std::vector<double> v;
  while (std::getline(ss, part, ',')) {
    try {
      std::size_t used = 0;
      v.push_back(std::stod(part, &used));
      if (used != part.size()) throw std::invalid_argument(part);
    } catch (const std::exception&) {
      GLINT_THROW_INPUT(what << ": expected x,y,z (got '" << s << "')");
    }
  }
  GLINT_CHECK_INPUT(v.size() == 3, what << ": expected x,y,z (got '" << s << "')");
  return Eigen::Vector3d(v[0], v[1], v[2]);
}

class Stopwatch {
 public:
  double Seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

struct FitRun {
  std::vector<VertexModel> model;
  Mesh mesh;
  int photos = 0;
  int skipped = 0;
};

FitRun FitFromFiles(const std::string& mesh_path, const std::string& camera_path, const std::string& lights_path,
                    const FitterOptions& options, const PhotoOptions& photo_options, bool incremental,
                    bool skip_bad_photos, std::ostream& err) {
  MeshReport report;
  Mesh mesh = ReadMesh(mesh_path, &report);
  err << "mesh: " << mesh_path << ": " << mesh.NumVertices() << " vertices, " << mesh.NumFaces() << " faces\n";
  for (const auto& m : report.Messages()) err << "mesh: " << m << "\n";
  const Camera camera = proto::ReadCameraFile(camera_path);
  const std::vector<LightSpec> lights = proto::ReadLightsFile(lights_path);
  GLINT_CHECK_INPUT(!lights.empty(), lights_path << ": no photos listed");
  Fitter fitter(mesh, camera, options);
  std::mutex err_mutex;
  fitter.SetProgress([&](const char* stage, int done, int total) {
    std::lock_guard<std::mutex> lock(err_mutex);
    err << "\r" << stage << ": " << done << "/" << total << " vertices" << (done == total ? "\n" : "") << std::flush;
  });
  FitRun run;
  for (std::size_t i = 0; i < lights.size(); ++i) {
    try {
      const Photo photo = LoadPhoto(lights[i].photo_path, photo_options);
      if (incremental) fitter.AddPhoto(photo, lights[i]);
      else fitter.AddSamples(fitter.SamplePhotoOnly(photo, lights[i]));
      ++run.photos;
    } catch (const InputError& e) {
      if (!skip_bad_photos) throw;
      err << "skipping photo: " << e.what() << "\n";
      ++run.skipped;
    }
    err << "\rsampled photo " << (i + 1) << "/" << lights.size() << (i + 1 == lights.size() ? "\n" : "") << std::flush;
  }
  GLINT_CHECK_INPUT(run.photos > 0, "no usable photo");
  if (incremental) fitter.Converge();
  else fitter.FitAll();
  run.model = fitter.Model();
  run.mesh = fitter.GetMesh();
  return run;
}

void PrintCoverage(const std::vector<VertexModel>& model, std::ostream& out) {
  int counts[4] = {0, 0, 0, 0};
  for (const auto& m : model) ++counts[static_cast<int>(m.coverage)];
  out << "coverage: none " << counts[0] << ", diffuse " << counts[1] << ", specular " << counts[2]
      << ", well_determined " << counts[3] << " (of " << model.size() << " vertices)\n";
}

}  // namespace

int RunSimulate(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  Args args(argv, {"out"}, {}, 1);
  GLINT_CHECK_INPUT(args.Positional().size() == 1, "usage: glint simulate SCENE.json --out DIR");
  const std::string dir = args.Get("out");
  const Scene scene = proto::ReadSceneFile(args.Positional()[0]);
  Stopwatch sw;
  const SimulatedCapture cap = Simulate(scene, [&](int done, int total) {
    err << "\rrendered " << done << "/" << total << (done == total ? "\n" : "") << std::flush;
  });
  WriteCapture(cap, dir);
  proto::WriteCameraFile((fs::path(dir) / "camera.json").string(), cap.camera);
  std::vector<LightSpec> lights;
  for (const auto& p : cap.photos) {
    LightSpec l = p.light;
    l.photo_path = (fs::path(dir) / l.photo_path).string();
    lights.push_back(l);
  }
  proto::WriteLightsJsonFile((fs::path(dir) / "lights.json").string(), lights);
  proto::WriteJsonFile((fs::path(dir) / "scene_truth.json").string(), proto::CaptureTruthToJson(cap));
  out << "simulated " << cap.photos.size() << " photos of " << cap.mesh.NumVertices() << " vertices into " << dir
      << " (" << std::fixed << std::setprecision(1) << sw.Seconds() << " s)\n";
  return 0;
}

int RunFit(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  Args args(argv, {"mesh", "camera", "lights", "out", "json", "method", "cycles", "encoding", "loss", "loss-scale"},
            {"incremental", "skip-bad-photos", "no-shadows"});
  FitterOptions options;
  options.fit.method = ParseMethod(args.Get("method", "robust"));
  options.fit.max_cycles = args.GetInt("cycles", options.fit.max_cycles);
  options.fit.loss = ParseLoss(args.Get("loss", "cauchy"));
  options.fit.loss_scale = args.GetDouble("loss-scale", options.fit.loss_scale);
  options.sampler.cast_shadows = !args.Has("no-shadows");
  PhotoOptions photo_options;
  photo_options.encoding = ParseEncoding(args.Get("encoding", "auto"));
  Stopwatch sw;
  const FitRun run = FitFromFiles(args.Get("mesh"), args.Get("camera"), args.Get("lights"), options, photo_options,
                                  args.Has("incremental"), args.Has("skip-bad-photos"), err);
  const std::string out_path = args.Get("out");
  WriteModelPly(out_path, run.mesh, run.model);
  if (args.Has("json")) proto::WriteJsonFile(args.Get("json"), proto::ModelToJson(run.model));
  out << "fitted " << run.mesh.NumVertices() << " vertices from " << run.photos << " photos"
      << (run.skipped ? " (" + std::to_string(run.skipped) + " skipped)" : std::string()) << " in " << std::fixed
      << std::setprecision(2) << sw.Seconds() << " s -> " << out_path << "\n";
  PrintCoverage(run.model, out);
  return 0;
}

int RunRelight(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  Args args(argv, {"fit", "camera", "light", "out", "intensity"}, {"no-shadows", "linear16"});
  const ModelFile mf = ReadModelPly(args.Get("fit"));
  const Camera camera = proto::ReadCameraFile(args.Get("camera"));
  LightSpec light;
  light.dir_rti = ValidateLightDir(ParseVec3(args.Get("light"), "--light"), "--light");
  light.intensity = args.GetDouble("intensity", 1.0);
  ValidateLightSpec(light, "--light");
  std::vector<PhongParams> params;
  for (const auto& m : mf.model) params.push_back(m.params);
  Mesh mesh = mf.mesh;
  MeshReport report;
  CleanMesh(&mesh, &report);
  RenderOptions ro;
  ro.cast_shadows = !args.Has("no-shadows");
  const cv::Mat img = RenderPhong(mesh, params, camera, light, ro);
  WriteLinearImage(args.Get("out"), img, !args.Has("linear16"));
  out << "relit " << args.Get("fit") << " under light " << light.dir_rti.transpose() << " -> " << args.Get("out") << "\n";
  return 0;
}

int RunCompare(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  Args args(argv, {"truth", "fit"}, {});
  const ModelFile truth = ReadModelPly(args.Get("truth"));
  const ModelFile fit = ReadModelPly(args.Get("fit"));
  out << FormatCompareTable(CompareModels(truth.model, fit.model));
  return 0;
}

int RunDemo(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  Args args(argv, {"out"}, {});
  const std::string dir = args.Get("out", (fs::temp_directory_path() / "glint-demo").string());
  const Scene scene = proto::SceneFromJson(proto::ParseJson(DemoSceneJson(), "demo scene"), "", "demo scene");
  out << "Glint demo: a bumpy sphere with three materials, 32 lights, cast shadows, 1% sensor noise\n";
  Stopwatch sw;
  const SimulatedCapture cap = Simulate(scene, [&](int done, int total) {
    err << "\rrendered " << done << "/" << total << (done == total ? "\n" : "") << std::flush;
  });
  WriteCapture(cap, dir);
  const std::string camera_path = (fs::path(dir) / "camera.json").string();
  proto::WriteCameraFile(camera_path, cap.camera);
  out << "simulated " << cap.photos.size() << " photos into " << dir << " (" << std::fixed << std::setprecision(1)
      << sw.Seconds() << " s)\n";
  for (FitMethod method : {FitMethod::kRobust, FitMethod::kSeed}) {
    FitterOptions options;
    options.fit.method = method;
    Stopwatch fsw;
    const FitRun run = FitFromFiles((fs::path(dir) / "mesh.ply").string(), camera_path,
                                    (fs::path(dir) / "lights.lp").string(), options, PhotoOptions{}, false, false, err);
    const char* name = method == FitMethod::kRobust ? "robust" : "seed";
    const std::string fit_path = (fs::path(dir) / (std::string("fit_") + name + ".ply")).string();
    WriteModelPly(fit_path, run.mesh, run.model);
    const ModelFile truth = ReadModelPly((fs::path(dir) / "truth.ply").string());
    out << "\n--method " << name << " (" << std::setprecision(2) << fsw.Seconds() << " s): glint compare --truth "
        << (fs::path(dir) / "truth.ply").string() << " --fit " << fit_path << "\n";
    PrintCoverage(run.model, out);
    out << FormatCompareTable(CompareModels(truth.model, run.model));
  }
  return 0;
}

}  // namespace glint::cli
