#pragma once
// The vectorised float CPU path of the robust fit (Backend::kCpuSimd): the method of
// core/fit/robust_fit.h in float, 8 (AVX-512: 16) vertices in lock step per batch (structure of
// arrays, masks instead of branches, so the compiler vectorises across vertices;
// one fused pass over the samples per LM trial),
// batches spread over the threads of core/util/parallel.h. Samples are kept in the
// same compact store as the GL backend: 8 bytes per vertex-photo sample (RGB as half
// floats and the flags; N.L and R.E recomputed from the normal, the light and the
// view). The kernel is compiled for SSE2 (the x86-64 baseline), AVX2+FMA+F16C and
// AVX-512 and the best one the CPU runs is picked at start. The covariance, determined bits
// and coverage class are then computed by FinishVertexModel's steps in double, on sums
// the kernel gathers at the final theta (SimdFinish::kFloatSums, the default) or on the
// gathered samples (kDouble, and where the sums do not suffice).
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
#include "core/util/enum_names.h"

namespace glint {

// Rounds sample colours to IEEE half precision, as the 8-byte stores hold them (so
// the double reference can run on identical inputs).
void QuantizeSamplesToHalf(PhotoSamples* samples);

enum class SimdIsa {
  kAuto,    // the fastest the CPU runs (AVX-512, else AVX2+FMA+F16C, else SSE2; SimdFitter::AutoIsa)
  kSse2,    // the x86-64 baseline, 8 lanes
  kAvx2,    // AVX2 + FMA + F16C, 8 lanes (InputError on a CPU without them)
  kAvx512,  // AVX-512 F/BW/DQ/VL, 16 lanes (InputError on a CPU without them)
};
// As flags spell them (SimdFitter::IsaName says which kernel runs: "avx2+fma" for kAvx2).
inline constexpr EnumName<SimdIsa> kSimdIsaNames[] = {
    {SimdIsa::kAuto, "auto"}, {SimdIsa::kSse2, "sse2"}, {SimdIsa::kAvx2, "avx2"}, {SimdIsa::kAvx512, "avx512"}};

// How the kernel spends its passes over the samples per LM trial.
enum class SimdCycle {
  kFused,    // one pass: the candidate's cost and normal equations together (default)
  kTwoPass,  // a normal-equation pass after each accepted step and a cost pass per trial
             // (the earlier kernel; tests hold the fused cycle to it)
};
inline constexpr EnumName<SimdCycle> kSimdCycleNames[] = {{SimdCycle::kFused, "fused"}, {SimdCycle::kTwoPass, "two-pass"}};

// How Fit finishes each vertex (sigmas, determined bits, coverage class).
enum class SimdFinish {
  kFloatSums,  // from sums the kernel gathers in its last pass (FinishArrays), the steps of
               // FinishVertexModel in double on them; the exact FinishVertexModel on the
               // samples where it needs them (< 8 residuals; a lobe removed as
               // insignificant). Default: no second look at the samples.
  kDouble,     // FinishVertexModel on every vertex's gathered samples (the reference)
};

class SimdFitter {
 public:
  // Bytes the store uses per vertex-photo sample.
  static constexpr int kBytesPerSample = 8;

  // `store`: the options of the fitter's own store (the one AddPhotos(photos, first)
  // fills); a store given to AddPhotos(store, first) has its own.
  explicit SimdFitter(SimdIsa isa = SimdIsa::kAuto, SimdCycle cycle = SimdCycle::kFused,
                      SampleStoreOptions store = {});
  // "avx512", "avx2+fma" or "sse2".
  const char* IsaName() const;
  // Vertices in lock step per batch of the kernel in use.
  int Lanes() const { return lanes_; }
  SimdCycle Cycle() const { return cycle_; }
  void SetFinish(SimdFinish finish) { finish_mode_ = finish; }
  // True when the CPU runs the AVX2 / the AVX-512 kernel.
  static bool CpuHasAvx2();
  static bool CpuHasAvx512();
  // What kAuto picks on this CPU.
  static SimdIsa AutoIsa();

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
  // when `warm`), then every vertex finished (SimdFinish) with `samples` (the same
  // photos, quantised as stored).
  std::vector<VertexModel> Fit(const VertexGeometry& geom, const std::vector<PhotoSamples>& samples,
                               const FitOptions& options, bool warm, int max_iterations);
  // The same, finishing with the samples decoded from the store (chunk by chunk: a
  // spilled store is read once per call).
  std::vector<VertexModel> Fit(const VertexGeometry& geom, const FitOptions& options, bool warm, int max_iterations);
  // The same for the vertices with refine[v] != 0 only (all when refine is nullptr):
  // their models in *model are replaced; every other vertex's model and kernel state
  // stay bit for bit as they were.
  void FitInto(const VertexGeometry& geom, const FitOptions& options, bool warm, int max_iterations,
               const std::vector<uint8_t>* refine, std::vector<VertexModel>* model);
  // A sparse refine (a few vertices in many batches, as the verified fits after a
  // photo) runs gathered into dense batches, bit for bit the same: the vertices touched
  // by the last FitInto that ran so (0: it ran in place; tests).
  std::size_t LastCompactedVertices() const { return last_compacted_; }
  // As above, `samples` being the store's photos (kept for the callers that hold them).
  void FitInto(const VertexGeometry& geom, const std::vector<PhotoSamples>& samples, const FitOptions& options,
               bool warm, int max_iterations, const std::vector<uint8_t>* refine, std::vector<VertexModel>* model);
  // The linearised update (FitBackend::UpdateLinearised) of the vertices with
  // refine[v]: those with a linearisation from a verified FitInto take one damped
  // Gauss-Newton step on it plus the photos added since (only those photos' samples are
  // read) and are finished from the sums kept at the linearisation; their models in
  // *model are replaced and marked not converged. (*verify)[v] = 1 for the vertices of
  // refine that need a verified FitInto instead (no linearisation, too many photos
  // absorbed, a step beyond `lin`'s bounds); every other vertex stays bit for bit.
  // With the two-pass cycle or SimdFinish::kDouble every vertex of refine is marked.
  // From now on (and after SetGeometry) finished fits keep each vertex's linearisation
  // for UpdateLinearised: 97 bytes per vertex (the first UpdateLinearised calls it).
  void KeepLinearisations();
  void UpdateLinearised(const VertexGeometry& geom, const FitOptions& options, const LinearisedUpdateOptions& lin,
                        const std::vector<uint8_t>& refine, std::vector<uint8_t>* verify,
                        std::vector<VertexModel>* model);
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
  // `refine`: as FitInto's (padded); `finish`: the kernel's finishing sums; `per_chunk`:
  // called after each store chunk's kernel run (the finishing, while the chunk is read).
  double Run(const FitOptions& options, bool warm, int max_iterations, int fixed_cycles, bool minimize_only,
             const uint8_t* refine = nullptr, const simd::FinishArrays* finish = nullptr,
             const std::function<void(const StoreChunk&)>& per_chunk = nullptr);

