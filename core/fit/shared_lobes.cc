#include "core/fit/shared_lobes.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <mutex>
#include <queue>

#include "core/fit/robust_fit.h"
#include "core/photo/photo.h"
#include "core/render/raster.h"
#include "core/render/renderer.h"
#include "core/util/error.h"
#include "core/util/parallel.h"

namespace glint {

void SharedLobeOptions::Check() const {
  GLINT_CHECK_INPUT(max_pool_vertices >= 16, "shared: max_pool_vertices must be >= 16");
  GLINT_CHECK_INPUT(ks_spread_min > 0 && ks_spread_min <= ks_spread && ks_spread <= ks_spread_max &&
                        std::isfinite(ks_spread_max),
                    "shared: need 0 < ks_spread_min <= ks_spread <= ks_spread_max");
  GLINT_CHECK_INPUT(label_margin >= 0 && std::isfinite(label_margin), "shared: label_margin must be >= 0");
  GLINT_CHECK_INPUT(label_misfit > 0, "shared: label_misfit must be > 0");
  GLINT_CHECK_INPUT(label_albedo_tolerance > 0 && std::isfinite(label_albedo_tolerance),
                    "shared: label_albedo_tolerance must be > 0");
  GLINT_CHECK_INPUT(label_albedo_floor > 0 && std::isfinite(label_albedo_floor),
                    "shared: label_albedo_floor must be > 0");
  GLINT_CHECK_INPUT(grazing_view_deg > 0 && grazing_view_deg < 90, "shared: grazing_view_deg must be in (0, 90)");
  GLINT_CHECK_INPUT(max_live_photos >= 0 && max_live_photos <= 1000, "shared: max_live_photos must be in 0..1000");
  GLINT_CHECK_INPUT(max_materials >= 1 && max_materials <= 64, "shared: max_materials must be in 1..64");
  GLINT_CHECK_INPUT(ladder_size >= 3 && ladder_size <= 256, "shared: ladder_size must be in 3..256");
  GLINT_CHECK_INPUT(ladder_min >= kMinShininess && ladder_max <= kMaxShininess && ladder_min < ladder_max,
                    "shared: the ladder must lie in [1, 10000] with ladder_min < ladder_max");
  GLINT_CHECK_INPUT(irls_iterations >= 1 && irls_iterations <= 20, "shared: irls_iterations must be in 1..20");
  GLINT_CHECK_INPUT(min_heldout_gain >= 0 && std::isfinite(min_heldout_gain), "shared: min_heldout_gain must be >= 0");
  GLINT_CHECK_INPUT(min_material_vertices >= 1, "shared: min_material_vertices must be >= 1");
  GLINT_CHECK_INPUT(label_smoothness >= 0 && std::isfinite(label_smoothness), "shared: label_smoothness must be >= 0");
  GLINT_CHECK_INPUT(label_sweeps >= 0 && label_sweeps <= 100, "shared: label_sweeps must be in 0..100");
  GLINT_CHECK_INPUT(albedo_similarity > 0 && std::isfinite(albedo_similarity), "shared: albedo_similarity must be > 0");
  GLINT_CHECK_INPUT(inherit_sweeps >= 0 && inherit_sweeps <= 10000, "shared: inherit_sweeps must be in 0..10000");
  GLINT_CHECK_INPUT(ks_spread > 0 && ks_spread_floor > 0 && std::isfinite(ks_spread) && std::isfinite(ks_spread_floor),
                    "shared: ks_spread and ks_spread_floor must be > 0");
  GLINT_CHECK_INPUT(refine_iterations >= 0 && refine_iterations <= 100, "shared: refine_iterations must be in 0..100");
}

std::vector<std::vector<int>> VertexNeighbours(const Mesh& mesh, const InterruptCheck& interrupt) {
  constexpr std::size_t kInterruptEvery = 16384;
  const int n = mesh.NumVertices();
  // Each face's valid edges (a, b), asking for a stop every kInterruptEvery faces.
  auto for_each_edge = [&](auto&& edge) {
    for (std::size_t fi = 0; fi < mesh.faces.size(); ++fi) {
      if (fi % kInterruptEvery == 0) ThrowIfInterrupted(interrupt);
      const auto& f = mesh.faces[fi];
      for (int k = 0; k < 3; ++k) {
        const int a = f[k], b = f[(k + 1) % 3];
        if (a >= 0 && b >= 0 && a < n && b < n && a != b) edge(a, b);
      }
    }
  };
  // Each list reserved at its edge count first: one allocation per vertex.
  std::vector<int> count(n, 0);
  for_each_edge([&](int a, int b) {
    ++count[a];
    ++count[b];
  });
  std::vector<std::vector<int>> nb(n);
  for (int v = 0; v < n; ++v) nb[v].reserve(count[v]);
  for_each_edge([&](int a, int b) {
    nb[a].push_back(b);
    nb[b].push_back(a);
  });
  ParallelFor(nb.size(), [&](std::size_t b, std::size_t e) {
    for (std::size_t v = b; v < e; ++v) {
      if ((v - b) % kInterruptEvery == 0) ThrowIfInterrupted(interrupt);
      auto& l = nb[v];
      std::sort(l.begin(), l.end());
      l.erase(std::unique(l.begin(), l.end()), l.end());
    }
  }, 4096);
  return nb;
}

std::vector<PixelFootprint> ComputePixelFootprints(const Mesh& mesh, const Camera& camera, const VertexGeometry& geom) {
  const int n = mesh.NumVertices();
  GLINT_CHECK(geom.NumVertices() == n);
  std::vector<PixelFootprint> out(n);
  const GBuffer g = Rasterize(ProjectVertices(mesh, camera), mesh.faces, camera.width, camera.height,
                              camera.model == CameraModel::kPinhole);
  ParallelFor(n, [&](std::size_t b, std::size_t e) {
    for (std::size_t v = b; v < e; ++v) {
      if (!geom.visible[v]) continue;
      const std::optional<BilinearFootprint> f = BilinearFootprintAt(camera.width, camera.height, geom.pixel[v]);
      if (!f) continue;
      PixelFootprint& fp = out[v];
      for (int t = 0; t < 4; ++t) {
        fp.weight[t] = f->weight[t];
        fp.normal[t] = mesh.normals[v];
        if (!(f->weight[t] > 0)) continue;
        const int x = f->x0 + (t & 1), y = f->y0 + (t >> 1);
        const int fi = g.FaceAt(x, y);
        if (fi < 0) continue;
        const Eigen::Vector2f bc = g.bary[static_cast<std::size_t>(y) * camera.width + x];
        const float w[3] = {1.0f - bc.x() - bc.y(), bc.x(), bc.y()};
        Eigen::Vector3f nrm = Eigen::Vector3f::Zero();
        for (int k = 0; k < 3; ++k) nrm += w[k] * mesh.normals[mesh.faces[fi][k]];
        if (nrm.norm() > 1e-6f) fp.normal[t] = nrm.normalized();
      }
    }
  });
  return out;
}

namespace {

constexpr double kSigmaCap = 1e3;
double Cap(double s) { return std::isfinite(s) ? std::min(s, kSigmaCap) : kSigmaCap; }

float LogCos(double c) {
  return c <= 0 ? -std::numeric_limits<float>::infinity() : c >= 1 ? 0.0f : static_cast<float>(std::log(c));
}

// Where a vertex's samples come from: their view weight and, with a footprint, the
// normals its pixels show.
struct SampleContext {
  float weight = 1;
  const PixelFootprint* footprint = nullptr;
  Eigen::Vector3d view = Eigen::Vector3d::UnitZ();
};

// The footprint's lobe cosines of a sample under light direction l.
void SetTaps(const SampleContext& ctx, const Eigen::Vector3d& l, LobeSample* r) {
  r->num_taps = 0;
  if (!ctx.footprint) return;
  for (int t = 0; t < 4; ++t) {
    const float w = ctx.footprint->weight[t];
    if (!(w > 0)) continue;
    const Eigen::Vector3d n = ctx.footprint->normal[t].cast<double>();
    // (No lobe where the pixel's surface faces away from the light, as in the formula.)
    r->log_tap[r->num_taps] = n.dot(l) > 0 ? LogCos(Reflect(l, n).dot(ctx.view))
                                           : -std::numeric_limits<float>::infinity();
    r->tap_weight[r->num_taps] = w;
    ++r->num_taps;
  }
}

// The weight of vertex v's samples: 1 up to grazing_view_deg, then (cos view / cos
// grazing_view_deg)^2.
double ViewWeight(const VertexGeometry& geom, std::size_t v, const SharedLobeOptions& o) {
  const double c = geom.normal_world[v].dot(geom.view_dir_world[v]);
  const double c0 = std::cos(o.grazing_view_deg * M_PI / 180.0);
  if (!(c < c0)) return 1.0;
  return std::max(c, 1e-3) * std::max(c, 1e-3) / (c0 * c0);
}

SampleContext ContextFor(const VertexGeometry& geom, std::size_t v, const SharedLobeOptions& o,
                         const std::vector<PixelFootprint>* footprint) {
  SampleContext ctx;
  ctx.weight = static_cast<float>(ViewWeight(geom, v, o));
  ctx.view = geom.view_dir_world[v];
  if (footprint && v < footprint->size()) {
    const PixelFootprint& f = (*footprint)[v];
    if (f.weight[0] + f.weight[1] + f.weight[2] + f.weight[3] > 0) ctx.footprint = &f;
  }
  return ctx;
}

double LobeOfLog(float log_r_dot_e, double alpha) {
  if (log_r_dot_e == -std::numeric_limits<float>::infinity()) return 0;
  if (log_r_dot_e >= 0) return 1;
  return SpecularLobeOfLog(static_cast<double>(log_r_dot_e), alpha);
}

double Lobe(const LobeSample& s, double alpha) {
  if (s.num_taps == 0) return LobeOfLog(s.log_r_dot_e, alpha);
  double l = 0;
  for (int t = 0; t < s.num_taps; ++t) l += s.tap_weight[t] * LobeOfLog(s.log_tap[t], alpha);
  return l;
}

// A usable sample with N.L > 0 as the solves read it; false for the others.
bool ToLobeSample(const VertexSample& s, LobeSample* r) {
  if (!IsUsable(s) || !(s.n_dot_l > 0)) return false;
  for (int c = 0; c < 3; ++c) {
    r->y[c] = static_cast<float>(s.rgb[c]);
    r->light[c] = static_cast<float>(s.light[c]);
  }
  r->n_dot_l = static_cast<float>(s.n_dot_l);
  r->log_r_dot_e = s.r_dot_e <= 0   ? -std::numeric_limits<float>::infinity()
                   : s.r_dot_e >= 1 ? 0.0f
                                    : static_cast<float>(std::log(s.r_dot_e));
  r->photo = s.photo;
  return true;
}

std::vector<LobeSample> Reduce(const std::vector<VertexSample>& samples, const SampleContext& ctx) {
  std::vector<LobeSample> out;
  out.reserve(samples.size());
  LobeSample r;
  r.weight = ctx.weight;
  for (const auto& s : samples) {
    if (!ToLobeSample(s, &r)) continue;
    SetTaps(ctx, s.light_dir, &r);
    out.push_back(r);
  }
  return out;
}

// Which samples a solve reads: every one, or one fold of the photos (even, odd).
enum class Fold { kAll, kEven, kOdd };
bool InFold(const LobeSample& s, Fold f) { return f == Fold::kAll || ((s.photo & 1) == (f == Fold::kOdd ? 1 : 0)); }

// The robust non-negative least squares in (a_r, a_g, a_b, w) at shininess alpha: the
// model is linear in them. The normal equations have an arrow shape (each channel's
// albedo couples only with w), solved by the Schur complement on w, with the
// non-negativity by an active set on the channels and w. The material's prior on w
// (a Gaussian around the material's ks) adds lambda to the w row.
using ArrowSums = SharedVertexSums;

struct LobePrior {
  double w0 = 0;      // the material's ks at this shininess
  double lambda = 0;  // cost += lambda / 2 (w - w0)^2 (0: no prior)
};

struct LinearSolve {
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  double w = 0;
  double cost = 0;   // robust cost at (a, w), the prior's term included
  double info = 0;   // the data's information on w (Schur complement of J^T W J, prior excluded)
  double data_cost = 0;  // the robust cost without the prior's term
  ArrowSums sums;    // the last reweighting's sums (prior excluded)
};

double Schur(const ArrowSums& e) {
  double s = e.h33;
  for (int c = 0; c < 3; ++c)
    if (e.hcc[c] > 0) s -= e.hc3[c] * e.hc3[c] / e.hcc[c];
  return std::max(0.0, s);
}

// The sums with the prior's term on w.
ArrowSums WithPrior(ArrowSums e, const LobePrior& prior) {
  e.h33 += prior.lambda;
  e.g3 += prior.lambda * prior.w0;
  return e;
}

// Adds one sample (IRLS weight wt) to the sums.
void AddToSums(const LobeSample& s, double lobe, const Eigen::Vector3d& a, double w, bool first, const FitOptions& fit,
               ArrowSums* e) {
  for (int c = 0; c < 3; ++c) {
    const double jd = s.light[c] * s.n_dot_l, jl = s.light[c] * lobe;
    const double r = s.y[c] - (a[c] * jd + w * jl);
    const double wt = s.weight * (first ? 1.0 : LossWeight(fit.loss, r, fit.loss_scale));
    e->hcc[c] += wt * jd * jd;
    e->hc3[c] += wt * jd * jl;
    e->h33 += wt * jl * jl;
    e->gc[c] += wt * jd * s.y[c];
    e->g3 += wt * jl * s.y[c];
    e->yy += wt * s.y[c] * s.y[c];
    e->weight += wt;
  }
}

// The weighted RMS residual of (a, w) from the sums: sum wt r^2 = yy - 2 x.g + x^T H x.
double RmsFromSums(const ArrowSums& e, const Eigen::Vector3d& a, double w) {
  if (!(e.weight > 0)) return 0;
  double sse = e.yy - 2 * w * e.g3 + w * w * e.h33;
  for (int c = 0; c < 3; ++c) sse += -2 * a[c] * e.gc[c] + a[c] * a[c] * e.hcc[c] + 2 * a[c] * w * e.hc3[c];
  return std::sqrt(std::max(0.0, sse) / e.weight);
}

void SolveArrow(const ArrowSums& e, bool with_lobe, LinearSolve* x) {
  bool free_c[3];
  for (int c = 0; c < 3; ++c) free_c[c] = e.hcc[c] > 0;
  double w = 0;
  for (int pass = 0; pass < 4; ++pass) {
    w = 0;
    if (with_lobe) {
      double num = e.g3, den = e.h33;
      for (int c = 0; c < 3; ++c) {
        if (!free_c[c]) continue;
        num -= e.hc3[c] * e.gc[c] / e.hcc[c];
        den -= e.hc3[c] * e.hc3[c] / e.hcc[c];
      }
      w = den > 1e-12 * std::max(e.h33, 1e-300) ? std::clamp(num / den, 0.0, kMaxKs) : 0.0;
    }
    bool changed = false;
    for (int c = 0; c < 3; ++c) {
      if (!free_c[c]) {
        x->a[c] = 0;
        continue;
      }
      x->a[c] = (e.gc[c] - e.hc3[c] * w) / e.hcc[c];
      if (x->a[c] < 0) {
        x->a[c] = 0;
        free_c[c] = false;
        changed = true;
      }
    }
    if (!changed) break;
  }
  x->w = w;
}

LinearSolve SolveAtShininess(const std::vector<LobeSample>& samples, double alpha, Fold fold, bool with_lobe,
                             const FitOptions& fit, int irls, const LobePrior& prior = {}) {
  LinearSolve x;
  std::vector<double> lobe(samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i) lobe[i] = with_lobe ? Lobe(samples[i], alpha) : 0.0;
  for (int it = 0; it < irls; ++it) {
    ArrowSums e;
    for (std::size_t i = 0; i < samples.size(); ++i) {
      const LobeSample& s = samples[i];
      if (InFold(s, fold)) AddToSums(s, lobe[i], x.a, x.w, it == 0, fit, &e);
    }
    x.info = Schur(e);
    x.sums = e;
    SolveArrow(with_lobe ? WithPrior(e, prior) : e, with_lobe, &x);
  }
  x.data_cost = 0;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const LobeSample& s = samples[i];
    if (!InFold(s, fold)) continue;
    for (int c = 0; c < 3; ++c) {
      const double r = s.y[c] - s.light[c] * (x.a[c] * s.n_dot_l + x.w * lobe[i]);
      x.data_cost += s.weight * LossValue(fit.loss, r, fit.loss_scale);
    }
  }
  x.cost = x.data_cost + (with_lobe ? 0.5 * prior.lambda * (x.w - prior.w0) * (x.w - prior.w0) : 0.0);
  return x;
}

// The material's ks at a shininess: the median of the vertices' own w weighted by the
// information their samples hold on it (vertices with none do not count).
double WeightedMedianKs(std::vector<std::pair<double, double>> w_info) {
  double total = 0;
  for (const auto& [w, info] : w_info) total += info;
  if (!(total > 0)) return 0;
  std::sort(w_info.begin(), w_info.end());
  double acc = 0;
  for (const auto& [w, info] : w_info) {
    acc += info;
    if (acc >= 0.5 * total) return w;
  }
  return w_info.back().first;
}

LobePrior PriorFor(double w0, double sigma2, const SharedLobeOptions& o, double spread = -1) {
  LobePrior p;
  p.w0 = w0;
  const double sd = std::max((spread > 0 ? spread : o.ks_spread) * w0, o.ks_spread_floor);
  p.lambda = sigma2 / (sd * sd);
  return p;
}

// The cost profiles of the evidence vertices over the ladder, per fold (even, odd
// photos), with the prior of a material at each ladder shininess (its ks from that
// fold's vertices).
struct Profiles {
  int J = 0;
  std::vector<double> ln_alpha;        // [J]
  std::vector<float> cost[2];          // [i * J + j], the prior's term included
  float A(std::size_t i, int j) const { return cost[0][i * J + j]; }
  float B(std::size_t i, int j) const { return cost[1][i * J + j]; }
};

// Greedy choice of k ladder columns minimising sum_i min_{j in set} cost(i, j).
template <typename Cost>
std::vector<int> GreedyColumns(std::size_t n, int J, int k, const Cost& cost) {
  std::vector<int> chosen;
  std::vector<double> best(n, std::numeric_limits<double>::infinity());
  for (int step = 0; step < k; ++step) {
    int pick = -1;
    double pick_total = std::numeric_limits<double>::infinity();
    for (int j = 0; j < J; ++j) {
      if (std::find(chosen.begin(), chosen.end(), j) != chosen.end()) continue;
      double total = 0;
      for (std::size_t i = 0; i < n; ++i) total += std::min(best[i], static_cast<double>(cost(i, j)));
      if (total < pick_total) {
        pick_total = total;
        pick = j;
      }
    }
    if (pick < 0) break;
    chosen.push_back(pick);
    for (std::size_t i = 0; i < n; ++i) best[i] = std::min(best[i], static_cast<double>(cost(i, pick)));
  }
  return chosen;
}

template <typename Cost>
int ArgminLabel(std::size_t i, const std::vector<int>& cols, const Cost& cost) {
  int best = 0;
  for (int k = 1; k < static_cast<int>(cols.size()); ++k)
    if (cost(i, cols[k]) < cost(i, cols[best])) best = k;
  return best;
}

double EdgeWeight(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double s) {
  const double d = (a - b).norm() / s;
  return std::exp(-d * d);
}

// Multi-source nearest along the mesh (edge length times 1 + albedo difference / s):
// for every vertex reachable from a source, the source it is nearest to; -1 elsewhere.
// `interrupt`: asked every kInterruptPops vertices taken from the queue.
std::vector<int> NearestSource(const Mesh& mesh, const std::vector<std::vector<int>>& nb,
                               const std::vector<uint8_t>& source, const std::vector<Eigen::Vector3d>& albedo,
                               const std::vector<uint8_t>& albedo_known, double s, const InterruptCheck& interrupt) {
  constexpr std::size_t kInterruptPops = 16384;
  const int n = mesh.NumVertices();
  std::vector<double> dist(n, std::numeric_limits<double>::infinity());
  std::vector<int> from(n, -1);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q;
  for (int v = 0; v < n; ++v) {
    if (!source[v]) continue;
    dist[v] = 0;
    from[v] = v;
    q.push({0.0, v});
  }
  for (std::size_t pops = 1; !q.empty(); ++pops) {
    if (pops % kInterruptPops == 0) ThrowIfInterrupted(interrupt);
    const auto [d, v] = q.top();
    q.pop();
    if (d > dist[v]) continue;
    for (int u : nb[v]) {
      if (!mesh.valid[u]) continue;
      double len = (mesh.positions[u] - mesh.positions[v]).cast<double>().norm();
      if (albedo_known[u] && albedo_known[v]) len *= 1.0 + (albedo[u] - albedo[v]).norm() / s;
      if (d + len < dist[u]) {
        dist[u] = d + len;
        from[u] = from[v];
        q.push({dist[u], u});
      }
    }
  }
  return from;
}

// Harmonic fill: values[v] for v not fixed become the weighted mean of their
// neighbours' (Jacobi sweeps from the nearest-source start); `interrupt` asked before
// every sweep.
void HarmonicFill(const std::vector<std::vector<int>>& nb, const std::vector<uint8_t>& fixed,
                  const std::vector<uint8_t>& active, const std::vector<Eigen::Vector3d>& albedo,
                  const std::vector<uint8_t>& albedo_known, double s, int sweeps,
                  std::vector<Eigen::Vector3d>* values, const InterruptCheck& interrupt) {
  const int n = static_cast<int>(nb.size());
  std::vector<int> open;  // the vertices the sweeps move
  for (int v = 0; v < n; ++v)
    if (active[v] && !fixed[v]) open.push_back(v);
  if (open.empty()) return;
  std::vector<Eigen::Vector3d> next(open.size());
  for (int it = 0; it < sweeps; ++it) {
    ThrowIfInterrupted(interrupt);
    ParallelFor(open.size(), [&](std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) {
        const int v = open[i];
        Eigen::Vector3d num = Eigen::Vector3d::Zero();
        double den = 0;
        for (int u : nb[v]) {
          if (!active[u]) continue;
          const double w = albedo_known[u] && albedo_known[v] ? EdgeWeight(albedo[u], albedo[v], s) + 1e-6 : 1.0;
          num += w * (*values)[u];
          den += w;
        }
        next[i] = den > 0 ? Eigen::Vector3d(num / den) : (*values)[v];
      }
    }, 4096);
    for (std::size_t i = 0; i < open.size(); ++i) (*values)[open[i]] = next[i];
  }
}

}  // namespace

