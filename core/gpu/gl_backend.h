#pragma once
#include <memory>
#include <string>

#include "core/fit/fit_backend.h"

namespace glint::gpu {

// The GL FitBackend (GlFitter behind the core/fit interface).
// nullptr and *why when no context can be made.
std::unique_ptr<FitBackend> CreateGlBackend(std::string* why);

// kCpu: nullptr. kGl: the GL backend or InputError with the reason. kAuto: the GL
// backend, or nullptr with *note saying why the CPU runs instead.
std::unique_ptr<FitBackend> CreateBackend(Backend backend, std::string* note);

}  // namespace glint::gpu
