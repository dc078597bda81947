#pragma once
// The vectorised float kernel of the robust fit (core/fit/robust_fit.h's method),
// internal to core/fit/simd_fitter.cc. The vertices are processed in batches of
// kSimdLanes in lock step: every loop over a batch's lanes is branch-free (masks and
// selects), so the compiler turns it into SIMD instructions. The same source
// (simd_kernel.inc) is compiled once per instruction set (SSE2, the x86-64 baseline,
// AVX2+FMA+F16C, and AVX-512 F/BW/DQ/VL with 16 lanes) and simd_fitter.cc picks one
// at run time. Each LM trial is one fused pass over the batch's decoded samples: the
// candidate's robust cost and its normal equations together (kept if the step is
// accepted), so a cycle reads the samples once.
#include <cstddef>
#include <cstdint>

namespace glint::simd {

// Vertices per store block: one AVX2 register of floats. A kernel's batch is one
// block (SSE2, AVX2) or two (AVX-512: 16 lanes); the vertex arrays and the store are
// padded to kMaxLanes vertices.
constexpr int kSimdLanes = 8;
constexpr int kMaxLanes = 16;

// One photo's samples of one block of kSimdLanes vertices in the compact store: 8
// bytes per sample, r, g, b as IEEE half floats and the SampleFlag bits.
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

// Per vertex, at the final theta of a fit, the sums FinishVertexModel takes from the
// samples (so that the finishing needs no second look at them): J^T J packed as
// the normal equations (0-2 h_cc, 3-5 h_c3, 6-8 h_c4, 9 h_33, 10 h_34, 11 h_44),
// sum psi(r)^2, sum psi'(r) and sum r^2 over the usable residuals, their median |r|
// where the MAD floor can bind (1.4826 median > the M-estimator sigma from those
// sums; to 2^-9 relative: 16 bisection steps on the float bits, then the midpoint)
// and 0 where it cannot, and the usable and specular sample counts.
struct FinishArrays {
  float* h[12];
  float* sum_psi2;
  float* sum_dpsi;
  float* sse;
  float* median_abs_r;
  int32_t* num_usable;
  int32_t* num_specular;
};

// Per vertex, the linearisation the linearised update works from (FitBackend::
// UpdateLinearised): a verified fit keeps, for every lane LM ran on (status bit 2),
// the normal equations and robust cost at its final theta (theta_lin) over photos
// [0, covered). A linearised update adds the new photos' normal equations at
// theta_lin and takes one damped Gauss-Newton step from theta_lin on the sum: the
// new photos' samples are read, the earlier ones are not. The finishing sums
// (FinishArrays) are kept at theta_lin the same way (the median |r| stays the
// verified fit's).
struct LinearisedArrays {
  float* ne[17];      // NormalPass layout: 0-11 J^T W J packed, 12-16 J^T W r
  float* theta[5];    // theta_lin
  float* cost;        // robust cost at theta_lin over photos [0, covered)
  int32_t* covered;   // photos the sums cover
  uint8_t* absorbed;  // photos added by linearised updates since theta_lin was verified
};

struct KernelArgs {
  int num_photos = 0;
  const float* light_dir = nullptr;  // [photo][3], world, unit
  const float* light_rgb = nullptr;  // [photo][3], S
  const SampleBlock* const* photos = nullptr;  // [photo] -> [batch] blocks
  // Near lamps: [photo][4] a near lamp's position (world) and reference distance (w),
  // w = 0 for a distant light (then light_dir holds); nullptr: every light distant.
  // A near lamp's direction and (reference / d)^2 falloff are taken per vertex at
  // `position`.
  const float* lamp = nullptr;
  const float* position[3] = {};     // [vertex], world (read only for near lamps)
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
  bool two_pass = false;             // tests: the two-pass cycle (a normal-equation pass, then the
                                     // trial's cost pass) instead of the fused one; same decisions
  const uint8_t* refine = nullptr;   // [vertex] 1: refit it; 0: its state is left bit for bit;
                                     // nullptr: every vertex
  const FinishArrays* finish = nullptr;  // set: also the finishing sums of every refitted vertex
  const LinearisedArrays* lin = nullptr;  // set: fits keep each refitted lane's linearisation (fused
                                          // cycle only); UpdateBatches reads and updates it
  int lin_max_photos = 8;            // UpdateBatches: at most this many photos absorbed per linearisation
  float lin_max_step = 0.02f;        // UpdateBatches: larger albedo or ks steps from theta_lin are past the
                                     // bounds (verified, or provisional below)
  float lin_max_log_shininess_step = 0.1f;  // UpdateBatches: the same for ln alpha
  uint8_t* verify = nullptr;         // UpdateBatches: [vertex] 1 where a lane of refine needs a verified fit
  uint8_t* provisional = nullptr;    // UpdateBatches: [vertex] 1 where a full lane's step went past the
                                     // bounds: its sums, cost and linearisation are updated, its theta
                                     // is not, and provisional_theta holds the step scaled back onto
                                     // the bounds; nullptr: such lanes are marked in verify
  float* provisional_theta[5] = {};  // UpdateBatches (with provisional): [k][vertex]
  float* scratch = nullptr;          // ScratchFloats(num_photos) floats, one batch's decoded samples
};

// Floats of scratch one batch needs (any kernel).
inline std::size_t ScratchFloats(int num_photos) {
  return static_cast<std::size_t>(num_photos) * (kMaxLanes * 10 + 3) + 64;
}

// Vertices per batch of each kernel.
constexpr int kSse2Lanes = 8, kAvx2Lanes = 8, kAvx512Lanes = 16;

// Fits batches [batch_begin, batch_end) of the kernel's lane count: reads the store,
// writes the state.
using FitBatchesFn = void (*)(const KernelArgs& args, std::size_t batch_begin, std::size_t batch_end);

// The linearised update of batches [batch_begin, batch_end) (LinearisedArrays): needs
// refine, finish, lin and verify; photos[p] for the new photos (p >= every eligible
// lane's covered) only.
using UpdateBatchesFn = FitBatchesFn;

namespace sse2 {
void FitBatches(const KernelArgs& args, std::size_t batch_begin, std::size_t batch_end);
void UpdateBatches(const KernelArgs& args, std::size_t batch_begin, std::size_t batch_end);
}
namespace avx2 {
void FitBatches(const KernelArgs& args, std::size_t batch_begin, std::size_t batch_end);
void UpdateBatches(const KernelArgs& args, std::size_t batch_begin, std::size_t batch_end);
}
namespace avx512 {
void FitBatches(const KernelArgs& args, std::size_t batch_begin, std::size_t batch_end);
void UpdateBatches(const KernelArgs& args, std::size_t batch_begin, std::size_t batch_end);
}

}  // namespace glint::simd
