#include "core/plan/rig.h"

#include <algorithm>
#include <cmath>

#include "core/plan/planner_internal.h"
#include "core/util/error.h"

namespace glint {

using plan_internal::AngleDeg;
using plan_internal::kDeg;

AzEl AzElFromRti(const Eigen::Vector3d& d) {
  const Eigen::Vector3d u = d.normalized();
  AzEl a;
  a.elevation_deg = std::asin(std::clamp(u.z(), -1.0, 1.0)) / kDeg;
  a.azimuth_deg = std::atan2(u.y(), u.x()) / kDeg;
  if (a.azimuth_deg < 0) a.azimuth_deg += 360.0;
  return a;
}

Eigen::Vector3d RtiFromAzEl(double az, double el) {
  return Eigen::Vector3d(std::cos(el * kDeg) * std::cos(az * kDeg), std::cos(el * kDeg) * std::sin(az * kDeg),
                         std::sin(el * kDeg));
}

bool RigLimits::Allows(const Eigen::Vector3d& d) const {
  if (!d.allFinite() || d.norm() < 1e-12) return false;
  const AzEl a = AzElFromRti(d);
  if (a.elevation_deg < min_elevation_deg - 1e-9 || a.elevation_deg > max_elevation_deg + 1e-9) return false;
  for (const auto& b : blocked)
    if (AngleDeg(d, b.dir_rti) < b.half_angle_deg) return false;
  return true;
}

void RigLimits::Check() const {
  GLINT_CHECK_INPUT(min_elevation_deg >= 0 && max_elevation_deg <= 90 && min_elevation_deg < max_elevation_deg,
                    "rig limits: need 0 <= min_elevation_deg < max_elevation_deg <= 90");
  for (const auto& b : blocked)
    GLINT_CHECK_INPUT(b.dir_rti.allFinite() && b.dir_rti.norm() > 0 && b.half_angle_deg > 0 && b.half_angle_deg < 180,
                      "rig limits: a blocked cone needs a direction and a half angle in (0, 180)");
  for (const auto& r : reachable)
    GLINT_CHECK_INPUT(r.allFinite() && r.norm() > 0, "rig limits: a reachable direction is zero or not finite");
  GLINT_CHECK_INPUT(reachable_lamps.empty() || reachable_lamps.size() == reachable.size(),
                    "rig limits: " << reachable_lamps.size() << " reachable lamps for " << reachable.size()
                                   << " reachable directions");
  for (const auto& l : reachable_lamps)
    GLINT_CHECK_INPUT(l.position_world.allFinite() && std::isfinite(l.reference_distance) && l.reference_distance > 0,
                      "rig limits: a reachable lamp's position is not finite or its reference distance not positive");
}

}  // namespace glint
