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

namespace glint {

enum class Backend {
  kCpu,      // the double-precision reference
  kGl,       // compute shaders through EGL (error when no context can be made)
  kAuto,     // the fastest available: GL on a hardware GPU, else cpu-simd (saying which and why)
  kCpuSimd,  // the vectorised float CPU path (core/fit/simd_fitter.h), always available
};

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
