#include "core/plan/next_light.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <map>
#include <mutex>

#include "core/model/phong.h"
#include "core/plan/coverage.h"
#include "core/render/shadow_map.h"
#include "core/util/error.h"
#include "core/util/parallel.h"

namespace glint {
namespace {

constexpr double kDeg = M_PI / 180.0;

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) / kDeg;
}

using Mat5 = Eigen::Matrix<double, 5, 5>;
using Vec5 = Eigen::Matrix<double, 5, 1>;

// Variance ratio to the threshold at which a parameter counts as unknown in the score.
constexpr double kNothingRatio = 100.0;

// Parameters at which a new sample's information is evaluated.
struct PlanParams {
  Eigen::Vector3d albedo;
  double ks, alpha;
  bool shininess_matters;
  Eigen::Vector3d tau;  // thresholds: albedo (worst channel), ks, ln alpha
  Eigen::Vector3d albedo_tau;
  // Information on ks and ln alpha from outside the vertex's own samples (1 / sigma^2):
  // the shared model's material, where the vertex's specular is determined through it.
  double prior_info_ks = 0, prior_info_log_shininess = 0;
};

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

// Information of one sample about (a, ks, ln alpha). Outside the specular cone a
// sample informs the albedo only: the classification counts only samples near the
// mirror direction as specular, and the lobe's tails are where a prior alpha would
// promise information the photos do not hold (measured: the planner then chases
// grazing vertices it can never cover).
void AddSampleInfo(const PlanParams& p, double nl, double re, const Eigen::Vector3d& light, double inv_var,
                   double cos_cone, Mat5* h) {
  const double lobe = re > cos_cone ? SpecularLobe(re, p.alpha) : 0.0;
  const double log_re = (lobe > 0 && re < 1) ? std::log(re) : 0.0;
  for (int c = 0; c < 3; ++c) {
    Vec5 j = Vec5::Zero();
    j[c] = light[c] * nl;
    j[3] = light[c] * lobe;
    j[4] = light[c] * p.ks * lobe * log_re * p.alpha;
    *h += inv_var * j * j.transpose();
  }
}

double Score(const Mat5& h, const PlanParams& p) {
  // Small prior so that the inverse exists; its variance is far above every threshold.
  Mat5 a = h;
  for (int k = 0; k < 5; ++k) a(k, k) += 1e-6;
  const Mat5 cov = a.ldlt().solve(Mat5::Identity());
  // Per parameter, log(1 + var / tau^2) on a scale where 1 is 'nothing known'
  // (var = kNothingRatio tau^2): a first sample that makes a parameter merely estimable counts,
  // not only the last one that crosses the threshold (a capped ratio makes the
  // planner myopic; measured in plan-eval).
  auto term = [](double var, double tau) {
    const double r = var / (tau * tau);
    static const double kNothing = std::log1p(kNothingRatio);
    return std::isfinite(r) && r >= 0 ? std::min(1.0, std::log1p(r) / kNothing) : 1.0;
  };
  double albedo = 0;
  for (int c = 0; c < 3; ++c) albedo = std::max(albedo, term(cov(c, c), p.albedo_tau[c]));
  const double ks = term(cov(3, 3), p.tau[1]);
  const double shin = p.shininess_matters ? term(cov(4, 4), p.tau[2]) : 0.0;
  return (albedo + ks + shin) / 3.0;
}

// The same information in closed form. Each albedo channel enters only its own
// sample rows, so the 5x5 matrix is block-arrowhead: a diagonal 3x3 albedo block, its
// coupling to (ks, ln alpha) and a 2x2 block. Kept as those 12 numbers; the
// covariance's diagonal follows from the 2x2 Schur complement.
struct Info5 {
  double d[3] = {0, 0, 0};                // H(c, c)
  double b[3][2] = {{0, 0}, {0, 0}, {0, 0}};  // H(c, 3), H(c, 4)
  double e[3] = {0, 0, 0};                // H(3, 3), H(3, 4), H(4, 4)
};

