#include "core/fit/vertex_model.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <optional>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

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
  GLINT_CHECK_INPUT(lobe_lr_threshold > 0 && std::isfinite(lobe_lr_threshold), "fit: lobe_lr_threshold must be > 0");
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

namespace {

using Variances = Eigen::Matrix<double, 5, 1>;

// The eigen path's cut: eigenvalues at or below kEigenCut * the largest are null.
constexpr double kEigenCut = 1e-10;
// The fast paths' margin on each side of the cut: they decide only where their bounds
// put every eigenvalue at least this factor clear of it (the bounds are exact up to
// rounding many orders of magnitude below this), and leave the rest to the eigen path.
constexpr double kCutMargin = 2;

// The eigen path: sum_j v_kj^2 / lambda_j over the eigenvalues above the cut;
// infinite where an eigenvector below the cut has weight in parameter k.
Variances EigenVariances(const Eigen::Matrix<double, 5, 5>& h) {
  Variances var = Variances::Zero();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 5, 5>> es(h);
  const auto& ev = es.eigenvalues();
  const auto& vec = es.eigenvectors();
  const double emax = std::max(ev.maxCoeff(), 1e-300);
  for (int j = 0; j < 5; ++j) {
    for (int k = 0; k < 5; ++k) {
      const double c2 = vec(k, j) * vec(k, j);
      if (ev[j] > kEigenCut * emax && ev[j] > 1e-300) var[k] += c2 / ev[j];
      else if (c2 > 1e-8) var[k] = std::numeric_limits<double>::infinity();
    }
  }
  return var;
}

// The Cholesky path's cut: every eigenvalue provably above the cut, as
// lambda_min >= 1 / trace(h^-1) and lambda_max <= lmax, the smaller of trace(h) and
// the largest absolute row sum (Gershgorin; both bound a positive definite h's).
bool CholeskyConditioned(double lmax, double tr_inv, double min_diag) {
  return std::isfinite(tr_inv) && min_diag > 0 && 1.0 / tr_inv > kCutMargin * kEigenCut * lmax;
}

// (r^-1)_ii of the leading N x N block of r by a Cholesky r = L L^T written out, then
// (r^-1)_ii = sum_j (L^-1)_ji^2; with the bound lmax of CholeskyConditioned, the
// trace of r^-1 and the smallest (r^-1)_ii. False where r is not positive definite.
// ParameterVariancesBatch below runs the same operations in the same order, lane by
// lane.
template <int N>
bool CholeskyInverseDiagonal(const double (&r)[5][5], double (&inv)[5], double* lmax, double* tr_inv,
                             double* min_diag) {
  double l[N][N] = {}, rl[N];  // rl: 1 / L_jj
  double tr = 0, row_max = 0;
  for (int i = 0; i < N; ++i) {
    double row = 0;
    for (int j = 0; j < N; ++j) row += std::abs(r[i][j]);
    row_max = std::max(row_max, row);
  }
  for (int j = 0; j < N; ++j) {
    tr += r[j][j];
    double d = r[j][j];
    for (int k = 0; k < j; ++k) d -= l[j][k] * l[j][k];
    if (!(d > 0)) return false;
    l[j][j] = std::sqrt(d);
    rl[j] = 1.0 / l[j][j];
    for (int i = j + 1; i < N; ++i) {
      double x = r[i][j];
      for (int k = 0; k < j; ++k) x -= l[i][k] * l[j][k];
      l[i][j] = x * rl[j];
    }
  }
  double li[N][N] = {};  // L^-1, lower triangular
  for (int i = 0; i < N; ++i) {
    li[i][i] = rl[i];
    for (int j = 0; j < i; ++j) {
      double x = 0;
      for (int k = j; k < i; ++k) x -= l[i][k] * li[k][j];
      li[i][j] = x * rl[i];
    }
  }
  *tr_inv = 0;
  *min_diag = std::numeric_limits<double>::infinity();
  for (int i = 0; i < N; ++i) {
    inv[i] = 0;
    for (int j = i; j < N; ++j) inv[i] += li[j][i] * li[j][i];
    *tr_inv += inv[i];
    *min_diag = std::min(*min_diag, inv[i]);
  }
  *lmax = std::min(tr, row_max);
  return true;
}

// CholeskyInverseDiagonal<n> (the size unrolled) and the Cholesky path's cut: false
// where r is not positive definite or not provably conditioned.
bool ConditionedInverseDiagonal(const double (&r)[5][5], int n, double (&inv)[5]) {
  double lmax = 0, tr_inv = 0, min_diag = 0;
  bool pd = false;
  switch (n) {
    case 5: pd = CholeskyInverseDiagonal<5>(r, inv, &lmax, &tr_inv, &min_diag); break;
    case 4: pd = CholeskyInverseDiagonal<4>(r, inv, &lmax, &tr_inv, &min_diag); break;
    case 3: pd = CholeskyInverseDiagonal<3>(r, inv, &lmax, &tr_inv, &min_diag); break;
    case 2: pd = CholeskyInverseDiagonal<2>(r, inv, &lmax, &tr_inv, &min_diag); break;
    case 1: pd = CholeskyInverseDiagonal<1>(r, inv, &lmax, &tr_inv, &min_diag); break;
    default: break;
  }
  return pd && CholeskyConditioned(lmax, tr_inv, min_diag);
}

// The eigen path's values without the eigen-decomposition where the n x n matrix r
// (no zero diagonal) is singular with a clean gap, as a vertex with too few photos for
// its lobe is: a pivoted Cholesky finds the rank and the null space Z (orthonormal),
// which must be provably null at the eigen path's cut (Z^T r Z's largest eigenvalue,
// which bounds r's m-th smallest from above, below the cut * the largest diagonal with
// the margin) while r + s Z Z^T is conditioned (its smallest eigenvalue bounds r's
// next one from below). Then the pseudo-inverse
// diagonal is (r + s Z Z^T)^-1 - diag(Z Z^T) / s, and infinite where Z has weight.
// Nothing where that cannot be shown: the eigen path decides.
std::optional<Variances> NullSpaceVariances(const double (&r)[5][5], int n) {
  double a[5][5], maxd = 0;
  int perm[5];
  for (int i = 0; i < n; ++i) {
    perm[i] = i;
    maxd = std::max(maxd, r[i][i]);
    for (int j = 0; j < n; ++j) a[i][j] = r[i][j];
  }
  if (!(maxd > 0) || !std::isfinite(maxd)) return std::nullopt;
  int rank = 0;
  for (int k = 0; k < n; ++k) {  // outer-product Cholesky, largest remaining diagonal first
    int p = k;
    for (int i = k + 1; i < n; ++i)
      if (a[i][i] > a[p][p]) p = i;
    if (!(a[p][p] > kEigenCut * maxd)) break;
    if (p != k) {
      std::swap(perm[k], perm[p]);
      for (int j = 0; j < n; ++j) std::swap(a[k][j], a[p][j]);
      for (int i = 0; i < n; ++i) std::swap(a[i][k], a[i][p]);
    }
    a[k][k] = std::sqrt(a[k][k]);
    for (int i = k + 1; i < n; ++i) a[i][k] /= a[k][k];
    for (int j = k + 1; j < n; ++j)  // the whole trailing block: the next swaps read both halves
      for (int i = k + 1; i < n; ++i) a[i][j] -= a[i][k] * a[j][k];
    ++rank;
  }
  const int m = n - rank;
  if (m == 0 || rank == 0) return std::nullopt;
  // Null basis [-L11^-T L21^T; I] (pivoted order), back in r's order, orthonormalised.
  double z[5][5] = {};  // z[t]: the t-th null vector
  for (int t = 0; t < m; ++t) {
    double y[5] = {};
    y[rank + t] = 1;
    for (int i = rank - 1; i >= 0; --i) {
      double x = -a[rank + t][i];
      for (int k = i + 1; k < rank; ++k) x -= a[k][i] * y[k];
      y[i] = x / a[i][i];
    }
    for (int i = 0; i < n; ++i) z[t][perm[i]] = y[i];
    for (int u = 0; u < t; ++u) {
      double d = 0;
      for (int i = 0; i < n; ++i) d += z[u][i] * z[t][i];
      for (int i = 0; i < n; ++i) z[t][i] -= d * z[u][i];
    }
    double norm = 0;
    for (int i = 0; i < n; ++i) norm += z[t][i] * z[t][i];
    norm = std::sqrt(norm);
    if (!(norm > 0) || !std::isfinite(norm)) return std::nullopt;
    for (int i = 0; i < n; ++i) z[t][i] /= norm;
  }
  // Null at the cut: every eigenvalue of Z^T r Z (Gershgorin discs: the diagonal plus
  // the row's other absolute values) at most the cut / the margin * maxd (maxd <= r's
  // largest eigenvalue), so r has m eigenvalues at least that small (Courant-Fischer).
  double rz[5][5];
  for (int t = 0; t < m; ++t)
    for (int i = 0; i < n; ++i) {
      rz[t][i] = 0;
      for (int j = 0; j < n; ++j) rz[t][i] += r[i][j] * z[t][j];
    }
  for (int t = 0; t < m; ++t) {
    double disc = 0;
    for (int u = 0; u < m; ++u) {
      double g = 0;
      for (int i = 0; i < n; ++i) g += z[u][i] * rz[t][i];
      disc += u == t ? g : std::abs(g);
    }
    if (!(disc <= kEigenCut / kCutMargin * maxd)) return std::nullopt;
  }
  double mr[5][5], proj[5] = {};
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      double zz = 0;
      for (int t = 0; t < m; ++t) zz += z[t][i] * z[t][j];
      mr[i][j] = r[i][j] + maxd * zz;
      if (i == j) proj[i] = zz;
    }
  double inv[5] = {};
  // The rest clear of the cut: lambda_{m+1}(r) >= lambda_min(r + s Z Z^T) (Weyl, a rank-m
  // positive shift), which CholeskyConditioned puts above the cut * the margin *
  // lambda_max(r + s Z Z^T) >= lambda_max(r).
  if (!ConditionedInverseDiagonal(mr, n, inv)) return std::nullopt;
  Variances var = Variances::Zero();
  for (int i = 0; i < n; ++i)
    var[i] = proj[i] > 1e-8 ? std::numeric_limits<double>::infinity() : std::max(0.0, inv[i] - proj[i] / maxd);
  return var;
}

}  // namespace