namespace {

struct Evidence {
  std::vector<int> vertices;                   // evidence vertex indices
  std::vector<std::vector<LobeSample>> samples;  // their usable samples
  std::vector<Eigen::Vector3d> albedo;         // their per-vertex fit's albedo
};

// Albedo groups of the evidence vertices (leader clustering at `tolerance`, RGB
// distance; groups under min_size join the nearest larger one): where the materials' ks
// is pooled while they are chosen, so that one material's weights do not set another's.
std::vector<int> AlbedoGroups(const std::vector<Eigen::Vector3d>& albedo, double tolerance, int min_size,
                              int* num_groups) {
  std::vector<Eigen::Vector3d> centre;
  std::vector<int> count, group(albedo.size());
  for (std::size_t i = 0; i < albedo.size(); ++i) {
    int g = -1;
    for (std::size_t c = 0; c < centre.size() && g < 0; ++c)
      if ((albedo[i] - centre[c]).norm() < tolerance) g = static_cast<int>(c);
    if (g < 0) {
      g = static_cast<int>(centre.size());
      centre.push_back(albedo[i]);
      count.push_back(0);
    }
    group[i] = g;
    ++count[g];
  }
  std::vector<int> remap(centre.size());
  int big = 0;
  for (std::size_t c = 0; c < centre.size(); ++c) remap[c] = count[c] >= min_size ? big++ : -1;
  if (big == 0) {
    *num_groups = 1;
    return std::vector<int>(albedo.size(), 0);
  }
  for (std::size_t c = 0; c < centre.size(); ++c) {
    if (remap[c] >= 0) continue;
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t d = 0; d < centre.size(); ++d)
      if (remap[d] >= 0 && (centre[c] - centre[d]).norm() < best) {
        best = (centre[c] - centre[d]).norm();
        remap[c] = remap[d];
      }
  }
  for (auto& g : group) g = remap[g];
  *num_groups = big;
  return group;
}

