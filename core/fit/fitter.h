#pragma once
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/camera/camera.h"
#include "core/fit/fit_backend.h"
#include "core/fit/sample_store.h"
#include "core/fit/sampler.h"
#include "core/fit/shared_lobes.h"
#include "core/fit/vertex_model.h"
#include "core/lights/lights.h"
#include "core/mesh/mesh.h"
#include "core/photo/photo.h"
#include "core/util/interrupt.h"

namespace glint {

// Which vertices a refinement refits. Vertices left out keep their model bit for bit:
// their data did not change (kTouched) or they converged on it (kUnconverged).
enum class RefineScope {
  kAll,          // every vertex
  kTouched,      // those with a usable sample in a photo added since the last update
  kUnconverged,  // those touched, and those whose model has not converged
};
inline constexpr EnumName<RefineScope> kRefineScopeNames[] = {
    {RefineScope::kTouched, "touched"}, {RefineScope::kAll, "all"}, {RefineScope::kUnconverged, "unconverged"}};

// How the refinement after a photo (RefineScope::kTouched) updates the vertices it touches.
enum class IncrementalUpdate {
  kLinearised,  // one damped Gauss-Newton step on the linearisation the last verified fit
                // left, plus the new photo's samples (only those are read; fit_backend.h's
                // LinearisedUpdateOptions): not converged until a background refit
                // verifies it. Backends without it (GL, the CPU reference), vertices with
                // no linearisation and steps past its bounds get kVerified. Default.
  kVerified,    // at most incremental_steps LM steps over all the vertex's samples, each
                // step's cost checked (every sample read)
};
inline constexpr EnumName<IncrementalUpdate> kIncrementalUpdateNames[] = {
    {IncrementalUpdate::kLinearised, "linearised"}, {IncrementalUpdate::kVerified, "verified"}};

// What Fitter::Model() holds.
enum class ReflectanceModel {
  kPerVertex,  // every vertex's own Phong fit (albedo, ks, shininess from its samples alone)
  kShared,     // specular lobes shared across the surface (core/fit/shared_lobes.h), fitted
               // over the per-vertex fit after every update
};
inline constexpr EnumName<ReflectanceModel> kReflectanceModelNames[] = {{ReflectanceModel::kPerVertex, "per-vertex"},
                                                                        {ReflectanceModel::kShared, "shared"}};
inline const char* ReflectanceModelName(ReflectanceModel m) { return NameOf(kReflectanceModelNames, m); }
inline std::optional<ReflectanceModel> ParseReflectanceModel(std::string_view s) {
  return ValueOf(kReflectanceModelNames, s);
}

struct FitterOptions {
  SamplerOptions sampler;
  FitOptions fit;
  int incremental_steps = 4;  // LM steps (seed: cycles) per vertex after each AddPhoto (the verified update)
  IncrementalUpdate incremental = IncrementalUpdate::kLinearised;  // see IncrementalUpdate
  LinearisedUpdateOptions linearised;  // the linearised update's bounds (defaults in fit_backend.h)
  SampleStoreOptions store;   // the float backends' compact store: RAM budget (default a quarter of RAM), spill folder (default the temp folder)
  // The library's default stays the per-vertex fit (what the backends compute); glint and
  // glintd ask for kShared.
  ReflectanceModel model = ReflectanceModel::kPerVertex;
  SharedLobeOptions shared;   // the shared model's options (used with model = kShared)
  // An interruptible refinement (Refine with an InterruptCheck) on a backend that refits
  // subsets (FitBackend::FitsSubsets: cpu-simd) hands it the refit in slices of about
  // this many vertices and asks between them: the longest stretch a waiting photo
  // waits on. 8192: a few ms a slice at 8 photos; the slices cost a pass over the
  // vertex flags each.
  int interruptible_slice_vertices = 8192;
  void Check() const;
};

// Per-vertex fitting over a growing set of photos: the incremental API the daemon
// calls per capture, and the batch fit the CLI runs.
class Fitter {
 public:
  using Progress = std::function<void(const char* stage, int done, int total)>;

  Fitter(Mesh mesh, Camera camera, FitterOptions options);
  // With the vertex geometry given instead of computed by ComputeVertexGeometry
  // (image-space fits, core/rti: every grid vertex is seen by construction).
  Fitter(Mesh mesh, Camera camera, VertexGeometry geometry, FitterOptions options);

  // Samples the photo (InputError when its size or light is wrong: nothing is
  // added then), appends its samples and refines every vertex it touches (a usable
  // sample in it) by at most incremental_steps steps, warm-started from the current
  // model. Returns the photo's index.
  int AddPhoto(const Photo& photo, const LightSpec& light);
  // Appends already-sampled data without refining (batch loading). InputError when
  // the sample count is wrong or the store cannot spill it: nothing is added then.
  int AddSamples(PhotoSamples samples);
  // Drops photo `index` (later photos move down by one) and starts the model again
  // (undetermined until the next refinement). InputError when there is no such photo.
  void RemovePhoto(int index);
  PhotoSamples SamplePhotoOnly(const Photo& photo, const LightSpec& light) const;

