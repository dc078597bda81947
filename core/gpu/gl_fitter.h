#pragma once
// The GL fit backend: the robust method of core/fit/robust_fit.h in a compute
// shader, one invocation per vertex, over a compact sample store on the GPU (8 bytes
// per vertex-photo sample: RGB as half floats and the flags; the angle terms are
// recomputed from the normal, the light and the view). The covariance, the
// determined bits and the coverage class are then computed on the CPU by the same
// FinishVertexModel as the CPU path.
#include <memory>
#include <string>
#include <vector>

#include "core/fit/samples.h"
#include "core/fit/vertex_model.h"
#include "core/gpu/gl_context.h"

namespace glint::gpu {

// Rounds sample colours to half precision, as the GPU store holds them (so the CPU
// reference can run on identical inputs).
void QuantizeToHalf(PhotoSamples* samples);

// Bytes the GPU store uses per vertex-photo sample.
constexpr int kBytesPerSample = 8;

class GlFitter {
 public:
  // nullptr (and *why) when no GL 4.5 context or the shaders do not compile.
  static std::unique_ptr<GlFitter> Create(std::string* why);
  ~GlFitter();

  const std::string& Description() const { return context_->Description(); }
  // The fitter's context (core/gpu/gl_backend.cc samples photos on it too).
  const GlContext& Context() const { return *context_; }

  // Sets the vertex geometry (and drops every photo).
  void SetGeometry(const VertexGeometry& geom);
  // Appends photos to the GPU store (grown as needed).
  void AddPhotos(const std::vector<PhotoSamples>& photos, std::size_t first);
  int NumPhotos() const { return num_photos_; }

  // Runs at most max_iterations LM steps per vertex (warm-started from the previous
  // GPU state when `warm`), then finishes every vertex on the CPU with `samples`
  // (the same photos, quantised as stored). Returns the models.
  std::vector<VertexModel> Fit(const VertexGeometry& geom, const std::vector<PhotoSamples>& samples,
                               const FitOptions& options, bool warm, int max_iterations);

  // GPU time of the last Fit's compute dispatch, in seconds (GL timer query).
  double LastDispatchSeconds() const { return last_dispatch_s_; }
  // Runs only the dispatch (no CPU finishing) and returns its GPU seconds: benchmarks.
  double DispatchOnly(const FitOptions& options, bool warm, int max_iterations);

  // Benchmarks: sets every vertex's GPU state to `models` (a warm start), then runs
  // exactly `cycles` LM cycles per vertex and returns the wall seconds (glFinish).
  void SetStates(const std::vector<VertexModel>& models);
  double RunFixedCycles(const FitOptions& options, int cycles);

  // Evaluates the GLSL PhongChannel on packed inputs (6 floats per case).
  std::vector<float> EvalPhong(const std::vector<float>& inputs);

 private:
  GlFitter() = default;
  double Dispatch(const FitOptions& options, bool warm, int max_iterations, int fixed_cycles = 0);

  std::unique_ptr<GlContext> context_;
  unsigned fit_program_ = 0, phong_program_ = 0;
  unsigned vertex_buffer_ = 0, photo_buffer_ = 0, sample_buffer_ = 0, state_buffer_ = 0;
  std::size_t sample_capacity_ = 0;  // samples the buffer holds
  int num_vertices_ = 0, num_photos_ = 0;
  double last_dispatch_s_ = 0;
};

}  // namespace glint::gpu
