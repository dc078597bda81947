#include "core/align/nelder_mead.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <vector>

#include "core/util/error.h"

namespace glint {

void NelderMeadOptions::Check() const {
  GLINT_CHECK_INPUT(max_evaluations >= 1, "Nelder-Mead: max_evaluations must be >= 1");
  GLINT_CHECK_INPUT(x_tolerance > 0 && f_tolerance >= 0, "Nelder-Mead: tolerances must be positive");
}

NelderMeadResult MinimiseNelderMead(const std::function<double(const Eigen::VectorXd&)>& f, const Eigen::VectorXd& x0,
                                    const Eigen::VectorXd& step, const NelderMeadOptions& options) {
  options.Check();
  const int n = static_cast<int>(x0.size());
  GLINT_CHECK(step.size() == n && (step.array() != 0).all());
  NelderMeadResult res;
  auto eval = [&](const Eigen::VectorXd& x) {
    ++res.evaluations;
    const double v = f(x);
    return std::isfinite(v) ? v : std::numeric_limits<double>::infinity();
  };
  // Adaptive coefficients (Gao & Han 2012): reflection 1, expansion 1 + 2/n,
  // contraction 0.75 - 1/(2n), shrink 1 - 1/n.
  const double alpha = 1.0, beta = 1.0 + 2.0 / n, gamma = 0.75 - 0.5 / n, delta = 1.0 - 1.0 / n;
  std::vector<Eigen::VectorXd> x(n + 1, x0);
  std::vector<double> fx(n + 1, std::numeric_limits<double>::infinity());
  fx[0] = eval(x0);
  int simplex = 1;  // vertices evaluated so far; the rest are not part of the simplex
  for (; simplex <= n && res.evaluations < options.max_evaluations; ++simplex) {
    x[simplex](simplex - 1) += step(simplex - 1);
    fx[simplex] = eval(x[simplex]);
  }
  std::vector<int> order(n + 1);
  // A budget below n + 1 evaluations leaves no simplex to iterate on: the answer is
  // the best point evaluated, with the value it was evaluated at.
  while (simplex == n + 1) {
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int a, int b) { return fx[a] < fx[b]; });
    const int best = order[0], worst = order[n], second = order[n - 1];
    double size = 0;
    for (int i = 0; i <= n; ++i) size = std::max(size, ((x[i] - x[best]).array() / step.array()).abs().maxCoeff());
    if (size <= options.x_tolerance && std::abs(fx[worst] - fx[best]) <= options.f_tolerance + 1e-12 * std::abs(fx[best])) {
      res.converged = true;
      break;
    }
    if (size <= options.x_tolerance * 1e-3) {  // collapsed on a flat region
      res.converged = true;
      break;
    }
    if (res.evaluations >= options.max_evaluations) break;
    Eigen::VectorXd centroid = Eigen::VectorXd::Zero(n);
    for (int i = 0; i <= n; ++i)
      if (i != worst) centroid += x[i];
    centroid /= n;
    const Eigen::VectorXd xr = centroid + alpha * (centroid - x[worst]);
    // Every step below evaluates at most once before the next budget check, except
    // expansion and contraction, which check it themselves.
    const double fr = eval(xr);
    if (fr < fx[best]) {
      const Eigen::VectorXd xe = centroid + beta * (xr - centroid);
      const double fe = res.evaluations < options.max_evaluations ? eval(xe) : std::numeric_limits<double>::infinity();
      if (fe < fr) {
        x[worst] = xe;
        fx[worst] = fe;
      } else {
        x[worst] = xr;
        fx[worst] = fr;
      }
      continue;
    }
    if (fr < fx[second]) {
      x[worst] = xr;
      fx[worst] = fr;
      continue;
    }
    // Contraction: outside when the reflection improved on the worst, else inside.
    const bool outside = fr < fx[worst];
    const Eigen::VectorXd xc = outside ? Eigen::VectorXd(centroid + gamma * (xr - centroid))
                                       : Eigen::VectorXd(centroid + gamma * (x[worst] - centroid));
    if (res.evaluations >= options.max_evaluations) break;
    const double fc = eval(xc);
    if (fc < (outside ? fr : fx[worst])) {
      x[worst] = xc;
      fx[worst] = fc;
      continue;
    }
    // A vertex moves only when it can be evaluated, so every fx[i] stays f(x[i]).
    for (int i = 0; i <= n && res.evaluations < options.max_evaluations; ++i) {
      if (i == best) continue;
      x[i] = x[best] + delta * (x[i] - x[best]);
      fx[i] = eval(x[i]);
    }
  }
  const int b = static_cast<int>(std::min_element(fx.begin(), fx.begin() + simplex) - fx.begin());
  res.x = x[b];
  res.f = fx[b];
  return res;
}

}  // namespace glint