Eigen::Matrix<double, 5, 1> ParameterVariances(const Eigen::Matrix<double, 5, 5>& h, bool cholesky_when_conditioned,
                                               VariancePath* path) {
  VariancePath taken = VariancePath::kEigen;
  if (cholesky_when_conditioned) {
    // Parameters whose row of h is exactly 0 (no sample moves them) span an exact null
    // eigenspace: infinite variance. The rest: (h^-1)_kk by Cholesky where that is
    // provably what the eigen-decomposition gives.
    int idx[5], n = 0;
    for (int k = 0; k < 5; ++k)
      if (h(k, k) != 0) idx[n++] = k;
    double r[5][5];
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) r[i][j] = h(idx[i], idx[j]);
    double inv[5] = {};
    std::optional<Variances> reduced;
    if (ConditionedInverseDiagonal(r, n, inv)) {
      reduced = Variances::Zero();
      for (int i = 0; i < n; ++i) (*reduced)[i] = inv[i];
      taken = VariancePath::kCholesky;
    } else if (n > 1) {
      reduced = NullSpaceVariances(r, n);
      taken = VariancePath::kNullSpace;
    }
    if (reduced) {
      if (path) *path = taken;
      Variances var = Variances::Constant(std::numeric_limits<double>::infinity());
      for (int i = 0; i < n; ++i) var[idx[i]] = (*reduced)[i];
      return var;
    }
  }
  if (path) *path = VariancePath::kEigen;
  return EigenVariances(h);
}