// AddSampleInfo on Info5 (the same Jacobian).
inline void AddSampleInfo5(const PlanParams& p, double nl, double re, const Eigen::Vector3d& light, double inv_var,
                           double cos_cone, Info5* h) {
  const double lobe = re > cos_cone ? SpecularLobe(re, p.alpha) : 0.0;
  const double log_re = (lobe > 0 && re < 1) ? std::log(re) : 0.0;
  for (int c = 0; c < 3; ++c) {
    const double j0 = light[c] * nl, j3 = light[c] * lobe, j4 = light[c] * p.ks * lobe * log_re * p.alpha;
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

// A seed bin: elevation band and azimuth cell (band -1: none), and the wanted direction.
struct BinKey {
  int band = -1, az = 0;
  Eigen::Vector3d want_rti = Eigen::Vector3d::Zero();
};

bool SameLimits(const RigLimits& a, const RigLimits& b) {
  if (a.min_elevation_deg != b.min_elevation_deg || a.max_elevation_deg != b.max_elevation_deg ||
      a.blocked.size() != b.blocked.size() || a.reachable != b.reachable)
    return false;
  for (std::size_t i = 0; i < a.blocked.size(); ++i)
    if (a.blocked[i].dir_rti != b.blocked[i].dir_rti || a.blocked[i].half_angle_deg != b.blocked[i].half_angle_deg)
      return false;
  return true;
}

std::vector<LightSuggestion> PickTop(std::vector<LightSuggestion> all, const PlannerOptions& o) {
  std::sort(all.begin(), all.end(),
            [](const LightSuggestion& a, const LightSuggestion& b) { return a.expected_gain > b.expected_gain; });
  std::vector<LightSuggestion> out;
  for (const auto& s : all) {
    if (static_cast<int>(out.size()) >= o.top_k) break;
    bool far = true;
    for (const auto& t : out) far &= AngleDeg(s.dir_rti, t.dir_rti) >= o.min_separation_deg;
    if (far) out.push_back(s);
  }
  return out;
}

Eigen::Vector3d Nearest(const std::vector<Eigen::Vector3d>& cands, const Eigen::Vector3d& d) {
  Eigen::Vector3d best = cands.front();
  double bd = -2;
  for (const auto& c : cands) {
    const double dot = c.dot(d);
    if (dot > bd) {
      bd = dot;
      best = c;
    }
  }
  return best;
}

}  // namespace

AzEl AzElFromRti(const Eigen::Vector3d& d) {
  const Eigen::Vector3d u = d.normalized();
  AzEl a;
  a.elevation_deg = std::asin(std::clamp(u.z(), -1.0, 1.0)) / kDeg;
  a.azimuth_deg = std::atan2(u.y(), u.x()) / kDeg;
  if (a.azimuth_deg < 0) a.azimuth_deg += 360.0;
  return a;
}

Eigen::Vector3d RtiFromAzEl(double az, double el) {
  return Eigen::Vector3d(std::cos(el * kDeg) * std::cos(az * kDeg), std::cos(el * kDeg) * std::sin(az * kDeg),
                         std::sin(el * kDeg));
}

bool RigLimits::Allows(const Eigen::Vector3d& d) const {
  if (!d.allFinite() || d.norm() < 1e-12) return false;
  const AzEl a = AzElFromRti(d);
  if (a.elevation_deg < min_elevation_deg - 1e-9 || a.elevation_deg > max_elevation_deg + 1e-9) return false;
  for (const auto& b : blocked)
    if (AngleDeg(d, b.dir_rti) < b.half_angle_deg) return false;
  return true;
}

void RigLimits::Check() const {
  GLINT_CHECK_INPUT(min_elevation_deg >= 0 && max_elevation_deg <= 90 && min_elevation_deg < max_elevation_deg,
                    "rig limits: need 0 <= min_elevation_deg < max_elevation_deg <= 90");
  for (const auto& b : blocked)
    GLINT_CHECK_INPUT(b.dir_rti.allFinite() && b.dir_rti.norm() > 0 && b.half_angle_deg > 0 && b.half_angle_deg < 180,
                      "rig limits: a blocked cone needs a direction and a half angle in (0, 180)");
  for (const auto& r : reachable)
    GLINT_CHECK_INPUT(r.allFinite() && r.norm() > 0, "rig limits: a reachable direction is zero or not finite");
}

void PlannerOptions::Check() const {
  limits.Check();
  GLINT_CHECK_INPUT(num_candidates >= 8 && num_candidates <= 20000, "planner: num_candidates must be in 8..20000");
  GLINT_CHECK_INPUT(limits.reachable.size() <= 20000, "planner: at most 20000 reachable directions (got "
                                                          << limits.reachable.size() << ")");
  GLINT_CHECK_INPUT(top_k >= 1 && top_k <= 100, "planner: top_k must be in 1..100");
  GLINT_CHECK_INPUT(bin_size_deg >= 1 && bin_size_deg <= 45, "planner: bin_size_deg must be in 1..45");
  GLINT_CHECK_INPUT(noise_sigma > 0 && stop_gain >= 0 && min_separation_deg >= 0, "planner: bad noise or thresholds");
  GLINT_CHECK_INPUT(shadow_resolution >= 16 && shadow_resolution <= 4096, "planner: shadow_resolution in 16..4096");
  GLINT_CHECK_INPUT(max_plan_vertices >= 0, "planner: max_plan_vertices must be >= 0");
}

std::vector<Eigen::Vector3d> CandidateDirections(const PlannerOptions& o) {
  std::vector<Eigen::Vector3d> out;
  if (!o.limits.reachable.empty()) {
    for (const auto& r : o.limits.reachable)
      if (o.limits.Allows(r)) out.push_back(r.normalized());
    return out;
  }
  const double zmin = std::sin(o.limits.min_elevation_deg * kDeg), zmax = std::sin(o.limits.max_elevation_deg * kDeg);
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < o.num_candidates; ++i) {
    const double z = zmax - (zmax - zmin) * (i + 0.5) / o.num_candidates;
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const Eigen::Vector3d d(r * std::cos(golden * i), r * std::sin(golden * i), z);
    if (o.limits.Allows(d)) out.push_back(d);
  }
  return out;
}

