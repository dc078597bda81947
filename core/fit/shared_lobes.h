#pragma once
// Specular lobes shared across the surface (after Lensch et al. 2003's material
// clusters): a few materials, each a shininess alpha_k and a specular strength ks_k found
// from every vertex that uses it, and per vertex its own albedo a_v (RGB) and lobe weight
// w_v, with a prior w_v ~ N(ks_k, (tau_k ks_k)^2):
//
//   f_vp = S_p * ( a_v (N.L_p) + w_v (R_vp.E_v)^alpha_k(v) )    (the one Phong formula)
//
// With one fixed camera a vertex's mirror direction is fixed, so a sharp lobe is seen by
// a vertex only when a lamp happens to sit within a few degrees of it: alone, its ks and
// alpha are rarely both determined. Neighbours of the same material see other points of
// the same lobe; pooled, they determine it, and given the material every vertex's
// (a_v, w_v) is a linear (non-negative, robustly reweighted) least-squares problem.
//
// The fit, from the photos' samples (docs/shared-model.md has the figures):
//  1. evidence: the vertices with a usable sample in the specular cone; the materials are
//     chosen from at most max_pool_vertices of them, per albedo group: the robust cost of
//     each vertex's best (a, w) at every shininess of a log-spaced ladder (under the
//     group's ks pooled there), on two folds of the photos (even and odd); materials
//     chosen greedily from the ladder, one more kept only while it lowers the held-out
//     cost (chosen on one fold, scored on the other, both ways); each material's
//     shininess refined by golden section on the pooled cost (its 1-sigma from the
//     pooled curvature), its ks the information-weighted median of its vertices' own,
//     its spread tau_k from the vertices whose samples pin their weight;
//  2. labels: every evidence vertex the material that costs it least, smoothed over the
//     mesh graph (a Potts prior, edges weighted by albedo similarity), confident where
//     the others cost clearly more and its own per-vertex fit is not clearly better;
//     every other vertex the label of the nearest confident one (along the mesh, through
//     similar albedo), trusted where its albedo matches;
//  3. every vertex's (a, w) at its material, with sigmas from its own normal equations;
//  4. what the photos do not determine (a vertex with no usable sample: its albedo; a
//     weight its own samples leave open: the material's ks) is inherited for display
//     and export, flagged in `determined` (kAlbedoInherited, kSpecularInherited).
#include <cstdint>
#include <vector>

#include "core/camera/camera.h"
#include "core/fit/samples.h"
#include "core/fit/vertex_model.h"
#include "core/mesh/mesh.h"
#include "core/util/interrupt.h"