  // Warm-started refinement of `scope`, at most max_steps per vertex. The first update
  // after construction or SetBackend refits every vertex whatever the scope.
  void Refine(int max_steps, RefineScope scope = RefineScope::kAll);
  // The same, ended at a safe point once `interrupt` asks (checked before every vertex
  // and between the shared stage's steps): false then. The vertices refitted before the
  // stop keep their new model (LastRefined() marks them); the others keep theirs and
  // stay due for the next update (touched, or unconverged, as before); the shared model
  // and its materials are replaced only by a shared fit that ran to its end. The CPU
  // reference and the shared stage stop between vertices, a backend that refits subsets
  // (cpu-simd) between slices of options.interruptible_slice_vertices (not with photos
  // spilled: the store would be read once a slice); the GL backend's per-vertex fit runs
  // to its end before the shared stage is asked.
  bool Refine(int max_steps, RefineScope scope, const InterruptCheck& interrupt);
  // Vertices refitted by the last update (1) and left as they were (0).
  const std::vector<uint8_t>& LastRefined() const { return last_refined_; }
  // Of those, the vertices the last update moved by the linearised step (the rest got
  // the verified fit).
  int LastLinearised() const { return last_linearised_; }
  // Seconds the last update spent in the shared-lobe stage (0 with the per-vertex model).
  double LastSharedSeconds() const { return last_shared_s_; }
  // Warm-started refinement until every vertex converged (or max_cycles).
  void Converge();
  // A full fit from scratch over every photo.
  void FitAll();

  // The model options.model asks for: the per-vertex fit, or the shared-lobe model
  // fitted over it (every vertex filled, inherited values flagged: kAlbedoInherited,
  // kSpecularInherited).
  const std::vector<VertexModel>& Model() const {
    return options_.model == ReflectanceModel::kShared ? shared_model_ : model_;
  }
  // The per-vertex fit (what Model() is with kPerVertex; the shared model starts from it).
  const std::vector<VertexModel>& PerVertexModel() const { return model_; }
  // The shared model's materials after the last update (empty with kPerVertex).
  const SharedLobeFit& SharedFit() const { return shared_fit_; }
  // The shared model has photos but no full fit yet (with options.shared.full_fit_in_background
  // a photo's update leaves it to the next background refinement).
  bool SharedFitDue() const {
    return options_.model == ReflectanceModel::kShared && NumPhotos() > 0 && shared_fit_.num_photos == 0;
  }
  // Increases on every model update.
  uint64_t Version() const { return version_; }
  const Mesh& GetMesh() const { return mesh_; }
  const Camera& GetCamera() const { return camera_; }
  const VertexGeometry& Geometry() const { return geometry_; }
  // The photos' samples: float in RAM with the CPU reference; with a backend the
  // compact store (half RGB + flags, spilled to disk past the RAM budget).
  SampleSet Photos() const { return store_ ? SampleSet(*store_) : SampleSet(photos_); }
  int NumPhotos() const { return static_cast<int>(Photos().size()); }
  // The backend's store (nullptr with the CPU reference).
  const SampleStore* Store() const { return store_.get(); }
  const FitterOptions& Options() const { return options_; }

  void SetProgress(Progress progress) { progress_ = std::move(progress); }

  // Runs the robust method on `backend` (not owned; it must outlive the Fitter and
  // be used from this thread only). nullptr: the CPU reference. The seed method
  // always runs on the CPU. With a backend the samples move into the compact store
  // (options.store) and the Fitter keeps no float copy; the CPU reference keeps its
  // float samples in RAM (13 bytes per sample: RAM-limited).
  void SetBackend(FitBackend* backend);
  std::string BackendName() const { return backend_ ? backend_->Name() : "cpu"; }

 private:
  // The constructors' checks and set-up; `geometry`: as given, else computed.
  void Init(std::optional<VertexGeometry> geometry);
  // false: stopped by `interrupt` (Refine's overload says what stays).
  bool Update(bool warm, int max_steps, const char* stage, RefineScope scope = RefineScope::kAll,
              const InterruptCheck& interrupt = {});

  Mesh mesh_;
  Camera camera_;
  FitterOptions options_;
  VertexGeometry geometry_;
  std::vector<PhotoSamples> photos_;      // the CPU reference's float samples (empty with a backend)
  std::unique_ptr<SampleStore> store_;    // the backend's compact store (with a backend only)
  std::vector<VertexModel> model_;         // the per-vertex fit
  std::vector<VertexModel> shared_model_;  // with ReflectanceModel::kShared: the shared model
  std::vector<PixelFootprint> footprint_;  // per vertex: the pixels its samples are read from (the shared
                                           // model's lobe; empty with a given geometry)
  SharedLobeFit shared_fit_;               // its materials
  // false: interrupted, nothing changed. `after_photo`: AddPhoto's refinement (RefineScope::kTouched
  // asked, even where the update widened it).
  bool UpdateShared(RefineScope scope, const InterruptCheck& interrupt = {}, bool after_photo = false);
  // True when the shared model can take the photos since its last fit by the live
  // update (UpdateSharedLobes): the shared model, fitted before, at most
  // options.shared.max_live_photos photos since its materials were chosen.
  bool SharedLiveUpdate() const;
  uint64_t version_ = 0;
  Progress progress_;
  FitBackend* backend_ = nullptr;
  std::size_t backend_photos_ = 0;  // photos already handed to the backend
  std::vector<uint8_t> touched_;     // [vertex] a usable sample in a photo since the last update
  bool all_stale_ = true;            // the next update refits every vertex
  std::vector<uint8_t> last_refined_;
  int last_linearised_ = 0;
  double last_shared_s_ = 0;
  bool keeps_linearisations_ = false;  // the backend was asked to keep them (first incremental update)
};

}  // namespace glint