// ---------------------------------------------------------------------------
// The cache and the two evaluations.

struct PlannerCache::State {
  // The mesh: its areas, checked by object and, when the object changes, by content.
  const Mesh* mesh = nullptr;
  int num_vertices = 0;
  uint64_t mesh_fingerprint = 0;
  std::vector<double> area;  // VertexAreas(mesh)

  // The evaluated vertices (this call's selection) and what stands behind them.
  std::vector<int> vertices;
  std::vector<double> weight;   // area each stands for
  std::vector<Eigen::Vector3d> normal, view;  // geom of the evaluated vertices

  // Shadow tests, per candidate: 1 when vertices[i] is in cast shadow. Valid for the key.
  std::vector<Eigen::Vector3d> shadow_cands_world;
  std::vector<int> shadow_vertices;
  std::vector<Eigen::Vector3d> shadow_normal;
  ShadowMapOptions shadow_options;
  bool shadow_cast = true;
  bool shadow_valid = false;
  std::vector<std::vector<uint8_t>> occluded;  // [candidate][i]

  // kIncremental: per vertex, the candidates that light it (N.L above the grazing
  // limit and not in cast shadow), as rows of a sparse matrix.
  bool pairs_valid = false;
  double pairs_cos_grazing = 2;
  std::vector<uint32_t> row;    // [i] .. [i + 1]: vertex i's entries
  std::vector<uint16_t> cand;   // candidate index of each entry

  // kIncremental: the photos folded into the information, and per vertex its state.
  struct PhotoKey {
    Eigen::Vector3d light_dir_world, light_rgb;
    uint64_t id = 0;  // SampleSet::PhotoId
    bool operator==(const PhotoKey& o) const {
      return light_dir_world == o.light_dir_world && light_rgb == o.light_rgb && id == o.id;
    }
  };
  std::vector<PhotoKey> folded;
  std::vector<std::vector<uint8_t>> folded_flags;  // [photo][i]: the folded photos' flags at `vertices`
  std::vector<uint8_t> info_valid;  // [i]: info[i] holds photos `folded` at params[i]
  std::vector<PlanParams> params;
  std::vector<Info5> info;
  std::vector<double> score;
  // Gains per entry (weight * (score - score with the candidate's sample)), valid for
  // the evaluation key below; empty when the pairs are too many to keep.
  std::vector<double> contrib;
  std::vector<uint8_t> contrib_valid;  // [i]
  double key_inv_var = 0, key_cos_cone = 0;
  Eigen::Vector3d key_light_rgb = Eigen::Vector3d::Zero();

  // Seed bins: each vertex's mirror-direction bin, for these limits, camera and geometry.
  Eigen::Matrix3d mirror_rot = Eigen::Matrix3d::Zero();
  RigLimits mirror_limits;
  double mirror_bin_size = 0;
  const Eigen::Vector3d* mirror_normals = nullptr;
  const Eigen::Vector3d* mirror_views = nullptr;
  uint64_t mirror_fingerprint = 0;
  std::vector<uint8_t> mirror_done;
  std::vector<BinKey> mirror_bins;

  PlannerCache::CallStats stats;
};

PlannerCache::PlannerCache() = default;
PlannerCache::~PlannerCache() = default;
PlannerCache::PlannerCache(PlannerCache&&) noexcept = default;
PlannerCache& PlannerCache::operator=(PlannerCache&&) noexcept = default;

