// The vectorised robust-fit kernel for AVX-512 F/BW/DQ/VL (this file is compiled with
// -mavx512f -mavx512bw -mavx512dq -mavx512vl -mfma -mf16c; simd_fitter.cc calls it only
// where the CPU has them): 16 vertices in lock step, one zmm register of floats.
#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/fit/simd_kernel.h"

namespace glint::simd::avx512 {
constexpr int kLanes = kAvx512Lanes;
#include "core/fit/simd_kernel.inc"
}  // namespace glint::simd::avx512
