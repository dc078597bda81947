#pragma once
// Held-out relighting of mesh fits (a digitisation team's train/test split): fit once
// on the photos not held out, render every held-out photo's light with the fitted model
// from the capture's camera and compare with the real photo.
//
// Scored pixels: every pixel the mesh covers in the camera view (its rasterised
// silhouette), whatever the fit says it determined; a vertex without a model renders
// as whatever the model holds (UndeterminedVertex: black), so unfitted rims count
// against the method. Only pixels saturated or non-finite in the real photo are left
// out. Errors over the three channels, in linear radiance (peak 1, prediction as
// rendered) and in sRGB display values (prediction and photo through the sRGB transfer
// function, clamped to [0, 1]); PSNR = 20 log10(1 / RMSE). Every model is scored on the
// same photos and pixels.
#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

#include "core/camera/camera.h"
#include "core/fit/fit_backend.h"
#include "core/fit/fitter.h"
#include "core/lights/lights.h"
#include "core/mesh/mesh.h"
#include "core/model/phong.h"
#include "core/photo/photo.h"
#include "core/render/renderer.h"

namespace glint {

struct MeshHoldoutOptions {
  // The one photo held out; -1: photos 0, stride, 2 stride, ... (HoldoutPhotos).
  int holdout = -1;
  // With holdout = -1: every stride-th photo is held out (1 would hold out every photo).
  int stride = 4;
  // The models fitted and scored side by side, in this order (no repeats).
  std::vector<ReflectanceModel> models = {ReflectanceModel::kPerVertex, ReflectanceModel::kShared};
  // Also fit on only the first n training photos for each n here (ascending, 1 ..
  // the number of training photos) and score each on the same held-out photos. Empty: none.
  std::vector<int> curve;
  // The fit. Its `model` is set per model; sampler.cast_shadows and sampler.shadow also
  // decide the renders' cast shadows.
  FitterOptions fitter;
  Backend backend = Backend::kCpu;  // kCpu (the double reference) or kCpuSimd
  void Check() const;
};

// Which photos train and which are scored.
struct MeshHoldoutSplit {
  std::vector<int> held_out;  // ascending
  std::vector<int> training;  // every other photo, ascending
};
// InputError when the holdout index is out of range, the held-out set leaves no
// training photo, or a curve size exceeds the training photos.
MeshHoldoutSplit SplitHoldout(const MeshHoldoutOptions& options, int num_photos);

// The errors of one prediction against one photo.
struct RelightScore {
  double rmse_linear = 0, psnr_linear = 0;
  double rmse_srgb = 0, psnr_srgb = 0;
};

// Renders `params` under `light` (RenderPhong with `render`) and scores it against
// `photo` over `mask` (CV_8U at the camera size, nonzero: scored; ScoredPixels). A
// non-finite prediction counts as 0. With no scored pixel every field is NaN.
RelightScore ScoreRelighting(const Mesh& mesh, const Camera& camera, const std::vector<PhongParams>& params,
                             const LightSpec& light, const Photo& photo, const cv::Mat& mask,
                             const RenderOptions& render);
// The scored mask of a photo: pixels the mesh covers (`gbuffer`, the camera's) that are
// usable in the photo. InputError when the photo's size is not the camera's.
cv::Mat ScoredPixels(const GBuffer& gbuffer, const Photo& photo, const std::string& what);

struct MeshHoldoutRow {
  int photo = 0;                    // index in the capture
  std::string name;                 // photo path
  Eigen::Vector3d light_dir_rti = Eigen::Vector3d::UnitZ();
  long long covered = 0;            // pixels the mesh covers
  long long pixels = 0;             // of those, scored (usable in the photo)
  std::vector<RelightScore> score;  // per model (MeshHoldoutResult::models)
};

// The mean over the held-out photos for each model, after fitting on the first
// `photos` training photos.
struct MeshCurvePoint {
  int photos = 0;
  std::vector<RelightScore> mean;  // per model
};

struct MeshHoldoutResult {
  std::vector<ReflectanceModel> models;
  MeshHoldoutSplit split;
  int fitted_photos = 0;              // the full fit's Fitter::NumPhotos() (the training photos)
  int visible_vertices = 0;           // vertices the camera sees (VertexGeometry::visible)
  std::vector<int> albedo_determined; // per model: visible vertices with kAlbedoDetermined
  std::vector<MeshHoldoutRow> rows;   // per held-out photo
  std::vector<RelightScore> mean;     // per model: the mean of the rows' RMSE and PSNR
  std::vector<MeshCurvePoint> curve;  // per options.curve entry
};

using MeshHoldoutProgress = std::function<void(const std::string& stage, int done, int total)>;

// Runs the evaluation. `load_photo(k)` decodes photo k of `lights` (InputError when it
// cannot); each photo is loaded once (training photos sampled and dropped, held-out
// ones scored one at a time against every fit). InputError for bad options (Check,
// SplitHoldout) or a photo of the wrong size.
MeshHoldoutResult EvaluateMeshHoldout(const Mesh& mesh, const Camera& camera, const std::vector<LightSpec>& lights,
                                      const std::function<Photo(int k)>& load_photo,
                                      const MeshHoldoutOptions& options, const MeshHoldoutProgress& progress = {});

// Markdown: one row per held-out photo and a mean row, one column group (linear RMSE,
// linear PSNR, sRGB RMSE, sRGB PSNR) per model.
std::string FormatMeshHoldoutTable(const MeshHoldoutResult& result);
// Markdown: mean held-out sRGB PSNR per model against the training photos fitted.
std::string FormatMeshHoldoutCurve(const MeshHoldoutResult& result);

}  // namespace glint
