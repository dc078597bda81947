#pragma once
// What the rig allows: directions in the RTI frame (x right, y up, z towards the
// camera, from the object to the light), their azimuth and elevation, and the limits
// of where a lamp can stand. Azimuth is measured in the image plane from the image's
// right (0) through up (90), counter-clockwise as the camera sees it; elevation from
// the image plane (0) to the camera's axis (90).
#include <Eigen/Core>
#include <vector>

namespace glint {

struct AzEl {
  double azimuth_deg = 0;
  double elevation_deg = 0;
};
AzEl AzElFromRti(const Eigen::Vector3d& dir_rti);
Eigen::Vector3d RtiFromAzEl(double azimuth_deg, double elevation_deg);

// A cone of directions the rig cannot use (the camera itself, a stand, a wall).
struct BlockedCone {
  Eigen::Vector3d dir_rti = Eigen::Vector3d::UnitZ();  // cone axis, unit
  double half_angle_deg = 5.0;
};

// A fixed dome's near lamp (LightSpec::position_world, reference_distance): the
// planner evaluates it per vertex, its direction from each vertex and its falloff
// (reference_distance / d)^2.
struct ReachableLamp {
  Eigen::Vector3d position_world = Eigen::Vector3d::Zero();  // world units
  double reference_distance = 1.0;                            // where its radiance is the photos' light_rgb
};

struct RigLimits {
  double min_elevation_deg = 10.0;      // lamp no lower than this above the image plane
  double max_elevation_deg = 90.0;      // and no higher
  std::vector<BlockedCone> blocked;     // directions the camera or stand would block
  std::vector<Eigen::Vector3d> reachable;  // fixed dome: only these directions (empty: any)
  // A dome of near lamps: reachable[k] is the direction of reachable_lamps[k] from the
  // dome's origin (same size as reachable); empty: the reachable directions are distant lights.
  std::vector<ReachableLamp> reachable_lamps;
  bool Allows(const Eigen::Vector3d& dir_rti) const;  // elevation range and not blocked
  void Check() const;
};

}  // namespace glint
