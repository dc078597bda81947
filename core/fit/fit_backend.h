#pragma once
// Where the per-vertex robust fit runs. The CPU reference (core/fit) is always
// built; core/gpu adds a GL backend (its own target) behind this interface, created
// by the caller (the CLI, the daemon's GPU owner thread) and handed to the Fitter.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/fit/sample_store.h"
#include "core/fit/sampler.h"
#include "core/fit/samples.h"
#include "core/fit/vertex_model.h"
#include "core/util/enum_names.h"

namespace glint {

enum class Backend {
  kCpu,      // the double-precision reference
  kGl,       // compute shaders through EGL (error when no context can be made)
  kAuto,     // the fastest available: GL on a hardware GPU, else cpu-simd (saying which and why)
  kCpuSimd,  // the vectorised float CPU path (core/fit/simd_fitter.h), always available
};
inline constexpr EnumName<Backend> kBackendNames[] = {
    {Backend::kCpu, "cpu"}, {Backend::kCpuSimd, "cpu-simd"}, {Backend::kGl, "gl"}, {Backend::kAuto, "auto"}};
inline const char* BackendName(Backend b) { return NameOf(kBackendNames, b); }
inline std::optional<Backend> ParseBackend(std::string_view s) { return ValueOf(kBackendNames, s); }

// What the linearised update does with a full (specular) vertex whose step would move
// it past LinearisedUpdateOptions' bounds.
enum class PastBoundsStep {
  kVerify,      // the verified fit, before the update returns
  kProvisional  // the step scaled back onto the bounds (direction kept) is its model (the albedo
                // re-solved on the linearisation where the lobe is insignificant), not converged;
                // its sums and linearisation take the photo, its state stays for the background
                // refit's warm start
};
inline constexpr EnumName<PastBoundsStep> kPastBoundsStepNames[] = {{PastBoundsStep::kProvisional, "provisional"},
                                                                    {PastBoundsStep::kVerify, "verify"}};

// The linearised update after a photo (FitterOptions::incremental): a vertex whose
// last verified fit left its linearisation takes one damped Gauss-Newton step from it
// with the new photos' normal equations added (only the new photos' samples are read);
// the others, and those the step would move too far (as past_bounds says), get the
// verified fit.
struct LinearisedUpdateOptions {
  int max_photos = 8;                  // photos absorbed per linearisation before a verified refit
  double max_step = 0.02;              // albedo or ks moved further than this from the linearisation: past the bounds
  double max_log_shininess_step = 0.1; // ln shininess moved further than this: past the bounds
  PastBoundsStep past_bounds = PastBoundsStep::kProvisional;
  void Check() const;
};

class SharedLobeSolver;  // core/fit/shared_lobes.h

class FitBackend {
 public:
  virtual ~FitBackend() = default;
  virtual std::string Name() const = 0;
  // Sets the vertex geometry and drops every photo and the state.
  virtual void SetGeometry(const VertexGeometry& geom) = 0;
  // The backends read the Fitter's compact store (core/fit/sample_store.h: 8 bytes
  // per sample, in RAM or spilled to disk); the Fitter keeps no float copy then.
  // The store's photos [first..] are new since the last call.
  virtual void AddPhotos(const SampleStore& store, std::size_t first) = 0;
  // The robust fit of every vertex (warm-started from the backend's own last state
  // when `warm`), at most max_steps LM steps each, finished in double with the
  // samples decoded from `store`.
  virtual std::vector<VertexModel> Fit(const VertexGeometry& geom, const SampleStore& store,
                                       const FitOptions& options, bool warm, int max_steps) = 0;
  // The same for the vertices with refine[v] != 0: their entries of *model are
  // replaced. A backend that refits subsets (cpu-simd) leaves every other vertex's
  // model and state bit for bit; this default refits every vertex (the whole *model
  // is replaced), which keeps the backend's warm state and the model consistent.
  virtual void FitSubset(const VertexGeometry& geom, const SampleStore& store, const FitOptions& options, bool warm,
                         int max_steps, const std::vector<uint8_t>& refine, std::vector<VertexModel>* model) {
    (void)refine;
    *model = Fit(geom, store, options, warm, max_steps);
  }
  // True when FitSubset refits only the vertices asked (its cost follows their number):
  // an interruptible refinement then hands it a long refit in slices and asks its
  // InterruptCheck between them (Fitter::Refine). False: the default FitSubset above.
  virtual bool FitsSubsets() const { return false; }
  // From now on (and after SetGeometry) the backend's finished fits keep what
  // UpdateLinearised starts from (memory: about 100 bytes per vertex).
  virtual void KeepLinearisations() {}
  // The linearised update of the vertices with refine[v] != 0 (LinearisedUpdateOptions):
  // their entries of *model are replaced where (*verify)[v] stays 0; (*verify)[v] = 1
  // marks those that need a verified FitSubset instead (the caller runs it). Models
  // so updated are not converged (a background refit verifies them); every other
  // vertex stays bit for bit. false: not provided (every vertex needs the verified fit).
  virtual bool UpdateLinearised(const VertexGeometry& /*geom*/, const SampleStore& /*store*/,
                                const FitOptions& /*options*/, const LinearisedUpdateOptions& /*lin*/,
                                const std::vector<uint8_t>& /*refine*/, std::vector<uint8_t>* /*verify*/,
                                std::vector<VertexModel>* /*model*/) {
    return false;
  }
  // Where the shared model's per-vertex solves run (core/fit/shared_lobes.h), owned by
  // the backend and used on the thread that calls Fit; nullptr: on the CPU, in double.
  virtual SharedLobeSolver* SharedSolver() { return nullptr; }
  // Samples one photo on the backend as glint::SamplePhoto does (the same InputErrors,
  // equal within tests/core/gpu/gl_sampler_test.cc's tolerance); `geom` is the one
  // last given to SetGeometry. nullopt: not provided, the caller samples on the CPU.
  virtual std::optional<PhotoSamples> SamplePhoto(const Mesh& /*mesh*/, const Camera& /*camera*/,
                                                  const VertexGeometry& /*geom*/, const Photo& /*photo*/,
                                                  const LightSpec& /*light*/, const SamplerOptions& /*options*/) {
    return std::nullopt;
  }
};

}  // namespace glint
