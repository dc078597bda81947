#pragma once
// Where to put the lamp next. Directions are in the RTI frame (x right, y up, z
// towards the camera, from the object to the light). Azimuth is measured in the
// image plane from the image's right (0) through up (90), counter-clockwise as the
// camera sees it; elevation from the image plane (0) to the camera's axis (90).
#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/camera/camera.h"
#include "core/fit/sampler.h"
#include "core/fit/samples.h"
#include "core/fit/vertex_model.h"
#include "core/mesh/mesh.h"

namespace glint {

struct AzEl {
  double azimuth_deg = 0;
  double elevation_deg = 0;
};
AzEl AzElFromRti(const Eigen::Vector3d& dir_rti);
Eigen::Vector3d RtiFromAzEl(double azimuth_deg, double elevation_deg);

// A cone of directions the rig cannot use (the camera itself, a stand, a wall).
struct BlockedCone {
  Eigen::Vector3d dir_rti = Eigen::Vector3d::UnitZ();  // cone axis, unit
  double half_angle_deg = 5.0;
};

struct RigLimits {
  double min_elevation_deg = 10.0;      // lamp no lower than this above the image plane
  double max_elevation_deg = 90.0;      // and no higher
  std::vector<BlockedCone> blocked;     // directions the camera or stand would block
  std::vector<Eigen::Vector3d> reachable;  // fixed dome: only these directions (empty: any)
  bool Allows(const Eigen::Vector3d& dir_rti) const;  // elevation range and not blocked
  void Check() const;
};

enum class PlannerMethod {
  kSeedBins,     // the seed's method: per-vertex wanted directions, binned on the hemisphere
  kUncertainty,  // expected reduction of area-weighted parameter uncertainty, with cast shadows
};

struct PlannerOptions {
  PlannerMethod method = PlannerMethod::kUncertainty;
  RigLimits limits;
  int num_candidates = 160;       // Fibonacci candidates over the allowed elevations (unless reachable)
  int top_k = 3;                  // suggestions returned
  double min_separation_deg = 10; // between returned suggestions
  double bin_size_deg = 10;       // seed bins: elevation band height and azimuth width at the horizon
  double noise_sigma = 0.01;      // per-channel noise assumed for the expected information
  int shadow_resolution = 256;    // candidate shadow maps (uncertainty method)
  // Uncertainty method: the expected gain is estimated on at most this many visible
  // vertices, drawn once by systematic sampling with probability proportional to
  // area (each standing for an equal share of the visible area); 0: every vertex.
  int max_plan_vertices = 8192;
  double stop_gain = 2e-4;        // stop when the best photo would lower the area-mean uncertainty by less
  // Prior parameters where the fit does not determine them yet (the information a new
  // photo would bring is evaluated at these).
  double prior_albedo = 0.5, prior_ks = 0.3, prior_shininess = 30;
  void Check() const;
};

struct LightSuggestion {
  Eigen::Vector3d dir_rti = Eigen::Vector3d::UnitZ();
  AzEl azel;
  double expected_gain = 0;  // area (world units^2) times the expected uncertainty reduction (kUncertainty),
                             // or the area of the vertices wanting this bin (kSeedBins)
  double gain_fraction = 0;  // expected_gain / visible area
};

struct PlanResult {
  std::vector<LightSuggestion> suggestions;  // best first, at most top_k
  bool stop = false;                         // more photos will no longer help
  std::string reason;                        // why stop (or empty)
};

// What the uncertainty planner can keep between calls of one session (the mesh and
// camera do not change): the vertices it evaluates and, per candidate direction,
// which of them that light's shadow map occludes. Used only while the mesh, the
// candidates, the vertex selection and the shadow options are the same; rebuilt
// otherwise. Not thread-safe: one per planner thread.
struct PlannerCache {
  const Mesh* mesh = nullptr;
  int num_vertices = 0;
  int shadow_resolution = 0;
  bool cast_shadows = true;
  std::vector<Eigen::Vector3d> candidates;
  std::vector<int> vertices;                   // the evaluated vertices
  std::vector<std::vector<uint8_t>> occluded;  // [candidate][i]: 1 when vertices[i] is in cast shadow
};

// Suggests the next lights for a session: its mesh, camera, the samples so far and
// the current fit. Never returns a direction the rig limits forbid. With a cache
// (optional) the candidates' shadow tests are computed once per session.
PlanResult SuggestLights(const Mesh& mesh, const Camera& camera, const VertexGeometry& geom,
                         const SampleSet& photos, const std::vector<VertexModel>& model,
                         const FitOptions& fit_options, const SamplerOptions& sampler_options,
                         const PlannerOptions& options, PlannerCache* cache = nullptr);

// The candidate directions the planner considers (allowed by the limits).
std::vector<Eigen::Vector3d> CandidateDirections(const PlannerOptions& options);

}  // namespace glint
