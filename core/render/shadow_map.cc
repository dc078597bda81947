#include "core/render/shadow_map.h"

#include <algorithm>
#include <cmath>

#include "core/util/error.h"

namespace glint {

void ShadowMapOptions::Check() const {
  GLINT_CHECK_INPUT(resolution >= 16 && resolution <= 16384, "shadow map: resolution must be in 16..16384");
  GLINT_CHECK_INPUT(slope_bias >= 0 && constant_bias >= 0 && max_bias >= constant_bias,
                    "shadow map: biases must be non-negative and max_bias >= constant_bias");
}

ShadowMap::ShadowMap(const Mesh& mesh, const Eigen::Vector3d& light_dir_world, const ShadowMapOptions& options)
    : options_(options) {
  options_.Check();
  w_ = -light_dir_world.normalized();
  const Eigen::Vector3d helper = std::abs(w_.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  u_ = w_.cross(helper).normalized();
  v_ = w_.cross(u_);
  const int n = mesh.NumVertices();
  std::vector<ScreenVertex> sv(n);
  double xmin = 1e300, xmax = -1e300, ymin = 1e300, ymax = -1e300, zmin = 1e300;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d p = mesh.positions[i].cast<double>();
    if (!p.allFinite()) continue;
    const double x = u_.dot(p), y = v_.dot(p), z = w_.dot(p);
    xmin = std::min(xmin, x); xmax = std::max(xmax, x);
    ymin = std::min(ymin, y); ymax = std::max(ymax, y);
    zmin = std::min(zmin, z);
  }
  const double extent = std::max({xmax - xmin, ymax - ymin, 1e-12});
  scale_ = (options_.resolution - 3) / extent;
  x0_ = xmin - 1.0 / scale_;
  y0_ = ymin - 1.0 / scale_;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d p = mesh.positions[i].cast<double>();
    if (!p.allFinite()) continue;
    const Eigen::Vector3d q = LightSpace(p);
    sv[i] = {q.x(), q.y(), q.z() - zmin + 1.0, true};
  }
  const int w = std::max(4, static_cast<int>(std::ceil((xmax - x0_) * scale_)) + 2);
  const int h = std::max(4, static_cast<int>(std::ceil((ymax - y0_) * scale_)) + 2);
  map_ = Rasterize(sv, mesh.faces, w, h, /*perspective=*/false);
  zmin_offset_ = zmin - 1.0;
}

Eigen::Vector3d ShadowMap::LightSpace(const Eigen::Vector3d& p) const {
  return Eigen::Vector3d((u_.dot(p) - x0_) * scale_, (v_.dot(p) - y0_) * scale_, w_.dot(p));
}

double ShadowMap::Bias(double n_dot_l) const {
  const double c = std::clamp(std::abs(n_dot_l), 0.05, 1.0);
  const double tan_theta = std::sqrt(1.0 - c * c) / c;
  const double texels = std::min(options_.max_bias, options_.constant_bias + options_.slope_bias * tan_theta);
  return texels / scale_;
}

double ShadowMap::Occlusion(const Eigen::Vector3d& p_world, double n_dot_l) const {
  const Eigen::Vector3d q = LightSpace(p_world);
  const double depth = q.z() - zmin_offset_;
  const double bias = Bias(n_dot_l);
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
