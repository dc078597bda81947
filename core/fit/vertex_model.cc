#include "core/fit/vertex_model.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "core/fit/robust_fit.h"
#include "core/util/error.h"

namespace glint {

void FitOptions::Check() const {
  GLINT_CHECK_INPUT(max_cycles >= 0 && max_cycles <= 100000, "fit: cycles must be in 0..100000");
  GLINT_CHECK_INPUT(tolerance >= 0 && tolerance < 1, "fit: tolerance must be in [0, 1)");
  GLINT_CHECK_INPUT(loss_scale > 0 && std::isfinite(loss_scale), "fit: loss_scale must be positive");
  GLINT_CHECK_INPUT(seed_initial_kd > 0, "fit: seed_initial_kd must be positive");
  GLINT_CHECK_INPUT(seed_initial_shininess >= kMinShininess && seed_initial_shininess <= kMaxShininess,
                    "fit: seed_initial_shininess must be in [1, 10000]");
  GLINT_CHECK_INPUT(specular_cone_deg > 0 && specular_cone_deg < 90, "fit: specular_cone_deg must be in (0, 90)");
  GLINT_CHECK_INPUT(min_diffuse_samples >= 1 && min_specular_samples >= 1, "fit: sample minimums must be >= 1");
  GLINT_CHECK_INPUT(determined_rel_sigma > 0 && determined_floor > 0 && determined_log_sigma > 0,
                    "fit: determination thresholds must be positive");
  GLINT_CHECK_INPUT(ks_significance > 0 && noise_sigma_prior > 0, "fit: ks_significance and noise prior must be > 0");
}

bool IsUsable(const VertexSample& s) { return (s.flags & kSampleUnusable) == 0; }

bool IsSpecular(const VertexSample& s, const FitOptions& options) {
  return IsUsable(s) && s.r_dot_e > std::cos(options.specular_cone_deg * M_PI / 180.0);
}

Eigen::Vector3d PredictSample(const PhongParams& p, const VertexSample& s) {
  const Eigen::Vector3d a = p.Albedo();
  Eigen::Vector3d out;
  for (int c = 0; c < 3; ++c) out[c] = PhongChannel(a[c], p.ks, p.shininess, s.n_dot_l, s.r_dot_e, s.light[c]);
  return out;
}

VertexModel UndeterminedVertex() {
  VertexModel m;
  m.params.kd = 0;
  m.params.color = Eigen::Vector3d::Ones();
  m.params.ks = 0;
  m.params.shininess = kMinShininess;
  return m;
}

namespace {
constexpr double kSigmaCap = 1e3;
double Cap(double s) { return std::isfinite(s) ? std::min(s, kSigmaCap) : kSigmaCap; }
}  // namespace

namespace {
double Rms(const std::vector<VertexSample>& samples, const PhongParams& p) {
  double sse = 0;
  int n = 0;
  for (const auto& s : samples) {
    if (!IsUsable(s)) continue;
    ++n;
    sse += (PredictSample(p, s) - s.rgb).squaredNorm();
  }
  return n > 0 ? std::sqrt(sse / (3.0 * n)) : 0.0;
}
}  // namespace

void SetParameterSigmas(const Eigen::Matrix<double, 5, 5>& h, double sigma2, bool cholesky_when_conditioned,
                        VertexModel* m) {
  Eigen::Matrix<double, 5, 1> var = Eigen::Matrix<double, 5, 1>::Zero();
  bool done = false;
  if (cholesky_when_conditioned) {
    // Parameters whose row of h is exactly 0 (no sample moves them) span an exact null
    // eigenspace: infinite variance. The rest: (h^-1)_kk by Cholesky where that is
    // provably what the eigen-decomposition below gives, i.e. where every eigenvalue is
    // above 1e-10 * the largest: lambda_min >= 1 / trace(h^-1), lambda_max <= trace(h)
    // (with a factor 10 of margin).
    int idx[5], n = 0;
    for (int k = 0; k < 5; ++k)
      if (h(k, k) != 0) idx[n++] = k;
    // Cholesky r = L L^T of the reduced matrix by hand (5x5 at most), then
    // (r^-1)_ii = sum_j (L^-1)_ji^2.
    double l[5][5] = {}, tr = 0;
    bool pd = n > 0;
    for (int j = 0; j < n && pd; ++j) {
      tr += h(idx[j], idx[j]);
      double d = h(idx[j], idx[j]);
      for (int k = 0; k < j; ++k) d -= l[j][k] * l[j][k];
      if (!(d > 0)) {
        pd = false;
        break;
      }
      l[j][j] = std::sqrt(d);
      for (int i = j + 1; i < n; ++i) {
        double x = h(idx[i], idx[j]);
        for (int k = 0; k < j; ++k) x -= l[i][k] * l[j][k];
        l[i][j] = x / l[j][j];
      }
    }
    if (pd) {
      double li[5][5] = {};  // L^-1, lower triangular
      for (int i = 0; i < n; ++i) {
        li[i][i] = 1.0 / l[i][i];
        for (int j = 0; j < i; ++j) {
          double x = 0;
          for (int k = j; k < i; ++k) x -= l[i][k] * li[k][j];
          li[i][j] = x / l[i][i];
        }
      }
      double inv[5] = {}, tr_inv = 0, min_diag = std::numeric_limits<double>::infinity();
      for (int i = 0; i < n; ++i) {
        for (int j = i; j < n; ++j) inv[i] += li[j][i] * li[j][i];
        tr_inv += inv[i];
        min_diag = std::min(min_diag, inv[i]);
      }
      if (std::isfinite(tr_inv) && min_diag > 0 && 1.0 / tr_inv > 1e-9 * tr) {
        for (int k = 0; k < 5; ++k) var[k] = std::numeric_limits<double>::infinity();
        for (int i = 0; i < n; ++i) var[idx[i]] = inv[i];
        done = true;
      }
    }
  }
  if (!done) {
    var.setZero();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 5, 5>> es(h);
    const auto& ev = es.eigenvalues();
    const auto& vec = es.eigenvectors();
    const double emax = std::max(ev.maxCoeff(), 1e-300);
    for (int j = 0; j < 5; ++j) {
      for (int k = 0; k < 5; ++k) {
        const double c2 = vec(k, j) * vec(k, j);
        if (ev[j] > 1e-10 * emax && ev[j] > 1e-300) var[k] += c2 / ev[j];
        else if (c2 > 1e-8) var[k] = std::numeric_limits<double>::infinity();
      }
    }
  }
  var *= sigma2;
  for (int c = 0; c < 3; ++c) m->albedo_sigma[c] = Cap(std::sqrt(var[c]));
  int cmax = 0;
  m->params.Albedo().maxCoeff(&cmax);
  m->kd_sigma = m->albedo_sigma[cmax];
  m->ks_sigma = Cap(std::sqrt(var[3]));
  m->log_shininess_sigma = Cap(std::sqrt(var[4]));
}

void ClassifyVertexModel(const FitOptions& options, bool ks_present, VertexModel* m) {
  m->determined = 0;
  const double rel = options.determined_rel_sigma, floor = options.determined_floor;
  if (m->num_usable >= options.min_diffuse_samples &&
      (m->albedo_sigma.array() < rel * m->params.Albedo().array().max(floor)).all())
    m->determined |= kAlbedoDetermined;
  if (m->num_specular >= 1 && m->ks_sigma < rel * std::max(m->params.ks, floor)) m->determined |= kKsDetermined;
  if ((m->determined & kKsDetermined) && ks_present && m->num_specular >= options.min_specular_samples &&
      m->log_shininess_sigma < options.determined_log_sigma)
    m->determined |= kShininessDetermined;

  if (!(m->determined & kAlbedoDetermined)) m->coverage = Coverage::kNone;
  else if (m->num_specular == 0) m->coverage = Coverage::kDiffuse;
  else if ((m->determined & kKsDetermined) &&
           ((m->determined & kShininessDetermined) || (!ks_present && m->num_specular >= options.min_specular_samples)))
    m->coverage = Coverage::kWellDetermined;
  else m->coverage = Coverage::kSpecular;
}

double RobustNoiseVariance(const FitOptions& options, int num_residuals, double sum_psi2, double sum_dpsi,
                           double median_abs_residual) {
  const int dof = num_residuals - 5;
  const double mean_dpsi = sum_dpsi / num_residuals;
  // No net curvature: the noise swamps the loss's bend and nothing is determined.
  double sigma2 = mean_dpsi > 1e-6 ? std::max(sum_psi2 / dof / (mean_dpsi * mean_dpsi), 1e-12)
                                   : std::numeric_limits<double>::infinity();
  // Never below least squares at the median noise scale: when the noise is many
  // loss scales wide the asymptotic formula above is itself unreliable.
  const double mad_sigma = 1.4826 * median_abs_residual;
  return std::max(sigma2, mad_sigma * mad_sigma);
}

void FinishVertexModel(const std::vector<VertexSample>& samples, const FitOptions& options,
                       bool zero_insignificant_ks, VertexModel* m) {
  m->num_usable = 0;
  m->num_specular = 0;
  for (const auto& s : samples) {
    if (!IsUsable(s)) continue;
    ++m->num_usable;
    if (IsSpecular(s, options)) ++m->num_specular;
  }

  // Covariance of (a_r, a_g, a_b, ks, ln alpha) from the normal equations. With
  // enough residuals, Huber's M-estimator covariance:
  //   sigma^2 (J^T J)^-1,  sigma^2 = (sum psi(r)^2 / dof) / mean(psi'(r))^2.
  // (sum w r^2 / dof with J^T W J, as for least squares, understates the variance
  // several times over once the noise exceeds loss_scale.)
  const Eigen::Matrix<double, 5, 1> theta = RobustParamsFromPhong(m->params);
  Eigen::Matrix<double, 5, 5> h;
  Eigen::Matrix<double, 5, 1> g;
  double wsse = 0, cost = 0;
  int nres = 0;
  NormalEquations(samples, theta, options, &h, &g, &cost, &wsse, &nres);
  const int dof = nres - 5;
  double sigma2 = options.noise_sigma_prior * options.noise_sigma_prior;
  if (dof >= 3) {
    double sum_psi2 = 0, sum_dpsi = 0;
    std::vector<double> abs_r;
    for (const auto& s : samples) {
      if (!IsUsable(s)) continue;
      const Eigen::Vector3d r = s.rgb - PredictSample(m->params, s);
      for (int c = 0; c < 3; ++c) {
        const double psi = LossWeight(options.loss, r[c], options.loss_scale) * r[c];
        sum_psi2 += psi * psi;
        sum_dpsi += LossCurvature(options.loss, r[c], options.loss_scale);
        abs_r.push_back(std::abs(r[c]));
      }
    }
    std::nth_element(abs_r.begin(), abs_r.begin() + abs_r.size() / 2, abs_r.end());
    sigma2 = RobustNoiseVariance(options, nres, sum_psi2, sum_dpsi, abs_r[abs_r.size() / 2]);
    FitOptions least_squares = options;
    least_squares.loss = RobustLoss::kNone;
    NormalEquations(samples, theta, least_squares, &h, &g, &cost, &wsse, &nres);  // h = J^T J
  }
  SetParameterSigmas(h, sigma2, true, m);

  bool ks_present = m->params.ks > options.ks_significance * m->ks_sigma;
  if (!ks_present) {
    if (zero_insignificant_ks && m->params.ks > 0) {
      m->params = PhongParams::FromAlbedo(SolveDiffuseAlbedo(samples, options), 0.0, kMinShininess);
    }
    if (m->params.ks == 0 || zero_insignificant_ks) {
      m->params.shininess = kMinShininess;
      m->log_shininess_sigma = kSigmaCap;
    }
  }
  m->rms = Rms(samples, m->params);

  ClassifyVertexModel(options, ks_present, m);
}

}  // namespace glint
