#pragma once
// Where the per-vertex robust fit runs. The CPU reference (core/fit) is always
// built; core/gpu adds a GL backend (its own target) behind this interface, created
// by the caller (the CLI, the daemon's GPU owner thread) and handed to the Fitter.
#include <cstdint>
#include <string>
#include <vector>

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
  // Rounds a photo's samples to what the backend stores (e.g. half floats), so the
  // CPU-side finishing works on exactly the backend's inputs.
  virtual void PrepareSamples(PhotoSamples* samples) const = 0;
  virtual void SetGeometry(const VertexGeometry& geom) = 0;
  // photos[first..] are new since the last call.
  virtual void AddPhotos(const std::vector<PhotoSamples>& photos, std::size_t first) = 0;
  // The robust fit of every vertex (warm-started from the backend's own last state
  // when `warm`), at most max_steps LM steps each.
  virtual std::vector<VertexModel> Fit(const VertexGeometry& geom, const std::vector<PhotoSamples>& photos,
                                       const FitOptions& options, bool warm, int max_steps) = 0;
  // The same for the vertices with refine[v] != 0: their entries of *model are
  // replaced. A backend that refits subsets (cpu-simd) leaves every other vertex's
  // model and state bit for bit; this default refits every vertex (the whole *model
  // is replaced), which keeps the backend's warm state and the model consistent.
  virtual void FitSubset(const VertexGeometry& geom, const std::vector<PhotoSamples>& photos,
                         const FitOptions& options, bool warm, int max_steps, const std::vector<uint8_t>& refine,
                         std::vector<VertexModel>* model) {
    (void)refine;
    *model = Fit(geom, photos, options, warm, max_steps);
  }
};

}  // namespace glint