void ParameterVariancesBatch(const Eigen::Matrix<double, 5, 5>* h, int count, Eigen::Matrix<double, 5, 1>* var) {
  constexpr int kB = 8;  // lanes: the innermost loops below run over them
  for (int b0 = 0; b0 < count; b0 += kB) {
    const int nb = std::min(kB, count - b0);
    // Every lane takes the interleaved 5 x 5 Cholesky of its h with the rows and columns
    // of a zero diagonal (parameters no sample moves, which ParameterVariances leaves
    // out) replaced by the identity's: the same steps on the other entries, as the
    // identity's contribute exact zeros to them (block diagonal), so the same values.
    // The bounds (traces, row sums, smallest diagonal) are over the other entries only.
    // Unused lanes run on the identity; lanes that fail are finished one by one.
    double r[5][5][kB], l[5][5][kB] = {}, rl[5][kB], li[5][5][kB] = {};
    double tr[kB] = {}, row_max[kB] = {}, tr_inv[kB] = {}, min_diag[kB], inv[5][kB];
    bool moved[5][kB], full[kB], pd[kB];
    for (int b = 0; b < kB; ++b) {
      full[b] = b < nb;
      pd[b] = false;
      for (int i = 0; i < 5; ++i) {
        moved[i][b] = b < nb && h[b0 + b](i, i) != 0;
        full[b] = full[b] && moved[i][b];
        pd[b] = pd[b] || moved[i][b];
      }
      for (int i = 0; i < 5; ++i)
        for (int j = 0; j < 5; ++j)
          r[i][j][b] = moved[i][b] && moved[j][b] ? h[b0 + b](i, j) : (i == j ? 1.0 : 0.0);
    }
    for (int i = 0; i < 5; ++i) {
      double row[kB] = {};
      for (int j = 0; j < 5; ++j)
        for (int b = 0; b < kB; ++b) row[b] += std::abs(r[i][j][b]);
      for (int b = 0; b < kB; ++b) row_max[b] = moved[i][b] ? std::max(row_max[b], row[b]) : row_max[b];
    }
    for (int j = 0; j < 5; ++j) {
      double d[kB];
      for (int b = 0; b < kB; ++b) {
        tr[b] += moved[j][b] ? r[j][j][b] : 0.0;
        d[b] = r[j][j][b];
      }
      for (int k = 0; k < j; ++k)
        for (int b = 0; b < kB; ++b) d[b] -= l[j][k][b] * l[j][k][b];
      for (int b = 0; b < kB; ++b) {
        pd[b] = pd[b] && d[b] > 0;
        d[b] = d[b] > 0 ? d[b] : 1.0;  // the lane is dropped where d <= 0
      }
#if defined(__SSE2__)
      // Two lanes per instruction (std::sqrt's errno check keeps the compiler scalar).
      for (int b = 0; b < kB; b += 2) {
        const __m128d root = _mm_sqrt_pd(_mm_loadu_pd(d + b));
        _mm_storeu_pd(&l[j][j][b], root);
        _mm_storeu_pd(&rl[j][b], _mm_div_pd(_mm_set1_pd(1.0), root));
      }
#else
      for (int b = 0; b < kB; ++b) {
        l[j][j][b] = std::sqrt(d[b]);
        rl[j][b] = 1.0 / l[j][j][b];
      }
#endif
      for (int i = j + 1; i < 5; ++i) {
        double x[kB];
        for (int b = 0; b < kB; ++b) x[b] = r[i][j][b];
        for (int k = 0; k < j; ++k)
          for (int b = 0; b < kB; ++b) x[b] -= l[i][k][b] * l[j][k][b];
        for (int b = 0; b < kB; ++b) l[i][j][b] = x[b] * rl[j][b];
      }
    }
    for (int i = 0; i < 5; ++i) {
      for (int b = 0; b < kB; ++b) li[i][i][b] = rl[i][b];
      for (int j = 0; j < i; ++j) {
        double x[kB] = {};
        for (int k = j; k < i; ++k)
          for (int b = 0; b < kB; ++b) x[b] -= l[i][k][b] * li[k][j][b];
        for (int b = 0; b < kB; ++b) li[i][j][b] = x[b] * rl[i][b];
      }
    }
    for (int b = 0; b < kB; ++b) min_diag[b] = std::numeric_limits<double>::infinity();
    for (int i = 0; i < 5; ++i) {
      for (int b = 0; b < kB; ++b) inv[i][b] = 0;
      for (int j = i; j < 5; ++j)
        for (int b = 0; b < kB; ++b) inv[i][b] += li[j][i][b] * li[j][i][b];
      for (int b = 0; b < kB; ++b) {
        tr_inv[b] += moved[i][b] ? inv[i][b] : 0.0;
        min_diag[b] = moved[i][b] ? std::min(min_diag[b], inv[i][b]) : min_diag[b];
      }
    }
    for (int b = 0; b < nb; ++b) {
      if (pd[b] && CholeskyConditioned(std::min(tr[b], row_max[b]), tr_inv[b], min_diag[b])) {
        for (int i = 0; i < 5; ++i) var[b0 + b][i] = moved[i][b] ? inv[i][b] : std::numeric_limits<double>::infinity();
      } else {
        // The lane failed the same Cholesky ParameterVariances would run: its next steps
        // (a full one's here, as r is h).
        std::optional<Variances> null_space;
        if (full[b]) {
          double rb[5][5];
          for (int i = 0; i < 5; ++i)
            for (int j = 0; j < 5; ++j) rb[i][j] = r[i][j][b];
          null_space = NullSpaceVariances(rb, 5);
        }
        var[b0 + b] = null_space ? *null_space : full[b] ? EigenVariances(h[b0 + b]) : ParameterVariances(h[b0 + b], true);
      }
    }
  }
}

