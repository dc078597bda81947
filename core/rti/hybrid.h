#pragma once
// The hybrid model: a physical base (Phong with predicted cast shadows, image_fit.h)
// plus a low-order residual where the physics runs out (inter-reflection, sub-surface
// scattering, shadows the heights miss), per vertex and colour channel a polynomial of
// total degree d in the light's (lu, lv), fitted in display values to photo - base by
// ridge-regularised least squares:
//   hybrid(l) = clamp(base(l) + r(l), 0, 1),   r(l) = sum_i c_i m_i(lu, lv),
// with the monomials m of HybridBasis: degree 2 is the PTM's biquadratic (ptm.h, same
// order), degrees 3 and 4 append lu^3, lu^2 lv, lu lv^2, lv^3 and then lu^4 ... lv^4.
//
// Past a leverage limit (leverage_gate) a residual fades to the base (HybridGate), in
// the final prediction and in each leave-one-out prediction alike (the left-out photo's
// leverage against the others, h_kk / (1 - h_kk), h the unregularised hat matrix).
//
// Per vertex, leave-one-out over the photos of the fit scores each candidate by the
// squared prediction error of a left-out photo (closed form for linear least squares:
// e_k / (1 - h_kk), h the hat matrix's diagonal; nested with base_without below):
//   - the base alone (no residual);
//   - the base plus the residual of each degree at each ridge weight of `ridge`
//     (lambda * photos * I);
//   - with `zero_base_candidate`, the residual of each degree on a zero base at
//     lambda 0: degree 2 is the classic PTM itself, for the vertices where the
//     physical base helps nowhere.
// With choice_radius > 0 the errors compared are their means over a vertex's
// neighbourhood (fewer noisy choices with few photos). A degree is a candidate only with at least `photos_per_term` photos per monomial
// (sparse sets keep the biquadratic alone). The best physical candidate (the base,
// alone or with a residual) and the best zero-base one are then stacked: the convex
// weight of the two whose combined left-out predictions err least (HybridOptions::blend).
// So a vertex leans on a residual or the polynomial only as far as that predicted the
// fit's own left-out photos better. With fewer than `stack_min_photos` photos no vertex
// chooses: the gated zero-base polynomial everywhere (the PTM inside the photos' lights,
// the base beyond). The design matrix is the same for
// every vertex (every photo is used, as the PTM uses them), so one hat matrix per
// candidate serves all vertices.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/rti/image_grid.h"
#include "core/rti/ptm.h"
#include "core/rti/rti_stack.h"

