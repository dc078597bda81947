#pragma once
// The GL fit backend: the robust method of core/fit/robust_fit.h in a compute
// shader, one invocation per vertex, over a compact sample store on the GPU (8 bytes
// per vertex-photo sample: RGB as half floats and the flags; the angle terms are
// recomputed from the normal, the light and the view; a near lamp's direction and
// falloff from the vertex's position). The covariance, the
// determined bits and the coverage class are then computed on the CPU by the same
// FinishVertexModel as the CPU path.
//
// GPU memory: the samples stay resident on the GPU while they fit the sample budget
// (GlFitterOptions; never more than GL_MAX_SHADER_STORAGE_BLOCK_SIZE); past it every
// dispatch streams them in vertex chunks: each chunk's samples of all photos are read
// from the sample store (core/fit/sample_store.h: RAM or the spill file), uploaded
// and fitted, so the photo count is bounded by the disk, not by the GPU.
#include <memory>
#include <string>
#include <vector>

#include "core/fit/sample_store.h"
#include "core/fit/samples.h"
#include "core/fit/vertex_model.h"
#include "core/gpu/gl_context.h"

namespace glint::gpu {

// Rounds sample colours to half precision, as the GPU store holds them (so the CPU
// reference can run on identical inputs).
void QuantizeToHalf(PhotoSamples* samples);

// Bytes the GPU store uses per vertex-photo sample.
constexpr int kBytesPerSample = 8;

struct GlFitterOptions {
  // Sample bytes kept on the GPU; 0: half the free memory the driver reports
  // (GL_NVX_gpu_memory_info / GL_ATI_meminfo), else 1 GiB. Always capped by the
  // driver's GL_MAX_SHADER_STORAGE_BLOCK_SIZE.
  std::size_t gpu_sample_budget_bytes = 0;
  SampleStoreOptions store;  // the fitter's own store, filled by AddPhotos(photos, first)
  void Check() const;
};

class GlFitter {
 public:
  // nullptr (and *why) when no GL 4.5 context or the shaders do not compile.
  static std::unique_ptr<GlFitter> Create(std::string* why, GlFitterOptions options = {});
  ~GlFitter();

  const std::string& Description() const { return context_->Description(); }
  // The fitter's context (core/gpu/gl_backend.cc samples photos on it too).
  const GlContext& Context() const { return *context_; }

  // Sets the vertex geometry (and drops every photo).
  void SetGeometry(const VertexGeometry& geom);
  // Appends photos[first..] to the fitter's own store (and the GPU, when resident).
  void AddPhotos(const std::vector<PhotoSamples>& photos, std::size_t first);
  // Reads `store` (not owned; it must outlive its use here) from now on: its photos
  // [first..] are new since the last call.
  void AddPhotos(const SampleStore& store, std::size_t first);
  int NumPhotos() const { return num_photos_; }
  // The sample budget in bytes (options and driver limits resolved).
  std::size_t SampleBudgetBytes() const { return budget_bytes_; }
  // Sets it (still capped by the driver's limit; 0: the default) from the next
  // SetGeometry on: tests and benchmarks compare streamed and resident in one context.
  void SetSampleBudgetBytes(std::size_t bytes);
  // True when the samples exceed the budget and every dispatch streams them.
  bool Streamed() const { return streamed_; }
  // Vertices per streamed chunk (all of them when resident).
  int ChunkVertices() const;

  // Runs at most max_iterations LM steps per vertex (warm-started from the previous
  // GPU state when `warm`), then finishes every vertex on the CPU with `samples`
  // (the same photos, quantised as stored). Returns the models.
  std::vector<VertexModel> Fit(const VertexGeometry& geom, const std::vector<PhotoSamples>& samples,
                               const FitOptions& options, bool warm, int max_iterations);
  // The same, finishing with the samples decoded from the store.
  std::vector<VertexModel> Fit(const VertexGeometry& geom, const FitOptions& options, bool warm, int max_iterations);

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
  explicit GlFitter(GlFitterOptions options) : options_(options), own_store_(options.store) {}
  double Dispatch(const FitOptions& options, bool warm, int max_iterations, int fixed_cycles = 0);
  // Packs photo p's samples of vertices [v0, v1) (v0 a multiple of the store's batch) as the shader reads them.
  void Pack(int p, int v0, int v1, std::vector<simd::SampleBlock>* blocks, uint32_t* out) const;

  GlFitterOptions options_;
  SampleStore own_store_;
  const SampleStore* store_ = &own_store_;
  std::size_t budget_bytes_ = 0;
  std::size_t max_block_bytes_ = 0;  // GL_MAX_SHADER_STORAGE_BLOCK_SIZE
  bool streamed_ = false;
  int resident_photos_ = 0;  // photos uploaded to the resident buffer

  std::unique_ptr<GlContext> context_;
  unsigned fit_program_ = 0, phong_program_ = 0;
  unsigned vertex_buffer_ = 0, photo_buffer_ = 0, sample_buffer_ = 0, state_buffer_ = 0;
  std::size_t sample_capacity_ = 0;  // samples the buffer holds
  int num_vertices_ = 0, num_photos_ = 0;
  bool has_positions_ = false;  // the geometry gave vertex positions (needed for near lamps)
  double last_dispatch_s_ = 0;
};

}  // namespace glint::gpu