const std::vector<int>& PlannerCache::PlanVertices() const {
  static const std::vector<int> kNone;
  return state ? state->vertices : kNone;
}

PlannerCache::CallStats PlannerCache::LastCall() const { return state ? state->stats : CallStats{}; }

namespace {

// Most candidate-vertex gains kept between calls (8 bytes each); beyond, every call
// evaluates every pair (max_plan_vertices = 0 on a large mesh).
constexpr std::size_t kMaxKeptPairs = std::size_t{8} << 20;

// A content fingerprint of the mesh (positions, faces, validity), computed when the
// Mesh object differs from the cached one.
uint64_t MeshFingerprint(const Mesh& mesh) {
  uint64_t h = 0x9E3779B97F4A7C15ull ^ static_cast<uint64_t>(mesh.NumVertices());
  auto mix = [&h](uint64_t x) {
    h ^= x + 0x9E3779B97F4A7C15ull + (h << 6) + (h >> 2);
    h *= 0xFF51AFD7ED558CCDull;
  };
  auto mix_bytes = [&](const void* data, std::size_t bytes) {
    const auto* p = static_cast<const unsigned char*>(data);
    std::size_t i = 0;
    for (; i + 8 <= bytes; i += 8) {
      uint64_t x;
      std::memcpy(&x, p + i, 8);
      mix(x);
    }
    uint64_t tail = 0;
    std::memcpy(&tail, p + i, bytes - i);
    mix(tail ^ bytes);
  };
  mix_bytes(mesh.positions.data(), mesh.positions.size() * sizeof(mesh.positions[0]));
  mix_bytes(mesh.faces.data(), mesh.faces.size() * sizeof(mesh.faces[0]));
  mix_bytes(mesh.valid.data(), mesh.valid.size() * sizeof(mesh.valid[0]));
  return h;
}

bool SameShadowOptions(const ShadowMapOptions& a, const ShadowMapOptions& b) {
  return a.resolution == b.resolution && a.slope_bias == b.slope_bias && a.constant_bias == b.constant_bias &&
         a.max_bias == b.max_bias;
}

bool SameParams(const PlanParams& a, const PlanParams& b) {
  return a.albedo == b.albedo && a.ks == b.ks && a.alpha == b.alpha && a.shininess_matters == b.shininess_matters &&
         a.tau == b.tau && a.albedo_tau == b.albedo_tau && a.prior_info_ks == b.prior_info_ks &&
         a.prior_info_log_shininess == b.prior_info_log_shininess;
}

// Binds the state to the mesh (areas), recomputing only when the mesh differs.
void BindMesh(const Mesh& mesh, PlannerCache::State* st) {
  const int n = mesh.NumVertices();
  if (st->mesh == &mesh && st->num_vertices == n && !st->area.empty()) return;
  const uint64_t fp = MeshFingerprint(mesh);
  const bool same = st->num_vertices == n && st->mesh_fingerprint == fp && !st->area.empty();
  st->mesh = &mesh;
  st->num_vertices = n;
  if (same) return;
  st->mesh_fingerprint = fp;
  st->area = VertexAreas(mesh);
  st->shadow_valid = false;
  st->pairs_valid = false;
}

// The visible vertices with area (and their total area).
double VisibleVertices(const Mesh& mesh, const VertexGeometry& geom, const std::vector<double>& area,
                       std::vector<int>* verts) {
  verts->clear();
  double visible_area = 0;
  for (int v = 0; v < mesh.NumVertices(); ++v) {
    if (!geom.visible[v] || (!mesh.valid.empty() && !mesh.valid[v]) || area[v] <= 0) continue;
    verts->push_back(v);
    visible_area += area[v];
  }
  return visible_area;
}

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

// ---- the reference evaluation (every call: info rebuilt, LDLT per pair) ----

std::vector<LightSuggestion> EvaluateReference(const VertexGeometry& geom, const SampleSet& photos,
                                               const std::vector<VertexModel>& model, const FitOptions& fo,
                                               const SamplerOptions& so, const PlannerOptions& po,
                                               const std::vector<Eigen::Vector3d>& cands,
                                               const std::vector<Eigen::Vector3d>& cands_world, double visible_area,
                                               const PlannerCache::State& st) {
  const std::vector<int>& verts = st.vertices;
  const std::vector<double>& weight = st.weight;
  // Current information per vertex from its usable samples, at the plan parameters.
  std::vector<Mat5> info(verts.size());
  std::vector<PlanParams> pp(verts.size());
  std::vector<double> score(verts.size());
  const double inv_var = 1.0 / (po.noise_sigma * po.noise_sigma);
  const double cos_cone = std::cos(fo.specular_cone_deg * kDeg);
  photos.ForEachVertex(geom, &verts, [&](std::size_t i, const std::vector<VertexSample>& samples) {
    pp[i] = MakePlanParams(model[verts[i]], fo, po);
    Mat5 h = Mat5::Zero();
    h(3, 3) = pp[i].prior_info_ks;
    h(4, 4) = pp[i].prior_info_log_shininess;
    for (const auto& s : samples)
      if (IsUsable(s) && s.n_dot_l > 0) AddSampleInfo(pp[i], s.n_dot_l, s.r_dot_e, s.light, inv_var, cos_cone, &h);
    info[i] = h;
    score[i] = Score(h, pp[i]);
  });
  const double cos_grazing = std::cos(so.grazing_light_deg * kDeg);
  const Eigen::Vector3d light_rgb = photos.empty() ? Eigen::Vector3d::Ones() : photos.LightRgb(photos.size() - 1);
  std::vector<LightSuggestion> all;
  for (std::size_t ci = 0; ci < cands.size(); ++ci) {
    const Eigen::Vector3d& c = cands[ci];
    const Eigen::Vector3d& l = cands_world[ci];
    const std::vector<uint8_t>& occluded = st.occluded[ci];
    std::mutex mu;
    double gain = 0;
    ParallelFor(verts.size(), [&](std::size_t b, std::size_t e) {
      double g = 0;
      for (std::size_t i = b; i < e; ++i) {
        if (score[i] <= 0) continue;
        const int v = verts[i];
        const Eigen::Vector3d& nrm = geom.normal_world[v];
        const double nl = nrm.dot(l);
        if (nl < cos_grazing) continue;
        const double re = Reflect(l, nrm).dot(geom.view_dir_world[v]);
        // A sample that would saturate brings nothing.
        const double peak = (pp[i].albedo.maxCoeff() * nl + pp[i].ks * SpecularLobe(re, pp[i].alpha)) *
                            light_rgb.maxCoeff();
        if (peak >= 0.98) continue;
        if (occluded[i]) continue;
        Mat5 h = info[i];
        AddSampleInfo(pp[i], nl, re, light_rgb, inv_var, cos_cone, &h);
        g += weight[i] * (score[i] - Score(h, pp[i]));
      }
      std::lock_guard<std::mutex> lock(mu);
      gain += g;
    }, 512);
    LightSuggestion s;
    s.dir_rti = c;
    s.azel = AzElFromRti(c);
    s.expected_gain = gain;
    s.gain_fraction = gain / visible_area;
    all.push_back(s);
  }
  return all;
}

// ---- the incremental evaluation ----

}  // namespace