Evidence GatherEvidence(const Mesh& mesh, const VertexGeometry& geom, const SampleSet& photos, const FitOptions& fit,
                        const SharedLobeOptions& o, const std::vector<PixelFootprint>* footprint,
                        std::vector<int>* num_usable, std::vector<int>* num_specular,
                        const InterruptCheck& interrupt) {
  const int n = mesh.NumVertices();
  num_usable->assign(n, 0);
  num_specular->assign(n, 0);
  std::vector<std::vector<LobeSample>> reduced(n);
  photos.ForEachVertex(geom, nullptr, [&](std::size_t v, const std::vector<VertexSample>& samples) {
    ThrowIfInterrupted(interrupt);
    if (!mesh.valid[v]) return;
    int usable = 0, spec = 0;
    for (const auto& s : samples) {
      usable += IsUsable(s);
      spec += IsSpecular(s, fit);
    }
    (*num_usable)[v] = usable;
    (*num_specular)[v] = spec;
    if (spec > 0 && usable >= 4) reduced[v] = Reduce(samples, ContextFor(geom, v, o, footprint));
  });
  Evidence e;
  for (int v = 0; v < n; ++v) {
    if (reduced[v].empty()) continue;
    e.vertices.push_back(v);
    e.samples.push_back(std::move(reduced[v]));
  }
  return e;
}

std::vector<double> Ladder(const SharedLobeOptions& o) {
  std::vector<double> ln_alpha;
  for (int j = 0; j < o.ladder_size; ++j)
    ln_alpha.push_back(std::log(o.ladder_min) +
                       (std::log(o.ladder_max) - std::log(o.ladder_min)) * j / (o.ladder_size - 1));
  return ln_alpha;
}

// The pooled robust noise level: the median absolute residual of every evidence
// vertex's best unregularised ladder fit (all its samples), times 1.4826.
double PooledNoiseSigma(const Evidence& ev, const std::vector<double>& ln_alpha, const FitOptions& fit,
                        const SharedLobeOptions& o, const InterruptCheck& interrupt) {
  std::vector<float> abs_r;
  std::mutex mu;
  ParallelFor(ev.vertices.size(), [&](std::size_t b, std::size_t e) {
    std::vector<float> local;
    for (std::size_t i = b; i < e; ++i) {
      ThrowIfInterrupted(interrupt);
      LinearSolve best;
      double best_alpha = 0;
      best.cost = std::numeric_limits<double>::infinity();
      for (double la : ln_alpha) {
        const LinearSolve x = SolveAtShininess(ev.samples[i], std::exp(la), Fold::kAll, true, fit, o.irls_iterations);
        if (x.cost < best.cost) {
          best = x;
          best_alpha = std::exp(la);
        }
      }
      for (const auto& s : ev.samples[i]) {
        const double l = Lobe(s, best_alpha);
        for (int c = 0; c < 3; ++c)
          local.push_back(static_cast<float>(std::sqrt(s.weight) *
                                             std::abs(s.y[c] - s.light[c] * (best.a[c] * s.n_dot_l + best.w * l))));
      }
    }
    std::lock_guard<std::mutex> lock(mu);
    abs_r.insert(abs_r.end(), local.begin(), local.end());
  }, 16);
  if (abs_r.empty()) return fit.noise_sigma_prior;
  std::nth_element(abs_r.begin(), abs_r.begin() + abs_r.size() / 2, abs_r.end());
  return std::max(1.4826 * abs_r[abs_r.size() / 2], 1e-6);
}

