#pragma once
// Compiling and linking GLSL programs, for every GL user under core/gpu. Needs a
// current context.
#include <string>
#include <utility>
#include <vector>

namespace glint::gpu {

// Compiles each (GL stage enum, source) and links them into one program. Returns the
// program, or 0 with *why = "<what> shader does not compile: <log>" or "<what>
// program does not link: <log>" (nothing is left allocated then).
unsigned LinkProgram(const std::vector<std::pair<unsigned, std::string>>& stages, const std::string& what,
                     std::string* why);

}  // namespace glint::gpu
