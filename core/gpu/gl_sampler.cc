#include "core/gpu/gl_sampler.h"

#include <epoxy/gl.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>

#include "core/gpu/gl_program.h"
#include "core/gpu/shaders.h"
#include "core/render/renderer.h"
#include "core/render/shadow_map.h"
#include "core/util/error.h"
#include "core/util/parallel.h"

namespace glint::gpu {
namespace {

// Bits of the per-vertex record's info.z (sample_photo.comp).
constexpr int kVertexVisible = 1;
constexpr int kVertexFootprint = 2;     // the bilinear footprint lies in the image
constexpr int kVertexNormalFinite = 4;
constexpr int kVertexViewFinite = 8;

constexpr float kEmptyCameraDepth = 3.0e38f;  // camera depth map where no face is drawn
constexpr int kDispatchChunk = 64 * 4096;     // vertices per dispatch (no driver watchdog)

struct VertexRecord {
  float normal[4];
  float view[4];
  float weights[4];
  int32_t info[4];
};
static_assert(sizeof(VertexRecord) == 64, "matches sample_photo.comp's std430 Vertex");

struct ProbeRecord {
  int32_t x0, y0;
  float depth, tolerance;
};
static_assert(sizeof(ProbeRecord) == 16, "matches visibility.comp's std430 Probe");

// The shader prelude: version and the flag values of core/fit/samples.h and
// core/photo/photo.h, so the shaders never restate them.
std::string Prelude() {
  std::string s = "#version 450 core\n";
  auto def = [&](const char* name, int v, bool as_uint) {
    s += std::string("#define ") + name + " " + std::to_string(v) + (as_uint ? "u\n" : "\n");
  };
  def("FLAG_HIDDEN", kSampleHidden, true);
  def("FLAG_SHADOWED", kSampleShadowed, true);
  def("FLAG_GRAZING", kSampleGrazing, true);
  def("FLAG_HIGHLIGHT", kSampleHighlight, true);
  def("FLAG_SATURATED", kSampleSaturated, true);
  def("FLAG_BAD_PIXEL", kSampleBadPixel, true);
  def("PIXEL_SATURATED", kPixelSaturated, true);
  def("PIXEL_NONFINITE", kPixelNonFinite, true);
  def("VERTEX_VISIBLE", kVertexVisible, false);
  def("VERTEX_FOOTPRINT", kVertexFootprint, false);
  def("VERTEX_NORMAL_FINITE", kVertexNormalFinite, false);
  def("VERTEX_VIEW_FINITE", kVertexViewFinite, false);
  return s;
}

double CosDeg(double deg) { return std::cos(deg * M_PI / 180.0); }

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

void Uniform3(GLuint prog, const char* name, const Eigen::Vector3d& v) {
  glUniform3f(glGetUniformLocation(prog, name), static_cast<float>(v.x()), static_cast<float>(v.y()),
              static_cast<float>(v.z()));
}

void SetNearestClamp(GLuint tex) {
  glTextureParameteri(tex, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  glTextureParameteri(tex, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  glTextureParameteri(tex, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTextureParameteri(tex, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
}

}  // namespace

std::unique_ptr<GlSampler> GlSampler::Create(const GlContext* context, std::string* why) {
  std::string local;
  std::string& w = why ? *why : local;
  std::unique_ptr<GlSampler> s(new GlSampler());
  if (context) {
    s->context_ = context;
    s->context_->MakeCurrent();
  } else {
    s->own_context_ = GlContext::Create(&w);
    if (!s->own_context_) return nullptr;
    s->context_ = s->own_context_.get();
  }
  s->description_ = s->context_->Description();
  glGetIntegerv(GL_MAX_TEXTURE_SIZE, &s->max_texture_size_);
  const std::string pre = Prelude();
  s->shadow_program_ = LinkProgram({{GL_VERTEX_SHADER, pre + shaders::kShader_shadow_depth_vert},
                                    {GL_FRAGMENT_SHADER, pre + shaders::kShader_shadow_depth_frag}},
                                   "shadow map", &w);
  if (!s->shadow_program_) return nullptr;
  s->camera_program_ = LinkProgram({{GL_VERTEX_SHADER, pre + shaders::kShader_camera_depth_vert},
                                    {GL_FRAGMENT_SHADER, pre + shaders::kShader_camera_depth_frag}},
                                   "camera depth", &w);
  if (!s->camera_program_) return nullptr;
  s->visibility_program_ = LinkProgram({{GL_COMPUTE_SHADER, pre + shaders::kShader_visibility_comp}}, "visibility", &w);
  if (!s->visibility_program_) return nullptr;
  s->sample_program_ = LinkProgram({{GL_COMPUTE_SHADER, pre + shaders::kShader_sample_photo_comp}}, "sampling", &w);
  if (!s->sample_program_) return nullptr;
  GLuint bufs[6];
  glCreateBuffers(6, bufs);
  s->position_buffer_ = bufs[0];
  s->shadow_index_buffer_ = bufs[1];
  s->camera_index_buffer_ = bufs[2];
  s->vertex_buffer_ = bufs[3];
  s->rgb_buffer_ = bufs[4];
  s->flag_buffer_ = bufs[5];
  glCreateVertexArrays(1, &s->vao_);
  glEnableVertexArrayAttrib(s->vao_, 0);
  glVertexArrayAttribFormat(s->vao_, 0, 3, GL_FLOAT, GL_FALSE, 0);
  glVertexArrayAttribBinding(s->vao_, 0, 0);
  glVertexArrayVertexBuffer(s->vao_, 0, s->position_buffer_, 0, 3 * sizeof(float));
  if (glGetError() != GL_NO_ERROR) {
    w = "GL error while setting up the sampler";
    return nullptr;
  }
  return s;
}

GlSampler::~GlSampler() {
  if (!context_) return;
  MakeCurrent();
  const GLuint bufs[6] = {position_buffer_, shadow_index_buffer_, camera_index_buffer_,
                          vertex_buffer_,   rgb_buffer_,          flag_buffer_};
  glDeleteBuffers(6, bufs);
  if (vao_) glDeleteVertexArrays(1, &vao_);
  const GLuint fbos[2] = {shadow_fbo_, camera_fbo_};
  glDeleteFramebuffers(2, fbos);
  const GLuint tex[5] = {shadow_depth_, camera_color_, camera_depth_, photo_rgb_, photo_flags_};
  glDeleteTextures(5, tex);
  for (GLuint p : {shadow_program_, camera_program_, visibility_program_, sample_program_})
    if (p) glDeleteProgram(p);
}

bool GlSampler::Fits(int photo_width, int photo_height, const SamplerOptions& options) const {
  return photo_width <= max_texture_size_ && photo_height <= max_texture_size_ &&
         (!options.cast_shadows || options.shadow.resolution <= max_texture_size_);
}

void GlSampler::MakeCurrent() const {
  if (!context_->MakeCurrent()) throw std::runtime_error("gl sampler: its GL context cannot be made current");
}

void GlSampler::SetMesh(const Mesh& mesh, const Camera& camera) {
  camera.Check();
  GLINT_CHECK_INPUT(mesh.normals.size() == mesh.positions.size(), "gl sampler: the mesh has no normals");
  MakeCurrent();
  num_vertices_ = mesh.NumVertices();
  mesh_ = mesh;
  camera_ = camera;
  // Positions relative to the centre of their bounds, so float keeps the precision
  // of objects far from the world origin.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (const auto& p : mesh.positions) {
    if (!p.allFinite()) continue;
    lo = lo.cwiseMin(p.cast<double>());
    hi = hi.cwiseMax(p.cast<double>());
  }
  centre_ = lo.x() <= hi.x() ? Eigen::Vector3d(0.5 * (lo + hi)) : Eigen::Vector3d::Zero();
  radius_ = lo.x() <= hi.x() ? std::max(0.5 * (hi - lo).norm(), 1e-12) : 1.0;
  std::vector<float> pos(static_cast<std::size_t>(num_vertices_) * 3, 0.f);
  std::vector<uint8_t> finite(num_vertices_, 0);
  for (int i = 0; i < num_vertices_; ++i) {
    const Eigen::Vector3d p = mesh.positions[i].cast<double>();
    if (!p.allFinite()) continue;
    finite[i] = 1;
    for (int k = 0; k < 3; ++k) pos[3 * i + k] = static_cast<float>(p[k] - centre_[k]);
  }
  glNamedBufferData(position_buffer_, std::max<std::size_t>(pos.size(), 3) * sizeof(float), pos.data(), GL_STATIC_DRAW);
  std::vector<GLuint> idx;
  idx.reserve(mesh.faces.size() * 3);
  for (const auto& f : mesh.faces)
    if (finite[f[0]] && finite[f[1]] && finite[f[2]])
      for (int k = 0; k < 3; ++k) idx.push_back(static_cast<GLuint>(f[k]));
  glNamedBufferData(shadow_index_buffer_, std::max<std::size_t>(idx.size(), 3) * sizeof(GLuint), idx.data(),
                    GL_STATIC_DRAW);
  shadow_index_count_ = static_cast<int>(idx.size());
  camera_index_count_ = 0;
  has_mesh_ = true;
  has_geometry_ = false;
}

void GlSampler::EnsureShadowTarget(int resolution) {
  if (resolution == shadow_resolution_ && shadow_fbo_) return;
  if (shadow_fbo_) {
    glDeleteFramebuffers(1, &shadow_fbo_);
    glDeleteTextures(1, &shadow_depth_);
  }
  glCreateTextures(GL_TEXTURE_2D, 1, &shadow_depth_);
  glTextureStorage2D(shadow_depth_, 1, GL_DEPTH_COMPONENT32F, resolution, resolution);
  SetNearestClamp(shadow_depth_);
  glCreateFramebuffers(1, &shadow_fbo_);
  glNamedFramebufferTexture(shadow_fbo_, GL_DEPTH_ATTACHMENT, shadow_depth_, 0);
  glNamedFramebufferDrawBuffer(shadow_fbo_, GL_NONE);
  glNamedFramebufferReadBuffer(shadow_fbo_, GL_NONE);
  GLINT_CHECK(glCheckNamedFramebufferStatus(shadow_fbo_, GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE);
  shadow_resolution_ = resolution;
}

void GlSampler::EnsureCameraTarget(int width, int height) {
  if (width == camera_width_ && height == camera_height_ && camera_fbo_) return;
  if (camera_fbo_) {
    glDeleteFramebuffers(1, &camera_fbo_);
    glDeleteTextures(1, &camera_color_);
    glDeleteTextures(1, &camera_depth_);
  }
  glCreateTextures(GL_TEXTURE_2D, 1, &camera_color_);
  glTextureStorage2D(camera_color_, 1, GL_R32F, width, height);
  SetNearestClamp(camera_color_);
  glCreateTextures(GL_TEXTURE_2D, 1, &camera_depth_);
  glTextureStorage2D(camera_depth_, 1, GL_DEPTH_COMPONENT32F, width, height);
  glCreateFramebuffers(1, &camera_fbo_);
  glNamedFramebufferTexture(camera_fbo_, GL_COLOR_ATTACHMENT0, camera_color_, 0);
  glNamedFramebufferTexture(camera_fbo_, GL_DEPTH_ATTACHMENT, camera_depth_, 0);
  glNamedFramebufferDrawBuffer(camera_fbo_, GL_COLOR_ATTACHMENT0);
  GLINT_CHECK(glCheckNamedFramebufferStatus(camera_fbo_, GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE);
  camera_width_ = width;
  camera_height_ = height;
}

void GlSampler::EnsurePhotoTextures(int width, int height) {
  if (width == photo_width_ && height == photo_height_ && photo_rgb_) return;
  if (photo_rgb_) {
    glDeleteTextures(1, &photo_rgb_);
    glDeleteTextures(1, &photo_flags_);
  }
  glCreateTextures(GL_TEXTURE_2D, 1, &photo_rgb_);
  glTextureStorage2D(photo_rgb_, 1, GL_RGB32F, width, height);
  SetNearestClamp(photo_rgb_);
  glCreateTextures(GL_TEXTURE_2D, 1, &photo_flags_);
  glTextureStorage2D(photo_flags_, 1, GL_R8UI, width, height);
  SetNearestClamp(photo_flags_);
  photo_width_ = width;
  photo_height_ = height;
}

VertexGeometry GlSampler::ComputeVertexGeometry(const SamplerOptions& options) {
  GLINT_CHECK(has_mesh_);
  options.Check();
  MakeCurrent();
  // The projection, normals, view directions and tolerances are the CPU's own
  // (double, core/fit/sampler.cc); the z-buffer and the depth test run on GL.
  const std::vector<ScreenVertex> sv = ProjectVertices(mesh_, camera_);
  std::vector<DepthProbe> probes;
  VertexGeometry g = ProjectVertexGeometry(mesh_, camera_, sv, options, &probes);
  const int n = num_vertices_;
  // Faces the CPU rasteriser draws: all three vertices projected (in front of a
  // pinhole camera, finite).
  std::vector<GLuint> idx;
  idx.reserve(mesh_.faces.size() * 3);
  double zlo = 1e300, zhi = -1e300;
  for (const auto& f : mesh_.faces) {
    if (!sv[f[0]].ok || !sv[f[1]].ok || !sv[f[2]].ok) continue;
    for (int k = 0; k < 3; ++k) {
      idx.push_back(static_cast<GLuint>(f[k]));
      zlo = std::min(zlo, sv[f[k]].z);
      zhi = std::max(zhi, sv[f[k]].z);
    }
  }
  glNamedBufferData(camera_index_buffer_, std::max<std::size_t>(idx.size(), 3) * sizeof(GLuint), idx.data(),
                    GL_STATIC_DRAW);
  camera_index_count_ = static_cast<int>(idx.size());
  const bool perspective = camera_.model == CameraModel::kPinhole;
  double near_z = 0, far_z = 1;
  if (zlo <= zhi) {
    const double span = std::max(zhi - zlo, 1e-9 * std::max(1.0, std::abs(zhi)));
    if (perspective) {
      // Nothing drawn is nearer than zlo (> 0): no face is clipped.
      near_z = 0.5 * zlo;
      far_z = zhi + 0.25 * span + zlo;
    } else {
      near_z = zlo - 0.25 * span;
      far_z = zhi + 0.25 * span;
    }
  }
  EnsureCameraTarget(camera_.width, camera_.height);
  glBindFramebuffer(GL_FRAMEBUFFER, camera_fbo_);
  glViewport(0, 0, camera_.width, camera_.height);
  glDisable(GL_SCISSOR_TEST);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDepthMask(GL_TRUE);
  glDisable(GL_CULL_FACE);
  glDisable(GL_BLEND);
  const float empty[4] = {kEmptyCameraDepth, 0, 0, 0};
  const float one = 1.0f;
  glClearNamedFramebufferfv(camera_fbo_, GL_COLOR, 0, empty);
  glClearNamedFramebufferfv(camera_fbo_, GL_DEPTH, 0, &one);
  glUseProgram(camera_program_);
  const Eigen::Matrix3d r = camera_.RotationCamFromWorld();
  const Eigen::Matrix3f rf = r.cast<float>();
  const Eigen::Vector3d t_cam = camera_.CamFromWorld(centre_);
  glUniformMatrix3fv(glGetUniformLocation(camera_program_, "rot_cam_from_world"), 1, GL_FALSE, rf.data());
  Uniform3(camera_program_, "t_cam", t_cam);
  glUniform1i(glGetUniformLocation(camera_program_, "perspective"), perspective ? 1 : 0);
  if (perspective)
    glUniform4f(glGetUniformLocation(camera_program_, "intrinsics"), static_cast<float>(camera_.fx),
                static_cast<float>(camera_.fy), static_cast<float>(camera_.cx), static_cast<float>(camera_.cy));
  else
    glUniform4f(glGetUniformLocation(camera_program_, "intrinsics"), static_cast<float>(camera_.pixels_per_unit),
                static_cast<float>(camera_.pixels_per_unit), static_cast<float>(camera_.cx),
                static_cast<float>(camera_.cy));
  glUniform2f(glGetUniformLocation(camera_program_, "size"), static_cast<float>(camera_.width),
              static_cast<float>(camera_.height));
  glUniform2f(glGetUniformLocation(camera_program_, "depth_range"), static_cast<float>(near_z),
              static_cast<float>(far_z));
  glBindVertexArray(vao_);
  glVertexArrayElementBuffer(vao_, camera_index_buffer_);
  glDrawElements(GL_TRIANGLES, camera_index_count_, GL_UNSIGNED_INT, nullptr);
  glBindVertexArray(0);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  // The depth test of every vertex.
  std::vector<ProbeRecord> pr(n);
  for (int i = 0; i < n; ++i)
    pr[i] = {probes[i].x0, probes[i].y0, static_cast<float>(probes[i].depth), static_cast<float>(probes[i].tolerance)};
  GLuint bufs[2];
  glCreateBuffers(2, bufs);
  glNamedBufferData(bufs[0], std::max<std::size_t>(pr.size(), 1) * sizeof(ProbeRecord), pr.data(), GL_STATIC_DRAW);
  glNamedBufferData(bufs[1], std::max<std::size_t>(n, 1) * sizeof(uint32_t), nullptr, GL_DYNAMIC_READ);
  glUseProgram(visibility_program_);
  glUniform1ui(glGetUniformLocation(visibility_program_, "num_vertices"), static_cast<GLuint>(n));
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, bufs[0]);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, bufs[1]);
  glBindTextureUnit(0, camera_color_);
  const GLint offset_loc = glGetUniformLocation(visibility_program_, "vertex_offset");
  for (int first = 0; first < n; first += kDispatchChunk) {
    glUniform1ui(offset_loc, static_cast<GLuint>(first));
    glDispatchCompute(static_cast<GLuint>((std::min(kDispatchChunk, n - first) + 63) / 64), 1, 1);
  }
  glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
  std::vector<uint32_t> vis(n);
  glGetNamedBufferSubData(bufs[1], 0, static_cast<GLsizeiptr>(n) * sizeof(uint32_t), vis.data());
  glBindTextureUnit(0, 0);
  glDeleteBuffers(2, bufs);
  for (int i = 0; i < n; ++i) g.visible[i] = vis[i] ? 1 : 0;
  if (glGetError() != GL_NO_ERROR) throw std::runtime_error("gl sampler: GL error while computing visibility");
  return g;
}

void GlSampler::SetGeometry(const VertexGeometry& geom) {
  GLINT_CHECK(has_mesh_ && geom.NumVertices() == num_vertices_);
  MakeCurrent();
  std::vector<VertexRecord> rec(num_vertices_);
  ParallelFor(num_vertices_, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      VertexRecord& r = rec[i];
      const Eigen::Vector3d& n = geom.normal_world[i];
      const Eigen::Vector3d& v = geom.view_dir_world[i];
      int bits = 0;
      if (geom.visible[i]) bits |= kVertexVisible;
      if (n.allFinite()) bits |= kVertexNormalFinite;
      if (v.allFinite()) bits |= kVertexViewFinite;
      for (int k = 0; k < 3; ++k) {
        r.normal[k] = n.allFinite() ? static_cast<float>(n[k]) : 0.f;
        r.view[k] = v.allFinite() ? static_cast<float>(v[k]) : 0.f;
      }
      r.normal[3] = r.view[3] = 0.f;
      const std::optional<BilinearFootprint> fp = BilinearFootprintAt(camera_.width, camera_.height, geom.pixel[i]);
      r.info[0] = r.info[1] = 0;
      for (int k = 0; k < 4; ++k) r.weights[k] = 0.f;
      if (fp) {
        bits |= kVertexFootprint;
        r.info[0] = fp->x0;
        r.info[1] = fp->y0;
        for (int k = 0; k < 4; ++k) r.weights[k] = fp->weight[k];
      }
      r.info[2] = bits;
      r.info[3] = 0;
    }
  });
  glNamedBufferData(vertex_buffer_, std::max<std::size_t>(rec.size(), 1) * sizeof(VertexRecord), rec.data(),
                    GL_STATIC_DRAW);
  glNamedBufferData(rgb_buffer_, std::max<std::size_t>(num_vertices_, 1) * 3 * sizeof(float), nullptr,
                    GL_DYNAMIC_READ);
  glNamedBufferData(flag_buffer_, std::max<std::size_t>(num_vertices_, 1) * sizeof(uint32_t), nullptr,
                    GL_DYNAMIC_READ);
  has_geometry_ = true;
}

PhotoSamples GlSampler::SamplePhoto(const Photo& given, const LightSpec& light, const SamplerOptions& options) {
  GLINT_CHECK(has_geometry_);
  // The textures take the whole photo as float RGB and flags.
  const Photo converted = ConvertedPhoto(given);
  const Photo& photo = converted;
  options.Check();
  PhotoSamples ps = BeginPhotoSamples(camera_, photo, light, num_vertices_);
  if (!Fits(photo.width(), photo.height(), options))
    throw std::runtime_error("gl sampler: " + ps.name + " or its shadow map exceeds GL_MAX_TEXTURE_SIZE " +
                             std::to_string(max_texture_size_));
  GLINT_CHECK(photo.rgb.type() == CV_32FC3 && photo.unusable.type() == CV_8U && photo.unusable.size() == photo.rgb.size());
  MakeCurrent();
  timing_s_ = GlSampleTiming{};
  auto finish_part = [&](double* slot, Clock::time_point t0) {
    if (timing_) glFinish();
    *slot = Since(t0);
  };
  const int n = num_vertices_;
  // 1. The shadow map: the frame on the CPU (shared with ShadowMap), the raster on GL.
  auto t0 = Clock::now();
  ShadowMapFrame frame;
  if (options.cast_shadows) frame = MakeShadowMapFrame(mesh_, ps.light_dir_world, options.shadow);
  finish_part(&timing_s_.frame_s, t0);
  // Stored depth (w.p - zmin) * depth_scale lies in [0, 0.5]: w.p - zmin <= 2 radius.
  const double depth_scale = 1.0 / (4.0 * radius_);
  const Eigen::Vector3d sx = frame.u * frame.scale, sy = frame.v * frame.scale, sz = frame.w * depth_scale;
  const Eigen::Vector3d offset((frame.u.dot(centre_) - frame.x0) * frame.scale,
                               (frame.v.dot(centre_) - frame.y0) * frame.scale,
                               (frame.w.dot(centre_) - frame.zmin) * depth_scale);
  // 2. The photo's textures.
  t0 = Clock::now();
  EnsurePhotoTextures(photo.width(), photo.height());
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  glPixelStorei(GL_UNPACK_ROW_LENGTH, static_cast<GLint>(photo.rgb.step[0] / photo.rgb.elemSize()));
  glTextureSubImage2D(photo_rgb_, 0, 0, 0, photo.width(), photo.height(), GL_RGB, GL_FLOAT, photo.rgb.data);
  glPixelStorei(GL_UNPACK_ROW_LENGTH, static_cast<GLint>(photo.unusable.step[0]));
  glTextureSubImage2D(photo_flags_, 0, 0, 0, photo.width(), photo.height(), GL_RED_INTEGER, GL_UNSIGNED_BYTE,
                      photo.unusable.data);
  glPixelStorei(GL_UNPACK_ROW_LENGTH, 0);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  finish_part(&timing_s_.upload_s, t0);
  // 3. Rasterise the shadow map.
  t0 = Clock::now();
  if (options.cast_shadows) {
    EnsureShadowTarget(options.shadow.resolution);
    GLINT_CHECK(frame.width <= shadow_resolution_ && frame.height <= shadow_resolution_);
    glBindFramebuffer(GL_FRAMEBUFFER, shadow_fbo_);
    glViewport(0, 0, frame.width, frame.height);
    glDisable(GL_SCISSOR_TEST);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDepthMask(GL_TRUE);
    glDisable(GL_CULL_FACE);  // both windings, as the CPU rasteriser
    glDisable(GL_BLEND);
    const float one = 1.0f;
    glClearNamedFramebufferfv(shadow_fbo_, GL_DEPTH, 0, &one);
    glUseProgram(shadow_program_);
    Uniform3(shadow_program_, "shadow_x", sx);
    Uniform3(shadow_program_, "shadow_y", sy);
    Uniform3(shadow_program_, "shadow_z", sz);
    Uniform3(shadow_program_, "shadow_offset", offset);
    glUniform2f(glGetUniformLocation(shadow_program_, "size"), static_cast<float>(frame.width),
                static_cast<float>(frame.height));
    glBindVertexArray(vao_);
    glVertexArrayElementBuffer(vao_, shadow_index_buffer_);
    glDrawElements(GL_TRIANGLES, shadow_index_count_, GL_UNSIGNED_INT, nullptr);
    glBindVertexArray(0);
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    shadow_width_ = frame.width;
    shadow_height_ = frame.height;
    depth_scale_ = depth_scale;
    zmin_ = frame.zmin;
  } else {
    shadow_width_ = shadow_height_ = 0;
  }
  finish_part(&timing_s_.shadow_s, t0);
  // 4. One invocation per vertex: flags and the bilinear read.
  t0 = Clock::now();
  const GLuint prog = sample_program_;
  glUseProgram(prog);
  auto u = [&](const char* name) { return glGetUniformLocation(prog, name); };
  glUniform1ui(u("num_vertices"), static_cast<GLuint>(n));
  Uniform3(prog, "light_dir", ps.light_dir_world);
  if (light.IsNear()) {
    const Eigen::Vector3d rel = *light.position_world - centre_;
    glUniform4f(u("lamp"), static_cast<float>(rel.x()), static_cast<float>(rel.y()), static_cast<float>(rel.z()), 1.f);
  } else {
    glUniform4f(u("lamp"), 0.f, 0.f, 0.f, 0.f);
  }
  glUniform1f(u("cos_light"), static_cast<float>(CosDeg(options.grazing_light_deg)));
  glUniform1f(u("cos_highlight"), static_cast<float>(CosDeg(options.highlight_deg)));
  glUniform1i(u("cast_shadows"), options.cast_shadows ? 1 : 0);
  Uniform3(prog, "shadow_x", sx);
  Uniform3(prog, "shadow_y", sy);
  Uniform3(prog, "shadow_z", sz);
  Uniform3(prog, "shadow_offset", offset);
  glUniform2i(u("shadow_size"), frame.width, frame.height);
  glUniform3f(u("shadow_bias"), static_cast<float>(options.shadow.constant_bias),
              static_cast<float>(options.shadow.slope_bias), static_cast<float>(options.shadow.max_bias));
  glUniform1f(u("depth_per_texel"), static_cast<float>(depth_scale / frame.scale));
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, position_buffer_);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, vertex_buffer_);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, rgb_buffer_);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 3, flag_buffer_);
  // Without cast shadows the shadow unit is bound but never read.
  EnsureShadowTarget(options.cast_shadows ? options.shadow.resolution : std::max(shadow_resolution_, 16));
  glBindTextureUnit(0, shadow_depth_);
  glBindTextureUnit(1, photo_rgb_);
  glBindTextureUnit(2, photo_flags_);
  const GLint offset_loc = u("vertex_offset");
  for (int first = 0; first < n; first += kDispatchChunk) {
    glUniform1ui(offset_loc, static_cast<GLuint>(first));
    const int count = std::min(kDispatchChunk, n - first);
    glDispatchCompute(static_cast<GLuint>((count + 63) / 64), 1, 1);
  }
  glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
  finish_part(&timing_s_.sample_s, t0);
  // 5. Back to the CPU.
  t0 = Clock::now();
  static_assert(sizeof(Eigen::Vector3f) == 3 * sizeof(float), "packed colours");
  glGetNamedBufferSubData(rgb_buffer_, 0, static_cast<GLsizeiptr>(n) * 3 * sizeof(float), ps.rgb.data());
  std::vector<uint32_t> flags(n);
  glGetNamedBufferSubData(flag_buffer_, 0, static_cast<GLsizeiptr>(n) * sizeof(uint32_t), flags.data());
  for (int i = 0; i < n; ++i) ps.flags[i] = static_cast<uint8_t>(flags[i]);
  for (int k = 0; k < 4; ++k) glBindTextureUnit(k, 0);
  // A near lamp's per-vertex light: the CPU sampler's values (core/fit/sampler.cc).
  if (light.IsNear()) {
    ps.near_lamp = NearLamp{*light.position_world, light.reference_distance};
    ps.near_dir_world.resize(n);
    ps.near_falloff.resize(n);
    for (int i = 0; i < n; ++i)
      NearLightAt(*ps.near_lamp, ps.light_dir_world, mesh_.positions[i].cast<double>(), &ps.near_dir_world[i],
                  &ps.near_falloff[i]);
  }
  timing_s_.readback_s = Since(t0);
  if (glGetError() != GL_NO_ERROR) throw std::runtime_error("gl sampler: GL error while sampling " + ps.name);
  return ps;
}

GBuffer GlSampler::ReadShadowMap() {
  GBuffer g;
  if (shadow_width_ == 0) return g;
  MakeCurrent();
  g.width = shadow_width_;
  g.height = shadow_height_;
  std::vector<float> all(static_cast<std::size_t>(shadow_resolution_) * shadow_resolution_);
  glGetTextureImage(shadow_depth_, 0, GL_DEPTH_COMPONENT, GL_FLOAT, static_cast<GLsizei>(all.size() * sizeof(float)),
                    all.data());
  g.depth.assign(static_cast<std::size_t>(g.width) * g.height, std::numeric_limits<float>::infinity());
  g.face.assign(g.depth.size(), -1);
  g.bary.assign(g.depth.size(), Eigen::Vector2f::Zero());
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x) {
      const float d = all[static_cast<std::size_t>(y) * shadow_resolution_ + x];
      if (d >= 1.0f) continue;
      const std::size_t i = static_cast<std::size_t>(y) * g.width + x;
      g.depth[i] = static_cast<float>(d / depth_scale_ + 1.0);
      g.face[i] = 0;  // covered (which face is not kept)
    }
  return g;
}

}  // namespace glint::gpu