// The gains of one vertex for its candidates outside the specular cone, four at a
// time (GCC vector extensions: an AVX2 clone where the CPU has it, SSE2 pairs
// otherwise, the same arithmetic in both). Outside the cone a sample adds to the
// albedo diagonal only (the lobe's Jacobian rows are zero), so Score5 needs d_c +
// inv_var (S_c N.L)^2 with the rest of the vertex's information unchanged.
namespace plan_internal {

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

}  // namespace plan_internal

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
    const Eigen::Vector3d& l = cands_world[st.cand[k]];
    const double nl = nrm.dot(l);
    const double re = Reflect(l, nrm).dot(e);
    if ((amax * nl + p.ks) * lmax >= sat_slack) {
      // A sample that would saturate brings nothing.
      const double peak = (amax * nl + p.ks * SpecularLobe(re, p.alpha)) * lmax;
      if (peak >= 0.98) {
        out[k - k0] = 0;
        continue;
      }
    }
    if (re > cos_cone) {
      // In the specular cone (few candidates): the general update.
      Info5 h = h0;
      AddSampleInfo5(p, nl, re, light_rgb, inv_var, cos_cone, &h);
      out[k - k0] = w * (score - Score5(h, p));
      continue;
    }
    nl_buf->push_back(nl);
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
      for (std::size_t ci = 0; ci < nc; ++ci)
        if (!(nrm.dot(cands_world[ci]) < cos_grazing) && !st->occluded[ci][i])
          st->cand.push_back(static_cast<uint16_t>(ci));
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
        const Eigen::Vector3d& light_dir_world = photos.LightDirWorld(p);
        const double nl = nrm.dot(light_dir_world);
        if (!(nl > 0)) continue;
        const double re = Reflect(light_dir_world, nrm).dot(ev);
        AddSampleInfo5(st->params[i], nl, re, photos.LightRgb(p), inv_var, cos_cone, &st->info[i]);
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

