#pragma once
// What the planner's files share (core/plan/next_light.cc, uncertainty_planner.cc,
// seed_bins.cc) and the hook the tests' reference evaluation takes
// (tests/core/plan/reference_evaluation.h); not part of the API.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "core/fit/samples.h"
#include "core/lights/lights.h"
#include "core/fit/vertex_model.h"
#include "core/mesh/mesh.h"
#include "core/plan/next_light.h"
#include "core/render/shadow_map.h"

namespace glint {
namespace plan_internal {

inline constexpr double kDeg = M_PI / 180.0;

inline double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) / kDeg;
}

// Variance ratio to the threshold at which a parameter counts as unknown in the score.
inline constexpr double kNothingRatio = 100.0;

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

PlanParams MakePlanParams(const VertexModel& m, const FitOptions& fo, const PlannerOptions& po);

// The same information in closed form. Each albedo channel enters only its own
// sample rows, so the 5x5 matrix is block-arrowhead: a diagonal 3x3 albedo block, its
// coupling to (ks, ln alpha) and a 2x2 block. Kept as those 12 numbers; the
// covariance's diagonal follows from the 2x2 Schur complement.
struct Info5 {
  double d[3] = {0, 0, 0};                // H(c, c)
  double b[3][2] = {{0, 0}, {0, 0}, {0, 0}};  // H(c, 3), H(c, 4)
  double e[3] = {0, 0, 0};                // H(3, 3), H(3, 4), H(4, 4)
};

// A seed bin: elevation band and azimuth cell (band -1: none), and the wanted direction.
struct BinKey {
  int band = -1, az = 0;
  Eigen::Vector3d want_rti = Eigen::Vector3d::Zero();
};

}  // namespace plan_internal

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
  std::vector<Eigen::Vector3d> position;      // mesh positions of the evaluated vertices (world)
  // A dome of near lamps: candidate ci's lamp (RigLimits::reachable_lamps of the
  // candidates kept); empty: the candidates are distant lights.
  std::vector<ReachableLamp> cand_lamps;

  // Shadow tests, per candidate: 1 when vertices[i] is in cast shadow. Valid for the key.
  std::vector<Eigen::Vector3d> shadow_cands_world;
  std::vector<int> shadow_vertices;
  std::vector<Eigen::Vector3d> shadow_normal;
  ShadowMapOptions shadow_options;
  bool shadow_cast = true;
  bool shadow_valid = false;
  std::vector<std::vector<uint8_t>> occluded;  // [candidate][i]

  // The fast evaluation: per vertex, the candidates that light it (N.L above the grazing
  // limit and not in cast shadow), as rows of a sparse matrix.
  bool pairs_valid = false;
  double pairs_cos_grazing = 2;
  std::vector<uint32_t> row;    // [i] .. [i + 1]: vertex i's entries
  std::vector<uint16_t> cand;   // candidate index of each entry

  // The fast evaluation: the photos folded into the information, and per vertex its state.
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
  std::vector<plan_internal::PlanParams> params;
  std::vector<plan_internal::Info5> info;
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
  std::vector<plan_internal::BinKey> mirror_bins;

  PlannerCache::CallStats stats;
};