// The pooled material ks at shininess alpha over `members` (evidence indices) on `fold`.
double PooledKs(const Evidence& ev, const std::vector<std::size_t>& members, double alpha, Fold fold,
                const FitOptions& fit, const SharedLobeOptions& o) {
  std::vector<std::pair<double, double>> w_info(members.size());
  ParallelFor(members.size(), [&](std::size_t b, std::size_t e) {
    for (std::size_t m = b; m < e; ++m) {
      const LinearSolve x = SolveAtShininess(ev.samples[members[m]], alpha, fold, true, fit, o.irls_iterations);
      w_info[m] = {x.w, x.info};
    }
  }, 16);
  return WeightedMedianKs(std::move(w_info));
}

Profiles ComputeProfiles(const Evidence& ev, const std::vector<int>& group, int num_groups, double sigma2,
                         const FitOptions& fit, const SharedLobeOptions& o, const InterruptCheck& interrupt) {
  Profiles p;
  p.ln_alpha = Ladder(o);
  p.J = o.ladder_size;
  const std::size_t n = ev.vertices.size();
  std::vector<std::vector<std::size_t>> members(num_groups);
  for (std::size_t i = 0; i < n; ++i) members[group[i]].push_back(i);
  for (int f = 0; f < 2; ++f) {
    const Fold fold = f == 0 ? Fold::kEven : Fold::kOdd;
    p.cost[f].resize(n * p.J);
    for (int j = 0; j < p.J; ++j) {
      ThrowIfInterrupted(interrupt);
      const double alpha = std::exp(p.ln_alpha[j]);
      std::vector<LobePrior> prior(num_groups);
      for (int g = 0; g < num_groups; ++g) prior[g] = PriorFor(PooledKs(ev, members[g], alpha, fold, fit, o), sigma2, o);
      ParallelFor(n, [&](std::size_t b, std::size_t e) {
        for (std::size_t i = b; i < e; ++i)
          p.cost[f][i * p.J + j] = static_cast<float>(
              SolveAtShininess(ev.samples[i], alpha, fold, true, fit, o.irls_iterations, prior[group[i]]).cost);
      }, 16);
    }
  }
  return p;
}

// How many materials: the greedy sets on one fold, scored on the other (both ways);
// one more only while the held-out cost falls by more than min_heldout_gain noise
// variances and every material keeps min_material_vertices evidence vertices.
int ChooseMaterialCount(const Profiles& p, std::size_t n, double sigma2, const SharedLobeOptions& o,
                        std::vector<double>* heldout) {
  auto cost_a = [&](std::size_t i, int j) { return p.A(i, j); };
  auto cost_b = [&](std::size_t i, int j) { return p.B(i, j); };
  const int kmax = std::min(o.max_materials, p.J);
  const std::vector<int> cols_a = GreedyColumns(n, p.J, kmax, cost_a);
  const std::vector<int> cols_b = GreedyColumns(n, p.J, kmax, cost_b);
  int chosen = 1;
  double best = std::numeric_limits<double>::infinity();
  for (int k = 1; k <= static_cast<int>(std::min(cols_a.size(), cols_b.size())); ++k) {
    const std::vector<int> sa(cols_a.begin(), cols_a.begin() + k), sb(cols_b.begin(), cols_b.begin() + k);
    double h = 0;
    std::vector<int> users_a(k, 0), users_b(k, 0);
    for (std::size_t i = 0; i < n; ++i) {
      const int la = ArgminLabel(i, sa, cost_a), lb = ArgminLabel(i, sb, cost_b);
      h += p.B(i, sa[la]) + p.A(i, sb[lb]);
      ++users_a[la];
      ++users_b[lb];
    }
    h /= sigma2;
    heldout->push_back(h);
    const bool populated = *std::min_element(users_a.begin(), users_a.end()) >= o.min_material_vertices &&
                           *std::min_element(users_b.begin(), users_b.end()) >= o.min_material_vertices;
    if (k == 1) {
      best = h;
      continue;
    }
    if (!populated || !(h < best - o.min_heldout_gain)) break;
    best = h;
    chosen = k;
  }
  return chosen;
}

// ICM on the evidence vertices' labels: own cost (cost[i * k + c], the material's
// prior included) plus the Potts prior over the mesh edges between evidence vertices
// (weighted by albedo similarity), in noise variances. `interrupt`: asked every 16384
// vertices of a sweep (Interrupted, *label part-swept: the caller drops it).
void SmoothLabels(const std::vector<double>& cost, int k, const Evidence& ev, const std::vector<std::vector<int>>& nb,
                  const std::vector<int>& evidence_index, const std::vector<Eigen::Vector3d>& albedo, double sigma2,
                  const SharedLobeOptions& o, std::vector<int>* label, const InterruptCheck& interrupt) {
  constexpr std::size_t kInterruptEvery = 16384;
  if (o.label_smoothness <= 0 || k < 2) return;
  const std::size_t n = ev.vertices.size();
  for (int sweep = 0; sweep < o.label_sweeps; ++sweep) {
    int changed = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (i % kInterruptEvery == 0) ThrowIfInterrupted(interrupt);
      const int v = ev.vertices[i];
      double best = std::numeric_limits<double>::infinity();
      int best_k = (*label)[i];
      for (int c = 0; c < k; ++c) {
        double e = cost[i * k + c] / sigma2;
        for (int u : nb[v]) {
          const int iu = evidence_index[u];
          if (iu < 0 || (*label)[iu] == c) continue;
          e += o.label_smoothness * EdgeWeight(albedo[u], albedo[v], o.albedo_similarity);
        }
        if (e < best) {
          best = e;
          best_k = c;
        }
      }
      changed += best_k != (*label)[i];
      (*label)[i] = best_k;
    }
    if (changed == 0) break;
  }
}

// An even subsample of at most `max` of the evidence vertices (all when fewer).
Evidence Subsample(const Evidence& ev, int max) {
  const std::size_t n = ev.vertices.size();
  if (n <= static_cast<std::size_t>(max)) return ev;
  Evidence out;
  for (int i = 0; i < max; ++i) {
    const std::size_t j = static_cast<std::size_t>(static_cast<double>(i) * n / max);
    out.vertices.push_back(ev.vertices[j]);
    out.samples.push_back(ev.samples[j]);
    out.albedo.push_back(ev.albedo[j]);
  }
  return out;
}

void RefineMaterial(const Evidence& ev, const std::vector<std::size_t>& members, double lo, double hi,
                    double sigma2, const FitOptions& fit, const SharedLobeOptions& o, SharedMaterial* mat,
                    const InterruptCheck& interrupt);

// How far the members' own lobe weights scatter around the material's ks (relative),
// from those whose samples pin their weight (information at least 4 times the prior's):
// the robust spread of (w_v - ks) / ks less what their own sigmas explain,
// tau^2 = median(r^2) / 0.455 - median(s^2) (0.455: the median of chi^2(1)), kept in
// [ks_spread_min, ks_spread_max]; and the 1-sigma of the material's ks, 1.2533 tau ks / sqrt(n)
// (a median's).
// The robust cost of `samples` in `fold` at (a, w) and shininess alpha.
double FoldCost(const std::vector<LobeSample>& samples, double alpha, Fold fold, const LinearSolve& x,
                const FitOptions& fit) {
  double cost = 0;
  for (const LobeSample& s : samples) {
    if (!InFold(s, fold)) continue;
    const double l = Lobe(s, alpha);
    for (int c = 0; c < 3; ++c)
      cost += s.weight * LossValue(fit.loss, s.y[c] - s.light[c] * (x.a[c] * s.n_dot_l + x.w * l), fit.loss_scale);
  }
  return cost;
}

// The spread that predicts the photos best: each of `pinned` (evidence indices) fitted
// on one fold of the photos under the prior at a spread, scored on the other fold, both
// ways; the least total over a log ladder within [ks_spread_min, ks_spread_max]. What
// the vertices' own weights hold beyond the material's ks counts only where it
// predicts photos they were not fitted to (sub-pixel sampling errors across a sharp
// highlight do not; a real variation of ks does).
double HeldOutSpread(const Evidence& ev, const std::vector<std::size_t>& pinned, const SharedMaterial& mat,
                     double sigma2, const FitOptions& fit, const SharedLobeOptions& o) {
  constexpr int kSteps = 9;
  std::vector<double> spread(kSteps), total(kSteps, 0.0);
  for (int j = 0; j < kSteps; ++j)
    spread[j] = o.ks_spread_min * std::pow(o.ks_spread_max / o.ks_spread_min, j / (kSteps - 1.0));
  std::vector<double> cost(pinned.size() * kSteps, 0.0);
  ParallelFor(pinned.size(), [&](std::size_t b, std::size_t e) {
    for (std::size_t m = b; m < e; ++m) {
      const std::vector<LobeSample>& samples = ev.samples[pinned[m]];
      for (int j = 0; j < kSteps; ++j) {
        const LobePrior prior = PriorFor(mat.ks, sigma2, o, spread[j]);
        for (const auto& [fit_on, score_on] : {std::pair{Fold::kEven, Fold::kOdd}, std::pair{Fold::kOdd, Fold::kEven}}) {
          const LinearSolve x = SolveAtShininess(samples, mat.shininess, fit_on, true, fit, o.irls_iterations, prior);
          cost[m * kSteps + j] += FoldCost(samples, mat.shininess, score_on, x, fit);
        }
      }
    }
  }, 16);
  for (std::size_t m = 0; m < pinned.size(); ++m)
    for (int j = 0; j < kSteps; ++j) total[j] += cost[m * kSteps + j];
  return spread[std::min_element(total.begin(), total.end()) - total.begin()];
}

