#pragma once
// A derivative-free minimiser: Nelder-Mead with the adaptive coefficients of Gao and
// Han (2012) for higher dimensions, a budget of function evaluations and a stop on
// simplex size. Written here rather than taken from OpenCV: cv::DownhillSolver has no
// evaluation budget and stops on the spread of function values only, which a
// piecewise-flat objective such as a histogram's mutual information fools.
#include <Eigen/Core>
#include <functional>

namespace glint {

struct NelderMeadOptions {
  int max_evaluations = 400;   // function evaluations (default 400)
  double x_tolerance = 1e-3;   // stop when every vertex is within this of the best, per coordinate in units of its step (default 1e-3)
  double f_tolerance = 1e-9;   // ... and the function values differ by less than this (default 1e-9)
  void Check() const;
};

struct NelderMeadResult {
  Eigen::VectorXd x;           // best point
  double f = 0;                // its value
  int evaluations = 0;
  bool converged = false;      // stopped on tolerance, not on the budget
};

// Minimises f from x0 with an initial simplex of x0 and x0 + step_i e_i. Never
// returns a point worse than x0. Non-finite values are treated as +inf.
NelderMeadResult MinimiseNelderMead(const std::function<double(const Eigen::VectorXd&)>& f, const Eigen::VectorXd& x0,
                                    const Eigen::VectorXd& step, const NelderMeadOptions& options = {});

}  // namespace glint
