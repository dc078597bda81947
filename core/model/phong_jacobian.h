#pragma once
// The Phong model of one sample's colour channel as the fits and the planner see it,
// and its derivatives, written once for C++:
//
//   m = S (a N.L + ks (R.E)^alpha)       a = kd C_c, the channel's albedo
//   dm/da       = S N.L
//   dm/dks      = S (R.E)^alpha
//   dm/dalpha   = S ks (R.E)^alpha ln(R.E)
//   dm/dln alpha = alpha dm/dalpha        (the fit's parameters are (a, ks, ln alpha))
//
// Every C++ caller takes its Jacobian from here (core/fit/robust_fit.cc,
// core/fit/seed_fit.cc, core/plan/). The vectorised kernel (core/fit/simd_kernel.inc:
// float lanes, its own exp and log) and the GLSL kernel (core/gpu/shaders/robust_fit.comp)
// cannot share C++ and are held to robust_fit.cc by their parity tests;
// tests/core/model/phong_jacobian_test.cc holds this one to ceres::Jet and to finite
// differences. T may be an automatic-differentiation type (ceres::Jet).
#include <cmath>

#include "core/model/phong.h"

namespace glint {

// The channel-independent part of one sample at a shininess.
template <typename T>
struct PhongSampleLobe {
  T n_dot_l;      // N.L where the light is in front (N.L > 0), else 0
  T lobe;         // (R.E)^alpha; 0 where the light is behind or R.E is not above the cone's cosine
  T log_r_dot_e;  // ln(R.E) where the lobe is positive and R.E < 1, else 0 (no derivative in alpha)
  T alpha;        // the shininess
};

// The lobe of a sample with cosines n_dot_l = N.L and r_dot_e = R.E. The lobe counts
// only where R.E > min_r_dot_e (the planner's specular cone); the default counts it
// wherever it is defined.
template <typename T>
inline PhongSampleLobe<T> PhongLobeOfSample(T n_dot_l, T r_dot_e, T alpha, T min_r_dot_e = T(-1)) {
  using std::log;
  PhongSampleLobe<T> s;
  const bool lit = n_dot_l > T(0);
  s.n_dot_l = lit ? n_dot_l : T(0);
  s.lobe = lit && r_dot_e > min_r_dot_e ? SpecularLobe(r_dot_e, alpha) : T(0);
  s.log_r_dot_e = s.lobe > T(0) && r_dot_e < T(1) ? T(log(r_dot_e)) : T(0);
  s.alpha = alpha;
  return s;
}

// m and its derivatives for one colour channel.
template <typename T>
struct PhongJacobian {
  T value;        // m
  T d_albedo;     // dm/da
  T d_ks;         // dm/dks
  T d_alpha;      // dm/dalpha
  T d_log_alpha;  // dm/d ln alpha
};

// The channel with albedo a, specular strength ks and light channel light_c at the
// sample's lobe.
template <typename T>
inline PhongJacobian<T> PhongChannelJacobian(const PhongSampleLobe<T>& s, T albedo_c, T ks, T light_c) {
  PhongJacobian<T> j;
  j.value = light_c * (albedo_c * s.n_dot_l + ks * s.lobe);
  j.d_albedo = light_c * s.n_dot_l;
  j.d_ks = light_c * s.lobe;
  j.d_alpha = light_c * ks * s.lobe * s.log_r_dot_e;
  j.d_log_alpha = j.d_alpha * s.alpha;
  return j;
}

}  // namespace glint
