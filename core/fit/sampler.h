#pragma once
#include "core/camera/camera.h"
#include "core/fit/samples.h"
#include "core/lights/lights.h"
#include "core/mesh/mesh.h"
#include "core/photo/photo.h"
#include "core/render/shadow_map.h"

namespace glint {

struct SamplerOptions {
  double grazing_view_deg = 80.0;   // samples with angle(N, E) above this are grazing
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

// Samples one photo at every vertex (bilinear), with flags. The photo must have the
// camera's size (InputError otherwise, naming `light.photo_path`).
PhotoSamples SamplePhoto(const Mesh& mesh, const Camera& camera, const VertexGeometry& geom, const Photo& photo,
                         const LightSpec& light, const SamplerOptions& options);

}  // namespace glint
