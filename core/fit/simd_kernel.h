#pragma once
// The vectorised float kernel of the robust fit (core/fit/robust_fit.h's method),
// internal to core/fit/simd_fitter.cc. The vertices are processed in batches of
// kSimdLanes in lock step: every loop over a batch's lanes is branch-free (masks and
// selects), so the compiler turns it into SIMD instructions. The same source
// (simd_kernel.inc) is compiled once per instruction set (SSE2, the x86-64 baseline,
// and AVX2+FMA+F16C) and simd_fitter.cc picks one at run time.
#include <cstddef>
#include <cstdint>

namespace glint::simd {

// Vertices per batch (lanes in lock step): one AVX2 register of floats.
constexpr int kSimdLanes = 8;

// One photo's samples of one batch in the compact store: 8 bytes per sample,
// r, g, b as IEEE half floats and the SampleFlag bits, each as 16 lanes.
struct SampleBlock {
  uint16_t r[kSimdLanes], g[kSimdLanes], b[kSimdLanes], flags[kSimdLanes];
};
static_assert(sizeof(SampleBlock) == 8 * kSimdLanes, "8 bytes per sample");

// Per-vertex state, structure of arrays over the padded vertex count.
struct StateArrays {
  float* theta[5];     // (a_r, a_g, a_b, ks, ln alpha)
  float* cost;         // robust cost at theta
  int32_t* iterations; // LM steps of the last fit
  uint8_t* status;     // bit 0 converged, bit 1 theta holds a fitted (warm) start
};

struct KernelArgs {
  int num_photos = 0;
  const float* light_dir = nullptr;  // [photo][3], world, unit
  const float* light_rgb = nullptr;  // [photo][3], S
  const SampleBlock* const* photos = nullptr;  // [photo] -> [batch] blocks
  const float* normal[3] = {};       // [vertex], world, unit; 0 for vertices not fitted
  const float* view[3] = {};         // [vertex], world, unit
  const uint8_t* fit_vertex = nullptr;  // [vertex] 1: fit it; 0: no usable sample
  StateArrays state;
  // Options (float versions of FitOptions).
  int loss = 2;                      // 0 none, 1 Huber, 2 Cauchy
  float loss_scale = 0.03f;
  float tolerance = 1e-6f;           // relative cost drop below which LM stops
  float cos_specular_cone = 0.966f;
  float init_shininess = 10.f;
  int max_iterations = 40;
  bool warm = false;                 // start from the state where its bit 1 is set
  int fixed_cycles = 0;              // > 0: benchmark mode, exactly this many LM cycles from the state
  bool minimize_only = false;        // LM from the state for every vertex with a usable lit sample
                                     // (MinimizeRobust: no class, no linear start)
  float* scratch = nullptr;          // ScratchFloats(num_photos) floats, one batch's decoded samples
};

// Floats of scratch one batch needs.
inline std::size_t ScratchFloats(int num_photos) {
  return static_cast<std::size_t>(num_photos) * kSimdLanes * 6 + 64;
}

// Fits batches [batch_begin, batch_end): reads the store, writes the state.
using FitBatchesFn = void (*)(const KernelArgs& args, std::size_t batch_begin, std::size_t batch_end);

namespace sse2 {
void FitBatches(const KernelArgs& args, std::size_t batch_begin, std::size_t batch_end);
}
namespace avx2 {
void FitBatches(const KernelArgs& args, std::size_t batch_begin, std::size_t batch_end);
}

}  // namespace glint::simd
