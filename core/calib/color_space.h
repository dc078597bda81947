#pragma once
// Colour spaces of the calibration: linear sRGB (D65 primaries), CIE XYZ and CIE Lab.
// Chart references are Lab under D50 (ICC convention); photos are corrected to linear
// sRGB, so the two are joined by the Bradford chromatic adaptation D65 <-> D50.
#include <Eigen/Core>

namespace glint {

// Reference whites (XYZ, Y = 1).
Eigen::Vector3d WhiteD50();
Eigen::Vector3d WhiteD65();

// CIE 1976 L*a*b* from XYZ relative to `white` (Y of white = 1), and back.
Eigen::Vector3d LabFromXyz(const Eigen::Vector3d& xyz, const Eigen::Vector3d& white);
Eigen::Vector3d XyzFromLab(const Eigen::Vector3d& lab, const Eigen::Vector3d& white);

// Linear sRGB (D65) <-> XYZ (D65), IEC 61966-2-1 matrix.
Eigen::Vector3d XyzD65FromLinearSrgb(const Eigen::Vector3d& rgb);
Eigen::Vector3d LinearSrgbFromXyzD65(const Eigen::Vector3d& xyz);

// Linear sRGB <-> Lab (D50) through the Bradford adaptation: what a chart reference is
// compared in.
Eigen::Vector3d LabD50FromLinearSrgb(const Eigen::Vector3d& rgb);
Eigen::Vector3d LinearSrgbFromLabD50(const Eigen::Vector3d& lab);

}  // namespace glint
