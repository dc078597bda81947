#pragma once
#include <Eigen/Core>
#include <string>
#include <vector>

namespace glint {

// One photo's light: a distant light in the RTI convention (camera frame, x right,
// y up, z towards the camera; from the object to the light), unit length.
struct LightSpec {
  std::string photo_path;                                  // absolute or relative to the cwd
  Eigen::Vector3d dir_rti = Eigen::Vector3d::UnitZ();      // unit
  double intensity = 1.0;                                  // scales the light colour
  Eigen::Vector3d color = Eigen::Vector3d::Ones();         // linear RGB of the light (S)

  // Radiance scale per channel: intensity * color.
  Eigen::Vector3d Rgb() const { return intensity * color; }
};

// Normalises a light direction, or throws InputError naming `what` when it is zero,
// not finite, or below the horizon (z < 0 in the RTI frame).
Eigen::Vector3d ValidateLightDir(const Eigen::Vector3d& dir_rti, const std::string& what);

// Checks intensity (finite, > 0) and colour (finite, >= 0, not all zero).
void ValidateLightSpec(const LightSpec& light, const std::string& what);

}  // namespace glint
