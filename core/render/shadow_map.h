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

  double TexelSize() const { return 1.0 / scale_; }

 private:
  Eigen::Vector3d LightSpace(const Eigen::Vector3d& p) const;
  double Bias(double n_dot_l) const;

  ShadowMapOptions options_;
  Eigen::Vector3d u_, v_, w_;  // w = -light direction (depth axis)
  double x0_ = 0, y0_ = 0, scale_ = 1;
  double zmin_offset_ = 0;
  GBuffer map_;
};

}  // namespace glint
