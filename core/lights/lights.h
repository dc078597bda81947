#pragma once
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

namespace glint {

// One photo's light: a distant light in the RTI convention (camera frame, x right,
// y up, z towards the camera; from the object to the light), unit length; or a near
// lamp at a point of the world frame, whose direction and falloff differ per vertex.
struct LightSpec {
  std::string photo_path;                                  // absolute or relative to the cwd
  // unit; for a near lamp the direction from the object's centre to the lamp (what
  // the planner, the coverage and the cast-shadow test use)
  Eigen::Vector3d dir_rti = Eigen::Vector3d::UnitZ();
  double intensity = 1.0;                                  // scales the light colour
  Eigen::Vector3d color = Eigen::Vector3d::Ones();         // linear RGB of the light (S)
  // A near lamp: where it is in the world frame (world units). Unset: a distant light.
  std::optional<Eigen::Vector3d> position_world;
  // A near lamp's radiance is Rgb() at this distance (world units, > 0); a point d away
  // receives Rgb() * (reference_distance / d)^2. Keeps the units of intensity those of
  // a distant light: a dome's radius, or the lamp's distance to the object's centre.
  double reference_distance = 1.0;

  bool IsNear() const { return position_world.has_value(); }
  // Radiance scale per channel: intensity * color.
  Eigen::Vector3d Rgb() const { return intensity * color; }
};

// A near lamp's light at a world point: the unit direction towards the lamp and the
// falloff (reference_distance / d)^2 that scales Rgb(). For a distant light,
// `distant_dir_world` and 1.
struct LightAtPoint {
  Eigen::Vector3d dir_world;
  double falloff = 1.0;
};
LightAtPoint LightAt(const LightSpec& light, const Eigen::Vector3d& distant_dir_world, const Eigen::Vector3d& point_world);
// The same for a lamp at `position_world` whose radiance is stated at `reference_distance`
// (LightAt of a near lamp is this; the sample store evaluates its lamps so).
LightAtPoint NearLampAt(const Eigen::Vector3d& position_world, double reference_distance,
                        const Eigen::Vector3d& distant_dir_world, const Eigen::Vector3d& point_world);

// Normalises a light direction, or throws InputError naming `what` when it is zero,
// not finite, or below the horizon (z < 0 in the RTI frame).
Eigen::Vector3d ValidateLightDir(const Eigen::Vector3d& dir_rti, const std::string& what);

// Checks intensity (finite, > 0) and colour (finite, >= 0, not all zero), and a near
// lamp's position (finite) and reference distance (finite, > 0).
void ValidateLightSpec(const LightSpec& light, const std::string& what);

}  // namespace glint