void SetParameterSigmasFromVariances(Eigen::Matrix<double, 5, 1> var, double sigma2, VertexModel* m) {
  var *= sigma2;
  for (int c = 0; c < 3; ++c) m->albedo_sigma[c] = Cap(std::sqrt(var[c]));
  int cmax = 0;
  m->params.Albedo().maxCoeff(&cmax);
  m->kd_sigma = m->albedo_sigma[cmax];
  m->ks_sigma = Cap(std::sqrt(var[3]));
  m->log_shininess_sigma = Cap(std::sqrt(var[4]));
}

void SetParameterSigmas(const Eigen::Matrix<double, 5, 5>& h, double sigma2, bool cholesky_when_conditioned,
                        VertexModel* m) {
  SetParameterSigmasFromVariances(ParameterVariances(h, cholesky_when_conditioned), sigma2, m);
}

double LobeLikelihoodRatio(double cost_diffuse, double cost_lobe, double sigma2, double mean_dpsi) {
  const double scale = sigma2 * std::max(mean_dpsi, 1e-6);
  if (!(scale > 0) || !std::isfinite(scale)) return 0;
  return std::max(0.0, 2 * (cost_diffuse - cost_lobe) / scale);
}

bool LobeExplainsSamples(const FitOptions& options, double cost_diffuse, double cost_lobe, double sigma2,
                         double mean_dpsi) {
  return LobeLikelihoodRatio(cost_diffuse, cost_lobe, sigma2, mean_dpsi) > options.lobe_lr_threshold;
}