// ---- the seed's bins ----


// Where vertex v wants the light (the seed's notion of lacking coverage: too few lit
// samples for the diffuse part, or no light near the mirror direction for the
// specular part) and its bin; band -1: it wants none the rig allows. `lit_order`:
// the candidates by decreasing distance to the lights used (ties by index), with
// their world directions.
BinKey BinOf(const Eigen::Vector3d& want_rti, const PlannerOptions& po, int bands) {
  BinKey key;
  if (want_rti.norm() < 0.5 || !po.limits.Allows(want_rti)) return key;
  const AzEl a = AzElFromRti(want_rti);
  key.band = std::min(bands - 1, static_cast<int>(a.elevation_deg / po.bin_size_deg));
  const double el_mid = (key.band + 0.5) * po.bin_size_deg;
  const int naz = std::max(1, static_cast<int>(std::round(360.0 * std::cos(el_mid * kDeg) / po.bin_size_deg)));
  key.az = std::min(naz - 1, static_cast<int>(a.azimuth_deg / 360.0 * naz));
  key.want_rti = want_rti;
  return key;
}

// The bin of vertex v's mirror direction (fixed for a session).
BinKey MirrorBin(int v, const Camera& camera, const VertexGeometry& geom, const PlannerOptions& po, int bands) {
  return BinOf(camera.RtiFromLightDirWorld(Reflect(geom.view_dir_world[v], geom.normal_world[v])), po, bands);
}

BinKey WantedBin(int v, const VertexModel& m, const Camera& camera, const VertexGeometry& geom, const FitOptions& fo,
                 const PlannerOptions& po, const std::vector<Eigen::Vector3d>& cands,
                 const std::vector<int>& lit_order, const std::vector<Eigen::Vector3d>& cands_world, int bands,
                 const BinKey* mirror) {
  const double cos_lit = std::cos(45.0 * kDeg);
  const Eigen::Vector3d& nrm = geom.normal_world[v];
  if (m.num_usable < fo.min_diffuse_samples) {
    // A well-lit direction far from the lights used so far.
    for (int k : lit_order)
      if (!(nrm.dot(cands_world[k]) < cos_lit)) return BinOf(cands[k], po, bands);
    return BinKey{};
  }
  if (m.num_specular == 0) return mirror ? *mirror : MirrorBin(v, camera, geom, po, bands);
  return BinKey{};
}

