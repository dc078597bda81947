#include "core/gpu/gl_context.h"

#include <epoxy/egl.h>
#include <epoxy/gl.h>

#include <map>
#include <mutex>
#include <sstream>
#include <vector>

namespace glint::gpu {
namespace {

// Contexts per EGL display. eglGetPlatformDisplayEXT hands every context of a platform
// the same display, and eglTerminate is not reference counted: the last context of a
// display terminates it, so destroying one context (a GL fit backend) leaves the
// others (a sampler, an alignment renderer) working.
std::mutex display_mu;
std::map<EGLDisplay, int>& DisplayUsers() {
  static std::map<EGLDisplay, int> users;
  return users;
}
void RetainDisplay(EGLDisplay d) {
  std::lock_guard<std::mutex> lock(display_mu);
  ++DisplayUsers()[d];
}
// Terminates `d` unless another context uses it.
void ReleaseDisplay(EGLDisplay d) {
  std::lock_guard<std::mutex> lock(display_mu);
  auto it = DisplayUsers().find(d);
  if (it != DisplayUsers().end() && --it->second > 0) return;
  if (it != DisplayUsers().end()) DisplayUsers().erase(it);
  eglTerminate(d);
}

EGLContext MakeContext(EGLDisplay d, std::string* why) {
  EGLint major = 0, minor = 0;
  if (!eglInitialize(d, &major, &minor)) {
    *why += "eglInitialize failed (0x" + std::to_string(eglGetError()) + "); ";
    return EGL_NO_CONTEXT;
  }
  RetainDisplay(d);  // released by the failure paths below or ~GlContext
  if (!eglBindAPI(EGL_OPENGL_API)) {
    ReleaseDisplay(d);
    *why += "eglBindAPI(OpenGL) failed; ";
    return EGL_NO_CONTEXT;
  }
  const EGLint cfg_attr[] = {EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
  EGLConfig cfg = nullptr;
  EGLint n = 0;
  eglChooseConfig(d, cfg_attr, &cfg, 1, &n);
  const EGLint ctx_attr[] = {EGL_CONTEXT_MAJOR_VERSION, 4, EGL_CONTEXT_MINOR_VERSION, 5,
                             EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
  EGLContext c = eglCreateContext(d, n > 0 ? cfg : EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT, ctx_attr);
  if (c == EGL_NO_CONTEXT) {
    *why += "no OpenGL 4.5 core context (0x" + std::to_string(eglGetError()) + "); ";
    ReleaseDisplay(d);
    return EGL_NO_CONTEXT;
  }
  if (!eglMakeCurrent(d, EGL_NO_SURFACE, EGL_NO_SURFACE, c)) {
    *why += "eglMakeCurrent without a surface failed; ";
    eglDestroyContext(d, c);
    ReleaseDisplay(d);
    return EGL_NO_CONTEXT;
  }
  if (epoxy_gl_version() < 45) {
    *why += "OpenGL " + std::to_string(epoxy_gl_version()) + " < 4.5; ";
    eglMakeCurrent(d, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglDestroyContext(d, c);
    ReleaseDisplay(d);
    return EGL_NO_CONTEXT;
  }
  return c;
}

}  // namespace

std::unique_ptr<GlContext> GlContext::Create(std::string* why) {
  std::string local;
  std::string& w = why ? *why : local;
  w.clear();
  std::unique_ptr<GlContext> ctx(new GlContext());
  auto finish = [&](EGLDisplay d, EGLContext c, const char* platform) {
    ctx->display_ = d;
    ctx->context_ = c;
    std::ostringstream s;
    s << platform << ", " << glGetString(GL_VERSION) << ", " << glGetString(GL_RENDERER);
    ctx->description_ = s.str();
    return std::move(ctx);
  };
  // 1. EGL devices (NVIDIA headless; Mesa lists its software device too).
  if (epoxy_has_egl_extension(EGL_NO_DISPLAY, "EGL_EXT_device_enumeration") &&
      epoxy_has_egl_extension(EGL_NO_DISPLAY, "EGL_EXT_platform_device")) {
    EGLint count = 0;
    eglQueryDevicesEXT(0, nullptr, &count);
    std::vector<EGLDeviceEXT> devices(std::max(count, 0));
    if (count > 0) eglQueryDevicesEXT(count, devices.data(), &count);
    for (EGLint i = 0; i < count; ++i) {
      const char* ext = eglQueryDeviceStringEXT(devices[i], EGL_EXTENSIONS);
      // Prefer real hardware: skip Mesa's software device here, surfaceless covers it.
      if (ext && std::string(ext).find("EGL_MESA_device_software") != std::string::npos) continue;
      EGLDisplay d = eglGetPlatformDisplayEXT(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr);
      if (d == EGL_NO_DISPLAY) continue;
      EGLContext c = MakeContext(d, &w);
      if (c != EGL_NO_CONTEXT) return finish(d, c, "EGL device");
    }
    if (count == 0) w += "no EGL device; ";
  } else {
    w += "EGL device enumeration unsupported; ";
  }
  // 2. Mesa surfaceless (llvmpipe without a GPU).
  if (epoxy_has_egl_extension(EGL_NO_DISPLAY, "EGL_MESA_platform_surfaceless")) {
    EGLDisplay d = eglGetPlatformDisplayEXT(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    if (d != EGL_NO_DISPLAY) {
      EGLContext c = MakeContext(d, &w);
      if (c != EGL_NO_CONTEXT) return finish(d, c, "Mesa surfaceless");
    }
  } else {
    w += "Mesa surfaceless platform unavailable; ";
  }
  return nullptr;
}

GlContext::~GlContext() {
  if (context_) {
    eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglDestroyContext(display_, context_);
    ReleaseDisplay(display_);
  }
}

bool GlContext::MakeCurrent() const {
  return eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_) == EGL_TRUE;
}

}  // namespace glint::gpu
