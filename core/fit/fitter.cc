#include "core/fit/fitter.h"

#include <algorithm>
#include <atomic>
#include <chrono>

#include "core/fit/robust_fit.h"
#include "core/fit/seed_fit.h"
#include "core/util/error.h"
#include "core/util/parallel.h"

namespace glint {

void FitterOptions::Check() const {
  sampler.Check();
  shared.Check();
  GLINT_CHECK_INPUT(model == ReflectanceModel::kPerVertex || model == ReflectanceModel::kShared,
                    "fitter: model is not a ReflectanceModel");
  fit.Check();
  store.Check();
  linearised.Check();
  GLINT_CHECK_INPUT(incremental_steps >= 0 && incremental_steps <= 1000, "fitter: incremental_steps must be in 0..1000");
  GLINT_CHECK_INPUT(interruptible_slice_vertices >= 64 && interruptible_slice_vertices <= (1 << 30),
                    "fitter: interruptible_slice_vertices must be in 64..2^30");
}

namespace {

// backend->FitSubset of the vertices of *refine in slices of about `slice` of them, on
// vertex ranges that start at multiples of 64 (no kernel batch, 8 or 16 lanes, is cut),
// `interrupt` asked before each. A stop throws Interrupted once *refine's entries of the
// slices not fitted are 0; the slices fitted keep their models (every other vertex stays
// bit for bit: FitBackend::FitsSubsets).
void FitSubsetInSlices(FitBackend* backend, const VertexGeometry& geom, const SampleStore& store,
                       const FitOptions& options, bool warm, int max_steps, int slice, const InterruptCheck& interrupt,
                       std::vector<uint8_t>* refine, std::vector<VertexModel>* model) {
  const std::size_t n = refine->size();
  std::vector<uint8_t> part(n, 0);
  std::size_t begin = 0;
  while (begin < n) {
    std::size_t end = begin;
    int count = 0;
    while (end < n && (count < slice || end % 64 != 0)) count += (*refine)[end++] != 0;
    if (count == 0) return;  // nothing left to refit
    if (interrupt && interrupt()) {
      std::fill(refine->begin() + static_cast<std::ptrdiff_t>(begin), refine->end(), 0);
      throw Interrupted();
    }
    std::copy(refine->begin() + static_cast<std::ptrdiff_t>(begin), refine->begin() + static_cast<std::ptrdiff_t>(end),
              part.begin() + static_cast<std::ptrdiff_t>(begin));
    backend->FitSubset(geom, store, options, warm, max_steps, part, model);
    std::fill(part.begin() + static_cast<std::ptrdiff_t>(begin), part.begin() + static_cast<std::ptrdiff_t>(end), 0);
    begin = end;
  }
}

}  // namespace

void LinearisedUpdateOptions::Check() const {
  GLINT_CHECK_INPUT(max_photos >= 1 && max_photos <= 255, "fitter: linearised.max_photos must be in 1..255");
  GLINT_CHECK_INPUT(max_step > 0 && max_step <= 1, "fitter: linearised.max_step must be in (0, 1]");
  GLINT_CHECK_INPUT(max_log_shininess_step > 0 && max_log_shininess_step <= 5,
                    "fitter: linearised.max_log_shininess_step must be in (0, 5]");
  GLINT_CHECK_INPUT(past_bounds == PastBoundsStep::kVerify || past_bounds == PastBoundsStep::kProvisional,
                    "fitter: linearised.past_bounds is not a PastBoundsStep");
}

Fitter::Fitter(Mesh mesh, Camera camera, FitterOptions options)
    : mesh_(std::move(mesh)), camera_(std::move(camera)), options_(std::move(options)) {
  Init(std::nullopt);
}

Fitter::Fitter(Mesh mesh, Camera camera, VertexGeometry geometry, FitterOptions options)
    : mesh_(std::move(mesh)), camera_(std::move(camera)), options_(std::move(options)) {
  Init(std::move(geometry));
}

void Fitter::Init(std::optional<VertexGeometry> geometry) {
  options_.Check();
  camera_.Check();
  GLINT_CHECK_INPUT(mesh_.NumVertices() > 0, "fitter: the mesh has no vertices");
  if (mesh_.valid.size() != mesh_.positions.size()) mesh_.valid.assign(mesh_.positions.size(), 1);
  GLINT_CHECK_INPUT(mesh_.normals.size() == mesh_.positions.size(), "fitter: the mesh has no normals");
  const bool given = geometry.has_value();
  if (given) {
    GLINT_CHECK_INPUT(geometry->NumVertices() == mesh_.NumVertices() &&
                          geometry->visible.size() == mesh_.positions.size() &&
                          geometry->pixel.size() == mesh_.positions.size() &&
                          geometry->view_dir_world.size() == mesh_.positions.size(),
                      "fitter: the vertex geometry does not match the mesh");
    geometry_ = std::move(*geometry);
  } else {
    geometry_ = ComputeVertexGeometry(mesh_, camera_, options_.sampler);
  }
  // Where near lamps are evaluated (a given geometry may come without the positions).
  if (geometry_.position_world.size() != mesh_.positions.size()) {
    geometry_.position_world.resize(mesh_.positions.size());
    for (std::size_t v = 0; v < mesh_.positions.size(); ++v)
      geometry_.position_world[v] = mesh_.positions[v].cast<double>();
  }
  // Pixel footprints only for a geometry computed here: a given one (core/rti's image grid) has none.
  if (!given && options_.model == ReflectanceModel::kShared)
    footprint_ = ComputePixelFootprints(mesh_, camera_, geometry_);
  model_.assign(mesh_.NumVertices(), UndeterminedVertex());
  shared_model_ = model_;
  touched_.assign(mesh_.NumVertices(), 0);
}

PhotoSamples Fitter::SamplePhotoOnly(const Photo& photo, const LightSpec& light) const {
  if (backend_) {  // the backend's own sampler where it has one (GL: rasterised shadow map)
    std::optional<PhotoSamples> s = backend_->SamplePhoto(mesh_, camera_, geometry_, photo, light, options_.sampler);
    if (s) return std::move(*s);
  }
  return SamplePhoto(mesh_, camera_, geometry_, photo, light, options_.sampler);
}

void Fitter::SetBackend(FitBackend* backend) {
  if (!backend) {
    if (store_) {
      std::vector<PhotoSamples> photos;
      for (int p = 0; p < store_->NumPhotos(); ++p) photos.push_back(store_->Decode(p));
      photos_ = std::move(photos);
      store_.reset();
    }
  } else if (!store_) {
    // Built aside, so a failed spill leaves the Fitter as it was.
    auto store = std::make_unique<SampleStore>(options_.store);
    store->Reset(mesh_.NumVertices());
    store->SetVertexPositions(geometry_.position_world);
    for (const auto& p : photos_) store->Append(p);
    store_ = std::move(store);
    photos_ = {};
  }
  backend_ = backend;
  backend_photos_ = 0;
  all_stale_ = true;  // the backend's state starts empty
  keeps_linearisations_ = false;
  if (backend_) backend_->SetGeometry(geometry_);
}

int Fitter::AddSamples(PhotoSamples samples) {
  GLINT_CHECK_INPUT(static_cast<int>(samples.rgb.size()) == mesh_.NumVertices() &&
                        samples.flags.size() == samples.rgb.size(),
                    "fitter: photo '" << samples.name << "' has " << samples.rgb.size() << " samples for "
                                      << mesh_.NumVertices() << " vertices");
  auto mark_touched = [&] {
    for (std::size_t v = 0; v < samples.flags.size(); ++v)
      touched_[v] |= (samples.flags[v] & kSampleUnusable) == 0 ? 1 : 0;
  };
  if (store_) {
    const int index = store_->Append(samples);  // throws with nothing added
    mark_touched();
    return index;
  }
  mark_touched();
  photos_.push_back(std::move(samples));
  return static_cast<int>(photos_.size()) - 1;
}

void Fitter::RemovePhoto(int index) {
  GLINT_CHECK_INPUT(index >= 0 && index < NumPhotos(),
                    "fitter: no photo " << index << " (the fit has " << NumPhotos() << ")");
  if (store_) {
    store_->Remove(index);
    backend_->SetGeometry(geometry_);  // its state and photo table start again
    backend_photos_ = 0;
  } else {
    photos_.erase(photos_.begin() + index);
  }
  // The removed photo must not linger in a warm start: the model starts again.
  model_.assign(mesh_.NumVertices(), UndeterminedVertex());
  shared_model_ = model_;
  shared_fit_ = SharedLobeFit{};
  all_stale_ = true;
  ++version_;
}

int Fitter::AddPhoto(const Photo& photo, const LightSpec& light) {
  const int index = AddSamples(SamplePhotoOnly(photo, light));
  Refine(options_.incremental_steps, RefineScope::kTouched);
  return index;
}

void Fitter::Refine(int max_steps, RefineScope scope) { Update(true, max_steps, "refine", scope); }
bool Fitter::Refine(int max_steps, RefineScope scope, const InterruptCheck& interrupt) {
  return Update(true, max_steps, "refine", scope, interrupt);
}
void Fitter::Converge() { Update(true, options_.fit.max_cycles, "converge"); }
void Fitter::FitAll() { Update(false, options_.fit.max_cycles, "fit"); }

bool Fitter::Update(bool warm, int max_steps, const char* stage, RefineScope scope, const InterruptCheck& interrupt) {
  const int n = mesh_.NumVertices();
  if (interrupt && interrupt()) return false;  // nothing started
  last_linearised_ = 0;
  // Which vertices to refit. Invalid or unseen vertices are never touched (no usable
  // sample): they keep the undetermined model the first update gave them.
  // Incremental use (AddPhoto's refinement): from now on the backend's fits keep what
  // the linearised update starts from (not for batch fits: it costs memory per vertex).
  if (backend_ && scope == RefineScope::kTouched && options_.incremental == IncrementalUpdate::kLinearised &&
      !keeps_linearisations_) {
    backend_->KeepLinearisations();
    keeps_linearisations_ = true;
  }
  const bool after_photo = scope == RefineScope::kTouched;  // AddPhoto's refinement, whatever it widens to
  if (all_stale_ || options_.fit.method == FitMethod::kSeed) scope = RefineScope::kAll;
  // The shared model's live update reads only the new photos' samples and the shared
  // model itself: the per-vertex refit of the vertices they touch waits for the next
  // round (touched_ keeps them), off the photo-to-suggestion path.
  if (scope == RefineScope::kTouched && SharedLiveUpdate()) {
    last_refined_ = touched_;
    UpdateShared(scope);
    ++version_;
    return true;
  }
  last_refined_.assign(n, 1);
  if (scope != RefineScope::kAll) {
    for (int v = 0; v < n; ++v)
      last_refined_[v] = touched_[v] || (scope == RefineScope::kUnconverged && !model_[v].converged &&
                                         mesh_.valid[v] && geometry_.visible[v]);
  }
  const bool was_stale = all_stale_;
  // What an interrupted CPU refit puts back for the vertices it did not reach.
  std::vector<uint8_t> touched_before;
  if (interrupt) touched_before = touched_;
  all_stale_ = false;
  std::fill(touched_.begin(), touched_.end(), 0);
  if (backend_ && options_.fit.method == FitMethod::kRobust) {
    const std::size_t np = static_cast<std::size_t>(store_->NumPhotos());
    try {
      if (backend_photos_ < np) backend_->AddPhotos(*store_, backend_photos_);
      backend_photos_ = np;
      if (scope == RefineScope::kAll) {
        model_ = backend_->Fit(geometry_, *store_, options_.fit, warm, max_steps);
      } else {
        // A spilled photo may fail to read back: into a copy, so the model stays as it was.
        std::vector<VertexModel> copy;
        if (store_->NumSpilled() > 0) copy = model_;
        std::vector<VertexModel>& model = store_->NumSpilled() > 0 ? copy : model_;
        std::vector<uint8_t> verify;
        const bool linearised = scope == RefineScope::kTouched && warm &&
                                options_.incremental == IncrementalUpdate::kLinearised &&
                                backend_->UpdateLinearised(geometry_, *store_, options_.fit, options_.linearised,
                                                           last_refined_, &verify, &model);
        if (linearised) {
          const int rest = static_cast<int>(std::count(verify.begin(), verify.end(), 1));
          last_linearised_ = static_cast<int>(std::count(last_refined_.begin(), last_refined_.end(), 1)) - rest;
          if (rest > 0) backend_->FitSubset(geometry_, *store_, options_.fit, warm, max_steps, verify, &model);
        } else if (interrupt && backend_->FitsSubsets() && store_->NumSpilled() == 0) {
          FitSubsetInSlices(backend_, geometry_, *store_, options_.fit, warm, max_steps,
                            options_.interruptible_slice_vertices, interrupt, &last_refined_, &model);
        } else {
          backend_->FitSubset(geometry_, *store_, options_.fit, warm, max_steps, last_refined_, &model);
        }
        if (store_->NumSpilled() > 0) model_ = std::move(copy);
      }
    } catch (const Interrupted&) {
      // Between two slices (nothing spilled: model_ itself was written): the slices
      // fitted keep their models and stay marked in last_refined_; the others are due
      // again as they were, and the shared model waits for a round that finishes.
      for (int v = 0; v < n; ++v)
        if (!last_refined_[v]) touched_[v] = touched_before[v];
      all_stale_ = was_stale;
      ++version_;
      return false;
    } catch (...) {
      all_stale_ = true;  // the touched vertices are forgotten: the next update refits every vertex
      throw;
    }
    for (int v = 0; v < n; ++v) {
      if (last_refined_[v] && (!mesh_.valid[v] || !geometry_.visible[v])) {
        model_[v] = UndeterminedVertex();
        model_[v].fitted = true;
      }
    }
    const bool shared_done = UpdateShared(scope, interrupt, after_photo);
    if (progress_) progress_(stage, n, n);
    ++version_;
    return shared_done;
  }
  std::atomic<int> done{0};
  FitOptions seed_options = options_.fit;
  seed_options.max_cycles = max_steps;
  // Float samples in RAM (the reference), or the store (the seed method with a backend).
  // With a store (which may fail to read back a spilled photo) into a copy, so the
  // model stays as it was then.
  std::vector<VertexModel> copy;
  if (store_) copy = model_;
  std::vector<VertexModel>& model = store_ ? copy : model_;
  std::vector<int> refit;
  for (int v = 0; v < n; ++v)
    if (last_refined_[v]) refit.push_back(v);
  std::vector<uint8_t> finished(interrupt ? refit.size() : 0, 0);  // [i]: refit[i]'s model written
  try {
    Photos().ForEachVertex(geometry_, &refit, [&](std::size_t i, const std::vector<VertexSample>& samples) {
      ThrowIfInterrupted(interrupt);
      const int v = refit[i];
      struct Finish {  // marks the vertex refitted however its fit ends below
        uint8_t* flag;
        ~Finish() {
          if (flag) *flag = 1;
        }
      } finish{interrupt ? &finished[i] : nullptr};
      if (!mesh_.valid[v] || !geometry_.visible[v]) {
        model[v] = UndeterminedVertex();
        model[v].fitted = true;
        return;
      }
      if (options_.fit.method == FitMethod::kSeed) {
        model[v] = FitVertexSeed(samples, seed_options);
      } else {
        const VertexModel prev = model[v];
        model[v] = FitVertexRobust(samples, options_.fit, warm ? &prev : nullptr, max_steps);
      }
      const int d = ++done;
      if (progress_ && (d % 16384 == 0)) progress_(stage, d, n);
    });
  } catch (const Interrupted&) {
    // A safe point: each vertex's model is whole (old or new). Those not reached are
    // due again as they were; the shared model waits for a round that finishes.
    for (std::size_t i = 0; i < refit.size(); ++i) {
      if (finished[i]) continue;
      last_refined_[refit[i]] = 0;
      touched_[refit[i]] = touched_before[refit[i]];
    }
    all_stale_ = was_stale;
    if (store_) model_ = std::move(copy);
    ++version_;
    return false;
  } catch (...) {
    all_stale_ = true;  // the touched vertices are forgotten: the next update refits every vertex
    throw;
  }
  if (store_) model_ = std::move(copy);
  const bool shared_done = UpdateShared(scope, interrupt, after_photo);
  if (progress_) progress_(stage, n, n);
  ++version_;
  return shared_done;
}

bool Fitter::SharedLiveUpdate() const {
  const int np = NumPhotos();
  return options_.model == ReflectanceModel::kShared && shared_fit_.num_photos > 0 && shared_fit_.num_photos < np &&
         (options_.shared.full_fit_in_background ||
          np - shared_fit_.materials_photos <= options_.shared.max_live_photos);
}

bool Fitter::UpdateShared(RefineScope scope, const InterruptCheck& interrupt, bool after_photo) {
  last_shared_s_ = 0;
  if (options_.model != ReflectanceModel::kShared) return true;
  const auto start = std::chrono::steady_clock::now();
  struct Timer {
    std::chrono::steady_clock::time_point start;
    double* out;
    ~Timer() { *out = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); }
  } timer{start, &last_shared_s_};
  // With the full fit left to the background rounds, a photo's refinement does not run
  // it before the first one either (the first photo's would be the costliest on the
  // photo path): until a round's full fit, the shared model is the per-vertex fit.
  if (after_photo && options_.shared.full_fit_in_background && shared_fit_.num_photos == 0) {
    shared_model_ = model_;
    return true;
  }
  const int np = NumPhotos();
  // After a photo: the live update (the materials kept, only the new photos' samples
  // read), until max_live_photos photos have come since the materials were chosen.
  if (scope == RefineScope::kTouched && SharedLiveUpdate()) {
    for (int p = shared_fit_.num_photos; p < np; ++p) {
      if (store_) {
        const PhotoSamples photo = store_->Decode(p);
        UpdateSharedLobes(mesh_, geometry_, photo, options_.fit, options_.shared, &shared_fit_, &shared_model_,
                          footprint_.empty() ? nullptr : &footprint_);
      } else {
        UpdateSharedLobes(mesh_, geometry_, photos_[p], options_.fit, options_.shared, &shared_fit_, &shared_model_,
                          footprint_.empty() ? nullptr : &footprint_);
      }
    }
    return true;
  }
  // A background round after the full fit of these very photos: the shared model reads
  // the samples (the per-vertex models only seed its smoothing weights and label checks),
  // so it stands; only whether each vertex converged follows the per-vertex fit.
  if (scope == RefineScope::kUnconverged && shared_fit_.num_photos == np && shared_fit_.materials_photos == np) {
    for (std::size_t v = 0; v < shared_model_.size(); ++v)
      shared_model_[v].converged = model_[v].converged || model_[v].num_usable == 0;
    return true;
  }
  // A full fit; the materials are chosen again only when photos came since they were.
  const SharedLobeFit* reuse = shared_fit_.materials_photos == np && shared_fit_.num_photos > 0 ? &shared_fit_ : nullptr;
  SharedLobeFit fit;
  std::vector<VertexModel> model;
  try {
    model = FitSharedLobes(mesh_, geometry_, Photos(), model_, options_.fit, options_.shared, &fit, reuse,
                           footprint_.empty() ? nullptr : &footprint_, backend_ ? backend_->SharedSolver() : nullptr,
                           interrupt);
  } catch (const Interrupted&) {
    return false;  // the shared model and its materials stay as they were
  }
  shared_model_ = std::move(model);
  shared_fit_ = std::move(fit);
  return true;
}

}  // namespace glint