void EstimateKsSpread(const Evidence& ev, const std::vector<std::size_t>& members, double sigma2,
                      const FitOptions& fit, const SharedLobeOptions& o, SharedMaterial* mat) {
  mat->ks_spread = o.ks_spread;
  mat->ks_sigma = kSigmaCap;
  if (!(mat->ks > 0)) return;
  const LobePrior prior = PriorFor(mat->ks, sigma2, o);
  std::vector<double> r2(members.size(), -1), s2(members.size(), -1);
  ParallelFor(members.size(), [&](std::size_t b, std::size_t e) {
    for (std::size_t m = b; m < e; ++m) {
      const LinearSolve x = SolveAtShininess(ev.samples[members[m]], mat->shininess, Fold::kAll, true, fit,
                                             o.irls_iterations);
      if (!(x.info >= 4 * prior.lambda)) continue;
      const double r = (x.w - mat->ks) / mat->ks, sd = std::sqrt(sigma2 / x.info) / mat->ks;
      r2[m] = r * r;
      s2[m] = sd * sd;
    }
  }, 16);
  std::vector<double> rr, ss;
  std::vector<std::size_t> pinned;  // the members whose samples pin their own weight
  for (std::size_t m = 0; m < members.size(); ++m)
    if (r2[m] >= 0) {
      rr.push_back(r2[m]);
      ss.push_back(s2[m]);
      pinned.push_back(members[m]);
    }
  if (rr.size() < 8) return;
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  const double median_r2 = median(rr);
  // The weights' scatter beyond what the noise explains bounds the spread from above
  // (it also holds sampling errors and what the weights absorb of a slightly wrong
  // shininess); within it, the spread that predicts held-out photos best.
  const double scatter = std::sqrt(std::max(median_r2 / 0.455 - median(ss), 0.0));
  mat->ks_spread =
      std::clamp(std::min(scatter, HeldOutSpread(ev, pinned, *mat, sigma2, fit, o)), o.ks_spread_min, o.ks_spread_max);
  mat->ks_sigma = 1.2533 * std::sqrt(median_r2 / 0.455) * mat->ks / std::sqrt(static_cast<double>(rr.size()));
}

// The albedo of a material's members: the per-channel median and the robust scatter
// around it (1.4826 times the median absolute deviation over the three channels),
// floored at label_albedo_floor.
void SetMaterialAlbedo(const Evidence& ev, const std::vector<std::size_t>& members, const SharedLobeOptions& o,
                       SharedMaterial* mat) {
  mat->albedo_spread = o.label_albedo_floor;
  if (members.empty()) return;
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  std::vector<double> dev;
  for (int c = 0; c < 3; ++c) {
    std::vector<double> a;
    for (std::size_t m : members) a.push_back(ev.albedo[m][c]);
    mat->albedo[c] = median(a);
    for (double x : a) dev.push_back(std::abs(x - mat->albedo[c]));
  }
  mat->albedo_spread = std::max(1.4826 * median(dev), o.label_albedo_floor);
}

// The Gaussian cost (in noise variances: chi^2 / 2) of a vertex's albedo `a` (1-sigma
// `a_sigma` per channel) under a material's albedo.
double AlbedoLabelCost(const Eigen::Vector3d& a, const Eigen::Vector3d& a_sigma, const SharedMaterial& mat) {
  double chi2 = 0;
  for (int c = 0; c < 3; ++c) {
    const double s = std::isfinite(a_sigma[c]) ? a_sigma[c] : 1.0;
    const double d = a[c] - mat.albedo[c];
    chi2 += d * d / (mat.albedo_spread * mat.albedo_spread + s * s);
  }
  return 0.5 * chi2;
}

// The materials from the pool: their number by the held-out cost, their shininess
// and ks refined over the pool vertices that take them.
// The rows `rows` of a profile set.
Profiles Rows(const Profiles& p, const std::vector<std::size_t>& rows) {
  Profiles out;
  out.J = p.J;
  out.ln_alpha = p.ln_alpha;
  for (int f = 0; f < 2; ++f) {
    out.cost[f].reserve(rows.size() * p.J);
    for (std::size_t i : rows) out.cost[f].insert(out.cost[f].end(), p.cost[f].begin() + i * p.J,
                                                  p.cost[f].begin() + (i + 1) * p.J);
  }
  return out;
}

// The materials from the pool, per albedo group (a material is a shininess and a ks
// shared by vertices of one albedo): each group's count by the held-out cost, each
// material's shininess and ks refined over the group's vertices that take it.
std::vector<SharedMaterial> ChooseMaterials(const Evidence& pool, double sigma2, const FitOptions& fit,
                                            const SharedLobeOptions& o, std::vector<std::vector<double>>* heldout,
                                            const InterruptCheck& interrupt) {
  int num_groups = 1;
  const std::vector<int> group =
      AlbedoGroups(pool.albedo, o.label_albedo_tolerance, o.min_material_vertices, &num_groups);
  const Profiles all = ComputeProfiles(pool, group, num_groups, sigma2, fit, o, interrupt);
  const double step = all.ln_alpha[1] - all.ln_alpha[0];
  std::vector<SharedMaterial> materials;
  heldout->assign(num_groups, {});
  for (int g = 0; g < num_groups; ++g) {
    std::vector<std::size_t> rows;
    for (std::size_t i = 0; i < group.size(); ++i)
      if (group[i] == g) rows.push_back(i);
    if (rows.empty()) continue;
    const Profiles p = Rows(all, rows);
    const std::size_t n = rows.size();
    const int k = ChooseMaterialCount(p, n, sigma2, o, &(*heldout)[g]);
    auto cost_ab = [&](std::size_t i, int j) { return p.A(i, j) + p.B(i, j); };
    std::vector<int> cols = GreedyColumns(n, p.J, k, cost_ab);
    std::sort(cols.begin(), cols.end());
    std::vector<std::vector<std::size_t>> members(cols.size());
    for (std::size_t i = 0; i < n; ++i) members[ArgminLabel(i, cols, cost_ab)].push_back(rows[i]);
    for (std::size_t c = 0; c < cols.size(); ++c) {
      if (members[c].empty()) continue;
      ThrowIfInterrupted(interrupt);
      SharedMaterial mat;
      const double x = p.ln_alpha[cols[c]];
      mat.shininess = std::exp(x);
      RefineMaterial(pool, members[c], std::max(x - step, std::log(kMinShininess)),
                     std::min(x + step, std::log(kMaxShininess)), sigma2, fit, o, &mat, interrupt);
      ThrowIfInterrupted(interrupt);
      EstimateKsSpread(pool, members[c], sigma2, fit, o, &mat);
      SetMaterialAlbedo(pool, members[c], o, &mat);
      mat.determined = mat.log_shininess_sigma < fit.determined_log_sigma &&
                       mat.ks_sigma < fit.determined_rel_sigma * std::max(mat.ks, fit.determined_floor);
      materials.push_back(mat);
    }
  }
  std::sort(materials.begin(), materials.end(),
            [](const SharedMaterial& a, const SharedMaterial& b) { return a.shininess < b.shininess; });
  return materials;
}

// The pooled cost of material members at ln alpha (every sample, each vertex's own
// best (a, w) under the material's prior, its ks pooled at that shininess); *ks: that ks.
double PooledCost(const Evidence& ev, const std::vector<std::size_t>& members, double ln_alpha, double sigma2,
                  const FitOptions& fit, const SharedLobeOptions& o, double* ks = nullptr) {
  const double alpha = std::exp(ln_alpha);
  const double w0 = PooledKs(ev, members, alpha, Fold::kAll, fit, o);
  if (ks) *ks = w0;
  const LobePrior prior = PriorFor(w0, sigma2, o);
  std::vector<double> part(members.size());
  ParallelFor(members.size(), [&](std::size_t b, std::size_t e) {
    for (std::size_t m = b; m < e; ++m)
      part[m] = SolveAtShininess(ev.samples[members[m]], alpha, Fold::kAll, true, fit, o.irls_iterations, prior).cost;
  }, 16);
  double total = 0;
  for (double c : part) total += c;
  return total;
}