void ClassifyVertexModel(const FitOptions& options, bool ks_present, VertexModel* m) {
  m->determined = 0;
  if (ks_present && m->params.ks > 0) m->determined |= kLobePresent;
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
  double mean_dpsi = 1;  // E[psi'] of the likelihood-ratio test (1: least squares at the prior noise)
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
    mean_dpsi = sum_dpsi / nres;
    FitOptions least_squares = options;
    least_squares.loss = RobustLoss::kNone;
    NormalEquations(samples, theta, least_squares, &h, &g, &cost, &wsse, &nres);  // h = J^T J
  }
  SetParameterSigmas(h, sigma2, true, m);

  bool ks_present = m->params.ks > options.ks_significance * m->ks_sigma;
  if (!ks_present && zero_insignificant_ks && m->params.ks > 0) {
    // Too weak by its marginal sigma (one or two highlight samples leave ks and the
    // shininess trading off): the lobe stays when it explains the samples.
    const PhongParams diffuse = PhongParams::FromAlbedo(SolveDiffuseAlbedo(samples, options), 0.0, kMinShininess);
    const double cost_lobe = RobustCost(samples, theta, options);
    const double cost_diffuse = RobustCost(samples, RobustParamsFromPhong(diffuse), options);
    if (LobeExplainsSamples(options, cost_diffuse, cost_lobe, sigma2, mean_dpsi)) ks_present = true;
    else m->params = diffuse;
  }
  if (!ks_present) {
    if (m->params.ks == 0 || zero_insignificant_ks) {
      m->params.shininess = kMinShininess;
      m->log_shininess_sigma = kSigmaCap;
    }
  }
  m->rms = Rms(samples, m->params);

  ClassifyVertexModel(options, ks_present, m);
}

}  // namespace glint
