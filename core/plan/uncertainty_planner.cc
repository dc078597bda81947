// The uncertainty planner's fast evaluation: per vertex, the information (a, ks,
// ln alpha) of its samples in closed form (block-arrowhead 5x5), kept in the
// PlannerCache and updated with the new photos only, and each candidate's expected
// reduction of the area-weighted uncertainty; candidates outside the specular cone four
// at a time.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>

#include "core/model/phong.h"
#include "core/model/phong_jacobian.h"
#include "core/plan/planner_internal.h"
#include "core/util/parallel.h"

namespace glint {
namespace plan_internal {

PlanParams MakePlanParams(const VertexModel& m, const FitOptions& fo, const PlannerOptions& po) {
  PlanParams p;
  const bool albedo_known = m.determined & kAlbedoDetermined;
  p.albedo = albedo_known ? m.params.Albedo() : Eigen::Vector3d::Constant(po.prior_albedo);
  const bool ks_known = m.determined & kKsDetermined;
  p.ks = (ks_known && m.params.ks > 0) ? m.params.ks : po.prior_ks;
  p.alpha = (m.determined & kShininessDetermined) ? m.params.shininess : po.prior_shininess;
  // A lobe established as absent (ks determined to be 0) leaves no shininess to learn.
  p.shininess_matters = !(ks_known && m.params.ks == 0);
  for (int c = 0; c < 3; ++c) p.albedo_tau[c] = fo.determined_rel_sigma * std::max(p.albedo[c], fo.determined_floor);
  p.tau = Eigen::Vector3d(0, fo.determined_rel_sigma * std::max(p.ks, fo.determined_floor), fo.determined_log_sigma);
  if (!po.shared_materials) return p;
  // Specular determined through a shared material (not by the vertex's own samples):
  // what the material knows is information the planner need not ask the photos for, so
  // its light goes where a material or a label is still open.
  const uint8_t through_material = kSpecularInherited | kKsDetermined | kShininessDetermined;
  if ((m.determined & through_material) == through_material && m.ks_sigma > 0 && m.log_shininess_sigma > 0) {
    p.prior_info_ks = 1.0 / (m.ks_sigma * m.ks_sigma);
    p.prior_info_log_shininess = 1.0 / (m.log_shininess_sigma * m.log_shininess_sigma);
  } else {
    // The shininess is the material's: held at a tenth of its threshold, out of the score.
    p.prior_info_log_shininess = 1.0 / (0.01 * p.tau[2] * p.tau[2]);
  }
  p.shininess_matters = false;
  return p;
}

namespace {

// AddSampleInfo on Info5 (the same Jacobian).
inline void AddSampleInfo5(const PlanParams& p, double nl, double re, const Eigen::Vector3d& light, double inv_var,
                           double cos_cone, Info5* h) {
  const PhongSampleLobe<double> lobe = PhongLobeOfSample(nl, re, p.alpha, cos_cone);
  for (int c = 0; c < 3; ++c) {
    const PhongJacobian<double> d = PhongChannelJacobian(lobe, 0.0, p.ks, light[c]);
    const double j0 = d.d_albedo, j3 = d.d_ks, j4 = d.d_log_alpha;
    const double x0 = inv_var * j0, x3 = inv_var * j3, x4 = inv_var * j4;
    h->d[c] += x0 * j0;
    h->b[c][0] += x0 * j3;
    h->b[c][1] += x0 * j4;
    h->e[0] += x3 * j3;
    h->e[1] += x3 * j4;
    h->e[2] += x4 * j4;
  }
}

// Score on Info5: the same prior, variances and terms. The terms are summed as one
// logarithm of the product of (1 + ratio) over the parameters below kNothingRatio
// (the others count 1), and the albedo's worst channel is its largest ratio.
inline double Score5(const Info5& h, const PlanParams& p) {
  constexpr double kPrior = 1e-6;
  double s00 = h.e[0] + kPrior, s01 = h.e[1], s11 = h.e[2] + kPrior;
  double inv_d[3];
  for (int c = 0; c < 3; ++c) {
    inv_d[c] = 1.0 / (h.d[c] + kPrior);
    s00 -= h.b[c][0] * h.b[c][0] * inv_d[c];
    s01 -= h.b[c][0] * h.b[c][1] * inv_d[c];
    s11 -= h.b[c][1] * h.b[c][1] * inv_d[c];
  }
  const double inv_det = 1.0 / (s00 * s11 - s01 * s01);
  const double var_ks = s11 * inv_det, var_shin = s00 * inv_det;
  double r_albedo = 0;
  bool albedo_unknown = false;
  for (int c = 0; c < 3; ++c) {
    const double u0 = h.b[c][0] * inv_d[c], u1 = h.b[c][1] * inv_d[c];
    const double var = inv_d[c] + (u0 * (s11 * u0 - s01 * u1) + u1 * (s00 * u1 - s01 * u0)) * inv_det;
    const double r = var / (p.albedo_tau[c] * p.albedo_tau[c]);
    if (!(r >= 0) || !(r < kNothingRatio)) albedo_unknown = true;  // NaN, negative, Inf or beyond: 1
    else r_albedo = std::max(r_albedo, r);
  }
  double unknown = 0, product = 1;
  auto add = [&](double r) {
    if (r >= 0 && r < kNothingRatio) product *= 1 + r;
    else unknown += 1;
  };
  if (albedo_unknown) unknown += 1;
  else product *= 1 + r_albedo;
  add(var_ks / (p.tau[1] * p.tau[1]));
  if (p.shininess_matters) add(var_shin / (p.tau[2] * p.tau[2]));
  static const double kNothing = std::log1p(kNothingRatio);
  return (unknown + std::log(product) / kNothing) / 3.0;
}

// Most candidate-vertex gains kept between calls (8 bytes each); beyond, every call
// evaluates every pair (max_plan_vertices = 0 on a large mesh).
constexpr std::size_t kMaxKeptPairs = std::size_t{8} << 20;

bool SameShadowOptions(const ShadowMapOptions& a, const ShadowMapOptions& b) {
  return a.resolution == b.resolution && a.slope_bias == b.slope_bias && a.constant_bias == b.constant_bias &&
         a.max_bias == b.max_bias;
}

bool SameParams(const PlanParams& a, const PlanParams& b) {
  return a.albedo == b.albedo && a.ks == b.ks && a.alpha == b.alpha && a.shininess_matters == b.shininess_matters &&
         a.tau == b.tau && a.albedo_tau == b.albedo_tau && a.prior_info_ks == b.prior_info_ks &&
         a.prior_info_log_shininess == b.prior_info_log_shininess;
}

}  // namespace

// The evaluated vertices and the area each stands for: every visible vertex with its
// own area, or a systematic area-proportional sample of max_plan_vertices draws (a
// vertex drawn k times stands for k equal shares of the visible area).
void SelectPlanVertices(const std::vector<double>& area, double visible_area, int max_plan_vertices,
                        std::vector<int>* verts, std::vector<double>* weight) {
  weight->clear();
  if (max_plan_vertices > 0 && static_cast<int>(verts->size()) > max_plan_vertices) {
    const int m = max_plan_vertices;
    const double share = visible_area / m;
    std::vector<int> sel;
    double cum = 0;
    int next = 0;
    for (int v : *verts) {
      cum += area[v];
      int k = 0;
      while (next < m && (next + 0.5) * share < cum) {
        ++k;
        ++next;
      }
      if (k > 0) {
        sel.push_back(v);
        weight->push_back(k * share);
      }
    }
    *verts = std::move(sel);
  } else {
    for (int v : *verts) weight->push_back(area[v]);
  }
}

// The per-candidate shadow tests of the evaluated vertices, kept while the mesh, the
// candidates (in the world frame), the vertices and the shadow options are the same.
// `parallel`: the candidates split over the threads (each shadow map's rasterisation
// also is); else one after the other, as the reference did.
void EnsureShadowTests(const Mesh& mesh, const VertexGeometry& geom, const std::vector<Eigen::Vector3d>& cands_world,
                       const ShadowMapOptions& smo, bool cast_shadows, bool parallel, PlannerCache::State* st) {
  std::vector<Eigen::Vector3d> normal(st->vertices.size());
  for (std::size_t i = 0; i < st->vertices.size(); ++i) normal[i] = geom.normal_world[st->vertices[i]];
  if (st->shadow_valid && st->shadow_cands_world == cands_world && st->shadow_vertices == st->vertices &&
      st->shadow_normal == normal && SameShadowOptions(st->shadow_options, smo) && st->shadow_cast == cast_shadows)
    return;
  st->stats.shadow_tests_computed = true;
  st->shadow_cands_world = cands_world;
  st->shadow_vertices = st->vertices;
  st->shadow_normal = std::move(normal);
  st->shadow_options = smo;
  st->shadow_cast = cast_shadows;
  st->occluded.assign(cands_world.size(), std::vector<uint8_t>(st->vertices.size(), 0));
  st->pairs_valid = false;
  if (cast_shadows) {
    ParallelFor(cands_world.size(), [&](std::size_t b, std::size_t e) {
      for (std::size_t ci = b; ci < e; ++ci) {
        const Eigen::Vector3d& l = cands_world[ci];
        const ShadowMap shadow(mesh, l, smo);
        std::vector<uint8_t>& occ = st->occluded[ci];
        for (std::size_t i = 0; i < st->vertices.size(); ++i) {
          const int v = st->vertices[i];
          const double nl = geom.normal_world[v].dot(l);
          occ[i] = nl > 0 && shadow.Occluded(mesh.positions[v].cast<double>(), nl) ? 1 : 0;
        }
      }
    }, parallel ? 1 : cands_world.size());
  }
  st->shadow_valid = true;
}

// The gains of one vertex for its candidates outside the specular cone, four at a
// time (GCC vector extensions: an AVX2 clone where the CPU has it, SSE2 pairs
// otherwise, the same arithmetic in both). Outside the cone a sample adds to the
// albedo diagonal only (the lobe's Jacobian rows are zero), so Score5 needs d_c +
// inv_var (S_c N.L)^2 with the rest of the vertex's information unchanged.

struct OutsideCone {
  double dp[3];           // d_c + prior
  double light[3];        // S of the candidates' photo
  double b0[3], b1[3];    // H(c, 3), H(c, 4)
  double bb[3][3];        // b0^2, b0 b1, b1^2 per channel
  double e00, e01, e11;   // (ks, ln alpha) block + prior
  double inv_tau2[3], inv_tau2_ks, inv_tau2_shin;
  double lobe_unknown, lobe_product;  // uncoupled: the (ks, ln alpha) terms, the same for every candidate
  double inv_var, score, weight, inv_nothing;
  bool coupled, shininess_matters;
};

using v4d = double __attribute__((vector_size(32)));
using v4l = int64_t __attribute__((vector_size(32)));

// ln x for finite x >= 1 (musl's log: the reduction to [sqrt(2)/2, sqrt(2)] and its
// polynomial, < 1 ulp), branch-free over the lanes.
// (An out-parameter: a 32-byte vector is not passed by value across the ABI.)
__attribute__((always_inline)) inline void LogAtLeastOne(const v4d& x, v4d* out) {
  const v4l bits = (v4l)x;
  v4l hx = (bits >> 32) + (0x3ff00000 - 0x3fe6a09e);
  const v4l k = (hx >> 20) - 0x3ff;
  hx = (hx & 0x000fffff) + 0x3fe6a09e;
  const v4d m = (v4d)((hx << 32) | (bits & 0xffffffffLL));
  const v4d f = m - 1.0;
  const v4d hfsq = 0.5 * f * f;
  const v4d s = f / (2.0 + f);
  const v4d z = s * s, w = z * z;
  const v4d t1 = w * (3.999999999940941908e-01 + w * (2.222219843214978396e-01 + w * 1.531383769920937332e-01));
  const v4d t2 = z * (6.666666666666735130e-01 +
                      w * (2.857142874366239149e-01 + w * (1.818357216161805012e-01 + w * 1.479819860511658591e-01)));
  const v4d dk = (v4d)(k | 0x4330000000000000LL) - 4503599627370496.0;  // k >= 0 as a double
  *out = s * (hfsq + t2 + t1) + dk * 1.90821492927058770002e-10 - hfsq + f + dk * 6.93147180369123816490e-01;
}

// AVX2 where the CPU has it, chosen at load time by an ifunc resolver. Not under TSan:
// it instruments the resolver, which runs before its runtime is up (every program that
// links the planner crashed at load in the TSan build); that build takes the default.
#if defined(__SANITIZE_THREAD__)  // gcc's -fsanitize=thread
#define GLINT_AVX2_CLONES
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)  // clang's
#define GLINT_AVX2_CLONES
#endif
#endif
#if !defined(GLINT_AVX2_CLONES)
#define GLINT_AVX2_CLONES __attribute__((target_clones("avx2", "default")))
#endif

// out[k] = weight * (score - score with a sample at N.L = nl[k]), n a multiple of 4.
GLINT_AVX2_CLONES void OutsideConeGains(const OutsideCone& c, const double* nl,
                                                                          std::size_t n, double* out) {
  const v4d zero = {0, 0, 0, 0}, one = {1, 1, 1, 1};
  for (std::size_t i = 0; i < n; i += 4) {
    v4d x;
    std::memcpy(&x, nl + i, sizeof x);
    v4d id[3], var[3];
    for (int ch = 0; ch < 3; ++ch) {
      const v4d j0 = c.light[ch] * x;
      id[ch] = 1.0 / (c.dp[ch] + c.inv_var * j0 * j0);
    }
    v4d unknown = zero + c.lobe_unknown, product = zero + c.lobe_product;
    if (c.coupled) {
      v4d s00 = zero + c.e00, s01 = zero + c.e01, s11 = zero + c.e11;
      for (int ch = 0; ch < 3; ++ch) {
        s00 -= c.bb[ch][0] * id[ch];
        s01 -= c.bb[ch][1] * id[ch];
        s11 -= c.bb[ch][2] * id[ch];
      }
      const v4d inv_det = 1.0 / (s00 * s11 - s01 * s01);
      for (int ch = 0; ch < 3; ++ch) {
        const v4d u0 = c.b0[ch] * id[ch], u1 = c.b1[ch] * id[ch];
        var[ch] = id[ch] + (u0 * (s11 * u0 - s01 * u1) + u1 * (s00 * u1 - s01 * u0)) * inv_det;
      }
      unknown = zero;
      product = one;
      const v4d r_ks = s11 * inv_det * c.inv_tau2_ks;
      const v4l ok_ks = (r_ks >= 0) & (r_ks < kNothingRatio);
      product = ok_ks ? product * (1 + r_ks) : product;
      unknown = ok_ks ? unknown : unknown + 1;
      if (c.shininess_matters) {
        const v4d r_sh = s00 * inv_det * c.inv_tau2_shin;
        const v4l ok_sh = (r_sh >= 0) & (r_sh < kNothingRatio);
        product = ok_sh ? product * (1 + r_sh) : product;
        unknown = ok_sh ? unknown : unknown + 1;
      }
    } else {
      for (int ch = 0; ch < 3; ++ch) var[ch] = id[ch];
    }
    v4l all_ok = {-1, -1, -1, -1};
    v4d r_albedo = zero;
    for (int ch = 0; ch < 3; ++ch) {
      const v4d r = var[ch] * c.inv_tau2[ch];
      const v4l ok = (r >= 0) & (r < kNothingRatio);  // NaN, negative, Inf or beyond: 'nothing known'
      all_ok &= ok;
      r_albedo = (ok & (r > r_albedo)) ? r : r_albedo;
    }
    product = all_ok ? product * (1 + r_albedo) : product;
    unknown = all_ok ? unknown : unknown + 1;
    v4d log_product;
    LogAtLeastOne(product, &log_product);
    const v4d g = c.weight * (c.score - (unknown + log_product * c.inv_nothing) / 3.0);
    std::memcpy(out + i, &g, sizeof g);
  }
}

namespace {

// One vertex's gain for each candidate that lights it, written to out[k] for the
// entries k of its row. `nl_buf`, `idx_buf`, `gain_buf`: scratch.
void VertexGains(const PlannerCache::State& st, std::size_t i, const std::vector<Eigen::Vector3d>& cands_world,
                 const Eigen::Vector3d& light_rgb, double inv_var, double cos_cone, double* out,
                 std::vector<double>* nl_buf, std::vector<uint32_t>* idx_buf, std::vector<double>* gain_buf) {
  const uint32_t k0 = st.row[i], k1 = st.row[i + 1];
  const double score = st.score[i];
  if (!(score > 0)) {
    std::fill(out, out + (k1 - k0), 0.0);
    return;
  }
  const PlanParams& p = st.params[i];
  const Info5& h0 = st.info[i];
  const Eigen::Vector3d& nrm = st.normal[i];
  const Eigen::Vector3d& e = st.view[i];
  const double w = st.weight[i];
  const double amax = p.albedo.maxCoeff(), lmax = light_rgb.maxCoeff();
  // (a N.L + ks lobe) S stays below 0.98 whatever the lobe (<= 1): no saturation test needed.
  const double sat_slack = 0.98 * (1 - 1e-12);
  nl_buf->clear();
  idx_buf->clear();
  for (uint32_t k = k0; k < k1; ++k) {
    // A near lamp: its direction from this vertex, its radiance scaled by the falloff.
    double falloff;
    const Eigen::Vector3d l = CandidateLightAt(st, cands_world, st.cand[k], i, &falloff);
    const double nl = nrm.dot(l);
    const double re = Reflect(l, nrm).dot(e);
    const double lmax_here = falloff * lmax;
    if ((amax * nl + p.ks) * lmax_here >= sat_slack) {
      // A sample that would saturate brings nothing.
      const double peak = (amax * nl + p.ks * SpecularLobe(re, p.alpha)) * lmax_here;
      if (peak >= 0.98) {
        out[k - k0] = 0;
        continue;
      }
    }
    if (re > cos_cone) {
      // In the specular cone (few candidates): the general update.
      Info5 h = h0;
      AddSampleInfo5(p, nl, re, falloff * light_rgb, inv_var, cos_cone, &h);
      out[k - k0] = w * (score - Score5(h, p));
      continue;
    }
    // Outside the cone a sample informs the albedo by (S N.L)^2 per channel: the
    // falloff goes with N.L.
    nl_buf->push_back(falloff * nl);
    idx_buf->push_back(k - k0);
  }
  if (nl_buf->empty()) return;
  constexpr double kPrior = 1e-6;
  plan_internal::OutsideCone c;
  c.coupled = false;
  for (int ch = 0; ch < 3; ++ch) {
    c.dp[ch] = h0.d[ch] + kPrior;
    c.light[ch] = light_rgb[ch];
    c.b0[ch] = h0.b[ch][0];
    c.b1[ch] = h0.b[ch][1];
    c.bb[ch][0] = h0.b[ch][0] * h0.b[ch][0];
    c.bb[ch][1] = h0.b[ch][0] * h0.b[ch][1];
    c.bb[ch][2] = h0.b[ch][1] * h0.b[ch][1];
    c.inv_tau2[ch] = 1.0 / (p.albedo_tau[ch] * p.albedo_tau[ch]);
    c.coupled |= h0.b[ch][0] != 0 || h0.b[ch][1] != 0;
  }
  c.e00 = h0.e[0] + kPrior;
  c.e01 = h0.e[1];
  c.e11 = h0.e[2] + kPrior;
  c.inv_tau2_ks = 1.0 / (p.tau[1] * p.tau[1]);
  c.inv_tau2_shin = 1.0 / (p.tau[2] * p.tau[2]);
  c.shininess_matters = p.shininess_matters;
  c.inv_var = inv_var;
  c.score = score;
  c.weight = w;
  c.inv_nothing = 1.0 / std::log1p(kNothingRatio);
  // Uncoupled (no lobe information yet): the (ks, ln alpha) block is the prior's.
  c.lobe_unknown = 0;
  c.lobe_product = 1;
  if (!c.coupled) {
    const double inv_det = 1.0 / (c.e00 * c.e11 - c.e01 * c.e01);
    auto add = [&](double r) {
      if (r >= 0 && r < kNothingRatio) c.lobe_product *= 1 + r;
      else c.lobe_unknown += 1;
    };
    add(c.e11 * inv_det * c.inv_tau2_ks);
    if (p.shininess_matters) add(c.e00 * inv_det * c.inv_tau2_shin);
  }
  const std::size_t n = nl_buf->size(), padded = (n + 3) / 4 * 4;
  nl_buf->resize(padded, 0.0);
  gain_buf->resize(padded);
  plan_internal::OutsideConeGains(c, nl_buf->data(), padded, gain_buf->data());
  for (std::size_t j = 0; j < n; ++j) out[(*idx_buf)[j]] = (*gain_buf)[j];
}

}  // namespace

std::vector<LightSuggestion> EvaluateIncremental(const VertexGeometry& geom, const SampleSet& photos,
                                                 const std::vector<VertexModel>& model, const FitOptions& fo,
                                                 const SamplerOptions& so, const PlannerOptions& po,
                                                 const std::vector<Eigen::Vector3d>& cands,
                                                 const std::vector<Eigen::Vector3d>& cands_world,
                                                 double visible_area, PlannerCache::State* st) {
  const std::size_t nv = st->vertices.size(), nc = cands.size();
  const double inv_var = 1.0 / (po.noise_sigma * po.noise_sigma);
  const double cos_cone = std::cos(fo.specular_cone_deg * kDeg);
  const double cos_grazing = std::cos(so.grazing_light_deg * kDeg);
  const Eigen::Vector3d light_rgb = photos.empty() ? Eigen::Vector3d::Ones() : photos.LightRgb(photos.size() - 1);

  // The candidates lighting each vertex (from the shadow tests and the grazing limit).
  if (!st->pairs_valid || st->pairs_cos_grazing != cos_grazing) {
    st->row.assign(nv + 1, 0);
    st->cand.clear();
    for (std::size_t i = 0; i < nv; ++i) {
      const Eigen::Vector3d& nrm = st->normal[i];
      for (std::size_t ci = 0; ci < nc; ++ci) {
        double falloff;
        const Eigen::Vector3d l = CandidateLightAt(*st, cands_world, ci, i, &falloff);  // a near lamp's own
        if (!(nrm.dot(l) < cos_grazing) && !st->occluded[ci][i]) st->cand.push_back(static_cast<uint16_t>(ci));
      }
      st->row[i + 1] = static_cast<uint32_t>(st->cand.size());
    }
    st->pairs_valid = true;
    st->pairs_cos_grazing = cos_grazing;
    st->info_valid.assign(nv, 0);
    st->folded.clear();
    st->folded_flags.clear();
    st->contrib.clear();
  }
  // The vertex state is for these vertices (a new selection or geometry drops it).
  if (st->info_valid.size() != nv) {
    st->info_valid.assign(nv, 0);
    st->folded.clear();
    st->folded_flags.clear();
  }
  st->params.resize(nv);
  st->info.resize(nv);
  st->score.resize(nv);
  // Photos: folded ones must be the same, else everything is refolded.
  std::vector<PlannerCache::State::PhotoKey> keys(photos.size());
  for (std::size_t p = 0; p < photos.size(); ++p)
    keys[p] = {photos.LightDirWorld(p), photos.LightRgb(p), photos.PhotoId(p)};
  bool prefix = st->folded.size() <= keys.size();
  for (std::size_t p = 0; prefix && p < st->folded.size(); ++p) prefix = st->folded[p] == keys[p];
  if (!prefix) {
    std::fill(st->info_valid.begin(), st->info_valid.end(), 0);
    st->folded.clear();
    st->folded_flags.clear();
  }
  // The information itself depends on the noise and the specular cone.
  if (st->key_inv_var != inv_var || st->key_cos_cone != cos_cone) {
    std::fill(st->info_valid.begin(), st->info_valid.end(), 0);
    st->folded.clear();
    st->folded_flags.clear();
    st->contrib.clear();
  }
  const std::size_t first_new = st->folded.size();
  // The new photos' flags at the evaluated vertices (the only per-vertex data folded).
  st->folded_flags.resize(photos.size());
  for (std::size_t p = first_new; p < photos.size(); ++p) photos.Flags(p, st->vertices, &st->folded_flags[p]);
  // Gains kept per entry when they fit; valid while the evaluation key holds.
  const bool keep = st->cand.size() <= kMaxKeptPairs;
  if (keep) {
    if (st->contrib.size() != st->cand.size() || st->key_light_rgb != light_rgb) {
      st->contrib.assign(st->cand.size(), 0.0);
      st->contrib_valid.assign(nv, 0);
    }
    st->key_inv_var = inv_var;
    st->key_cos_cone = cos_cone;
    st->key_light_rgb = light_rgb;
  } else {
    st->contrib.clear();
    st->contrib_valid.assign(nv, 0);
    st->key_inv_var = inv_var;
    st->key_cos_cone = cos_cone;
  }
  // Per vertex: a new ks or alpha refolds every photo; else the new photos are folded
  // in; a vertex with no new sample and the same plan parameters keeps its gains.
  std::vector<uint8_t> evaluate(nv, 0);
  ParallelFor(nv, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      const int v = st->vertices[i];
      const PlanParams pp = MakePlanParams(model[v], fo, po);
      // The information depends on ks, alpha and the prior only (not on the albedo or thresholds).
      const bool refold = !st->info_valid[i] || pp.ks != st->params[i].ks || pp.alpha != st->params[i].alpha ||
                          pp.prior_info_ks != st->params[i].prior_info_ks ||
                          pp.prior_info_log_shininess != st->params[i].prior_info_log_shininess;
      bool changed = refold || !SameParams(pp, st->params[i]);
      const std::size_t from = refold ? 0 : first_new;
      st->params[i] = pp;
      if (refold) {
        st->info[i] = Info5{};
        st->info[i].e[0] = pp.prior_info_ks;
        st->info[i].e[2] = pp.prior_info_log_shininess;
      }
      const Eigen::Vector3d& nrm = geom.normal_world[v];
      const Eigen::Vector3d& ev = geom.view_dir_world[v];
      for (std::size_t p = from; p < photos.size(); ++p) {
        if ((st->folded_flags[p][i] & kSampleUnusable) != 0) continue;
        // (A near lamp's own direction and falloff at the vertex.)
        const Eigen::Vector3d light_dir_world = photos.LightDirAt(p, v);
        const double nl = nrm.dot(light_dir_world);
        if (!(nl > 0)) continue;
        const double re = Reflect(light_dir_world, nrm).dot(ev);
        AddSampleInfo5(st->params[i], nl, re, photos.LightRgbAt(p, v), inv_var, cos_cone, &st->info[i]);
        changed = true;
      }
      if (changed) st->score[i] = Score5(st->info[i], st->params[i]);
      st->info_valid[i] = 1;
      evaluate[i] = changed || !keep || !st->contrib_valid[i];
    }
  }, 256);
  st->folded = keys;

  // Gains: the changed vertices' entries recomputed; summed per candidate in blocks of
  // vertices, the blocks added in order (the same sums whatever the thread count).
  constexpr std::size_t kBlock = 512;
  const std::size_t blocks = (nv + kBlock - 1) / kBlock;
  std::vector<double> block_gain(blocks * nc, 0.0);
  std::atomic<int> evaluated{0};
  ParallelFor(blocks, [&](std::size_t b0, std::size_t b1) {
    std::vector<double> scratch, nl_buf, gain_buf;
    std::vector<uint32_t> idx_buf;
    for (std::size_t bk = b0; bk < b1; ++bk) {
      double* g = &block_gain[bk * nc];
      int count = 0;
      for (std::size_t i = bk * kBlock; i < std::min(nv, (bk + 1) * kBlock); ++i) {
        const uint32_t k0 = st->row[i], k1 = st->row[i + 1];
        double* out;
        if (keep) {
          out = &st->contrib[k0];
        } else {
          scratch.resize(k1 - k0);
          out = scratch.data();
        }
        if (evaluate[i]) {
          VertexGains(*st, i, cands_world, light_rgb, inv_var, cos_cone, out, &nl_buf, &idx_buf, &gain_buf);
          ++count;
          if (keep) st->contrib_valid[i] = 1;
        }
        for (uint32_t k = k0; k < k1; ++k) g[st->cand[k]] += out[k - k0];
      }
      evaluated += count;
    }
  }, 1);
  st->stats.vertices_evaluated = evaluated.load();
  st->stats.vertices_reused = static_cast<int>(nv) - st->stats.vertices_evaluated;
  std::vector<LightSuggestion> all;
  for (std::size_t ci = 0; ci < nc; ++ci) {
    double gain = 0;
    for (std::size_t bk = 0; bk < blocks; ++bk) gain += block_gain[bk * nc + ci];
    LightSuggestion s;
    s.dir_rti = cands[ci];
    s.azel = AzElFromRti(cands[ci]);
    s.expected_gain = gain;
    s.gain_fraction = gain / visible_area;
    all.push_back(s);
  }
  return all;
}

}  // namespace plan_internal
}  // namespace glint
