#pragma once
// The default fit: per vertex, theta = (a_r, a_g, a_b, ks, ln alpha) with a = kd*C
// (so the gauge max(C) = 1 is fixed by construction: kd = max(a), C = a / kd),
// solved jointly by projected Levenberg-Marquardt on a robust loss (IRLS weights),
// bounds a, ks >= 0 and alpha in [1, 10000].
#include <Eigen/Core>
#include <vector>

#include "core/fit/vertex_model.h"

namespace glint {

using RobustTheta = Eigen::Matrix<double, 5, 1>;

RobustTheta RobustParamsFromPhong(const PhongParams& p);
PhongParams PhongFromRobustParams(const RobustTheta& theta);

// Loss value and IRLS weight of a residual r at scale s.
double LossValue(RobustLoss loss, double r, double s);
double LossWeight(RobustLoss loss, double r, double s);
// Second derivative of the loss, psi'(r) (negative beyond the Cauchy bend).
double LossCurvature(RobustLoss loss, double r, double s);

// Robust cost of theta over the usable samples.
double RobustCost(const std::vector<VertexSample>& samples, const RobustTheta& theta, const FitOptions& options);

// Gauss-Newton normal equations at theta over the usable samples: *h = J^T W J,
// *g = J^T W r (r = measured - model), *cost the robust cost, *wsse = sum w r^2,
// *num_residuals the number of scalar residuals.
void NormalEquations(const std::vector<VertexSample>& samples, const RobustTheta& theta, const FitOptions& options,
                     Eigen::Matrix<double, 5, 5>* h, Eigen::Matrix<double, 5, 1>* g, double* cost, double* wsse,
                     int* num_residuals);

// Diffuse-only albedo (ks = 0) by iteratively reweighted least squares.
Eigen::Vector3d SolveDiffuseAlbedo(const std::vector<VertexSample>& samples, const FitOptions& options);

// Starting point: the linear least-squares (a, ks) at a ladder of fixed alphas,
// keeping the one of lowest robust cost.
RobustTheta LinearInitialisation(const std::vector<VertexSample>& samples, const FitOptions& options);

// Benchmark kernel: exactly `cycles` LM cycles from theta, each one pass for the
// normal equations and one for the candidate's cost (no early exit), as the GL
// shader's fixed-cycle mode. Returns the final theta; *cost its robust cost.
RobustTheta RunFixedCycles(const std::vector<VertexSample>& samples, const FitOptions& options, RobustTheta theta,
                           int cycles, double* cost);

// Projected Levenberg-Marquardt from theta: the minimiser FitVertexRobust runs after
// its start (no finishing). Fills m->iterations, m->converged, m->cost.
RobustTheta MinimizeRobust(const std::vector<VertexSample>& samples, const FitOptions& options, RobustTheta theta,
                           int max_iterations, VertexModel* m);

// Fits one vertex. With a fitted `warm` model the iterations start from it (and
// from the linear initialisation too when `warm` had no lobe, keeping the better);
// at most `max_iterations` LM steps are taken.
VertexModel FitVertexRobust(const std::vector<VertexSample>& samples, const FitOptions& options,
                            const VertexModel* warm, int max_iterations);

}  // namespace glint