// Golden section on ln alpha in [lo, hi]; the 1-sigma from the curvature of the pooled
// cost at the optimum (cost ~ chi^2 / 2 in noise variances).
void RefineMaterial(const Evidence& ev, const std::vector<std::size_t>& members, double lo, double hi,
                    double sigma2, const FitOptions& fit, const SharedLobeOptions& o, SharedMaterial* mat,
                    const InterruptCheck& interrupt) {
  const double g = (std::sqrt(5.0) - 1) / 2;
  double a = lo, b = hi;
  double x1 = b - g * (b - a), x2 = a + g * (b - a);
  double f1 = PooledCost(ev, members, x1, sigma2, fit, o), f2 = PooledCost(ev, members, x2, sigma2, fit, o);
  for (int it = 0; it < o.refine_iterations; ++it) {
    ThrowIfInterrupted(interrupt);
    if (f1 < f2) {
      b = x2;
      x2 = x1;
      f2 = f1;
      x1 = b - g * (b - a);
      f1 = PooledCost(ev, members, x1, sigma2, fit, o);
    } else {
      a = x1;
      x1 = x2;
      f1 = f2;
      x2 = a + g * (b - a);
      f2 = PooledCost(ev, members, x2, sigma2, fit, o);
    }
  }
  const double x = std::clamp(f1 < f2 ? x1 : x2, std::log(kMinShininess), std::log(kMaxShininess));
  mat->shininess = std::exp(x);
  const double h = 0.05;
  const double fm = PooledCost(ev, members, x - h, sigma2, fit, o),
               f0 = PooledCost(ev, members, x, sigma2, fit, o, &mat->ks),
               fp = PooledCost(ev, members, x + h, sigma2, fit, o);
  const double curvature = (fp - 2 * f0 + fm) / (h * h);
  mat->log_shininess_sigma = curvature > 0 ? Cap(std::sqrt(sigma2 / curvature)) : kSigmaCap;
}

// The sigmas of a vertex from its sums: var(w) = 1 / (h33 + prior - sum h_c3^2 / h_cc),
// var(a_c) = 1/h_cc + (h_c3 / h_cc)^2 var(w), times its noise variance (the prior's
// lambda was set against the pooled one); *informative: the samples hold at least as
// much information on w as the prior (they at least halve its variance).
void SetSharedSigmas(const ArrowSums& e, const LobePrior& prior, bool with_lobe, double pooled_sigma2,
                     const SharedMaterial* mat, VertexModel* m, bool* informative) {
  const double sigma2 = e.sigma2 > 0 ? e.sigma2 : pooled_sigma2;
  // lambda = pooled_sigma2 / sd^2 holds the prior's variance at sd^2 against the pooled
  // noise; against the vertex's own, its information is sigma2 / sd^2.
  const double prior_h = with_lobe ? prior.lambda * sigma2 / pooled_sigma2 : 0.0;
  const double schur = Schur(e) + prior_h;
  *informative = with_lobe && Schur(e) >= prior_h;
  const double var_w = with_lobe && schur > 0 ? 1.0 / schur : std::numeric_limits<double>::infinity();
  for (int c = 0; c < 3; ++c) {
    double var = e.hcc[c] > 0 ? 1.0 / e.hcc[c] : std::numeric_limits<double>::infinity();
    if (with_lobe && std::isfinite(var_w) && e.hcc[c] > 0)
      var += (e.hc3[c] / e.hcc[c]) * (e.hc3[c] / e.hcc[c]) * var_w;
    m->albedo_sigma[c] = Cap(std::sqrt(var * sigma2));
  }
  int cmax = 0;
  m->params.Albedo().maxCoeff(&cmax);
  m->kd_sigma = m->albedo_sigma[cmax];
  m->ks_sigma = Cap(std::sqrt(var_w * sigma2));
  m->log_shininess_sigma = mat ? mat->log_shininess_sigma : kSigmaCap;
}

// The final per-vertex solve at its material's shininess under its prior (or diffuse
// where there is no material); its sums (with its robust noise variance) kept in *sums.
VertexModel SolveVertex(const std::vector<LobeSample>& samples, int num_usable, int num_specular,
                        const SharedMaterial* mat, const FitOptions& fit, const SharedLobeOptions& o,
                        double pooled_sigma2, bool* informative, ArrowSums* sums,
                        const LinearSolve* solved = nullptr) {
  *informative = false;
  *sums = ArrowSums{};
  VertexModel m = UndeterminedVertex();
  m.fitted = true;
  m.converged = true;
  m.num_usable = num_usable;
  m.num_specular = num_specular;
  const double alpha = mat ? mat->shininess : kMinShininess;
  const LobePrior prior = mat ? PriorFor(mat->ks, pooled_sigma2, o, mat->ks_spread) : LobePrior{};
  if (samples.empty()) {
    m.params = PhongParams::FromAlbedo(Eigen::Vector3d::Zero(), mat ? mat->ks : 0.0, alpha);
    return m;
  }
  const LinearSolve x =
      solved ? *solved : SolveAtShininess(samples, alpha, Fold::kAll, mat != nullptr, fit, o.irls_iterations, prior);
  m.params = PhongParams::FromAlbedo(x.a, x.w, alpha);
  m.cost = x.cost;
  // The M-estimator noise (as FinishVertexModel) for the sigmas.
  double sse = 0, sum_psi2 = 0, sum_dpsi = 0;
  std::vector<double> abs_r;
  for (const auto& s : samples) {
    const double l = mat ? Lobe(s, alpha) : 0.0;
    for (int c = 0; c < 3; ++c) {
      const double r = s.y[c] - s.light[c] * (x.a[c] * s.n_dot_l + x.w * l);
      sse += r * r;
      const double psi = LossWeight(fit.loss, r, fit.loss_scale) * r;
      sum_psi2 += psi * psi;
      sum_dpsi += LossCurvature(fit.loss, r, fit.loss_scale);
      abs_r.push_back(std::abs(r));
    }
  }
  const int nres = static_cast<int>(abs_r.size());
  *sums = x.sums;
  sums->sigma2 = pooled_sigma2;
  if (nres - 5 >= 3) {
    std::nth_element(abs_r.begin(), abs_r.begin() + nres / 2, abs_r.end());
    sums->sigma2 = RobustNoiseVariance(fit, nres, sum_psi2, sum_dpsi, abs_r[nres / 2]);
  }
  m.rms = nres > 0 ? std::sqrt(sse / nres) : 0.0;
  SetSharedSigmas(*sums, prior, mat != nullptr, pooled_sigma2, mat, &m, informative);
  return m;
}

// The determined bits and coverage class of a shared-model vertex. The albedo from its
// own samples (as ClassifyVertexModel). ks (the posterior under the material's prior)
// determined by its own samples where they hold at least as much information on w as the
// prior; else inherited from the material (kSpecularInherited), and determined through
// it where the material is determined and the vertex's label is its own or trusted (its
// albedo matches the vertex it took the label from). The shininess through the material
// (determined when the material's is and the vertex's lobe is significant).
void ClassifyShared(const FitOptions& fit, const SharedMaterial* mat, bool own_evidence, bool informative,
                    bool label_trusted, VertexModel* m) {
  m->determined = 0;
  const double rel = fit.determined_rel_sigma, floor = fit.determined_floor;
  if (m->num_usable >= fit.min_diffuse_samples &&
      (m->albedo_sigma.array() < rel * m->params.Albedo().array().max(floor)).all())
    m->determined |= kAlbedoDetermined;
  const bool sigma_ok = mat && m->ks_sigma < rel * std::max(m->params.ks, floor);
  // (Under an untrusted label the lobe's shape is open, so its ks is too.)
  const bool own = sigma_ok && informative && label_trusted;
  const bool through = sigma_ok && !informative && mat->determined && label_trusted;
  const bool ks_det = own || through;
  if (ks_det) m->determined |= kKsDetermined;
  if (mat && !informative) m->determined |= kSpecularInherited;
  const bool significant = m->params.ks > fit.ks_significance * m->ks_sigma;
  if (mat && m->params.ks > 0 && (significant || (own_evidence && mat->ks > 0 && mat->determined)))
    m->determined |= kLobePresent;
  if (ks_det && significant && mat->determined && label_trusted) m->determined |= kShininessDetermined;
  if (!(m->determined & kAlbedoDetermined)) m->coverage = Coverage::kNone;
  else if (ks_det && (!significant || (mat->determined && label_trusted))) m->coverage = Coverage::kWellDetermined;
  else if (!own_evidence && !informative) m->coverage = Coverage::kDiffuse;
  else m->coverage = Coverage::kSpecular;
}

// Vertices (or evidence vertices) per batch handed to a SharedLobeSolver: bounds the
// reduced samples held at once (about 4.6 KB per vertex at 64 photos).
constexpr std::size_t kSolveBatch = 16384;

LinearSolve FromResult(const SharedSolveResult& r) {
  LinearSolve x;
  x.a = r.a;
  x.w = r.w;
  x.cost = r.cost;
  x.data_cost = r.data_cost;
  x.info = r.info;
  x.sums = r.sums;
  return x;
}

SharedSolveJob JobFor(int list, const SharedMaterial* mat, double sigma2, const SharedLobeOptions& o) {
  SharedSolveJob job;
  job.list = list;
  job.with_lobe = mat != nullptr;
  job.shininess = mat ? mat->shininess : kMinShininess;
  if (mat) {
    const LobePrior prior = PriorFor(mat->ks, sigma2, o, mat->ks_spread);
    job.w0 = prior.w0;
    job.lambda = prior.lambda;
  }
  return job;
}

