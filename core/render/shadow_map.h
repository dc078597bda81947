#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/mesh/mesh.h"
#include "core/render/raster.h"

namespace glint {

struct ShadowMapOptions {
  int resolution = 1024;     // texels along the longer side of the mesh's light-space bounds
  double slope_bias = 1.6;   // bias per texel and unit tan(angle to the light)
  double constant_bias = 1.0;// bias in texels
  double max_bias = 12.0;    // cap, in texels
  void Check() const;
};

// Where a ShadowMap lies: orthographic along the light, texel (x, y) = ((u.p - x0) *
// scale, (v.p - y0) * scale) with integers at texel centres, depth w.p growing away
// from the light. Shared by the CPU map below and core/gpu's rasterised one.
struct ShadowMapFrame {
  Eigen::Vector3d u = Eigen::Vector3d::UnitX(), v = Eigen::Vector3d::UnitY(),
                  w = Eigen::Vector3d::UnitZ();  // light-space axes, world frame (w = -light direction)
  double x0 = 0, y0 = 0;      // world-unit offsets of texel 0 along u and v
  double scale = 1;           // texels per world unit
  double zmin = 0;            // least w.p over the mesh's finite vertices
  int width = 4, height = 4;  // texels

  // (texel x, texel y, w.p).
  Eigen::Vector3d LightSpace(const Eigen::Vector3d& p) const {
    return Eigen::Vector3d((u.dot(p) - x0) * scale, (v.dot(p) - y0) * scale, w.dot(p));
  }
  // Depth bias in world units for a surface with cosine n_dot_l to the light.
  double Bias(double n_dot_l, const ShadowMapOptions& options) const;
};

// The frame of the mesh's shadow map for a distant light (towards the light, world).
ShadowMapFrame MakeShadowMapFrame(const Mesh& mesh, const Eigen::Vector3d& light_dir_world,
                                  const ShadowMapOptions& options);

// A distant light's depth map over the mesh, rendered orthographically along the
// light direction. Depth grows away from the light.
class ShadowMap {
 public:
  ShadowMap(const Mesh& mesh, const Eigen::Vector3d& light_dir_world, const ShadowMapOptions& options = {});

  // True when a surface point with cosine n_dot_l to the light is occluded by the
  // mesh. 3x3 percentage-closer test: occluded when any tap occludes by more than
  // the bias (conservative, so the fit never takes a penumbra sample as lit).
  bool Occluded(const Eigen::Vector3d& p_world, double n_dot_l) const;
  // Fraction of the 3x3 taps that occlude (soft edge, for rendering).
  double Occlusion(const Eigen::Vector3d& p_world, double n_dot_l) const;

  double TexelSize() const { return 1.0 / frame_.scale; }
  const ShadowMapFrame& Frame() const { return frame_; }
  // The rasterised depth, w.p - (zmin - 1), +inf where empty (tests compare GL against
  // it); depth only: face and bary are empty.
  const GBuffer& Map() const { return map_; }

 private:
  ShadowMapOptions options_;
  ShadowMapFrame frame_;
  double zmin_offset_ = 0;  // zmin - 1: stored depths start at 1
  GBuffer map_;
};

}  // namespace glint
