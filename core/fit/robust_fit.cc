#include "core/fit/robust_fit.h"

#include <Eigen/Cholesky>
#include <cmath>

#include "core/model/phong_jacobian.h"

namespace glint {
namespace {

const double kMaxLogShininess = std::log(kMaxShininess);

RobustTheta Project(RobustTheta t) {
  for (int k = 0; k < 3; ++k) t[k] = std::max(0.0, t[k]);
  t[3] = std::clamp(t[3], 0.0, kMaxKs);
  t[4] = std::clamp(t[4], 0.0, kMaxLogShininess);
  return t;
}

}  // namespace

RobustTheta RobustParamsFromPhong(const PhongParams& p) {
  RobustTheta t;
  t.head<3>() = p.Albedo();
  t[3] = p.ks;
  t[4] = std::log(std::clamp(p.shininess, kMinShininess, kMaxShininess));
  return t;
}

PhongParams PhongFromRobustParams(const RobustTheta& t) {
  return PhongParams::FromAlbedo(t.head<3>(), t[3], std::exp(t[4]));
}

double LossValue(RobustLoss loss, double r, double s) {
  switch (loss) {
    case RobustLoss::kNone:
      return 0.5 * r * r;
    case RobustLoss::kHuber: {
      const double a = std::abs(r);
      return a <= s ? 0.5 * r * r : s * a - 0.5 * s * s;
    }
    case RobustLoss::kCauchy:
      return 0.5 * s * s * std::log1p((r / s) * (r / s));
  }
  return 0.5 * r * r;
}

double LossWeight(RobustLoss loss, double r, double s) {
  switch (loss) {
    case RobustLoss::kNone:
      return 1.0;
    case RobustLoss::kHuber: {
      const double a = std::abs(r);
      return a <= s ? 1.0 : s / a;
    }
    case RobustLoss::kCauchy:
      return 1.0 / (1.0 + (r / s) * (r / s));
  }
  return 1.0;
}

double LossCurvature(RobustLoss loss, double r, double s) {
  switch (loss) {
    case RobustLoss::kNone:
      return 1.0;
    case RobustLoss::kHuber:
      return std::abs(r) <= s ? 1.0 : 0.0;
    case RobustLoss::kCauchy: {
      const double z2 = (r / s) * (r / s);
      return (1.0 - z2) / ((1.0 + z2) * (1.0 + z2));
    }
  }
  return 1.0;
}

double RobustCost(const std::vector<VertexSample>& samples, const RobustTheta& t, const FitOptions& o) {
  const double alpha = std::exp(t[4]);
  double cost = 0;
  for (const auto& s : samples) {
    if (!IsUsable(s)) continue;
    for (int c = 0; c < 3; ++c) {
      const double m = PhongChannel(t[c], t[3], alpha, s.n_dot_l, s.r_dot_e, s.light[c]);
      cost += LossValue(o.loss, s.rgb[c] - m, o.loss_scale);
    }
  }
  return cost;
}

void NormalEquations(const std::vector<VertexSample>& samples, const RobustTheta& t, const FitOptions& o,
                     Eigen::Matrix<double, 5, 5>* h, Eigen::Matrix<double, 5, 1>* g, double* cost, double* wsse,
                     int* num_residuals) {
  h->setZero();
  g->setZero();
  *cost = 0;
  *wsse = 0;
  *num_residuals = 0;
  const double alpha = std::exp(t[4]);
  for (const auto& s : samples) {
    if (!IsUsable(s)) continue;
    const PhongSampleLobe<double> lobe = PhongLobeOfSample(s.n_dot_l, s.r_dot_e, alpha);
    for (int c = 0; c < 3; ++c) {
      const PhongJacobian<double> j = PhongChannelJacobian(lobe, t[c], t[3], s.light[c]);
      const double r = s.rgb[c] - j.value;
      const double w = LossWeight(o.loss, r, o.loss_scale);
      *cost += LossValue(o.loss, r, o.loss_scale);
      *wsse += w * r * r;
      ++*num_residuals;
      // Jacobian row: d m / d (a_c, ks, ln alpha).
      const double ja = j.d_albedo, jk = j.d_ks, jt = j.d_log_alpha;
      (*h)(c, c) += w * ja * ja;
      (*h)(c, 3) += w * ja * jk;
      (*h)(c, 4) += w * ja * jt;
      (*h)(3, 3) += w * jk * jk;
      (*h)(3, 4) += w * jk * jt;
      (*h)(4, 4) += w * jt * jt;
      (*g)[c] += w * ja * r;
      (*g)[3] += w * jk * r;
      (*g)[4] += w * jt * r;
    }
  }
  for (int c = 0; c < 3; ++c) {
    (*h)(3, c) = (*h)(c, 3);
    (*h)(4, c) = (*h)(c, 4);
  }
  (*h)(4, 3) = (*h)(3, 4);
}

Eigen::Vector3d SolveDiffuseAlbedo(const std::vector<VertexSample>& samples, const FitOptions& o) {
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  for (int iter = 0; iter < 6; ++iter) {
    Eigen::Vector3d num = Eigen::Vector3d::Zero(), den = Eigen::Vector3d::Zero();
    for (const auto& s : samples) {
      if (!IsUsable(s) || !(s.n_dot_l > 0)) continue;
      for (int c = 0; c < 3; ++c) {
        const double j = s.light[c] * s.n_dot_l;
        const double w = iter == 0 ? 1.0 : LossWeight(o.loss, s.rgb[c] - a[c] * j, o.loss_scale);
        num[c] += w * j * s.rgb[c];
        den[c] += w * j * j;
      }
    }
    for (int c = 0; c < 3; ++c) a[c] = den[c] > 0 ? std::max(0.0, num[c] / den[c]) : 0.0;
  }
  return a;
}

RobustTheta LinearInitialisation(const std::vector<VertexSample>& samples, const FitOptions& o) {
  static const double kLadder[] = {2, 8, 32, 128, 512, 2048, 8192};
  RobustTheta best;
  best << SolveDiffuseAlbedo(samples, o), 0.0, std::log(o.seed_initial_shininess);
  double best_cost = RobustCost(samples, best, o);
  for (double alpha : kLadder) {
    // Normal equations of the linear problem in (a_r, a_g, a_b, ks) at fixed alpha.
    Eigen::Matrix4d h = Eigen::Matrix4d::Zero();
    Eigen::Vector4d g = Eigen::Vector4d::Zero();
    for (const auto& s : samples) {
      if (!IsUsable(s) || !(s.n_dot_l > 0)) continue;
      const double lobe = SpecularLobe(s.r_dot_e, alpha);
      for (int c = 0; c < 3; ++c) {
        const double ja = s.light[c] * s.n_dot_l, jk = s.light[c] * lobe;
        h(c, c) += ja * ja;
        h(c, 3) += ja * jk;
        h(3, 3) += jk * jk;
        g[c] += ja * s.rgb[c];
        g[3] += jk * s.rgb[c];
      }
    }
    for (int c = 0; c < 3; ++c) h(3, c) = h(c, 3);
    if (!(h(3, 3) > 1e-12)) continue;  // no sample sees this lobe
    const double ridge = 1e-9 * h.trace();
    Eigen::Vector4d x = (h + ridge * Eigen::Matrix4d::Identity()).ldlt().solve(g);
    if (x[3] < 0) x[3] = 0;
    RobustTheta t;
    t << x[0], x[1], x[2], x[3], std::log(alpha);
    t = Project(t);
    const double cost = RobustCost(samples, t, o);
    if (cost < best_cost) {
      best_cost = cost;
      best = t;
    }
  }
  return best;
}

RobustTheta MinimizeRobust(const std::vector<VertexSample>& samples, const FitOptions& o, RobustTheta theta,
                           int max_iterations, VertexModel* m) {
  double lambda = 1e-3;
  double cost = RobustCost(samples, theta, o);
  m->converged = false;
  m->iterations = 0;
  for (int it = 0; it < max_iterations; ++it) {
    Eigen::Matrix<double, 5, 5> h;
    Eigen::Matrix<double, 5, 1> g;
    double c0, wsse;
    int nres;
    NormalEquations(samples, theta, o, &h, &g, &c0, &wsse, &nres);
    ++m->iterations;
    if (!(g.norm() > 1e-300)) {
      m->converged = true;
      break;
    }
    bool accepted = false;
    while (!accepted) {
      Eigen::Matrix<double, 5, 5> a = h;
      const double eps = 1e-12 * std::max(h.trace(), 1e-30);
      for (int k = 0; k < 5; ++k) a(k, k) += lambda * h(k, k) + eps;
      const Eigen::Matrix<double, 5, 1> step = a.ldlt().solve(g);
      if (!step.allFinite()) {
        lambda *= 10;
        if (lambda > 1e10) break;
        continue;
      }
      const RobustTheta cand = Project(theta + step);
      const double cost_new = RobustCost(samples, cand, o);
      if (cost_new < cost) {
        const double drop = cost - cost_new;
        theta = cand;
        accepted = true;
        lambda = std::max(lambda * 0.3, 1e-9);
        if (drop <= o.tolerance * cost) m->converged = true;
        cost = cost_new;
      } else {
        lambda *= 10;
        if (lambda > 1e10) break;
      }
    }
    if (!accepted) {
      m->converged = true;  // no step lowers the cost: a (bounded) minimum
      break;
    }
    if (m->converged) break;
  }
  m->cost = cost;
  return theta;
}

RobustTheta RunFixedCycles(const std::vector<VertexSample>& samples, const FitOptions& o, RobustTheta theta,
                           int cycles, double* cost_out) {
  double lambda = 1e-3;
  double cost = RobustCost(samples, theta, o);
  for (int it = 0; it < cycles; ++it) {
    Eigen::Matrix<double, 5, 5> h;
    Eigen::Matrix<double, 5, 1> g;
    double c0, wsse;
    int nres;
    NormalEquations(samples, theta, o, &h, &g, &c0, &wsse, &nres);
    Eigen::Matrix<double, 5, 5> a = h;
    const double eps = 1e-12 * std::max(h.trace(), 1e-30);
    for (int k = 0; k < 5; ++k) a(k, k) += lambda * h(k, k) + eps;
    const RobustTheta cand = Project(theta + a.ldlt().solve(g));
    const double cost_new = RobustCost(samples, cand, o);
    if (cost_new < cost) {
      theta = cand;
      cost = cost_new;
      lambda = std::max(lambda * 0.3, 1e-9);
    } else {
      lambda = std::min(lambda * 10, 1e10);
    }
  }
  if (cost_out) *cost_out = cost;
  return theta;
}

VertexModel FitVertexRobust(const std::vector<VertexSample>& samples, const FitOptions& options,
                            const VertexModel* warm, int max_iterations) {
  VertexModel m = UndeterminedVertex();
  int usable = 0;
  for (const auto& s : samples) usable += IsUsable(s) && s.n_dot_l > 0;
  if (usable == 0) {
    m.fitted = true;
    m.converged = true;
    FinishVertexModel(samples, options, false, &m);
    return m;
  }
  int specular = 0;
  for (const auto& s : samples) specular += IsSpecular(s, options);
  if (specular == 0) {
    // No light near the mirror direction: the lobe is seen only through its tails,
    // where ks and alpha trade off without bound. Fit the diffuse part alone; ks
    // stays undetermined (and 0) until a specular sample arrives.
    m.params = PhongParams::FromAlbedo(SolveDiffuseAlbedo(samples, options), 0.0, kMinShininess);
    m.cost = RobustCost(samples, RobustParamsFromPhong(m.params), options);
    m.fitted = true;
    m.converged = true;
    FinishVertexModel(samples, options, false, &m);
    return m;
  }
  RobustTheta start;
  if (warm && warm->fitted) {
    start = Project(RobustParamsFromPhong(warm->params));
    if (warm->params.ks == 0) {
      const RobustTheta init = LinearInitialisation(samples, options);
      if (RobustCost(samples, init, options) < RobustCost(samples, start, options)) start = init;
    }
  } else {
    start = LinearInitialisation(samples, options);
  }
  const RobustTheta theta = MinimizeRobust(samples, options, start, max_iterations, &m);
  m.params = PhongFromRobustParams(theta);
  m.fitted = true;
  FinishVertexModel(samples, options, true, &m);
  return m;
}

}  // namespace glint
