#include "core/lights/lights.h"

#include <cmath>

#include "core/util/error.h"

namespace glint {

Eigen::Vector3d ValidateLightDir(const Eigen::Vector3d& d, const std::string& what) {
  GLINT_CHECK_INPUT(d.allFinite(), what << ": light direction is not finite (" << d.transpose() << ")");
  const double n = d.norm();
  GLINT_CHECK_INPUT(n > 1e-9, what << ": light direction is zero");
  const Eigen::Vector3d u = d / n;
  GLINT_CHECK_INPUT(u.z() >= -1e-9, what << ": light direction (" << u.transpose()
                                         << ") is below the horizon (z < 0 in the RTI frame)");
  return u;
}

void ValidateLightSpec(const LightSpec& light, const std::string& what) {
  GLINT_CHECK_INPUT(std::isfinite(light.intensity) && light.intensity > 0,
                    what << ": light intensity must be positive and finite (got " << light.intensity << ")");
  GLINT_CHECK_INPUT(light.color.allFinite() && (light.color.array() >= 0).all() && light.color.maxCoeff() > 0,
                    what << ": light colour must be finite, non-negative and not black");
  if (light.position_world) {
    GLINT_CHECK_INPUT(light.position_world->allFinite(),
                      what << ": lamp position is not finite (" << light.position_world->transpose() << ")");
    GLINT_CHECK_INPUT(std::isfinite(light.reference_distance) && light.reference_distance > 0,
                      what << ": lamp reference distance must be positive and finite (got " << light.reference_distance
                           << ")");
  }
}

LightAtPoint LightAt(const LightSpec& light, const Eigen::Vector3d& distant_dir_world, const Eigen::Vector3d& point_world) {
  if (!light.position_world) return {distant_dir_world, 1.0};
  return NearLampAt(*light.position_world, light.reference_distance, distant_dir_world, point_world);
}

LightAtPoint NearLampAt(const Eigen::Vector3d& position_world, double reference_distance,
                        const Eigen::Vector3d& distant_dir_world, const Eigen::Vector3d& point_world) {
  const Eigen::Vector3d to_lamp = position_world - point_world;
  const double d = to_lamp.norm();
  if (!(d > 0)) return {distant_dir_world, 1.0};  // at the lamp itself: nothing sensible to say
  const double r = reference_distance / d;
  return {to_lamp / d, r * r};
}

}  // namespace glint
