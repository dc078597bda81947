#include "core/calib/ciede2000.h"

#include <cmath>

namespace glint {

namespace {
constexpr double kPi = 3.14159265358979323846;
double Deg(double rad) { return rad * 180.0 / kPi; }
double Rad(double deg) { return deg * kPi / 180.0; }
}  // namespace

double Ciede2000(const Eigen::Vector3d& lab1, const Eigen::Vector3d& lab2) {
  const double l1 = lab1.x(), a1 = lab1.y(), b1 = lab1.z();
  const double l2 = lab2.x(), a2 = lab2.y(), b2 = lab2.z();
  const double c1 = std::hypot(a1, b1), c2 = std::hypot(a2, b2);
  const double c_bar = 0.5 * (c1 + c2);
  const double c_bar7 = std::pow(c_bar, 7.0);
  const double g = 0.5 * (1.0 - std::sqrt(c_bar7 / (c_bar7 + std::pow(25.0, 7.0))));
  const double a1p = (1.0 + g) * a1, a2p = (1.0 + g) * a2;
  const double c1p = std::hypot(a1p, b1), c2p = std::hypot(a2p, b2);
  auto hue = [](double b, double ap) {
    if (b == 0 && ap == 0) return 0.0;
    double h = Deg(std::atan2(b, ap));
    return h < 0 ? h + 360.0 : h;
  };
  const double h1p = hue(b1, a1p), h2p = hue(b2, a2p);
  const double dlp = l2 - l1, dcp = c2p - c1p;
  double dhp = 0;
  if (c1p * c2p != 0) {
    dhp = h2p - h1p;
    if (dhp > 180) dhp -= 360;
    else if (dhp < -180) dhp += 360;
  }
  const double dHp = 2.0 * std::sqrt(c1p * c2p) * std::sin(Rad(0.5 * dhp));
  const double lp_bar = 0.5 * (l1 + l2), cp_bar = 0.5 * (c1p + c2p);
  double hp_bar = h1p + h2p;
  if (c1p * c2p != 0) {
    if (std::abs(h1p - h2p) <= 180) hp_bar = 0.5 * (h1p + h2p);
    else if (h1p + h2p < 360) hp_bar = 0.5 * (h1p + h2p + 360);
    else hp_bar = 0.5 * (h1p + h2p - 360);
  }
  const double t = 1.0 - 0.17 * std::cos(Rad(hp_bar - 30)) + 0.24 * std::cos(Rad(2 * hp_bar)) +
                   0.32 * std::cos(Rad(3 * hp_bar + 6)) - 0.20 * std::cos(Rad(4 * hp_bar - 63));
  const double d_theta = 30.0 * std::exp(-std::pow((hp_bar - 275.0) / 25.0, 2.0));
  const double cp_bar7 = std::pow(cp_bar, 7.0);
  const double rc = 2.0 * std::sqrt(cp_bar7 / (cp_bar7 + std::pow(25.0, 7.0)));
  const double lb50 = (lp_bar - 50.0) * (lp_bar - 50.0);
  const double sl = 1.0 + 0.015 * lb50 / std::sqrt(20.0 + lb50);
  const double sc = 1.0 + 0.045 * cp_bar;
  const double sh = 1.0 + 0.015 * cp_bar * t;
  const double rt = -std::sin(Rad(2.0 * d_theta)) * rc;
  const double tl = dlp / sl, tc = dcp / sc, th = dHp / sh;
  return std::sqrt(tl * tl + tc * tc + th * th + rt * tc * th);
}

}  // namespace glint
