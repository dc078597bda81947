#pragma once
// The seed system's method, kept step by step (selectable as --method seed):
//  (1) diffuse colour C as the N.L-weighted average of P / (kd N.L) over lit,
//      non-grazing, non-highlight samples, with kd = seed_initial_kd;
//  (2) ks from the specular residual of each specularly covered photo through the
//      pseudo-inverse of S (R.E)^alpha, averaged over photos, alpha = seed_initial_shininess;
//  (3) cycles until converged: kd and ks by a gradient step on the squared error
//      (exact line search, the error being quadratic in them), shininess by Newton's
//      method on the summed first and second derivatives, then the colour.
// No gauge is fixed while it runs (kd and C trade off freely); the result is reported
// in the gauge max(C) = 1 with kd*C unchanged, so the two methods compare.
#include <vector>

#include "core/fit/vertex_model.h"

namespace glint {

VertexModel FitVertexSeed(const std::vector<VertexSample>& samples, const FitOptions& options);

}  // namespace glint
