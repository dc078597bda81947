#pragma once
// Reference values of the 24-patch ColorChecker: CIE Lab under D50, row-major from
// A01 (dark skin) to D06 (black).
#include <Eigen/Core>
#include <array>
#include <string>

namespace glint {

using ChartLab = std::array<Eigen::Vector3d, 24>;

// The GretagMacbeth reference shipped with ArgyllCMS (ColorChecker.cie, argyll-ref 2.3.1).
const ChartLab& ColorCheckerReferenceLabD50();

// The patch names A01..D06 (row letter, column number) in chart order.
std::string ColorCheckerPatchName(int index);

// Reads a CGATS reference file with SAMPLE_ID and LAB_L, LAB_A, LAB_B fields (e.g.
// ArgyllCMS's ColorChecker.cie). Throws InputError naming the file and line when a
// field, a patch or a number is missing or malformed.
ChartLab ReadCgatsLab(const std::string& path);

}  // namespace glint