namespace plan_internal {

// Candidate ci's light at evaluated vertex i: a near lamp's direction from the vertex
// and its falloff (reference_distance / d)^2, or the distant direction and 1.
inline Eigen::Vector3d CandidateLightAt(const PlannerCache::State& st, const std::vector<Eigen::Vector3d>& cands_world,
                                        std::size_t ci, std::size_t i, double* falloff) {
  if (st.cand_lamps.empty()) {
    *falloff = 1.0;
    return cands_world[ci];
  }
  const ReachableLamp& lamp = st.cand_lamps[ci];
  const LightAtPoint at = NearLampAt(lamp.position_world, lamp.reference_distance, cands_world[ci], st.position[i]);
  *falloff = at.falloff;
  return at.dir_world;
}

// The near lamps of the candidates CandidateDirections keeps (empty without any).
std::vector<ReachableLamp> CandidateLamps(const PlannerOptions& options);

// The evaluated vertices and the area each stands for (uncertainty_planner.cc).
void SelectPlanVertices(const std::vector<double>& area, double visible_area, int max_plan_vertices,
                        std::vector<int>* verts, std::vector<double>* weight);

// The per-candidate shadow tests of the evaluated vertices (uncertainty_planner.cc).
void EnsureShadowTests(const Mesh& mesh, const VertexGeometry& geom, const std::vector<Eigen::Vector3d>& cands_world,
                       const ShadowMapOptions& smo, bool cast_shadows, bool parallel, PlannerCache::State* st);

// The uncertainty planner's gain per candidate, with the cache (uncertainty_planner.cc).
std::vector<LightSuggestion> EvaluateIncremental(const VertexGeometry& geom, const SampleSet& photos,
                                                 const std::vector<VertexModel>& model, const FitOptions& fo,
                                                 const SamplerOptions& so, const PlannerOptions& po,
                                                 const std::vector<Eigen::Vector3d>& cands,
                                                 const std::vector<Eigen::Vector3d>& cands_world,
                                                 double visible_area, PlannerCache::State* st);

// The seed's bins: the area wanting each bin (seed_bins.cc). `st`: the cache, or null.
std::vector<LightSuggestion> SeedBins(const Camera& camera, const VertexGeometry& geom,
                                      const SampleSet& photos, const std::vector<VertexModel>& model,
                                      const FitOptions& fo, const PlannerOptions& po,
                                      const std::vector<Eigen::Vector3d>& cands, const std::vector<int>& verts,
                                      const std::vector<double>& area, double visible_area,
                                      PlannerCache::State* st);

// A seed bin's suggestion: its area-weighted wanted direction (the nearest candidate
// where the limits forbid it or the dome is fixed) and its area (seed_bins.cc).
LightSuggestion BinSuggestion(double bin_area, const Eigen::Vector3d& sum, const PlannerOptions& po,
                              const std::vector<Eigen::Vector3d>& cands, double visible_area);

// The evaluations SuggestLights runs once it has the candidates, the visible vertices
// (and, for the uncertainty method, the evaluated ones and their shadow tests in the
// state): the fast ones (SeedBins, EvaluateIncremental), or the tests' reference
// (tests/core/plan/reference_evaluation.cc), the oracle the fast ones are held to.
struct PlanEvaluations {
  // Every call from scratch: the vertex areas computed again, the shadow tests kept
  // only for the same mesh object and computed one candidate after another.
  bool from_scratch = false;
  // `st`: the cache's state, or null without a cache.
  std::vector<LightSuggestion> (*seed_bins)(const Camera& camera, const VertexGeometry& geom, const SampleSet& photos,
                                            const std::vector<VertexModel>& model, const FitOptions& fo,
                                            const PlannerOptions& po, const std::vector<Eigen::Vector3d>& cands,
                                            const std::vector<int>& verts, const std::vector<double>& area,
                                            double visible_area, PlannerCache::State* st) = nullptr;
  std::vector<LightSuggestion> (*uncertainty)(const VertexGeometry& geom, const SampleSet& photos,
                                              const std::vector<VertexModel>& model, const FitOptions& fo,
                                              const SamplerOptions& so, const PlannerOptions& po,
                                              const std::vector<Eigen::Vector3d>& cands,
                                              const std::vector<Eigen::Vector3d>& cands_world, double visible_area,
                                              PlannerCache::State* st) = nullptr;
};

// SuggestLights with `evaluations` (SuggestLights: the fast ones).
PlanResult SuggestLightsWith(const PlanEvaluations& evaluations, const Mesh& mesh, const Camera& camera,
                             const VertexGeometry& geom, const SampleSet& photos,
                             const std::vector<VertexModel>& model, const FitOptions& fo, const SamplerOptions& so,
                             const PlannerOptions& po, PlannerCache* cache);

}  // namespace plan_internal
}  // namespace glint
