#pragma once
// A headless OpenGL 4.5 core context through EGL (libepoxy), no X and no window:
// the EGL device platform first (NVIDIA headless), then Mesa's surfaceless platform
// (llvmpipe on CPU-only machines). The context is current on the thread that made
// it; the daemon keeps one owner thread for it.
#include <memory>
#include <string>

namespace glint::gpu {

class GlContext {
 public:
  // nullptr when no context can be made; *why says what was tried and failed.
  static std::unique_ptr<GlContext> Create(std::string* why);
  ~GlContext();
  GlContext(const GlContext&) = delete;
  GlContext& operator=(const GlContext&) = delete;

  // "EGL device" or "Mesa surfaceless", GL_VERSION and GL_RENDERER.
  const std::string& Description() const { return description_; }
  // Makes the context current on the calling thread.
  bool MakeCurrent() const;

 private:
  GlContext() = default;
  void* display_ = nullptr;
  void* context_ = nullptr;
  std::string description_;
};

}  // namespace glint::gpu
