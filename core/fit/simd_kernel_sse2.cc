// The vectorised robust-fit kernel for the x86-64 baseline (SSE2).
#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/fit/simd_kernel.h"

namespace glint::simd::sse2 {
constexpr int kLanes = kSse2Lanes;
#include "core/fit/simd_kernel.inc"
}  // namespace glint::simd::sse2
