// The vectorised robust-fit kernel for AVX2 + FMA + F16C (this file is compiled with
// -mavx2 -mfma -mf16c; simd_fitter.cc calls it only where the CPU has them).
#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/fit/simd_kernel.h"

namespace glint::simd::avx2 {
constexpr int kLanes = kAvx2Lanes;
#include "core/fit/simd_kernel.inc"
}  // namespace glint::simd::avx2