  // FitInto's kernel run for the vertices of refine gathered into dense batches (their
  // arrays and samples copied, the state written back): false, with nothing done, where
  // that would not save a third of the batches or a photo is spilled.
  bool RunCompacted(const FitOptions& options, bool warm, int max_iterations, const std::vector<uint8_t>& refine);
  // The kernel arguments every call shares: the photos' lights, the vertex arrays, the
  // state and the loss (photos, refine and the rest are the caller's).
  simd::KernelArgs BaseArgs(const FitOptions& options);
  // Vertex v's model from the kernel state and (sums) the finishing sums, in two steps
  // around its parameter variances (computed for a group of vertices at once):
  // FinishStart fills *out with the state's params and counts, and h and sigma2 where
  // the sums finish it (kSigmas); kSamples: FinishVertexModel must finish it from its
  // samples (*out then holds the state's params, as that call expects). FinishEnd:
  // kDone, or kSamples where it must still (a lobe removed as insignificant);
  // `linearised`: v was just moved by the linearised update (the lobe is then re-solved
  // on its linearisation); `provisional`: that step went past the bounds, and the
  // params are its step scaled back onto them (prov_theta_), not the state's.
  enum class FinishStep { kDone, kSigmas, kSamples };
  FinishStep FinishStart(const VertexGeometry& geom, const FitOptions& options, int v, bool sums, bool provisional,
                         VertexModel* out, Eigen::Matrix<double, 5, 5>* h, double* sigma2) const;
  FinishStep FinishEnd(const FitOptions& options, int v, bool linearised, bool provisional,
                       const Eigen::Matrix<double, 5, 1>& var, double sigma2, VertexModel* out) const;
  // Both steps for the vertices in [begin, end) where refine (if given) and not skip
  // (if given), provisional where `provisional` (if given) says; those to finish from
  // their samples are appended to *from_samples.
  void FinishRange(const VertexGeometry& geom, const FitOptions& options, bool sums, bool linearised,
                   const uint8_t* provisional, std::size_t begin, std::size_t end, const uint8_t* refine,
                   const uint8_t* skip, std::vector<VertexModel>* model, std::vector<int>* from_samples) const;
  // FinishVertexModel on the samples of `vertices` (ascending), read from the store.
  void FinishFromSamples(const VertexGeometry& geom, const FitOptions& options, const std::vector<int>& vertices,
                         std::vector<VertexModel>* model) const;

  SimdIsa isa_;
  SimdCycle cycle_;
  simd::FitBatchesFn kernel_;
  simd::UpdateBatchesFn update_kernel_;
  int lanes_ = simd::kSimdLanes;
  SimdFinish finish_mode_ = SimdFinish::kFloatSums;
  std::vector<float> fin_h_[12], fin_psi2_, fin_dpsi_, fin_sse_, fin_median_;
  std::vector<int32_t> fin_usable_, fin_specular_;
  simd::FinishArrays finish_{};
  int num_vertices_ = 0;
  std::size_t num_batches_ = 0;
  std::vector<float> normal_[3], view_[3];
  std::vector<float> position_[3];                           // [vertex] world, for near lamps; empty: not given
  std::vector<uint8_t> fit_vertex_;
  std::vector<float> light_dir_, light_rgb_;                 // [photo][3]
  std::vector<float> lamp_;                                  // [photo][4] near lamp: position, reference distance
                                                             // (0: a distant light)
  bool near_lamps_ = false;                                  // some photo is a near lamp's
  SampleStore own_store_;                                   // AddPhotos(photos, first) fills it
  const SampleStore* store_ = &own_store_;                  // the store read: own_store_ or the Fitter's
  std::vector<float> theta_[5], cost_;
  std::vector<int32_t> iterations_;
  std::vector<uint8_t> status_;
  // The linearisations (simd::LinearisedArrays; allocated by the first UpdateLinearised,
  // then kept by every finished fit).
  std::vector<float> lin_ne_[17], lin_theta_[5], lin_cost_;
  std::vector<float> prov_theta_[5];  // the linearised update's provisional steps (simd::KernelArgs)
  std::vector<int32_t> lin_covered_;
  std::vector<uint8_t> lin_absorbed_;
  simd::LinearisedArrays lin_{};
  bool keep_lin_ = false;
  std::size_t last_compacted_ = 0;
};

// The SimdFitter behind the FitBackend interface.
std::unique_ptr<FitBackend> CreateCpuSimdBackend(SimdIsa isa = SimdIsa::kAuto);

}  // namespace glint
