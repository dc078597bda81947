#include "core/plan/next_light.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/plan/coverage.h"
#include "core/plan/planner_internal.h"
#include "core/util/error.h"

namespace glint {

using plan_internal::AngleDeg;
using plan_internal::kDeg;

namespace {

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

}  // namespace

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

namespace plan_internal {

std::vector<ReachableLamp> CandidateLamps(const PlannerOptions& o) {
  std::vector<ReachableLamp> out;
  if (o.limits.reachable_lamps.empty()) return out;
  for (std::size_t k = 0; k < o.limits.reachable.size(); ++k)  // as CandidateDirections keeps them
    if (o.limits.Allows(o.limits.reachable[k])) out.push_back(o.limits.reachable_lamps[k]);
  return out;
}

}  // namespace plan_internal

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

}  // namespace

PlanResult SuggestLights(const Mesh& mesh, const Camera& camera, const VertexGeometry& geom,
                         const SampleSet& photos, const std::vector<VertexModel>& model,
                         const FitOptions& fo, const SamplerOptions& so, const PlannerOptions& po,
                         PlannerCache* cache) {
  const plan_internal::PlanEvaluations fast{false, plan_internal::SeedBins, plan_internal::EvaluateIncremental};
  return plan_internal::SuggestLightsWith(fast, mesh, camera, geom, photos, model, fo, so, po, cache);
}

namespace plan_internal {

PlanResult SuggestLightsWith(const PlanEvaluations& evaluations, const Mesh& mesh, const Camera& camera,
                             const VertexGeometry& geom, const SampleSet& photos,
                             const std::vector<VertexModel>& model, const FitOptions& fo, const SamplerOptions& so,
                             const PlannerOptions& po, PlannerCache* cache) {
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
  // From scratch (the tests' reference): the areas computed every call and the shadow
  // tests keyed on the mesh object.
  const bool reference = evaluations.from_scratch;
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
    all = evaluations.seed_bins(camera, geom, photos, model, fo, po, cands, verts, area, visible_area,
                                cache ? &st : nullptr);
  } else {
    SelectPlanVertices(area, visible_area, po.max_plan_vertices, &verts, &st.weight);
    if (st.vertices != verts) {
      st.vertices = std::move(verts);
      st.info_valid.clear();
      st.pairs_valid = false;
    }
    st.normal.resize(st.vertices.size());
    st.view.resize(st.vertices.size());
    st.position.resize(st.vertices.size());
    bool same_geometry = true;
    for (std::size_t i = 0; i < st.vertices.size(); ++i) {
      const int v = st.vertices[i];
      same_geometry &= st.normal[i] == geom.normal_world[v] && st.view[i] == geom.view_dir_world[v];
      st.normal[i] = geom.normal_world[v];
      st.view[i] = geom.view_dir_world[v];
      st.position[i] = mesh.positions[v].cast<double>();
    }
    if (!same_geometry) st.info_valid.clear();
    // Near lamps are evaluated per vertex: other lamps, other pairs and gains.
    std::vector<ReachableLamp> lamps = CandidateLamps(po);
    bool same_lamps = lamps.size() == st.cand_lamps.size();
    for (std::size_t k = 0; same_lamps && k < lamps.size(); ++k)
      same_lamps = lamps[k].position_world == st.cand_lamps[k].position_world &&
                   lamps[k].reference_distance == st.cand_lamps[k].reference_distance;
    if (!same_lamps) {
      st.cand_lamps = std::move(lamps);
      st.pairs_valid = false;
    }
    std::vector<Eigen::Vector3d> cands_world(cands.size());
    for (std::size_t ci = 0; ci < cands.size(); ++ci) cands_world[ci] = camera.LightDirWorldFromRti(cands[ci]);
    ShadowMapOptions smo = so.shadow;
    smo.resolution = po.shadow_resolution;
    EnsureShadowTests(mesh, geom, cands_world, smo, so.cast_shadows, !reference, &st);
    all = evaluations.uncertainty(geom, photos, model, fo, so, po, cands, cands_world, visible_area, &st);
  }
  result.suggestions = PickTop(std::move(all), po);
  // On a fixed dome each suggestion is one of its lamps: say which.
  for (LightSuggestion& sg : result.suggestions) {
    double best = -2;
    for (std::size_t k = 0; k < po.limits.reachable.size(); ++k) {
      const double c = po.limits.reachable[k].normalized().dot(sg.dir_rti);
      if (c > best) {
        best = c;
        sg.lamp = static_cast<int>(k);
      }
    }
  }
  if (result.suggestions.empty() || result.suggestions.front().gain_fraction < po.stop_gain) {
    result.stop = true;
    result.reason = "the best direction's expected gain is below the stop threshold";
  }
  return result;
}

}  // namespace plan_internal
}  // namespace glint
