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
}

}  // namespace glint
