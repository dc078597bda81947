#pragma once
#include <memory>
#include <string>

#include "core/fit/fit_backend.h"

namespace glint::gpu {

// The GL FitBackend (GlFitter behind the core/fit interface).
// nullptr and *why when no context can be made.
std::unique_ptr<FitBackend> CreateGlBackend(std::string* why);

// kCpu: nullptr (the Fitter's double reference). kCpuSimd: the vectorised float CPU
// backend. kGl: the GL backend or InputError with the reason. kAuto: the fastest
// available: GL on a hardware GPU; on a software rasteriser (llvmpipe, measured
// slower than the vectorised CPU path: docs/performance.md) or without a context the
// cpu-simd backend, with *note saying which and why.
std::unique_ptr<FitBackend> CreateBackend(Backend backend, std::string* note);

// True when a GL description names a software rasteriser (llvmpipe, softpipe, swrast).
bool IsSoftwareRenderer(const std::string& description);

}  // namespace glint::gpu
