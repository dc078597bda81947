#pragma once
#include "core/camera/camera.h"
#include "core/fit/samples.h"
#include "core/lights/lights.h"
#include "core/mesh/mesh.h"
#include "core/photo/photo.h"
#include "core/render/shadow_map.h"

namespace glint {

struct SamplerOptions {
  double grazing_view_deg = 80.0;   // vertices seen beyond this angle(N, E) are grazing: sampled, and the shared
                                    // model weighs their samples down (SharedLobeOptions::grazing_view_deg)
  // Vertices seen beyond this angle(N, E) are not sampled: at the silhouette the 2x2
  // bilinear footprint straddles the object's edge (the depth test drops most of them
  // anyway). Between grazing_view_deg and this the pixel's footprint on the surface is
  // up to 1 / cos(88 deg) = 29 times longer: the samples are kept, with the weight the
  // shared model gives them, so that no vertex the camera sees renders black.
  double max_view_deg = 88.0;
  double grazing_light_deg = 82.0;  // samples with angle(N, L) above this are grazing
  double highlight_deg = 20.0;      // angle(R, E) below this marks a highlight (seed's diffuse step)
  // Visibility: a vertex is seen when the camera depth at each of its bilinear taps
  // is within this many pixel footprints (times 1 + tan of the view angle) of its own.
  double depth_tolerance_px = 1.5;
  bool cast_shadows = true;         // test cast shadows with a shadow map per photo
  ShadowMapOptions shadow;          // for the cast-shadow test
  void Check() const;
};

// Projects every vertex and decides its camera visibility (depth test against the
// rasterised mesh, grazing view, image bounds).
VertexGeometry ComputeVertexGeometry(const Mesh& mesh, const Camera& camera, const SamplerOptions& options);

// ComputeVertexGeometry's two halves, so core/gpu can test against its own rasterised
// depth map. A vertex is visible when each of the camera depths at pixels (x0, y0) ..
// (x0 + 1, y0 + 1) is within `tolerance` of `depth`.
struct DepthProbe {
  int x0 = 0, y0 = 0;     // top-left pixel of the 2x2 footprint
  double depth = 0;       // the vertex's own depth along the view axis
  double tolerance = -1;  // world units; < 0: not visible whatever the depth map says
};
// Normals, view directions and pixels of every vertex (`visible` all 0) and one probe
// per vertex. `screen` = ProjectVertices(mesh, camera) (core/render/renderer.h).
VertexGeometry ProjectVertexGeometry(const Mesh& mesh, const Camera& camera, const std::vector<ScreenVertex>& screen,
                                     const SamplerOptions& options, std::vector<DepthProbe>* probes);

// SamplePhoto's checks and header, shared with core/gpu's sampler: InputError (naming
// `light.photo_path`) when the photo's size differs from the camera's or the light is
// unusable; else the name, light direction and colour, and zeroed per-vertex arrays.
PhotoSamples BeginPhotoSamples(const Camera& camera, const Photo& photo, const LightSpec& light, int num_vertices);

// Samples one photo at every vertex (bilinear), with flags. The photo must have the
// camera's size (InputError otherwise, naming `light.photo_path`).
PhotoSamples SamplePhoto(const Mesh& mesh, const Camera& camera, const VertexGeometry& geom, const Photo& photo,
                         const LightSpec& light, const SamplerOptions& options);

}  // namespace glint
