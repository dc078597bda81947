#include "core/fit/fitter.h"

#include <atomic>

#include "core/fit/robust_fit.h"
#include "core/fit/seed_fit.h"
#include "core/util/error.h"
#include "core/util/parallel.h"

namespace glint {

void FitterOptions::Check() const {
  sampler.Check();
  fit.Check();
  GLINT_CHECK_INPUT(incremental_steps >= 0 && incremental_steps <= 1000, "fitter: incremental_steps must be in 0..1000");
}

Fitter::Fitter(Mesh mesh, Camera camera, FitterOptions options)
    : mesh_(std::move(mesh)), camera_(std::move(camera)), options_(std::move(options)) {
  options_.Check();
  camera_.Check();
  GLINT_CHECK_INPUT(mesh_.NumVertices() > 0, "fitter: the mesh has no vertices");
  if (mesh_.valid.size() != mesh_.positions.size()) mesh_.valid.assign(mesh_.positions.size(), 1);
  GLINT_CHECK_INPUT(mesh_.normals.size() == mesh_.positions.size(), "fitter: the mesh has no normals");
  geometry_ = ComputeVertexGeometry(mesh_, camera_, options_.sampler);
  model_.assign(mesh_.NumVertices(), UndeterminedVertex());
  touched_.assign(mesh_.NumVertices(), 0);
}

Fitter::Fitter(Mesh mesh, Camera camera, VertexGeometry geometry, FitterOptions options)
    : mesh_(std::move(mesh)), camera_(std::move(camera)), options_(std::move(options)) {
  options_.Check();
  camera_.Check();
  GLINT_CHECK_INPUT(mesh_.NumVertices() > 0, "fitter: the mesh has no vertices");
  if (mesh_.valid.size() != mesh_.positions.size()) mesh_.valid.assign(mesh_.positions.size(), 1);
  GLINT_CHECK_INPUT(mesh_.normals.size() == mesh_.positions.size(), "fitter: the mesh has no normals");
  GLINT_CHECK_INPUT(geometry.NumVertices() == mesh_.NumVertices() &&
                        geometry.visible.size() == mesh_.positions.size() &&
                        geometry.pixel.size() == mesh_.positions.size() &&
                        geometry.view_dir_world.size() == mesh_.positions.size(),
                    "fitter: the vertex geometry does not match the mesh");
  geometry_ = std::move(geometry);
  model_.assign(mesh_.NumVertices(), UndeterminedVertex());
  touched_.assign(mesh_.NumVertices(), 0);
}

PhotoSamples Fitter::SamplePhotoOnly(const Photo& photo, const LightSpec& light) const {
  return SamplePhoto(mesh_, camera_, geometry_, photo, light, options_.sampler);
}

void Fitter::SetBackend(FitBackend* backend) {
  backend_ = backend;
  backend_photos_ = 0;
  all_stale_ = true;  // the backend's state starts empty
  if (!backend_) return;
  for (auto& p : photos_) backend_->PrepareSamples(&p);
  backend_->SetGeometry(geometry_);
}

int Fitter::AddSamples(PhotoSamples samples) {
  assert(static_cast<int>(samples.rgb.size()) == mesh_.NumVertices());
  if (backend_) backend_->PrepareSamples(&samples);
  for (std::size_t v = 0; v < samples.flags.size(); ++v)
    touched_[v] |= (samples.flags[v] & kSampleUnusable) == 0 ? 1 : 0;
  photos_.push_back(std::move(samples));
  return static_cast<int>(photos_.size()) - 1;
}

int Fitter::AddPhoto(const Photo& photo, const LightSpec& light) {
  const int index = AddSamples(SamplePhotoOnly(photo, light));
  Refine(options_.incremental_steps, RefineScope::kTouched);
  return index;
}

void Fitter::Refine(int max_steps, RefineScope scope) { Update(true, max_steps, "refine", scope); }
void Fitter::Converge() { Update(true, options_.fit.max_cycles, "converge"); }
void Fitter::FitAll() { Update(false, options_.fit.max_cycles, "fit"); }

void Fitter::Update(bool warm, int max_steps, const char* stage, RefineScope scope) {
  const int n = mesh_.NumVertices();
  // Which vertices to refit. Invalid or unseen vertices are never touched (no usable
  // sample): they keep the undetermined model the first update gave them.
  if (all_stale_ || options_.fit.method == FitMethod::kSeed) scope = RefineScope::kAll;
  last_refined_.assign(n, 1);
  if (scope != RefineScope::kAll) {
    for (int v = 0; v < n; ++v)
      last_refined_[v] = touched_[v] || (scope == RefineScope::kUnconverged && !model_[v].converged &&
                                         mesh_.valid[v] && geometry_.visible[v]);
  }
  all_stale_ = false;
  std::fill(touched_.begin(), touched_.end(), 0);
  if (backend_ && options_.fit.method == FitMethod::kRobust) {
    if (backend_photos_ < photos_.size()) backend_->AddPhotos(photos_, backend_photos_);
    backend_photos_ = photos_.size();
    if (scope == RefineScope::kAll) {
      model_ = backend_->Fit(geometry_, photos_, options_.fit, warm, max_steps);
    } else {
      backend_->FitSubset(geometry_, photos_, options_.fit, warm, max_steps, last_refined_, &model_);
    }
    for (int v = 0; v < n; ++v) {
      if (last_refined_[v] && (!mesh_.valid[v] || !geometry_.visible[v])) {
        model_[v] = UndeterminedVertex();
        model_[v].fitted = true;
      }
    }
    if (progress_) progress_(stage, n, n);
    ++version_;
    return;
  }
  std::atomic<int> done{0};
  FitOptions seed_options = options_.fit;
  seed_options.max_cycles = max_steps;
  ParallelFor(n, [&](std::size_t b, std::size_t e) {
    std::vector<VertexSample> samples;
    for (std::size_t v = b; v < e; ++v) {
      if (!last_refined_[v]) continue;
      if (!mesh_.valid[v] || !geometry_.visible[v]) {
        model_[v] = UndeterminedVertex();
        model_[v].fitted = true;
        continue;
      }
      GatherVertexSamples(geometry_, photos_, static_cast<int>(v), &samples);
      if (options_.fit.method == FitMethod::kSeed) {
        model_[v] = FitVertexSeed(samples, seed_options);
      } else {
        const VertexModel prev = model_[v];
        model_[v] = FitVertexRobust(samples, options_.fit, warm ? &prev : nullptr, max_steps);
      }
      const int d = ++done;
      if (progress_ && (d % 16384 == 0)) progress_(stage, d, n);
    }
  }, 64);
  if (progress_) progress_(stage, n, n);
  ++version_;
}

}  // namespace glint
