#pragma once
// The CIEDE2000 colour difference (Sharma, Wu and Dalal 2005), kL = kC = kH = 1.
#include <Eigen/Core>

namespace glint {

// Delta E 2000 between two CIE Lab colours (symmetric, >= 0).
double Ciede2000(const Eigen::Vector3d& lab1, const Eigen::Vector3d& lab2);

}  // namespace glint
