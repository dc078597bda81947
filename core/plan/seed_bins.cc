// The seed's planner: each vertex lacking coverage wants a direction (a well-lit one
// far from the lights used, or its mirror direction), and the bins of the hemisphere
// are ranked by the area wanting them.
#include <algorithm>
#include <cmath>

#include "core/model/phong.h"
#include "core/plan/planner_internal.h"
#include "core/util/parallel.h"

namespace glint {
namespace plan_internal {
namespace {

bool SameLimits(const RigLimits& a, const RigLimits& b) {
  if (a.min_elevation_deg != b.min_elevation_deg || a.max_elevation_deg != b.max_elevation_deg ||
      a.blocked.size() != b.blocked.size() || a.reachable != b.reachable ||
      a.reachable_lamps.size() != b.reachable_lamps.size())
    return false;
  for (std::size_t i = 0; i < a.reachable_lamps.size(); ++i)
    if (a.reachable_lamps[i].position_world != b.reachable_lamps[i].position_world ||
        a.reachable_lamps[i].reference_distance != b.reachable_lamps[i].reference_distance)
      return false;
  for (std::size_t i = 0; i < a.blocked.size(); ++i)
    if (a.blocked[i].dir_rti != b.blocked[i].dir_rti || a.blocked[i].half_angle_deg != b.blocked[i].half_angle_deg)
      return false;
  return true;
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

// Candidate k's light direction at vertex v (world): a near lamp's from the vertex
// (where the geometry has positions), else the distant direction.
Eigen::Vector3d CandidateDirAt(const std::vector<ReachableLamp>& lamps, const std::vector<Eigen::Vector3d>& cands_world,
                               std::size_t k, const VertexGeometry& geom, int v) {
  if (lamps.empty() || geom.position_world.empty()) return cands_world[k];
  return NearLampAt(lamps[k].position_world, lamps[k].reference_distance, cands_world[k], geom.position_world[v])
      .dir_world;
}

// The bin of vertex v's mirror direction (fixed for a session). Near lamps: the mirror
// direction moved by the parallax of the lamp whose direction from the vertex is
// nearest it (its direction from the origin minus its direction from the vertex), i.e.
// where, seen from the origin, a lamp stands that the vertex sees in its mirror
// direction; far lamps have no parallax, and the bin is the distant mirror's.
BinKey MirrorBin(int v, const Camera& camera, const VertexGeometry& geom, const PlannerOptions& po, int bands,
                 const std::vector<ReachableLamp>& lamps, const std::vector<Eigen::Vector3d>& cands,
                 const std::vector<Eigen::Vector3d>& cands_world) {
  const Eigen::Vector3d mirror_world = Reflect(geom.view_dir_world[v], geom.normal_world[v]);
  if (lamps.empty() || geom.position_world.empty() || cands.empty())
    return BinOf(camera.RtiFromLightDirWorld(mirror_world), po, bands);
  std::size_t best = 0;
  double best_cos = -2;
  for (std::size_t k = 0; k < cands.size(); ++k) {
    const double c = CandidateDirAt(lamps, cands_world, k, geom, v).dot(mirror_world);
    if (c > best_cos) {
      best_cos = c;
      best = k;
    }
  }
  const Eigen::Vector3d parallax =
      cands[best] - camera.RtiFromLightDirWorld(CandidateDirAt(lamps, cands_world, best, geom, v));
  return BinOf((camera.RtiFromLightDirWorld(mirror_world) + parallax).normalized(), po, bands);
}

BinKey WantedBin(int v, const VertexModel& m, const Camera& camera, const VertexGeometry& geom, const FitOptions& fo,
                 const PlannerOptions& po, const std::vector<Eigen::Vector3d>& cands,
                 const std::vector<int>& lit_order, const std::vector<Eigen::Vector3d>& cands_world, int bands,
                 const BinKey* mirror, const std::vector<ReachableLamp>& lamps) {
  const double cos_lit = std::cos(45.0 * kDeg);
  const Eigen::Vector3d& nrm = geom.normal_world[v];
  if (m.num_usable < fo.min_diffuse_samples) {
    // A well-lit direction far from the lights used so far (a near lamp's from the vertex).
    for (int k : lit_order)
      if (!(nrm.dot(CandidateDirAt(lamps, cands_world, k, geom, v)) < cos_lit)) return BinOf(cands[k], po, bands);
    return BinKey{};
  }
  if (m.num_specular == 0) return mirror ? *mirror : MirrorBin(v, camera, geom, po, bands, lamps, cands, cands_world);
  return BinKey{};
}

}  // namespace

LightSuggestion BinSuggestion(double bin_area, const Eigen::Vector3d& sum, const PlannerOptions& po,
                              const std::vector<Eigen::Vector3d>& cands, double visible_area) {
  LightSuggestion s;
  Eigen::Vector3d d = sum.normalized();
  if (!po.limits.Allows(d) || !po.limits.reachable.empty()) d = Nearest(cands, d);
  s.dir_rti = d;
  s.azel = AzElFromRti(d);
  s.expected_gain = bin_area;
  s.gain_fraction = bin_area / visible_area;
  return s;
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
  // The same, with what does not depend on the vertex computed once: each candidate's
  // distance to the lights used (a vertex takes the farthest candidate that lights it
  // well, the first by index among equals), the candidates' world directions; the
  // vertices split over the threads and the bins summed in vertex order.
  std::vector<Eigen::Vector3d> cands_world(cands.size());
  const std::vector<ReachableLamp> lamps = CandidateLamps(po);  // a dome's near lamps: per vertex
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
          st->mirror_bins[v] = MirrorBin(v, camera, geom, po, bands, lamps, cands, cands_world);
          st->mirror_done[v] = 1;
        }
        mirror = &st->mirror_bins[v];
      }
      keys[i] = WantedBin(v, model[v], camera, geom, fo, po, cands, lit_order, cands_world, bands, mirror, lamps);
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
    if (touched[idx]) all.push_back(BinSuggestion(bin_area[idx], bin_sum[idx], po, cands, visible_area));
  return all;
}

}  // namespace plan_internal
}  // namespace glint