// The label costs of every evidence vertex under every material (cost[i * k + c], the
// material's prior and the albedo's term included; data_cost without them), on the solver.
void LabelCostsOn(SharedLobeSolver* solver, const Evidence& ev, const std::vector<SharedMaterial>& materials,
                  const std::vector<VertexModel>& per_vertex, double sigma2, const FitOptions& fit,
                  const SharedLobeOptions& o, std::vector<double>* cost, std::vector<double>* data_cost) {
  const std::size_t ne = ev.vertices.size(), k = materials.size();
  for (std::size_t i0 = 0; i0 < ne; i0 += kSolveBatch) {
    const std::size_t i1 = std::min(ne, i0 + kSolveBatch);
    std::vector<const std::vector<LobeSample>*> lists;
    std::vector<SharedSolveJob> jobs;
    for (std::size_t i = i0; i < i1; ++i) {
      lists.push_back(&ev.samples[i]);
      for (std::size_t c = 0; c < k; ++c) jobs.push_back(JobFor(static_cast<int>(i - i0), &materials[c], sigma2, o));
    }
    const std::vector<SharedSolveResult> r = solver->Solve(lists, jobs, fit, o.irls_iterations);
    GLINT_CHECK(r.size() == jobs.size());
    for (std::size_t i = i0; i < i1; ++i)
      for (std::size_t c = 0; c < k; ++c) {
        const SharedSolveResult& x = r[(i - i0) * k + c];
        const VertexModel& own = per_vertex[ev.vertices[i]];
        (*cost)[i * k + c] = x.cost + sigma2 * AlbedoLabelCost(ev.albedo[i], own.albedo_sigma, materials[c]);
        (*data_cost)[i * k + c] = x.data_cost;
      }
  }
}

}  // namespace

std::vector<SharedSolveResult> SolveSharedJobs(const std::vector<const std::vector<LobeSample>*>& lists,
                                               const std::vector<SharedSolveJob>& jobs, const FitOptions& fit,
                                               int irls_iterations) {
  std::vector<SharedSolveResult> out(jobs.size());
  ParallelFor(jobs.size(), [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      const SharedSolveJob& job = jobs[i];
      GLINT_CHECK(job.list >= 0 && static_cast<std::size_t>(job.list) < lists.size());
      LobePrior prior;
      prior.w0 = job.w0;
      prior.lambda = job.lambda;
      const LinearSolve x =
          SolveAtShininess(*lists[job.list], job.shininess, Fold::kAll, job.with_lobe, fit, irls_iterations, prior);
      SharedSolveResult& r = out[i];
      r.a = x.a;
      r.w = x.w;
      r.cost = x.cost;
      r.data_cost = x.data_cost;
      r.info = x.info;
      r.sums = x.sums;
    }
  }, 64);
  return out;
}

void UpdateSharedLobes(const Mesh& mesh, const VertexGeometry& geom, const PhotoSamples& photo,
                       const FitOptions& fit, const SharedLobeOptions& o, SharedLobeFit* result,
                       std::vector<VertexModel>* model, const std::vector<PixelFootprint>* footprint) {
  const int n = mesh.NumVertices();
  GLINT_CHECK(static_cast<int>(result->sums.size()) == n && static_cast<int>(model->size()) == n);
  GLINT_CHECK(static_cast<int>(photo.flags.size()) == n);
  const double sigma2 = result->noise_sigma * result->noise_sigma;
  const double cos_cone = std::cos(fit.specular_cone_deg * M_PI / 180.0);
  const int index = result->num_photos;
  ParallelFor(n, [&](std::size_t b, std::size_t e) {
    for (std::size_t v = b; v < e; ++v) {
      if (!mesh.valid[v] || (photo.flags[v] & kSampleUnusable)) continue;
      VertexSample s;
      s.rgb = photo.rgb[v].cast<double>();
      const Eigen::Vector3d l = photo.LightDirAt(static_cast<int>(v));
      s.light = photo.LightRgbAt(static_cast<int>(v));
      s.light_dir = l;
      s.n_dot_l = geom.normal_world[v].dot(l);
      s.r_dot_e = Reflect(l, geom.normal_world[v]).dot(geom.view_dir_world[v]);
      s.flags = photo.flags[v];
      s.photo = index;
      LobeSample reduced;
      const SampleContext ctx = ContextFor(geom, v, o, footprint);
      reduced.weight = ctx.weight;
      VertexModel& m = (*model)[v];
      ++m.num_usable;
      if (s.r_dot_e > cos_cone) ++m.num_specular;
      if (!ToLobeSample(s, &reduced)) continue;  // N.L <= 0: the model predicts nothing there
      SetTaps(ctx, l, &reduced);
      const int k = result->material[v];
      const SharedMaterial* mat = k >= 0 ? &result->materials[k] : nullptr;
      const double alpha = mat ? mat->shininess : kMinShininess;
      const LobePrior prior = mat ? PriorFor(mat->ks, sigma2, o, mat->ks_spread) : LobePrior{};
      const bool first = (m.determined & kAlbedoInherited) != 0 || m.num_usable == 1;
      ArrowSums& sums = result->sums[v];
      const double lobe = mat ? Lobe(reduced, alpha) : 0.0;
      AddToSums(reduced, lobe, first ? Eigen::Vector3d::Zero() : m.params.Albedo(), first ? 0.0 : m.params.ks, first,
                fit, &sums);
      LinearSolve x;
      SolveArrow(mat ? WithPrior(sums, prior) : sums, mat != nullptr, &x);
      m.params = PhongParams::FromAlbedo(x.a, mat ? x.w : 0.0, alpha);
      m.rms = RmsFromSums(sums, x.a, mat ? x.w : 0.0);
      m.converged = false;  // the next full fit verifies it
      bool informative = false;
      SetSharedSigmas(sums, prior, mat != nullptr, sigma2, mat, &m, &informative);
      ClassifyShared(fit, mat, m.num_specular > 0, informative, result->label_trusted[v] != 0, &m);
    }
  }, 4096);
  ++result->num_photos;
}

