#include "core/model/phong.h"

namespace glint {

PhongParams PhongParams::FromAlbedo(const Eigen::Vector3d& albedo, double ks, double shininess) {
  PhongParams p;
  p.kd = std::max(0.0, albedo.maxCoeff());
  p.color = p.kd > 0 ? Eigen::Vector3d(albedo.cwiseMax(0.0) / p.kd) : Eigen::Vector3d::Ones();
  p.ks = std::max(0.0, ks);
  p.shininess = std::clamp(shininess, kMinShininess, kMaxShininess);
  return p;
}

}  // namespace glint