namespace glint {

constexpr int kHybridMaxDegree = 4;
constexpr int kHybridMaxTerms = (kHybridMaxDegree + 1) * (kHybridMaxDegree + 2) / 2;  // 15
using HybridCoefficients = Eigen::Matrix<float, kHybridMaxTerms, 3>;  // rows: HybridBasis's monomials

// The number of monomials of total degree <= `degree` in (lu, lv).
int HybridTerms(int degree);
// Those monomials of a light direction (RTI frame, normalised here); entries past
// HybridTerms(degree) are zero.
Eigen::Matrix<double, kHybridMaxTerms, 1> HybridBasis(const Eigen::Vector3d& light_dir_rti, int degree);

struct HybridOptions {
  std::vector<double> ridge = {1e-3, 1e-2, 1e-1};  // residual ridge weights tried (times the number of photos)
  std::vector<int> degrees = {2, 3, 4};            // residual degrees tried, each in [1, kHybridMaxDegree]
  double photos_per_term = 4;                      // a degree is tried with at least this many photos per monomial
  bool zero_base_candidate = true;                 // the residual on a zero base (degree 2: the plain PTM) too
  // The leverage gate's limit in units of the mean leverage terms / photos (0: no gate):
  // a polynomial fitted to the photos is trusted where a light is as well surrounded by
  // the photos' lights as a typical one, and fades to the physical base where it would
  // extrapolate (a light beyond the photos' lights: the PTM's failure at grazing lights).
  double leverage_gate = 2;
  // The choice pools each candidate's leave-one-out error over the grid vertices within
  // this many cells (0: each vertex alone), so neighbours of one material choose alike.
  int choice_radius = 0;
  // With at most this many photos FitHybridImage (hybrid_fit.h) refits the physical base
  // without each photo in turn for the choice's leave-one-out (FitHybrid's base_without):
  // with few photos the base's error on photos it was fitted to flatters it (the UW
  // sets' 11 photos against ~5 parameters a pixel). Above, its own error stands in. Only
  // where vertices choose (stack_min_photos); off by default: refitting 40+ times per
  // fit is costly and the default choosing sets (40+ photos) are flattered little.
  int refit_base_photos = 0;
  // Per vertex the best physical candidate (the base alone or with a residual) and the
  // best zero-base one are combined, with the convex weight whose combination of their
  // left-out predictions errs least (stacking); false: the one that errs less alone.
  bool blend = true;
  // With fewer photos than this no vertex chooses: each takes the zero-base polynomial
  // (blend 1; its degree still chosen by leave-one-out) gated by leverage, i.e. the
  // polynomial texture inside the photos' lights and the physical base beyond them.
  // Measured on the UW sets (11 photos a fit): every vertex's own choice, nested or not,
  // predicts held-out photos worse than this rule (docs/rti.md).
  int stack_min_photos = 40;
  void Check() const;
};

// One residual candidate of a fit.
struct HybridCandidate {
  int degree = 2;
  double ridge = 0;        // lambda (times the number of photos)
  bool zero_base = false;  // fitted to the photo itself, not to photo - base
  // The leverage gate: a light's leverage h(l) = b(l)^T G^-1 b(l) (b the basis, G the
  // photos' Gram matrix B^T B, unregularised) measures how far the fit extrapolates
  // there; past leverage_limit the residual fades (HybridGate).
  Eigen::MatrixXd inverse_normal;  // G^-1, terms x terms
  double leverage_limit = 0;       // 0: no gate
};

// The weight of a candidate's residual at a light: 1 up to the leverage limit, then
// (limit / h)^2; the rest of the prediction is the base. For a zero-base candidate the
// prediction is w poly(l) + (1 - w) base(l); otherwise base(l) + w r(l).
double HybridGate(double leverage, double leverage_limit);
double HybridGate(const HybridCandidate& candidate, const Eigen::Vector3d& light_dir_rti);

struct HybridModel {
  std::vector<HybridCandidate> candidates;  // what a choice i > 0 means: candidates[i - 1]
  // Per vertex the physical part: 0 the base alone, else the base plus the residual of
  // the residual candidate `choice` (display values in `residual`).
  std::vector<uint8_t> choice;
  std::vector<HybridCoefficients> residual;
  // Per vertex the zero-base part (0: none; else that zero-base candidate, its
  // polynomial in `ptm_residual`) and its weight `blend` in [0, 1]:
  //   hybrid(l) = clamp((1 - blend) physical(l) + blend polynomial(l), 0, 1).
  std::vector<uint8_t> ptm_choice;
  std::vector<HybridCoefficients> ptm_residual;
  std::vector<float> blend;
};

// base_without[j][i][v]: the base fitted without photo j, display RGB of vertex v under
// photo i (every i, j of the stack).
using HybridBaseWithout = std::vector<std::vector<std::vector<Eigen::Vector3f>>>;

// `base_display[k][v]`: the base model's display RGB (unclamped is fine) of vertex v
// under photo k of `stack`. InputError when fewer than 7 photos or their (lu, lv) do
// not determine a biquadratic.
//
// Without `base_without` a candidate's leave-one-out error of photo j takes the base
// as fitted to every photo (j included). With it the leave-one-out is nested and
// exact: the base fitted without j predicts j, and each residual is refitted to the
// other photos' photo - that base (so the base alone is scored on photos it never saw,
// as the residual candidates are). The coefficients kept are fitted to every photo.
HybridModel FitHybrid(const RtiStack& stack, const ImageGrid& grid,
                      const std::vector<std::vector<Eigen::Vector3d>>& base_display, const HybridOptions& options,
                      const HybridBaseWithout* base_without = nullptr);

// The hybrid's display RGB of vertex v under a light, given the base's display RGB there.
Eigen::Vector3d EvaluateHybrid(const HybridModel& model, int v, const Eigen::Vector3d& light_dir_rti,
                               const Eigen::Vector3d& base_display);

}  // namespace glint
