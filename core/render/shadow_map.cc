#include "core/render/shadow_map.h"

#include <algorithm>
#include <cmath>

#include "core/util/error.h"
#include "core/util/parallel.h"

namespace glint {

void ShadowMapOptions::Check() const {
  GLINT_CHECK_INPUT(resolution >= 16 && resolution <= 16384, "shadow map: resolution must be in 16..16384");
  GLINT_CHECK_INPUT(slope_bias >= 0 && constant_bias >= 0 && max_bias >= constant_bias,
                    "shadow map: biases must be non-negative and max_bias >= constant_bias");
}

ShadowMapFrame MakeShadowMapFrame(const Mesh& mesh, const Eigen::Vector3d& light_dir_world,
                                  const ShadowMapOptions& options) {
  options.Check();
  ShadowMapFrame f;
  f.w = -light_dir_world.normalized();
  const Eigen::Vector3d helper = std::abs(f.w.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  f.u = f.w.cross(helper).normalized();
  f.v = f.w.cross(f.u);
  double xmin = 1e300, xmax = -1e300, ymin = 1e300, ymax = -1e300, zmin = 1e300;
  for (int i = 0; i < mesh.NumVertices(); ++i) {
    const Eigen::Vector3d p = mesh.positions[i].cast<double>();
    if (!p.allFinite()) continue;
    const double x = f.u.dot(p), y = f.v.dot(p), z = f.w.dot(p);
    xmin = std::min(xmin, x); xmax = std::max(xmax, x);
    ymin = std::min(ymin, y); ymax = std::max(ymax, y);
    zmin = std::min(zmin, z);
  }
  const double extent = std::max({xmax - xmin, ymax - ymin, 1e-12});
  f.scale = (options.resolution - 3) / extent;
  f.x0 = xmin - 1.0 / f.scale;
  f.y0 = ymin - 1.0 / f.scale;
  f.zmin = zmin;
  // Every vertex lands within [1, resolution - 2] texels; rounding in the ceil can ask
  // one texel more than the resolution, which the GL sampler's target does not have.
  f.width = std::clamp(static_cast<int>(std::ceil((xmax - f.x0) * f.scale)) + 2, 4, std::max(4, options.resolution));
  f.height = std::clamp(static_cast<int>(std::ceil((ymax - f.y0) * f.scale)) + 2, 4, std::max(4, options.resolution));
  return f;
}

double ShadowMapFrame::Bias(double n_dot_l, const ShadowMapOptions& options) const {
  const double c = std::clamp(std::abs(n_dot_l), 0.05, 1.0);
  const double tan_theta = std::sqrt(1.0 - c * c) / c;
  const double texels = std::min(options.max_bias, options.constant_bias + options.slope_bias * tan_theta);
  return texels / scale;
}

ShadowMap::ShadowMap(const Mesh& mesh, const Eigen::Vector3d& light_dir_world, const ShadowMapOptions& options)
    : options_(options), frame_(MakeShadowMapFrame(mesh, light_dir_world, options)) {
  const int n = mesh.NumVertices();
  std::vector<ScreenVertex> sv(n);
  ParallelFor(n, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      const Eigen::Vector3d p = mesh.positions[i].cast<double>();
      if (!p.allFinite()) continue;
      const Eigen::Vector3d q = frame_.LightSpace(p);
      sv[i] = {q.x(), q.y(), q.z() - frame_.zmin + 1.0, true};
    }
  }, 4096);
  map_ = Rasterize(sv, mesh.faces, frame_.width, frame_.height, /*perspective=*/false, RasterOutput::kDepth);
  zmin_offset_ = frame_.zmin - 1.0;
}

double ShadowMap::Occlusion(const Eigen::Vector3d& p_world, double n_dot_l) const {
  const Eigen::Vector3d q = frame_.LightSpace(p_world);
  const double depth = q.z() - zmin_offset_;
  const double bias = frame_.Bias(n_dot_l, options_);
  const int cx = static_cast<int>(std::lround(q.x()));
  const int cy = static_cast<int>(std::lround(q.y()));
  int occluded = 0, taps = 0;
  for (int dy = -1; dy <= 1; ++dy) {
    for (int dx = -1; dx <= 1; ++dx) {
      const int x = cx + dx, y = cy + dy;
      ++taps;
      if (x < 0 || y < 0 || x >= map_.width || y >= map_.height) continue;
      if (depth > map_.DepthAt(x, y) + bias) ++occluded;
    }
  }
  return static_cast<double>(occluded) / taps;
}

bool ShadowMap::Occluded(const Eigen::Vector3d& p_world, double n_dot_l) const {
  return Occlusion(p_world, n_dot_l) > 0.0;
}

}  // namespace glint
