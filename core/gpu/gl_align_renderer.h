#pragma once
// The alignment renders (core/align/align_render.h) through OpenGL on a headless EGL
// context: the same camera-frame normals and ambient visibility as the CPU reference,
// held equal to it by tests/core/gpu/gl_align_renderer_test.cc.
#include <memory>
#include <string>
#include <vector>

#include "core/align/align_render.h"
#include "core/fit/fit_backend.h"
#include "core/mesh/mesh.h"

namespace glint::gpu {

// nullptr and *why when no context can be made or the shaders fail. The context is
// current on the calling thread; use the renderer on that thread only.
std::unique_ptr<AlignRenderer> CreateGlAlignRenderer(const Mesh& mesh, const std::vector<float>& vertex_occlusion,
                                                     std::string* why);

// kCpu: the CPU renderer. kGl: the GL one or InputError with the reason. kAuto: GL
// when a hardware context can be made, else the CPU with *note saying why (Mesa's
// software GL is slower than the CPU rasteriser: see docs/alignment.md's bench-align table).
std::unique_ptr<AlignRenderer> CreateAlignRenderer(Backend backend, const Mesh& mesh,
                                                   const std::vector<float>& vertex_occlusion, std::string* note);

}  // namespace glint::gpu
