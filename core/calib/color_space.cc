#include "core/calib/color_space.h"

#include <Eigen/LU>
#include <cmath>

namespace glint {

namespace {

const Eigen::Matrix3d& XyzFromSrgbMatrix() {
  static const Eigen::Matrix3d m = (Eigen::Matrix3d() << 0.4124564, 0.3575761, 0.1804375,  //
                                    0.2126729, 0.7151522, 0.0721750,                       //
                                    0.0193339, 0.1191920, 0.9503041)
                                       .finished();
  return m;
}

// Bradford cone response matrix.
const Eigen::Matrix3d& Bradford() {
  static const Eigen::Matrix3d m = (Eigen::Matrix3d() << 0.8951, 0.2664, -0.1614,  //
                                    -0.7502, 1.7135, 0.0367,                     //
                                    0.0389, -0.0685, 1.0296)
                                       .finished();
  return m;
}

Eigen::Matrix3d Adapt(const Eigen::Vector3d& from, const Eigen::Vector3d& to) {
  const Eigen::Vector3d s = Bradford() * from, d = Bradford() * to;
  return Bradford().inverse() * d.cwiseQuotient(s).asDiagonal() * Bradford();
}

const Eigen::Matrix3d& D50FromD65() {
  static const Eigen::Matrix3d m = Adapt(WhiteD65(), WhiteD50());
  return m;
}

const Eigen::Matrix3d& D65FromD50() {
  static const Eigen::Matrix3d m = Adapt(WhiteD50(), WhiteD65());
  return m;
}

constexpr double kEpsilon = 216.0 / 24389.0;
constexpr double kKappa = 24389.0 / 27.0;

double F(double t) { return t > kEpsilon ? std::cbrt(t) : (kKappa * t + 16.0) / 116.0; }
double FInv(double f) {
  const double f3 = f * f * f;
  return f3 > kEpsilon ? f3 : (116.0 * f - 16.0) / kKappa;
}

}  // namespace

Eigen::Vector3d WhiteD50() { return Eigen::Vector3d(0.96422, 1.0, 0.82521); }
Eigen::Vector3d WhiteD65() { return Eigen::Vector3d(0.95047, 1.0, 1.08883); }

Eigen::Vector3d LabFromXyz(const Eigen::Vector3d& xyz, const Eigen::Vector3d& white) {
  const double fx = F(xyz.x() / white.x()), fy = F(xyz.y() / white.y()), fz = F(xyz.z() / white.z());
  return Eigen::Vector3d(116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz));
}

Eigen::Vector3d XyzFromLab(const Eigen::Vector3d& lab, const Eigen::Vector3d& white) {
  const double fy = (lab.x() + 16.0) / 116.0;
  const double fx = fy + lab.y() / 500.0, fz = fy - lab.z() / 200.0;
  const double yr = lab.x() > kKappa * kEpsilon ? fy * fy * fy : lab.x() / kKappa;
  return Eigen::Vector3d(FInv(fx) * white.x(), yr * white.y(), FInv(fz) * white.z());
}

Eigen::Vector3d XyzD65FromLinearSrgb(const Eigen::Vector3d& rgb) { return XyzFromSrgbMatrix() * rgb; }

Eigen::Vector3d LinearSrgbFromXyzD65(const Eigen::Vector3d& xyz) {
  static const Eigen::Matrix3d inv = XyzFromSrgbMatrix().inverse();
  return inv * xyz;
}

Eigen::Vector3d LabD50FromLinearSrgb(const Eigen::Vector3d& rgb) {
  return LabFromXyz(D50FromD65() * XyzD65FromLinearSrgb(rgb), WhiteD50());
}

Eigen::Vector3d LinearSrgbFromLabD50(const Eigen::Vector3d& lab) {
  return LinearSrgbFromXyzD65(D65FromD50() * XyzFromLab(lab, WhiteD50()));
}

}  // namespace glint
