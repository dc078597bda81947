#pragma once
// A test parameterised by the cpu-simd kernel it runs (SimdIsa), skipped with the reason
// where this CPU lacks the kernel's instructions.
#include <gtest/gtest.h>

#include "core/fit/simd_fitter.h"

namespace glint::testing {

class SimdIsaTest : public ::testing::TestWithParam<SimdIsa> {
 protected:
  void SetUp() override {
    if (GetParam() == SimdIsa::kAvx2 && !SimdFitter::CpuHasAvx2())
      GTEST_SKIP() << "this CPU has no AVX2+FMA+F16C: the AVX2 kernel cannot run here";
    if (GetParam() == SimdIsa::kAvx512 && !SimdFitter::CpuHasAvx512())
      GTEST_SKIP() << "this CPU has no AVX-512 F/BW/DQ/VL: the AVX-512 kernel cannot run here";
  }
};

}  // namespace glint::testing