std::vector<LightSuggestion> SeedBins(const Camera& camera, const VertexGeometry& geom,
                                      const SampleSet& photos, const std::vector<VertexModel>& model,
                                      const FitOptions& fo, const PlannerOptions& po,
                                      const std::vector<Eigen::Vector3d>& cands, const std::vector<int>& verts,
                                      const std::vector<double>& area, double visible_area,
                                      PlannerCache::State* st) {
  std::vector<Eigen::Vector3d> used;
  for (std::size_t p = 0; p < photos.size(); ++p) used.push_back(camera.RtiFromLightDirWorld(photos.LightDirWorld(p)));
  const int bands = std::max(1, static_cast<int>(std::ceil(90.0 / po.bin_size_deg)));
  std::vector<LightSuggestion> all;
  auto emit = [&](double bin_area, const Eigen::Vector3d& sum) {
    LightSuggestion s;
    Eigen::Vector3d d = sum.normalized();
    if (!po.limits.Allows(d) || !po.limits.reachable.empty()) d = Nearest(cands, d);
    s.dir_rti = d;
    s.azel = AzElFromRti(d);
    s.expected_gain = bin_area;
    s.gain_fraction = bin_area / visible_area;
    all.push_back(s);
  };
  if (po.evaluation == PlannerEvaluation::kReference) {
    // Wanted directions: the mirror of the view for vertices without a determined
    // lobe; a well-lit direction far from the lights used so far for vertices
    // without a determined albedo.
    std::map<std::pair<int, int>, std::pair<double, Eigen::Vector3d>> bins;
    const double cos_lit = std::cos(45.0 * kDeg);
    auto world_dir = [&](const Eigen::Vector3d& rti) { return camera.LightDirWorldFromRti(rti); };
    for (int v : verts) {
      const VertexModel& m = model[v];
      const Eigen::Vector3d& nrm = geom.normal_world[v];
      const Eigen::Vector3d& e = geom.view_dir_world[v];
      Eigen::Vector3d want_rti = Eigen::Vector3d::Zero();
      // The seed's notion of lacking coverage: too few lit samples for the diffuse
      // part, or no light near the mirror direction for the specular part.
      if (m.num_usable < fo.min_diffuse_samples) {
        double best = -1;
        for (const auto& c : cands) {
          if (nrm.dot(world_dir(c)) < cos_lit) continue;
          double dmin = 180;
          for (const auto& u : used) dmin = std::min(dmin, AngleDeg(c, u));
          if (dmin > best) {
            best = dmin;
            want_rti = c;
          }
        }
      } else if (m.num_specular == 0) {
        const Eigen::Vector3d mirror = Reflect(e, nrm);
        want_rti = camera.RtiFromLightDirWorld(mirror);
      }
      if (want_rti.norm() < 0.5 || !po.limits.Allows(want_rti)) continue;
      const AzEl a = AzElFromRti(want_rti);
      const int band = std::min(bands - 1, static_cast<int>(a.elevation_deg / po.bin_size_deg));
      const double el_mid = (band + 0.5) * po.bin_size_deg;
      const int naz = std::max(1, static_cast<int>(std::round(360.0 * std::cos(el_mid * kDeg) / po.bin_size_deg)));
      const int az = std::min(naz - 1, static_cast<int>(a.azimuth_deg / 360.0 * naz));
      auto it = bins.find({band, az});
      if (it == bins.end()) it = bins.emplace(std::make_pair(band, az), std::make_pair(0.0, Eigen::Vector3d::Zero())).first;
      it->second.first += area[v];
      it->second.second += area[v] * want_rti;
    }
    for (const auto& [key, value] : bins) emit(value.first, value.second);
    return all;
  }
  // The same, with what does not depend on the vertex computed once: each candidate's
  // distance to the lights used (a vertex takes the farthest candidate that lights it
  // well, the first by index among equals), the candidates' world directions; the
  // vertices split over the threads and the bins summed in vertex order.
  std::vector<Eigen::Vector3d> cands_world(cands.size());
  std::vector<double> dmin(cands.size(), 180.0);
  std::vector<int> lit_order;
  for (std::size_t k = 0; k < cands.size(); ++k) {
    cands_world[k] = camera.LightDirWorldFromRti(cands[k]);
    for (const auto& u : used) dmin[k] = std::min(dmin[k], AngleDeg(cands[k], u));
    if (dmin[k] > -1) lit_order.push_back(static_cast<int>(k));  // (a NaN distance never wins)
  }
  std::stable_sort(lit_order.begin(), lit_order.end(), [&](int a, int b) { return dmin[a] > dmin[b]; });
  // With a cache, each vertex's mirror bin is computed once per session.
  const bool keep_mirrors = st != nullptr;
  if (keep_mirrors) {
    const Eigen::Matrix3d rot = (Eigen::Matrix3d() << camera.LightDirWorldFromRti(Eigen::Vector3d::UnitX()),
                                 camera.LightDirWorldFromRti(Eigen::Vector3d::UnitY()),
                                 camera.LightDirWorldFromRti(Eigen::Vector3d::UnitZ()))
                                    .finished();
    const int n = geom.NumVertices();
    if (!(st->mirror_rot == rot) || !SameLimits(st->mirror_limits, po.limits) || st->mirror_bin_size != po.bin_size_deg ||
        st->mirror_normals != geom.normal_world.data() || st->mirror_views != geom.view_dir_world.data() ||
        static_cast<int>(st->mirror_done.size()) != n || st->mirror_fingerprint != st->mesh_fingerprint) {
      st->mirror_rot = rot;
      st->mirror_limits = po.limits;
      st->mirror_bin_size = po.bin_size_deg;
      st->mirror_normals = geom.normal_world.data();
      st->mirror_views = geom.view_dir_world.data();
      st->mirror_fingerprint = st->mesh_fingerprint;
      st->mirror_done.assign(n, 0);
      st->mirror_bins.assign(n, BinKey{});
    }
  }
  std::vector<BinKey> keys(verts.size());
  ParallelFor(verts.size(), [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      const int v = verts[i];
      const BinKey* mirror = nullptr;
      if (keep_mirrors) {
        if (!st->mirror_done[v]) {
          st->mirror_bins[v] = MirrorBin(v, camera, geom, po, bands);
          st->mirror_done[v] = 1;
        }
        mirror = &st->mirror_bins[v];
      }
      keys[i] = WantedBin(v, model[v], camera, geom, fo, po, cands, lit_order, cands_world, bands, mirror);
    }
  }, 2048);
  int max_naz = 1;
  for (const auto& k : keys) max_naz = std::max(max_naz, k.az + 1);
  std::vector<double> bin_area(static_cast<std::size_t>(bands) * max_naz, 0.0);
  std::vector<Eigen::Vector3d> bin_sum(bin_area.size(), Eigen::Vector3d::Zero());
  std::vector<uint8_t> touched(bin_area.size(), 0);
  for (std::size_t i = 0; i < verts.size(); ++i) {
    if (keys[i].band < 0) continue;
    const std::size_t idx = static_cast<std::size_t>(keys[i].band) * max_naz + keys[i].az;
    bin_area[idx] += area[verts[i]];
    bin_sum[idx] += area[verts[i]] * keys[i].want_rti;
    touched[idx] = 1;
  }
  for (std::size_t idx = 0; idx < bin_area.size(); ++idx)
    if (touched[idx]) emit(bin_area[idx], bin_sum[idx]);
  return all;
}

}  // namespace

