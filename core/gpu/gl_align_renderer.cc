#include "core/gpu/gl_align_renderer.h"

#include <epoxy/gl.h>

#include <algorithm>
#include <cmath>

#include "core/gpu/gl_context.h"
#include "core/gpu/gl_program.h"
#include "core/gpu/shaders.h"
#include "core/util/error.h"

namespace glint::gpu {
namespace {

class GlAlignRenderer : public AlignRenderer {
 public:
  ~GlAlignRenderer() override {
    if (!context_ || !context_->MakeCurrent()) return;
    glDeleteFramebuffers(1, &fbo_);
    glDeleteTextures(1, &color_);
    glDeleteRenderbuffers(1, &depth_);
    glDeleteBuffers(3, buffers_);
    glDeleteVertexArrays(1, &vao_);
    glDeleteProgram(program_);
  }

  static std::unique_ptr<GlAlignRenderer> Create(const Mesh& mesh, const std::vector<float>& occlusion, std::string* why) {
    std::unique_ptr<GlAlignRenderer> r(new GlAlignRenderer());
    r->context_ = GlContext::Create(why);
    if (!r->context_) return nullptr;
    const std::string header = "#version 450 core\n";
    r->program_ = LinkProgram({{GL_VERTEX_SHADER, header + shaders::kShader_align_render_vert},
                               {GL_FRAGMENT_SHADER, header + shaders::kShader_align_render_frag}},
                              "alignment", why);
    if (!r->program_) return nullptr;
    // Vertex data: position, normal, visibility (invalid vertices are in no face).
    std::vector<float> attrib(static_cast<std::size_t>(mesh.NumVertices()) * 7, 0.0f);
    for (int i = 0; i < mesh.NumVertices(); ++i) {
      float* a = &attrib[static_cast<std::size_t>(i) * 7];
      for (int k = 0; k < 3; ++k) {
        a[k] = std::isfinite(mesh.positions[i][k]) ? mesh.positions[i][k] : 0.0f;
        a[3 + k] = mesh.normals.empty() ? 0.0f : mesh.normals[i][k];
      }
      a[6] = occlusion[i];
    }
    glGenVertexArrays(1, &r->vao_);
    glBindVertexArray(r->vao_);
    glGenBuffers(3, r->buffers_);
    glBindBuffer(GL_ARRAY_BUFFER, r->buffers_[0]);
    glBufferData(GL_ARRAY_BUFFER, attrib.size() * sizeof(float), attrib.data(), GL_STATIC_DRAW);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 7 * sizeof(float), reinterpret_cast<void*>(0));
    glEnableVertexAttribArray(1);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 7 * sizeof(float), reinterpret_cast<void*>(3 * sizeof(float)));
    glEnableVertexAttribArray(2);
    glVertexAttribPointer(2, 1, GL_FLOAT, GL_FALSE, 7 * sizeof(float), reinterpret_cast<void*>(6 * sizeof(float)));
    std::vector<GLuint> idx;
    idx.reserve(static_cast<std::size_t>(mesh.NumFaces()) * 3);
    for (const auto& f : mesh.faces)
      for (int k = 0; k < 3; ++k) idx.push_back(static_cast<GLuint>(f[k]));
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, r->buffers_[1]);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, idx.size() * sizeof(GLuint), idx.data(), GL_STATIC_DRAW);
    r->index_count_ = static_cast<GLsizei>(idx.size());
    glBindVertexArray(0);
    // Bounding sphere for the depth range.
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
    for (int i = 0; i < mesh.NumVertices(); ++i) {
      if (!mesh.positions[i].allFinite()) continue;
      lo = lo.cwiseMin(mesh.positions[i].cast<double>());
      hi = hi.cwiseMax(mesh.positions[i].cast<double>());
    }
    r->center_ = 0.5 * (lo + hi);
    r->radius_ = 0.5 * (hi - lo).norm();
    r->description_ = "gl (" + r->context_->Description() + ")";
    if (glGetError() != GL_NO_ERROR) {
      *why = "GL error while uploading the mesh";
      return nullptr;
    }
    return r;
  }

  std::string Name() const override { return description_; }

  AlignRender Render(const Camera& camera, int supersample) override {
    context_->MakeCurrent();
    const Camera rc = SupersampledCamera(camera, supersample);
    Resize(rc.width, rc.height);
    glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
    glViewport(0, 0, rc.width, rc.height);
    const float clear[4] = {0, 0, 0, -1};
    glClearBufferfv(GL_COLOR, 0, clear);
    glClear(GL_DEPTH_BUFFER_BIT);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDisable(GL_CULL_FACE);
    glUseProgram(program_);
    const Eigen::Matrix3f r = rc.RotationCamFromWorld().cast<float>();
    const Eigen::Vector3f t = rc.cam_from_world.topRightCorner<3, 1>().cast<float>();
    glUniformMatrix3fv(glGetUniformLocation(program_, "rot_cam_from_world"), 1, GL_FALSE, r.data());  // column-major
    glUniform3f(glGetUniformLocation(program_, "t_cam_from_world"), t.x(), t.y(), t.z());
    glUniform4f(glGetUniformLocation(program_, "intrinsics"), static_cast<float>(rc.fx), static_cast<float>(rc.fy),
                static_cast<float>(rc.cx), static_cast<float>(rc.cy));
    glUniform2f(glGetUniformLocation(program_, "size"), static_cast<float>(rc.width), static_cast<float>(rc.height));
    const double d = rc.CamFromWorld(center_).z();
    const double far_z = std::max(d + 1.05 * radius_, 1e-6);
    const double near_z = std::max(d - 1.05 * radius_, far_z * 1e-4);
    glUniform2f(glGetUniformLocation(program_, "depth_range"), static_cast<float>(near_z), static_cast<float>(far_z));
    glBindVertexArray(vao_);
    glDrawElements(GL_TRIANGLES, index_count_, GL_UNSIGNED_INT, nullptr);
    glBindVertexArray(0);
    AlignRender out;
    out.width = rc.width;
    out.height = rc.height;
    out.supersample = supersample;
    const std::size_t np = static_cast<std::size_t>(rc.width) * rc.height;
    pixels_.resize(np * 4);
    glReadBuffer(GL_COLOR_ATTACHMENT0);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadPixels(0, 0, rc.width, rc.height, GL_RGBA, GL_FLOAT, pixels_.data());
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    out.normal_cam.assign(np, Eigen::Vector3f::Zero());
    out.occlusion.assign(np, 0.0f);
    out.covered.assign(np, 0);
    for (std::size_t i = 0; i < np; ++i) {
      const float* p = &pixels_[4 * i];
      if (!(p[3] >= 0)) continue;
      out.normal_cam[i] = Eigen::Vector3f(p[0], p[1], p[2]);
      out.occlusion[i] = p[3];
      out.covered[i] = 1;
    }
    return out;
  }

 private:
  GlAlignRenderer() = default;

  void Resize(int w, int h) {
    if (w == width_ && h == height_ && fbo_) return;
    if (fbo_) {
      glDeleteFramebuffers(1, &fbo_);
      glDeleteTextures(1, &color_);
      glDeleteRenderbuffers(1, &depth_);
    }
    glGenTextures(1, &color_);
    glBindTexture(GL_TEXTURE_2D, color_);
    glTexStorage2D(GL_TEXTURE_2D, 1, GL_RGBA32F, w, h);
    glGenRenderbuffers(1, &depth_);
    glBindRenderbuffer(GL_RENDERBUFFER, depth_);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT32F, w, h);
    glGenFramebuffers(1, &fbo_);
    glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, color_, 0);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_);
    const GLenum draw = GL_COLOR_ATTACHMENT0;
    glDrawBuffers(1, &draw);
    GLINT_CHECK(glCheckFramebufferStatus(GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE);
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    width_ = w;
    height_ = h;
  }

  std::unique_ptr<GlContext> context_;
  GLuint program_ = 0, vao_ = 0, buffers_[3] = {0, 0, 0}, fbo_ = 0, color_ = 0, depth_ = 0;
  GLsizei index_count_ = 0;
  int width_ = 0, height_ = 0;
  Eigen::Vector3d center_ = Eigen::Vector3d::Zero();
  double radius_ = 1;
  std::string description_;
  std::vector<float> pixels_;
};

}  // namespace