std::vector<VertexModel> FitSharedLobes(const Mesh& mesh, const VertexGeometry& geom, const SampleSet& photos,
                                        const std::vector<VertexModel>& per_vertex, const FitOptions& fit,
                                        const SharedLobeOptions& o, SharedLobeFit* result,
                                        const SharedLobeFit* reuse, const std::vector<PixelFootprint>* footprint,
                                        SharedLobeSolver* solver, const InterruptCheck& interrupt) {
  o.Check();
  const int n = mesh.NumVertices();
  GLINT_CHECK(static_cast<int>(per_vertex.size()) == n && geom.NumVertices() == n);
  GLINT_CHECK(mesh.valid.size() == static_cast<std::size_t>(n));
  SharedLobeFit fitres;
  std::vector<int> num_usable, num_specular;
  Evidence ev = GatherEvidence(mesh, geom, photos, fit, o, footprint, &num_usable, &num_specular, interrupt);
  const std::size_t ne = ev.vertices.size();
  fitres.num_evidence_vertices = static_cast<int>(ne);
  std::vector<int> evidence_index(n, -1);
  for (std::size_t i = 0; i < ne; ++i) evidence_index[ev.vertices[i]] = static_cast<int>(i);
  ThrowIfInterrupted(interrupt);
  const auto nb = VertexNeighbours(mesh, interrupt);
  ThrowIfInterrupted(interrupt);
  std::vector<Eigen::Vector3d> albedo(n);
  std::vector<uint8_t> albedo_known(n, 0);
  for (int v = 0; v < n; ++v) {
    albedo[v] = per_vertex[v].params.Albedo();
    albedo_known[v] = per_vertex[v].num_usable > 0;
  }
  for (int v : ev.vertices) ev.albedo.push_back(albedo[v]);

  // Materials from (a subsample of) the evidence vertices; every evidence vertex's label
  // from its cost under each material, smoothed over the mesh.
  std::vector<int> label(ne, 0);  // index into fitres.materials
  std::vector<uint8_t> confident(ne, 1);
  double sigma2 = fit.noise_sigma_prior * fit.noise_sigma_prior;
  fitres.noise_sigma = fit.noise_sigma_prior;
  if (ne > 0) {
    if (reuse && !reuse->materials.empty()) {
      fitres.noise_sigma = reuse->noise_sigma;
      fitres.heldout_cost = reuse->heldout_cost;
      fitres.materials = reuse->materials;
      for (auto& m : fitres.materials) m.num_vertices = m.num_evidence_vertices = 0;
      sigma2 = fitres.noise_sigma * fitres.noise_sigma;
    } else {
      const Evidence pool = Subsample(ev, o.max_pool_vertices);
      ThrowIfInterrupted(interrupt);
      fitres.noise_sigma = PooledNoiseSigma(pool, Ladder(o), fit, o, interrupt);
      sigma2 = fitres.noise_sigma * fitres.noise_sigma;
      ThrowIfInterrupted(interrupt);
      fitres.materials = ChooseMaterials(pool, sigma2, fit, o, &fitres.heldout_cost, interrupt);
    }
    ThrowIfInterrupted(interrupt);
    const int k = static_cast<int>(fitres.materials.size());
    std::vector<double> cost(ne * k), data_cost(ne * k);
    if (solver) LabelCostsOn(solver, ev, fitres.materials, per_vertex, sigma2, fit, o, &cost, &data_cost);
    else ParallelFor(ne, [&](std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) {
        ThrowIfInterrupted(interrupt);
        for (int c = 0; c < k; ++c) {
          const SharedMaterial& mat = fitres.materials[c];
          const LinearSolve x = SolveAtShininess(ev.samples[i], mat.shininess, Fold::kAll, true, fit,
                                                 o.irls_iterations, PriorFor(mat.ks, sigma2, o, mat.ks_spread));
          // The vertex's albedo under the material's joins its samples' cost.
          const VertexModel& own = per_vertex[ev.vertices[i]];
          cost[i * k + c] = x.cost + sigma2 * AlbedoLabelCost(ev.albedo[i], own.albedo_sigma, mat);
          data_cost[i * k + c] = x.data_cost;
        }
      }
    }, 64);
    ThrowIfInterrupted(interrupt);
    for (std::size_t i = 0; i < ne; ++i)
      label[i] = static_cast<int>(std::min_element(cost.begin() + i * k, cost.begin() + (i + 1) * k) -
                                  (cost.begin() + i * k));
    SmoothLabels(cost, k, ev, nb, evidence_index, albedo, sigma2, o, &label, interrupt);
    ThrowIfInterrupted(interrupt);
    // A label is confident where every other material costs the vertex at least
    // label_margin noise variances more (a likelihood ratio of e^(margin/2)).
    // And no material fits it: its samples cost it at least label_misfit noise variances
    // more under its label than under its own per-vertex fit (a material the photos have
    // not shown enough of to be chosen).
    confident.assign(ne, 1);
    for (std::size_t i = 0; i < ne; ++i) {
      ++fitres.materials[label[i]].num_evidence_vertices;
      for (int c = 0; c < k; ++c)
        if (c != label[i] && (cost[i * k + c] - cost[i * k + label[i]]) / sigma2 < o.label_margin) confident[i] = 0;
      const VertexModel& own = per_vertex[ev.vertices[i]];
      if (own.fitted && own.num_usable > 0 && 2 * (data_cost[i * k + label[i]] - own.cost) / sigma2 > o.label_misfit)
        confident[i] = 0;
    }
  }

  // Every vertex's label: its own where it is confident, else that of the nearest
  // confident vertex along the mesh (through similar albedo), trusted where the albedo
  // matches; where no vertex is confident, the nearest evidence vertex's (untrusted).
  fitres.material.assign(n, -1);
  fitres.label_trusted.assign(n, 0);
  if (!fitres.materials.empty()) {
    std::vector<uint8_t> source(n, 0);
    bool any_confident = false;
    for (std::size_t i = 0; i < ne; ++i) any_confident = any_confident || confident[i];
    for (std::size_t i = 0; i < ne; ++i) source[ev.vertices[i]] = any_confident ? confident[i] : 1;
    const std::vector<int> from =
        NearestSource(mesh, nb, source, albedo, albedo_known, o.albedo_similarity, interrupt);
    for (int v = 0; v < n; ++v) {
      if (!mesh.valid[v]) continue;
      const int src = from[v];
      fitres.material[v] = src >= 0 ? label[evidence_index[src]] : 0;
      fitres.label_trusted[v] = src >= 0 && confident[evidence_index[src]] &&
                                (src == v || (albedo_known[v] && albedo_known[src] &&
                                              (albedo[v] - albedo[src]).norm() < o.label_albedo_tolerance));
    }
  }

  // Every vertex's (a, w) at its material's shininess.
  fitres.sums.assign(n, ArrowSums{});
  fitres.num_photos = fitres.materials_photos = static_cast<int>(photos.size());
  std::vector<VertexModel> model(n, UndeterminedVertex());
  for (auto& m : model) m.fitted = true;
  // (solved: the vertex's solve from the solver; nullptr: solved here.)
  auto finish = [&](std::size_t v, const std::vector<LobeSample>& s, const LinearSolve* solved) {
    const int k = fitres.material[v];
    const SharedMaterial* mat = k >= 0 ? &fitres.materials[k] : nullptr;
    bool informative = false;
    model[v] =
        SolveVertex(s, num_usable[v], num_specular[v], mat, fit, o, sigma2, &informative, &fitres.sums[v], solved);
    model[v].converged = per_vertex[v].converged || per_vertex[v].num_usable == 0;
    ClassifyShared(fit, mat, evidence_index[v] >= 0, informative, fitres.label_trusted[v] != 0, &model[v]);
  };
  if (!solver) {
    photos.ForEachVertex(geom, nullptr, [&](std::size_t v, const std::vector<VertexSample>& samples) {
      ThrowIfInterrupted(interrupt);
      if (!mesh.valid[v]) return;
      const int ei = evidence_index[v];
      const std::vector<LobeSample> reduced =
          ei >= 0 ? std::vector<LobeSample>() : Reduce(samples, ContextFor(geom, v, o, footprint));
      finish(v, ei >= 0 ? ev.samples[ei] : reduced, nullptr);
    });
  } else {
    // In batches of vertices: their samples reduced (the evidence vertices' are), solved
    // on the solver, finished here.
    for (int v0 = 0; v0 < n; v0 += static_cast<int>(kSolveBatch)) {
      ThrowIfInterrupted(interrupt);
      const int v1 = std::min(n, v0 + static_cast<int>(kSolveBatch));
      std::vector<int> to_reduce;
      for (int v = v0; v < v1; ++v)
        if (mesh.valid[v] && evidence_index[v] < 0) to_reduce.push_back(v);
      std::vector<std::vector<LobeSample>> reduced(v1 - v0);
      photos.ForEachVertex(geom, &to_reduce, [&](std::size_t i, const std::vector<VertexSample>& samples) {
        const int v = to_reduce[i];
        reduced[v - v0] = Reduce(samples, ContextFor(geom, v, o, footprint));
      });
      std::vector<const std::vector<LobeSample>*> lists(v1 - v0);
      std::vector<SharedSolveJob> jobs;
      std::vector<int> job_of(v1 - v0, -1);
      for (int v = v0; v < v1; ++v) {
        const int ei = evidence_index[v];
        lists[v - v0] = ei >= 0 ? &ev.samples[ei] : &reduced[v - v0];
        if (!mesh.valid[v] || lists[v - v0]->empty()) continue;
        const int k = fitres.material[v];
        job_of[v - v0] = static_cast<int>(jobs.size());
        jobs.push_back(JobFor(v - v0, k >= 0 ? &fitres.materials[k] : nullptr, sigma2, o));
      }
      const std::vector<SharedSolveResult> r = jobs.empty() ? std::vector<SharedSolveResult>()
                                                            : solver->Solve(lists, jobs, fit, o.irls_iterations);
      GLINT_CHECK(r.size() == jobs.size());
      ParallelFor(v1 - v0, [&](std::size_t b, std::size_t e) {
        for (std::size_t i = b; i < e; ++i) {
          const std::size_t v = v0 + i;
          if (!mesh.valid[v]) continue;
          if (job_of[i] < 0) {
            finish(v, *lists[i], nullptr);
            continue;
          }
          const LinearSolve x = FromResult(r[job_of[i]]);
          finish(v, *lists[i], &x);
        }
      }, 256);
    }
  }
  for (int v = 0; v < n; ++v)
    if (mesh.valid[v] && fitres.material[v] >= 0) ++fitres.materials[fitres.material[v]].num_vertices;

  // Inheritance for display and export: the albedo where there is no usable sample,
  // ks where the vertex's own samples leave it undetermined.
  std::vector<uint8_t> active(n, 0), fixed_albedo(n, 0), fixed_ks(n, 0);
  for (int v = 0; v < n; ++v) {
    active[v] = mesh.valid[v];
    fixed_albedo[v] = mesh.valid[v] && model[v].num_usable > 0;
    fixed_ks[v] = mesh.valid[v] && (model[v].determined & kKsDetermined);
  }
  ThrowIfInterrupted(interrupt);
  std::vector<Eigen::Vector3d> own_albedo(n);
  for (int v = 0; v < n; ++v) own_albedo[v] = model[v].params.Albedo();
  // The albedo where there is no usable sample: the nearest sampled vertex's, then the
  // harmonic fill from there (one pass for the three channels).
  std::vector<Eigen::Vector3d> inherited_albedo = own_albedo;
  if (std::any_of(fixed_albedo.begin(), fixed_albedo.end(), [](uint8_t f) { return f != 0; })) {
    const std::vector<int> from =
        NearestSource(mesh, nb, fixed_albedo, own_albedo, fixed_albedo, o.albedo_similarity, interrupt);
    std::vector<uint8_t> reach(n, 0);
    for (int v = 0; v < n; ++v) {
      if (!active[v] || from[v] < 0) continue;
      reach[v] = 1;
      inherited_albedo[v] = own_albedo[from[v]];
    }
    HarmonicFill(nb, fixed_albedo, reach, own_albedo, fixed_albedo, o.albedo_similarity, o.inherit_sweeps,
                 &inherited_albedo, interrupt);
    for (int v = 0; v < n; ++v)
      if (!reach[v]) inherited_albedo[v] = own_albedo[v];
      else inherited_albedo[v] = inherited_albedo[v].cwiseMax(0.0);
  }
  for (int v = 0; v < n; ++v) {
    if (!active[v] || fixed_albedo[v] || inherited_albedo[v] == own_albedo[v]) continue;
    model[v].params = PhongParams::FromAlbedo(inherited_albedo[v], model[v].params.ks, model[v].params.shininess);
    model[v].determined |= kAlbedoInherited;
  }
  if (result) *result = std::move(fitres);
  return model;
}

}  // namespace glint