namespace glint {

struct SharedLobeOptions {
  int max_materials = 6;           // at most this many shared lobes
  int max_pool_vertices = 2000;    // the materials are chosen and refined from at most this many evidence
                                   // vertices (an even subsample; every evidence vertex then takes its label)
  int ladder_size = 25;            // log-spaced shininesses over [ladder_min, ladder_max] for the cost profiles
  double ladder_min = 2.0;         // the ladder's ends (a lobe broader than 2 is not told from the albedo)
  double ladder_max = 5000.0;
  int irls_iterations = 3;         // reweightings of each vertex's linear solve (Cauchy weights as the per-vertex fit)
  // A material is added only when it lowers the held-out cost by more than this many
  // noise variances (per added material), on top of a plain decrease.
  double min_heldout_gain = 10.0;
  int min_material_vertices = 8;   // a material needs this many evidence vertices
  double label_smoothness = 2.0;   // Potts weight per disagreeing mesh edge, in noise variances (0: none)
  int label_sweeps = 4;            // ICM sweeps of the label smoothing
  double albedo_similarity = 0.1;  // edge weight exp(-(|a_u - a_v| / this)^2) in the smoothing and inheritance
  int inherit_sweeps = 50;         // Jacobi sweeps of the harmonic fill (after a nearest-neighbour start)
  int refine_iterations = 12;      // golden-section steps of each material's shininess
  // Each vertex's lobe weight w_v scatters around its material's ks (a Gaussian prior,
  // relative; the floor is absolute): one highlight sample then pins the lobe's shape,
  // and a vertex with none takes its material's ks. The spread is chosen per material,
  // within [ks_spread_min, ks_spread_max] (ks_spread while the materials are chosen), by
  // held-out cost: the vertices whose samples pin their own weight fitted on one fold of
  // the photos under each spread of a ladder and scored on the other (at most their
  // weights' scatter beyond what the noise explains). A material whose weights
  // scatter more than determined_rel_sigma determines no vertex's ks through it.
  double ks_spread = 0.25;
  double ks_spread_min = 0.03;
  double ks_spread_max = 1.0;
  double ks_spread_floor = 0.01;
  // A vertex's label is trusted where it is confident (every other material costs its
  // samples at least label_margin noise variances more) or, without lobe samples of its
  // own, where it took the label from a confident vertex (the nearest with lobe samples)
  // whose albedo is within label_albedo_tolerance (RGB distance) of its own. Through an
  // untrusted label nothing is determined: the specular is only inherited.
  double label_margin = 4.0;
  // ... and not where the vertex's samples cost it more than this many noise variances
  // (2 delta cost / sigma^2) under its label than under its own per-vertex fit.
  double label_misfit = 25.0;
  double label_albedo_tolerance = 0.05;
  // A material also holds the albedo of the vertices that take it (their median and
  // robust scatter, at least label_albedo_floor per channel): a vertex's label cost adds
  // the Gaussian cost of its albedo under each material's, so that two materials of
  // different albedo and similar lobes are told apart by what every vertex's diffuse
  // samples determine well (two materials of the same albedo cost it the same there).
  double label_albedo_floor = 0.01;
  // After a photo the Fitter runs the live update (UpdateSharedLobes) until this many
  // photos have come since the materials were chosen; then, and in every background or
  // batch refinement, the full fit.
  int max_live_photos = 8;
  // Keeps the live update on the photo path past max_live_photos: the full fit then runs
  // only in background and batch refinements (LiveFit sets it when it converges in the
  // background, so a photo never waits for a full fit, which a background round does and
  // a new photo may stop; before the first full fit a photo's shared model is the
  // per-vertex fit). Default false: the Fitter's own callers get the bounded drift.
  bool full_fit_in_background = false;
  // A vertex seen beyond this angle(N, E) (up to SamplerOptions::max_view_deg) has its
  // samples weighed by (cos view / cos grazing_view_deg)^2: the pixel's footprint on the
  // surface is 1 / cos view long, and the sample's error (the normal's and the albedo's
  // variation within the footprint, the vertex's position error) grows with it. Its own
  // estimate does not move (every sample of a vertex shares the weight); its pull on
  // the materials and its sigmas do, and its material's prior weighs more against it.
  double grazing_view_deg = 80.0;
  void Check() const;
};

// One shared lobe.
struct SharedMaterial {
  double shininess = kMinShininess;   // alpha_k
  double log_shininess_sigma = 1e3;   // 1-sigma of ln alpha_k from the pooled curvature (capped)
  double ks = 0;                      // the material's ks: the information-weighted median of its vertices' own
  double ks_sigma = 1e3;              // its 1-sigma (a median's over the vertices that pin their weight; capped)
  double ks_spread = 0.25;            // the relative scatter of its vertices' weights around ks
  Eigen::Vector3d albedo = Eigen::Vector3d::Zero();  // the median albedo of the vertices it was chosen from (RGB)
  double albedo_spread = 1.0;         // their robust scatter around it (1-sigma per channel, >= label_albedo_floor)
  int num_vertices = 0;               // vertices labelled with it (evidence and inherited)
  int num_evidence_vertices = 0;      // of those, with lobe samples of their own (all of them, not only the pool's)
  bool determined = false;            // log_shininess_sigma < FitOptions::determined_log_sigma and ks_sigma
                                      // < determined_rel_sigma * max(ks, determined_floor)
};

// A vertex's normal equations in (a_r, a_g, a_b, w) at its material's shininess, IRLS
// weighted, the material's prior excluded: what the live update adds a photo to.
struct SharedVertexSums {
  double hcc[3] = {0, 0, 0}, hc3[3] = {0, 0, 0}, h33 = 0, gc[3] = {0, 0, 0}, g3 = 0;
  double yy = 0;       // sum of the weighted squared measurements (for the residual)
  double weight = 0;   // sum of the weights (for the residual's mean)
  double sigma2 = 0;  // the vertex's noise variance at the last full fit (the pooled one with too few samples)
};

struct SharedLobeFit {
  std::vector<SharedMaterial> materials;
  std::vector<int> material;          // per vertex: its material, -1 where none (no lobe anywhere)
  std::vector<uint8_t> label_trusted; // per vertex: 1 where its label is trusted (SharedLobeOptions::label_margin)
  // [group][K-1]: per albedo group of the pool, the held-out cost with K materials (noise variances)
  std::vector<std::vector<double>> heldout_cost;
  double noise_sigma = 0;             // the pooled robust noise level (linear radiance)
  int num_evidence_vertices = 0;      // vertices with a usable sample in the specular cone
  int num_photos = 0;                 // photos in the model (the full fit's, plus those the live update added)
  int materials_photos = 0;           // photos the materials were chosen from
  std::vector<SharedVertexSums> sums; // per vertex
};

// The pixels a vertex's samples are read from (the sampler's bilinear 2x2 at its
// projection) and the surface normal each of them shows (the mesh's normals interpolated
// at the pixel centre, as a renderer or a lens integrates them). A sample is the blend of
// those pixels, so a sharp highlight is seen through the spread of their normals, not at
// the vertex normal alone: read at the vertex normal it looks broader and lower than
// the surface's lobe (on the bunny, delrin's shininess 97 came out 87-90 and its ks 7-10%
// low). The shared model predicts each sample's lobe as the same blend of the pixels'
// lobes (the diffuse term is linear in N and stays at the vertex normal).
struct PixelFootprint {
  Eigen::Vector3f normal[4];        // the normal the pixel shows (unit; the vertex's where the pixel shows no face)
  float weight[4] = {0, 0, 0, 0};   // the bilinear weights (sum 1); all 0: no footprint (the vertex normal alone)
};

// One usable sample (N.L > 0) as the shared model's solves read it.
struct LobeSample {
  float y[3];       // measured linear radiance
  float light[3];   // S
  float n_dot_l;    // > 0
  float log_r_dot_e;  // log(R.E); +0 where R.E >= 1, -inf where R.E <= 0
  int photo;
  float weight = 1;   // the vertex's view weight (SharedLobeOptions::grazing_view_deg)
  // With a footprint: log(R.E) at the normal each of its pixels shows, and their
  // bilinear weights (num_taps 0: the vertex normal's log_r_dot_e alone).
  float log_tap[4];
  float tap_weight[4];
  int num_taps = 0;
};

// One solve of a vertex's samples at a shininess: the robust non-negative least squares
// in (a_r, a_g, a_b, w), irls_iterations reweightings (the first with the view weights
// alone), under the prior w ~ N(w0, sigma2 / lambda) (lambda 0: none); without the lobe
// (with_lobe false) the albedo alone.
struct SharedSolveJob {
  int list = 0;         // which of the sample lists
  double shininess = kMinShininess;
  double w0 = 0, lambda = 0;
  bool with_lobe = true;
};

struct SharedSolveResult {
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  double w = 0;
  double cost = 0;       // the robust cost at (a, w), the prior's term included
  double data_cost = 0;  // without it
  double info = 0;       // the data's information on w (Schur complement of J^T W J, prior excluded)
  SharedVertexSums sums; // the last reweighting's sums (prior excluded; sigma2 0)
};

// Where the shared stage's per-vertex solves run (the part that scales with vertices
// times photos): the label costs of every evidence vertex under every material and
// every vertex's final solve. FitSharedLobes without one solves them on the CPU in
// double; a backend may run them in batches (core/gpu: a compute shader, in float).
class SharedLobeSolver {
 public:
  virtual ~SharedLobeSolver() = default;
  // The result of every job, over the sample list jobs[i].list of `lists`.
  virtual std::vector<SharedSolveResult> Solve(const std::vector<const std::vector<LobeSample>*>& lists,
                                               const std::vector<SharedSolveJob>& jobs, const FitOptions& fit,
                                               int irls_iterations) = 0;
};

// The CPU reference of SharedLobeSolver::Solve (double; what FitSharedLobes runs without a solver).
std::vector<SharedSolveResult> SolveSharedJobs(const std::vector<const std::vector<LobeSample>*>& lists,
                                               const std::vector<SharedSolveJob>& jobs, const FitOptions& fit,
                                               int irls_iterations);

// Every vertex's footprint in `camera` (all weights 0 where the vertex is not visible).
std::vector<PixelFootprint> ComputePixelFootprints(const Mesh& mesh, const Camera& camera, const VertexGeometry& geom);

// Fits the shared model over `photos` and returns the model of every vertex in the
// per-vertex form (params: albedo a_v, ks = w_v, shininess = alpha_k; sigmas; bits as
// ClassifyVertexModel sets them, shininess determined through the material, plus
// kAlbedoInherited / kSpecularInherited where inherited). With `footprint` (per vertex)
// each sample's lobe is predicted over the pixels it is read from. `per_vertex` is the
// per-vertex fit (its albedo seeds nothing but the smoothing weights of vertices that
// have no samples). Vertices that are invalid in `mesh` stay UndeterminedVertex().
// With `reuse` (a previous fit over the same photos) its materials and noise level are
// kept and only the labels and vertices fitted again. With `solver` the label costs and
// the vertices' final solves run on it (called from the calling thread only).
// `interrupt` is asked between stages, before every vertex (or solver batch), every
// sweep of the albedo fill and every 16384 vertices of the walks along the mesh: once
// it says stop, Interrupted is thrown and *result is left as it was.
std::vector<VertexModel> FitSharedLobes(const Mesh& mesh, const VertexGeometry& geom, const SampleSet& photos,
                                        const std::vector<VertexModel>& per_vertex, const FitOptions& fit,
                                        const SharedLobeOptions& options, SharedLobeFit* result,
                                        const SharedLobeFit* reuse = nullptr,
                                        const std::vector<PixelFootprint>* footprint = nullptr,
                                        SharedLobeSolver* solver = nullptr, const InterruptCheck& interrupt = {});

// The live update between full fits: photo `photo` (the next one after result->num_photos)
// added to every vertex it has a usable sample of, at the materials, labels and noise
// of `result` (kept): the sample joins the vertex's running sums (its IRLS weight at the
// model before the photo), and its (a, w), sigmas and bits are solved from them. O(one
// photo's samples). A vertex seen for the first time takes its own albedo (its
// inherited bit goes); labels, materials and inheritance wait for the next full fit.
void UpdateSharedLobes(const Mesh& mesh, const VertexGeometry& geom, const PhotoSamples& photo,
                       const FitOptions& fit, const SharedLobeOptions& options, SharedLobeFit* result,
                       std::vector<VertexModel>* model, const std::vector<PixelFootprint>* footprint = nullptr);

// The vertices adjacent to each vertex over the mesh's faces (sorted, no repeats).
// `interrupt`: asked every 16384 faces and vertices (Interrupted, nothing returned).
std::vector<std::vector<int>> VertexNeighbours(const Mesh& mesh, const InterruptCheck& interrupt = {});

}  // namespace glint
