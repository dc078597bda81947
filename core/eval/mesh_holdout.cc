#include "core/eval/mesh_holdout.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "core/fit/simd_fitter.h"
#include "core/rti/holdout.h"
#include "core/util/color.h"
#include "core/util/error.h"

namespace glint {

void MeshHoldoutOptions::Check() const {
  GLINT_CHECK_INPUT(holdout >= -1, "--holdout must be a photo index or all (got " << holdout << ")");
  GLINT_CHECK_INPUT(stride >= 1, "--stride must be >= 1 (got " << stride << ")");
  GLINT_CHECK_INPUT(!models.empty(), "--models: no model given");
  for (std::size_t i = 0; i < models.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      GLINT_CHECK_INPUT(models[i] != models[j], "--models: " << ReflectanceModelName(models[i]) << " given twice");
  for (std::size_t i = 0; i < curve.size(); ++i) {
    GLINT_CHECK_INPUT(curve[i] >= 1, "--curve: photo counts must be >= 1 (got " << curve[i] << ")");
    GLINT_CHECK_INPUT(i == 0 || curve[i] > curve[i - 1], "--curve: photo counts must be ascending (got "
                                                              << curve[i - 1] << " then " << curve[i] << ")");
  }
  GLINT_CHECK_INPUT(backend == Backend::kCpu || backend == Backend::kCpuSimd,
                    "evaluate --mesh: the backend must be cpu or cpu-simd");
  fitter.Check();
}

MeshHoldoutSplit SplitHoldout(const MeshHoldoutOptions& options, int num_photos) {
  options.Check();
  GLINT_CHECK_INPUT(num_photos > 0, "evaluate --mesh: the capture has no photo");
  MeshHoldoutSplit split;
  if (options.holdout >= 0) {
    GLINT_CHECK_INPUT(options.holdout < num_photos, "--holdout " << options.holdout << " is not a photo index (0.."
                                                                 << num_photos - 1 << ")");
    split.held_out = {options.holdout};
  } else {
    split.held_out = HoldoutPhotos(num_photos, options.stride);
  }
  std::vector<uint8_t> held(num_photos, 0);
  for (int k : split.held_out) held[k] = 1;
  for (int k = 0; k < num_photos; ++k)
    if (!held[k]) split.training.push_back(k);
  GLINT_CHECK_INPUT(!split.training.empty(), "evaluate --mesh: holding out " << split.held_out.size() << " of "
                                                 << num_photos << " photos leaves no photo to fit"
                                                 << (options.holdout < 0 ? " (use --stride 2 or more)" : ""));
  for (int n : options.curve)
    GLINT_CHECK_INPUT(n <= static_cast<int>(split.training.size()),
                      "--curve " << n << ": only " << split.training.size() << " training photos");
  return split;
}

cv::Mat ScoredPixels(const GBuffer& gbuffer, const Photo& photo, const std::string& what) {
  GLINT_CHECK_INPUT(photo.width() == gbuffer.width && photo.height() == gbuffer.height,
                    what << ": the photo is " << photo.width() << " x " << photo.height() << " but the camera is "
                         << gbuffer.width << " x " << gbuffer.height);
  cv::Mat mask = cv::Mat::zeros(gbuffer.height, gbuffer.width, CV_8U);
  for (int y = 0; y < gbuffer.height; ++y) {
    const uint8_t* bad = photo.unusable.ptr<uint8_t>(y);
    const auto* rgb = photo.rgb.ptr<cv::Vec3f>(y);
    uint8_t* m = mask.ptr<uint8_t>(y);
    for (int x = 0; x < gbuffer.width; ++x) {
      if (!gbuffer.Covered(x, y) || bad[x]) continue;
      // (LoadPhoto flags non-finite pixels; a photo built in memory may not.)
      if (!std::isfinite(rgb[x][0]) || !std::isfinite(rgb[x][1]) || !std::isfinite(rgb[x][2])) continue;
      m[x] = 255;
    }
  }
  return mask;
}

RelightScore ScoreRelighting(const Mesh& mesh, const Camera& camera, const std::vector<PhongParams>& params,
                             const LightSpec& light, const Photo& photo, const cv::Mat& mask,
                             const RenderOptions& render) {
  const cv::Mat predicted = RenderPhong(mesh, params, camera, light, render);
  double sse_linear = 0, sse_srgb = 0;
  long long n = 0;
  for (int y = 0; y < predicted.rows; ++y) {
    const auto* p = predicted.ptr<cv::Vec3f>(y);
    const auto* m = photo.rgb.ptr<cv::Vec3f>(y);
    const uint8_t* scored = mask.ptr<uint8_t>(y);
    for (int x = 0; x < predicted.cols; ++x) {
      if (!scored[x]) continue;
      ++n;
      for (int c = 0; c < 3; ++c) {
        const double pred = std::isfinite(p[x][c]) ? p[x][c] : 0.0;
        const double real = m[x][c];
        sse_linear += (pred - real) * (pred - real);
        const double d = LinearToSrgb(pred) - LinearToSrgb(real);  // both clamped to [0, 1]
        sse_srgb += d * d;
      }
    }
  }
  RelightScore s;
  if (n == 0) {
    s.rmse_linear = s.psnr_linear = s.rmse_srgb = s.psnr_srgb = std::numeric_limits<double>::quiet_NaN();
    return s;
  }
  auto psnr = [](double rmse) { return rmse > 0 ? 20 * std::log10(1.0 / rmse) : INFINITY; };
  s.rmse_linear = std::sqrt(sse_linear / (3.0 * n));
  s.rmse_srgb = std::sqrt(sse_srgb / (3.0 * n));
  s.psnr_linear = psnr(s.rmse_linear);
  s.psnr_srgb = psnr(s.rmse_srgb);
  return s;
}

namespace {

bool Wants(const std::vector<ReflectanceModel>& models, ReflectanceModel m) {
  return std::find(models.begin(), models.end(), m) != models.end();
}

// One fit on the first `n` training samples: every requested model's parameters. A
// single Fitter gives both models (the shared one is fitted over the per-vertex fit,
// which PerVertexModel() keeps).
struct FitResult {
  std::vector<std::vector<PhongParams>> params;  // [model][vertex]
  std::vector<int> albedo_determined;            // [model], visible vertices
  int photos = 0;
};

FitResult FitFirst(const Mesh& mesh, const Camera& camera, const std::vector<PhotoSamples>& samples, int n,
                   const MeshHoldoutOptions& options, const VertexGeometry& geom) {
  FitterOptions fo = options.fitter;
  fo.model = Wants(options.models, ReflectanceModel::kShared) ? ReflectanceModel::kShared
                                                              : ReflectanceModel::kPerVertex;
  std::unique_ptr<FitBackend> backend;
  if (options.backend == Backend::kCpuSimd) backend = CreateCpuSimdBackend();
  Fitter fitter(mesh, camera, fo);
  if (backend) fitter.SetBackend(backend.get());
  for (int i = 0; i < n; ++i) fitter.AddSamples(samples[i]);
  fitter.FitAll();
  FitResult r;
  r.photos = fitter.NumPhotos();
  for (ReflectanceModel m : options.models) {
    const std::vector<VertexModel>& model =
        m == ReflectanceModel::kShared ? fitter.Model() : fitter.PerVertexModel();
    if (static_cast<int>(model.size()) != mesh.NumVertices())
      throw std::logic_error(std::string("evaluate --mesh: the ") + ReflectanceModelName(m) + " model has " +
                             std::to_string(model.size()) + " vertices, the mesh " +
                             std::to_string(mesh.NumVertices()));
    std::vector<PhongParams> params(model.size());
    int determined = 0;
    for (std::size_t v = 0; v < model.size(); ++v) {
      params[v] = model[v].params;
      determined += geom.visible[v] && (model[v].determined & kAlbedoDetermined);
    }
    r.params.push_back(std::move(params));
    r.albedo_determined.push_back(determined);
  }
  return r;
}

void AddTo(RelightScore* sum, const RelightScore& s) {
  sum->rmse_linear += s.rmse_linear;
  sum->psnr_linear += s.psnr_linear;
  sum->rmse_srgb += s.rmse_srgb;
  sum->psnr_srgb += s.psnr_srgb;
}

RelightScore Divided(RelightScore s, int n) {
  const double d = n > 0 ? n : std::numeric_limits<double>::quiet_NaN();
  s.rmse_linear /= d;
  s.psnr_linear /= d;
  s.rmse_srgb /= d;
  s.psnr_srgb /= d;
  return s;
}

}  // namespace

MeshHoldoutResult EvaluateMeshHoldout(const Mesh& mesh, const Camera& camera, const std::vector<LightSpec>& lights,
                                      const std::function<Photo(int k)>& load_photo,
                                      const MeshHoldoutOptions& options, const MeshHoldoutProgress& progress) {
  MeshHoldoutResult result;
  result.split = SplitHoldout(options, static_cast<int>(lights.size()));
  result.models = options.models;
  const std::vector<int>& training = result.split.training;
  const std::vector<int>& held_out = result.split.held_out;
  auto report = [&](const std::string& stage, int done, int total) {
    if (progress) progress(stage, done, total);
  };

  // Sample every training photo once; each fit takes copies of the first n.
  FitterOptions sampler_options = options.fitter;
  sampler_options.model = ReflectanceModel::kPerVertex;
  const Fitter sampler(mesh, camera, sampler_options);
  const VertexGeometry& geom = sampler.Geometry();
  result.visible_vertices = static_cast<int>(std::count(geom.visible.begin(), geom.visible.end(), 1));
  std::vector<PhotoSamples> samples;
  samples.reserve(training.size());
  for (std::size_t i = 0; i < training.size(); ++i) {
    const Photo photo = load_photo(training[i]);
    samples.push_back(sampler.SamplePhotoOnly(photo, lights[training[i]]));
    report("sampled training photo", static_cast<int>(i) + 1, static_cast<int>(training.size()));
  }

  // The fits: all training photos first, then the curve's subsets (the full size reused).
  std::vector<int> sizes = {static_cast<int>(training.size())};
  for (int n : options.curve)
    if (n != sizes[0]) sizes.push_back(n);
  std::vector<FitResult> fits;
  for (std::size_t i = 0; i < sizes.size(); ++i) {
    report("fitted", static_cast<int>(i), static_cast<int>(sizes.size()));
    fits.push_back(FitFirst(mesh, camera, samples, sizes[i], options, geom));
  }
  report("fitted", static_cast<int>(sizes.size()), static_cast<int>(sizes.size()));
  samples.clear();
  samples.shrink_to_fit();
  result.fitted_photos = fits[0].photos;
  result.albedo_determined = fits[0].albedo_determined;

  // Score: one held-out photo at a time against every fit.
  RenderOptions render;
  render.cast_shadows = options.fitter.sampler.cast_shadows;
  render.shadow = options.fitter.sampler.shadow;
  const GBuffer gbuffer = RenderCameraGBuffer(mesh, camera);
  long long covered = 0;
  for (int f : gbuffer.face) covered += f >= 0;
  const std::size_t num_models = options.models.size();
  std::vector<std::vector<RelightScore>> fit_sums(fits.size(), std::vector<RelightScore>(num_models));
  std::vector<std::vector<int>> fit_counts(fits.size(), std::vector<int>(num_models, 0));
  for (std::size_t i = 0; i < held_out.size(); ++i) {
    const int k = held_out[i];
    const Photo photo = load_photo(k);
    const cv::Mat mask = ScoredPixels(gbuffer, photo, lights[k].photo_path);
    MeshHoldoutRow row;
    row.photo = k;
    row.name = lights[k].photo_path;
    row.light_dir_rti = lights[k].dir_rti;
    row.covered = covered;
    row.pixels = cv::countNonZero(mask);
    for (std::size_t f = 0; f < fits.size(); ++f)
      for (std::size_t m = 0; m < num_models; ++m) {
        const RelightScore s = ScoreRelighting(mesh, camera, fits[f].params[m], lights[k], photo, mask, render);
        if (f == 0) row.score.push_back(s);
        if (row.pixels > 0) {
          AddTo(&fit_sums[f][m], s);
          ++fit_counts[f][m];
        }
      }
    result.rows.push_back(std::move(row));
    report("scored held-out photo", static_cast<int>(i) + 1, static_cast<int>(held_out.size()));
  }
  for (std::size_t m = 0; m < num_models; ++m) result.mean.push_back(Divided(fit_sums[0][m], fit_counts[0][m]));
  for (int n : options.curve) {
    const std::size_t f = std::find(sizes.begin(), sizes.end(), n) - sizes.begin();
    MeshCurvePoint point;
    point.photos = n;
    for (std::size_t m = 0; m < num_models; ++m) point.mean.push_back(Divided(fit_sums[f][m], fit_counts[f][m]));
    result.curve.push_back(std::move(point));
  }
  return result;
}

namespace {

std::string Num(double v, int precision) {
  if (std::isnan(v)) return "n/a";
  std::ostringstream o;
  o << std::fixed << std::setprecision(precision) << v;
  return o.str();
}

}  // namespace

std::string FormatMeshHoldoutTable(const MeshHoldoutResult& r) {
  std::ostringstream o;
  o << "| held out | light (x, y, z) | pixels |";
  std::string rule = "|---|---|---|";
  for (ReflectanceModel m : r.models) {
    const std::string name = ReflectanceModelName(m);
    o << " " << name << " RMSE lin | " << name << " PSNR lin dB | " << name << " RMSE sRGB | " << name
      << " PSNR sRGB dB |";
    rule += "---|---|---|---|";
  }
  o << "\n" << rule << "\n";
  long long pixels = 0;
  for (const MeshHoldoutRow& row : r.rows) {
    o << "| " << row.photo << " | " << Num(row.light_dir_rti.x(), 3) << ", " << Num(row.light_dir_rti.y(), 3) << ", "
      << Num(row.light_dir_rti.z(), 3) << " | " << row.pixels << " |";
    for (const RelightScore& s : row.score)
      o << " " << Num(s.rmse_linear, 4) << " | " << Num(s.psnr_linear, 2) << " | " << Num(s.rmse_srgb, 4) << " | "
        << Num(s.psnr_srgb, 2) << " |";
    o << "\n";
    pixels += row.pixels;
  }
  if (!r.rows.empty()) {
    o << "| mean of " << r.rows.size() << " |  | " << pixels / static_cast<long long>(r.rows.size()) << " |";
    for (const RelightScore& s : r.mean)
      o << " " << Num(s.rmse_linear, 4) << " | " << Num(s.psnr_linear, 2) << " | " << Num(s.rmse_srgb, 4) << " | "
        << Num(s.psnr_srgb, 2) << " |";
    o << "\n";
  }
  return o.str();
}

std::string FormatMeshHoldoutCurve(const MeshHoldoutResult& r) {
  std::ostringstream o;
  o << "| training photos |";
  std::string rule = "|---|";
  for (ReflectanceModel m : r.models) {
    o << " " << ReflectanceModelName(m) << " mean PSNR sRGB dB |";
    rule += "---|";
  }
  o << "\n" << rule << "\n";
  for (const MeshCurvePoint& p : r.curve) {
    o << "| " << p.photos << " |";
    for (const RelightScore& s : p.mean) o << " " << Num(s.psnr_srgb, 2) << " |";
    o << "\n";
  }
  return o.str();
}

}  // namespace glint