PlanResult SuggestLights(const Mesh& mesh, const Camera& camera, const VertexGeometry& geom,
                         const SampleSet& photos, const std::vector<VertexModel>& model,
                         const FitOptions& fo, const SamplerOptions& so, const PlannerOptions& po,
                         PlannerCache* cache) {
  po.Check();
  PlanResult result;
  const std::vector<Eigen::Vector3d> cands = CandidateDirections(po);
  if (cands.empty()) {
    result.stop = true;
    result.reason = "the rig limits allow no light direction";
    return result;
  }
  PlannerCache local;
  PlannerCache& pc = cache ? *cache : local;
  if (!pc.state) pc.state = std::make_unique<PlannerCache::State>();
  PlannerCache::State& st = *pc.state;
  st.stats = {};
  // The reference computes the areas every call and keys the shadow tests on the mesh
  // object, as it always did.
  const bool reference = po.evaluation == PlannerEvaluation::kReference;
  std::vector<double> fresh_area;
  if (reference) {
    fresh_area = VertexAreas(mesh);
    if (st.mesh != &mesh || st.num_vertices != mesh.NumVertices()) st.shadow_valid = false;
    st.mesh = &mesh;
    st.num_vertices = mesh.NumVertices();
    st.area.clear();  // (a later incremental call recomputes them)
  } else {
    BindMesh(mesh, &st);
  }
  const std::vector<double>& area = reference ? fresh_area : st.area;
  std::vector<int> verts;
  const double visible_area = VisibleVertices(mesh, geom, area, &verts);
  if (verts.empty()) {
    result.stop = true;
    result.reason = "the camera sees no part of the mesh";
    return result;
  }
  std::vector<LightSuggestion> all;
  if (po.method == PlannerMethod::kSeedBins) {
    all = SeedBins(camera, geom, photos, model, fo, po, cands, verts, area, visible_area, cache ? &st : nullptr);
  } else {
    SelectPlanVertices(area, visible_area, po.max_plan_vertices, &verts, &st.weight);
    if (st.vertices != verts) {
      st.vertices = std::move(verts);
      st.info_valid.clear();
      st.pairs_valid = false;
    }
    st.normal.resize(st.vertices.size());
    st.view.resize(st.vertices.size());
    bool same_geometry = true;
    for (std::size_t i = 0; i < st.vertices.size(); ++i) {
      const int v = st.vertices[i];
      same_geometry &= st.normal[i] == geom.normal_world[v] && st.view[i] == geom.view_dir_world[v];
      st.normal[i] = geom.normal_world[v];
      st.view[i] = geom.view_dir_world[v];
    }
    if (!same_geometry) st.info_valid.clear();
    std::vector<Eigen::Vector3d> cands_world(cands.size());
    for (std::size_t ci = 0; ci < cands.size(); ++ci) cands_world[ci] = camera.LightDirWorldFromRti(cands[ci]);
    ShadowMapOptions smo = so.shadow;
    smo.resolution = po.shadow_resolution;
    EnsureShadowTests(mesh, geom, cands_world, smo, so.cast_shadows, !reference, &st);
    all = reference ? EvaluateReference(geom, photos, model, fo, so, po, cands, cands_world, visible_area, st)
              : EvaluateIncremental(geom, photos, model, fo, so, po, cands, cands_world, visible_area, &st);
  }
  result.suggestions = PickTop(std::move(all), po);
  if (result.suggestions.empty() || result.suggestions.front().gain_fraction < po.stop_gain) {
    result.stop = true;
    result.reason = "the best direction's expected gain is below the stop threshold";
  }
  return result;
}

}  // namespace glint
