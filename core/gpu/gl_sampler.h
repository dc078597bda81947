#pragma once
// Per-photo sampling on the GPU: the GL twin of core/fit/sampler.h. Per photo the
// light's shadow map is rasterised into a depth texture (an FBO, no window; the frame,
// resolution, bias and 3x3 percentage-closer test of core/render/shadow_map.h), the
// photo is uploaded as float and flag textures, and one compute invocation per vertex
// tests the cast shadow, sets the grazing / highlight / saturated / bad-pixel flags as
// glint::SamplePhoto does and reads the photo bilinearly. Once per session the camera
// depth map is rasterised the same way for the visibility of glint::ComputeVertexGeometry.
// Held equal to the CPU by tests/core/gpu/gl_sampler_test.cc.
#include <memory>
#include <string>
#include <vector>

#include "core/camera/camera.h"
#include "core/fit/sampler.h"
#include "core/fit/samples.h"
#include "core/gpu/gl_context.h"
#include "core/lights/lights.h"
#include "core/mesh/mesh.h"
#include "core/photo/photo.h"

namespace glint::gpu {

// Wall seconds of the parts of the last GlSampler::SamplePhoto (glFinish between them
// only when GlSampler::SetTiming(true): benchmarks).
struct GlSampleTiming {
  double frame_s = 0;     // the shadow map's light-space frame (CPU, over the vertices)
  double upload_s = 0;    // the photo's textures
  double shadow_s = 0;    // rasterising the shadow map
  double sample_s = 0;    // the compute pass
  double readback_s = 0;  // PhotoSamples back to the CPU
};

class GlSampler {
 public:
  // On `context` (borrowed: current on the calling thread, outliving the sampler; the
  // GL fit backend passes its own) or, when nullptr, on a context of its own. nullptr
  // and *why when no context can be made or a shader does not compile.
  static std::unique_ptr<GlSampler> Create(const GlContext* context, std::string* why);
  ~GlSampler();
  GlSampler(const GlSampler&) = delete;
  GlSampler& operator=(const GlSampler&) = delete;

  // GL_VERSION and GL_RENDERER of the context.
  const std::string& Description() const { return description_; }

  // Uploads the mesh's positions and faces (faces with a non-finite vertex are not
  // drawn) and keeps the camera. Drops the vertex geometry.
  void SetMesh(const Mesh& mesh, const Camera& camera);
  // glint::ComputeVertexGeometry of the mesh set last, with the camera depth map
  // rasterised on GL and the depth test in a compute shader.
  VertexGeometry ComputeVertexGeometry(const SamplerOptions& options);
  // Uploads the session's vertex geometry (normals, view directions, bilinear
  // footprints, visibility) of the mesh set last.
  void SetGeometry(const VertexGeometry& geom);
  bool Ready() const { return has_geometry_; }

  // Whether a photo of this size and the shadow map of `options` fit the GL limits
  // (GL_MAX_TEXTURE_SIZE); the GL fit backend samples on the CPU when not.
  bool Fits(int photo_width, int photo_height, const SamplerOptions& options) const;

  // glint::SamplePhoto on the mesh and geometry set last: the same InputErrors (photo
  // size, light), the same flags and colours within the parity test's tolerance.
  PhotoSamples SamplePhoto(const Photo& photo, const LightSpec& light, const SamplerOptions& options);

  // Benchmarks: glFinish after each part of SamplePhoto so LastTiming() splits it.
  void SetTiming(bool on) { timing_ = on; }
  const GlSampleTiming& LastTiming() const { return timing_s_; }

  // Tests: the last SamplePhoto's shadow map read back in the CPU map's units
  // (ShadowMap::Map(): w.p - zmin + 1, +inf where empty); empty without cast shadows.
  GBuffer ReadShadowMap();

 private:
  GlSampler() = default;
  void MakeCurrent() const;
  void EnsureShadowTarget(int resolution);
  void EnsureCameraTarget(int width, int height);
  void EnsurePhotoTextures(int width, int height);

  std::unique_ptr<GlContext> own_context_;
  const GlContext* context_ = nullptr;
  std::string description_;
  unsigned shadow_program_ = 0, camera_program_ = 0, visibility_program_ = 0, sample_program_ = 0;
  unsigned vao_ = 0;
  unsigned position_buffer_ = 0;       // vec3 per vertex, relative to centre_ (VBO and SSBO)
  unsigned shadow_index_buffer_ = 0;   // faces with three finite vertices
  unsigned camera_index_buffer_ = 0;   // faces with three vertices in front of the camera
  unsigned vertex_buffer_ = 0;         // per-vertex records of the geometry
  unsigned rgb_buffer_ = 0, flag_buffer_ = 0;
  unsigned shadow_fbo_ = 0, shadow_depth_ = 0;
  unsigned camera_fbo_ = 0, camera_color_ = 0, camera_depth_ = 0;
  unsigned photo_rgb_ = 0, photo_flags_ = 0;
  int shadow_resolution_ = 0, camera_width_ = 0, camera_height_ = 0, photo_width_ = 0, photo_height_ = 0;
  int shadow_index_count_ = 0, camera_index_count_ = 0;
  Mesh mesh_;  // the last SetMesh's (the shadow map's frame and the projection are computed on it)
  Camera camera_;
  Eigen::Vector3d centre_ = Eigen::Vector3d::Zero();
  double radius_ = 1;  // of the finite positions around centre_
  int num_vertices_ = 0;
  int max_texture_size_ = 0;  // GL_MAX_TEXTURE_SIZE
  bool has_mesh_ = false, has_geometry_ = false;
  // The last shadow map, for ReadShadowMap.
  int shadow_width_ = 0, shadow_height_ = 0;
  double depth_scale_ = 1, zmin_ = 0;
  bool timing_ = false;
  GlSampleTiming timing_s_;
};

}  // namespace glint::gpu
