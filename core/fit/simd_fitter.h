#pragma once
// The vectorised float CPU path of the robust fit (Backend::kCpuSimd): the method of
// core/fit/robust_fit.h in float, 16 vertices in lock step per batch (structure of
// arrays, masks instead of branches, so the compiler vectorises across vertices),
// batches spread over the threads of core/util/parallel.h. Samples are kept in the
// same compact store as the GL backend: 8 bytes per vertex-photo sample (RGB as half
// floats and the flags; N.L and R.E recomputed from the normal, the light and the
// view). The kernel is compiled for SSE2 (the x86-64 baseline) and for AVX2+FMA+F16C
// and the best one the CPU runs is picked at start. The covariance, determined bits
// and coverage class are then computed in double by the same FinishVertexModel as
// the reference.
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/fit/fit_backend.h"
#include "core/fit/sample_store.h"
#include "core/fit/samples.h"
#include "core/fit/simd_kernel.h"
#include "core/fit/vertex_model.h"

namespace glint {

// Rounds sample colours to IEEE half precision, as the 8-byte stores hold them (so
// the double reference can run on identical inputs).
void QuantizeSamplesToHalf(PhotoSamples* samples);

enum class SimdIsa {
  kAuto,  // the widest the CPU runs (AVX2+FMA+F16C, else SSE2)
  kSse2,  // the x86-64 baseline
  kAvx2,  // AVX2 + FMA + F16C (InputError on a CPU without them)
};

class SimdFitter {
 public:
  // Bytes the store uses per vertex-photo sample.
  static constexpr int kBytesPerSample = 8;

  // `store`: the options of the fitter's own store (the one AddPhotos(photos, first)
  // fills); a store given to AddPhotos(store, first) has its own.
  explicit SimdFitter(SimdIsa isa = SimdIsa::kAuto, SampleStoreOptions store = {});
  // "avx2+fma" or "sse2".
  const char* IsaName() const { return isa_ == SimdIsa::kAvx2 ? "avx2+fma" : "sse2"; }
  // True when the CPU runs the AVX2 kernel.
  static bool CpuHasAvx2();

  // Sets the vertex geometry (and drops every photo and the state).
  void SetGeometry(const VertexGeometry& geom);
  // Appends photos[first..] to the fitter's own store.
  void AddPhotos(const std::vector<PhotoSamples>& photos, std::size_t first);
  // Reads `store` (not owned; it must outlive its use here and have the geometry's
  // vertex count) from now on: its photos [first..] are new since the last call.
  void AddPhotos(const SampleStore& store, std::size_t first);
  int NumPhotos() const { return static_cast<int>(light_dir_.size() / 3); }
  // Bytes held by the sample store (in RAM and spilled).
  std::size_t StoreBytes() const;
  const SampleStore& Store() const { return *store_; }

  // At most max_iterations LM steps per vertex (warm-started from the previous state
  // when `warm`), then every vertex finished in double with `samples` (the same
  // photos, quantised as stored).
  std::vector<VertexModel> Fit(const VertexGeometry& geom, const std::vector<PhotoSamples>& samples,
                               const FitOptions& options, bool warm, int max_iterations);
  // The same, finishing with the samples decoded from the store (chunk by chunk: a
  // spilled store is read once per call).
  std::vector<VertexModel> Fit(const VertexGeometry& geom, const FitOptions& options, bool warm, int max_iterations);
  // The kernel alone (no finishing): wall seconds.
  double RunKernel(const FitOptions& options, bool warm, int max_iterations);
  // Projected LM alone (MinimizeRobust) from the state set by SetStates, for every
  // vertex with a usable lit sample: wall seconds.
  double RunMinimizer(const FitOptions& options, int max_iterations);

  // Benchmarks: sets every vertex's state to `models` (a warm start), then runs
  // exactly `cycles` LM cycles per vertex; returns the wall seconds.
  void SetStates(const std::vector<VertexModel>& models);
  double RunFixedCycles(const FitOptions& options, int cycles);
  // The current state's theta and cost of vertex v (tests).
  void State(int v, float theta[5], float* cost) const;

 private:
  // `finish`: called after each store chunk's kernel run (Fit's finishing).
  double Run(const FitOptions& options, bool warm, int max_iterations, int fixed_cycles, bool minimize_only,
             const std::function<void(const StoreChunk&)>& finish = nullptr);

  SimdIsa isa_;
  simd::FitBatchesFn kernel_;
  int num_vertices_ = 0;
  std::size_t num_batches_ = 0;
  std::vector<float> normal_[3], view_[3];
  std::vector<uint8_t> fit_vertex_;
  std::vector<float> light_dir_, light_rgb_;                 // [photo][3]
  SampleStore own_store_;                                   // AddPhotos(photos, first) fills it
  const SampleStore* store_ = &own_store_;                  // the store read: own_store_ or the Fitter's
  std::vector<float> theta_[5], cost_;
  std::vector<int32_t> iterations_;
  std::vector<uint8_t> status_;
};

// The SimdFitter behind the FitBackend interface.
std::unique_ptr<FitBackend> CreateCpuSimdBackend(SimdIsa isa = SimdIsa::kAuto);

}  // namespace glint