std::unique_ptr<AlignRenderer> CreateGlAlignRenderer(const Mesh& mesh, const std::vector<float>& vertex_occlusion,
                                                     std::string* why) {
  GLINT_CHECK(static_cast<int>(vertex_occlusion.size()) == mesh.NumVertices());
  std::string local;
  return GlAlignRenderer::Create(mesh, vertex_occlusion, why ? why : &local);
}

std::unique_ptr<AlignRenderer> CreateAlignRenderer(Backend backend, const Mesh& mesh,
                                                   const std::vector<float>& vertex_occlusion, std::string* note) {
  if (backend == Backend::kCpu) return MakeCpuAlignRenderer(mesh, vertex_occlusion);
  std::string why;
  auto r = CreateGlAlignRenderer(mesh, vertex_occlusion, &why);
  if (r && backend == Backend::kAuto &&
      (r->Name().find("llvmpipe") != std::string::npos || r->Name().find("softpipe") != std::string::npos)) {
    // Measured (glint bench-align, docs/alignment.md): Mesa's software GL is several times slower
    // than the CPU rasteriser here, so auto takes GL only on hardware.
    if (note) *note = "GL is software (" + r->Name() + "): rendering on the CPU, which is faster there";
    return MakeCpuAlignRenderer(mesh, vertex_occlusion);
  }
  if (r) return r;
  if (backend == Backend::kGl) GLINT_THROW_INPUT("--renderer gl: no OpenGL 4.5 context through EGL: " << why);
  if (note) *note = "no OpenGL 4.5 context (" + why + "): rendering on the CPU";
  return MakeCpuAlignRenderer(mesh, vertex_occlusion);
}

}  // namespace glint::gpu
