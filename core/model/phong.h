#pragma once
// The Phong reflectance model, written once for C++ (core/gpu/shaders/phong.glsl is
// its GLSL twin; a parity test holds them equal).
//
//   f(L, E) = S * ( kd (N.L) C + ks (R.E)^alpha ),   R = 2 (N.L) N - L
//
// L: unit direction from the surface to the light; E: unit direction from the surface
// to the camera; N: unit normal; C: diffuse colour (gauge: max component 1);
// S: the light's linear RGB (intensity * colour); kd: diffuse strength; ks: specular
// strength; alpha: shininess. Both terms vanish when the light is behind the surface
// (N.L <= 0) and the lobe vanishes for R.E <= 0. The light colour multiplies the
// diffuse term too (with a white light this is exactly the design formula).
#include <Eigen/Core>
#include <algorithm>
#include <cmath>

namespace glint {

constexpr double kMinShininess = 1.0;
constexpr double kMaxShininess = 10000.0;
// Upper bound on ks in the fit: a lobe peak of 4x the light's radiance is already
// far beyond a physical Phong lobe; it only stops runaway ks/alpha trade-offs.
constexpr double kMaxKs = 4.0;

struct PhongParams {
  double kd = 0.0;                                // diffuse strength, >= 0
  Eigen::Vector3d color = Eigen::Vector3d::Ones();  // diffuse colour C, max component 1
  double ks = 0.0;                                // specular strength, >= 0
  double shininess = kMinShininess;               // alpha in [1, 10000]

  Eigen::Vector3d Albedo() const { return kd * color; }
  // Splits an RGB albedo into kd (its max component) and C (max component 1).
  static PhongParams FromAlbedo(const Eigen::Vector3d& albedo, double ks, double shininess);
};

// (R.E)^alpha for a cosine r_dot_e, safe for r_dot_e <= 0, = 1, tiny, and any alpha
// in [0, inf): never NaN or Inf; underflows smoothly to 0.
// T may be an automatic-differentiation type (ceres::Jet): log and exp are found by
// argument-dependent lookup.
template <typename T>
inline T SpecularLobeOfLog(T log_r_dot_e, T shininess);
template <typename T>
inline T SpecularLobe(T r_dot_e, T shininess) {
  using std::log;
  if (!(r_dot_e > T(0))) return T(0);
  if (r_dot_e >= T(1)) return T(1);
  if (!(shininess > T(0))) return T(1);
  return SpecularLobeOfLog(log(r_dot_e), shininess);
}

// The lobe from log(R.E) for 0 < R.E < 1 and shininess > 0 (SpecularLobe's last step), for
// callers that evaluate one sample at many shininesses (core/fit/shared_lobes.cc).
template <typename T>
inline T SpecularLobeOfLog(T log_r_dot_e, T shininess) {
  using std::exp;
  const T e = shininess * log_r_dot_e;
  return e < T(-700) ? T(0) : exp(e);
}

// Mirror direction of L about N.
template <typename T>
inline Eigen::Matrix<T, 3, 1> Reflect(const Eigen::Matrix<T, 3, 1>& l, const Eigen::Matrix<T, 3, 1>& n) {
  return T(2) * n.dot(l) * n - l;
}

// One colour channel of f, from the two cosines: n_dot_l = N.L and r_dot_e = R.E.
template <typename T>
inline T PhongChannel(T albedo_c, T ks, T shininess, T n_dot_l, T r_dot_e, T light_c) {
  if (!(n_dot_l > T(0))) return T(0);
  return light_c * (albedo_c * n_dot_l + ks * SpecularLobe(r_dot_e, shininess));
}

// f for unit vectors n, l, e and light RGB s.
inline Eigen::Vector3d PhongRadiance(const PhongParams& p, const Eigen::Vector3d& n, const Eigen::Vector3d& l,
                                     const Eigen::Vector3d& e, const Eigen::Vector3d& s) {
  const double nl = n.dot(l);
  const double re = Reflect(l, n).dot(e);
  const Eigen::Vector3d a = p.Albedo();
  return Eigen::Vector3d(PhongChannel(a.x(), p.ks, p.shininess, nl, re, s.x()),
                         PhongChannel(a.y(), p.ks, p.shininess, nl, re, s.y()),
                         PhongChannel(a.z(), p.ks, p.shininess, nl, re, s.z()));
}

}  // namespace glint
