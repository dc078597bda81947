#include "core/fit/seed_fit.h"

#include <Eigen/Dense>
#include <cmath>

#include "core/model/phong_jacobian.h"

namespace glint {
namespace {

struct SeedState {
  double kd;
  Eigen::Vector3d c;
  double ks;
  double alpha;
};

double SquaredError(const std::vector<VertexSample>& samples, const SeedState& st) {
  double e = 0;
  for (const auto& s : samples) {
    if (!IsUsable(s)) continue;
    for (int c = 0; c < 3; ++c) {
      const double m = PhongChannel(st.kd * st.c[c], st.ks, st.alpha, s.n_dot_l, s.r_dot_e, s.light[c]);
      e += (s.rgb[c] - m) * (s.rgb[c] - m);
    }
  }
  return e;
}

}  // namespace

VertexModel FitVertexSeed(const std::vector<VertexSample>& samples, const FitOptions& o) {
  VertexModel m = UndeterminedVertex();
  m.fitted = true;
  SeedState st{o.seed_initial_kd, Eigen::Vector3d::Zero(), 0.0, o.seed_initial_shininess};

  // (1) Diffuse colour.
  // Per channel: a light without some colour (S_c = 0) says nothing about C_c.
  Eigen::Vector3d sum_p = Eigen::Vector3d::Zero();
  Eigen::Vector3d sum_nl = Eigen::Vector3d::Zero();
  for (const auto& s : samples) {
    if (!IsUsable(s) || (s.flags & kSampleHighlight) || !(s.n_dot_l > 0)) continue;
    for (int c = 0; c < 3; ++c) {
      if (!(s.light[c] > 0)) continue;
      sum_p[c] += s.rgb[c] / s.light[c];
      sum_nl[c] += s.n_dot_l;
    }
  }
  if (!(sum_nl.maxCoeff() > 0)) {
    m.converged = true;
    FinishVertexModel(samples, o, false, &m);
    return m;
  }
  for (int c = 0; c < 3; ++c) st.c[c] = sum_nl[c] > 0 ? sum_p[c] / (st.kd * sum_nl[c]) : 0.0;

  // (2) ks from the specular residuals.
  double ks_sum = 0;
  int ks_n = 0;
  for (const auto& s : samples) {
    if (!IsSpecular(s, o) || !(s.n_dot_l > 0)) continue;
    const Eigen::Vector3d b = s.light * SpecularLobe(s.r_dot_e, st.alpha);
    const double bb = b.squaredNorm();
    if (!(bb > 1e-30)) continue;
    const Eigen::Vector3d r = s.rgb - s.light.cwiseProduct(st.kd * s.n_dot_l * st.c);
    ks_sum += b.dot(r) / bb;  // pinv of a column vector
    ++ks_n;
  }
  st.ks = ks_n > 0 ? std::max(0.0, ks_sum / ks_n) : 0.0;

  // (3) Optimisation cycles.
  double err = SquaredError(samples, st);
  for (int cycle = 0; cycle < o.max_cycles; ++cycle) {
    ++m.iterations;
    const double err_before = err;
    // kd, ks: gradient and Hessian of the (quadratic) error, exact line search.
    Eigen::Vector2d g = Eigen::Vector2d::Zero();
    Eigen::Matrix2d h = Eigen::Matrix2d::Zero();
    for (const auto& s : samples) {
      if (!IsUsable(s) || !(s.n_dot_l > 0)) continue;
      const double lobe = SpecularLobe(s.r_dot_e, st.alpha);
      for (int c = 0; c < 3; ++c) {
        const Eigen::Vector2d j(s.light[c] * st.c[c] * s.n_dot_l, s.light[c] * lobe);
        const double r = s.rgb[c] - (st.kd * j[0] + st.ks * j[1]);
        g += -2.0 * r * j;
        h += 2.0 * j * j.transpose();
      }
    }
    const double ghg = g.dot(h * g);
    if (ghg > 1e-300) {
      const double eta = g.squaredNorm() / ghg;
      st.kd = std::max(0.0, st.kd - eta * g[0]);
      st.ks = std::max(0.0, st.ks - eta * g[1]);
    }
    // Shininess: Newton on dE/dalpha with the summed derivatives.
    double d1 = 0, d2 = 0;
    for (const auto& s : samples) {
      if (!IsUsable(s) || !(s.n_dot_l > 0)) continue;
      const PhongSampleLobe<double> lobe = PhongLobeOfSample(s.n_dot_l, s.r_dot_e, st.alpha);
      if (!(lobe.lobe > 0) || s.r_dot_e >= 1) continue;
      for (int c = 0; c < 3; ++c) {
        const PhongJacobian<double> j = PhongChannelJacobian(lobe, st.kd * st.c[c], st.ks, s.light[c]);
        const double r = s.rgb[c] - j.value;
        const double dm = j.d_alpha;                  // dm/dalpha
        const double d2m = dm * lobe.log_r_dot_e;     // d2m/dalpha2
        d1 += -2.0 * r * dm;
        d2 += 2.0 * (dm * dm - r * d2m);
      }
    }
    if (d2 > 1e-300) {
      st.alpha -= d1 / d2;
    } else if (d1 != 0) {
      st.alpha -= std::copysign(std::min(1.0, 0.1 * st.alpha), d1);  // not convex here: a small safe step
    }
    st.alpha = std::clamp(st.alpha, kMinShininess, kMaxShininess);
    // Colour: closed form per channel given kd, ks, alpha.
    if (st.kd > 0) {
      Eigen::Vector3d num = Eigen::Vector3d::Zero(), den = Eigen::Vector3d::Zero();
      for (const auto& s : samples) {
        if (!IsUsable(s) || !(s.n_dot_l > 0)) continue;
        const double lobe = SpecularLobe(s.r_dot_e, st.alpha);
        for (int c = 0; c < 3; ++c) {
          const double j = s.light[c] * st.kd * s.n_dot_l;
          num[c] += j * (s.rgb[c] - s.light[c] * st.ks * lobe);
          den[c] += j * j;
        }
      }
      for (int c = 0; c < 3; ++c) if (den[c] > 0) st.c[c] = std::max(0.0, num[c] / den[c]);
    }
    err = SquaredError(samples, st);
    if (err_before - err <= o.tolerance * err_before) {
      m.converged = true;
      break;
    }
  }
  m.params = PhongParams::FromAlbedo(st.kd * st.c, st.ks, st.alpha);
  m.cost = 0.5 * err;
  FinishVertexModel(samples, o, false, &m);
  return m;
}

}  // namespace glint
