#include "core/align/nelder_mead.h"

#include <gtest/gtest.h>

#include <cmath>

namespace glint {
namespace {

TEST(NelderMead, MinimisesRosenbrock) {
  auto f = [](const Eigen::VectorXd& x) { return 100 * std::pow(x(1) - x(0) * x(0), 2) + std::pow(1 - x(0), 2); };
  NelderMeadOptions o;
  o.max_evaluations = 2000;
  o.x_tolerance = 1e-6;
  o.f_tolerance = 1e-14;
  const auto r = MinimiseNelderMead(f, Eigen::Vector2d(-1.2, 1.0), Eigen::Vector2d(0.5, 0.5), o);
  EXPECT_TRUE(r.converged);
  EXPECT_NEAR(r.x(0), 1.0, 1e-3);
  EXPECT_NEAR(r.x(1), 1.0, 2e-3);
  EXPECT_LE(r.evaluations, 2000);
}

TEST(NelderMead, SevenDimensionalIllScaledQuadratic) {
  Eigen::VectorXd scale(7), centre(7);
  scale << 1, 10, 0.1, 3, 0.5, 20, 2;
  centre << 0.3, -0.2, 0.1, 0.05, -0.4, 0.01, 0.2;
  auto f = [&](const Eigen::VectorXd& x) { return ((x - centre).array() * scale.array()).square().sum(); };
  NelderMeadOptions o;
  o.max_evaluations = 5000;
  o.x_tolerance = 1e-5;
  o.f_tolerance = 1e-14;
  const auto r = MinimiseNelderMead(f, Eigen::VectorXd::Zero(7), Eigen::VectorXd::Constant(7, 0.1), o);
  EXPECT_LT(r.f, 1e-6);
  EXPECT_LT((r.x - centre).cwiseProduct(scale).norm(), 1e-3);
}

TEST(NelderMead, RespectsTheBudgetAndNeverReturnsWorseThanTheStart) {
  int calls = 0;
  auto f = [&](const Eigen::VectorXd& x) {
    ++calls;
    return x.squaredNorm() + (x(0) > 0.6 ? NAN : 0.0);  // NaN counts as +inf
  };
  NelderMeadOptions o;
  o.max_evaluations = 25;
  const auto r = MinimiseNelderMead(f, Eigen::Vector3d(0.5, 0.5, 0.5), Eigen::Vector3d(0.2, 0.2, 0.2), o);
  EXPECT_LE(r.evaluations, 25);
  EXPECT_EQ(calls, r.evaluations);
  EXPECT_FALSE(r.converged);
  EXPECT_TRUE(std::isfinite(r.f));
  EXPECT_LE(r.f, 0.75);
}

// A budget below n + 1 evaluations cannot build the simplex: the result must be a
// point that was evaluated, reported with its own value (it once reported f = 0 at
// x0, whose value is 1.75).
TEST(NelderMead, BudgetBelowTheSimplexReportsAnEvaluatedPoint) {
  auto f = [](const Eigen::VectorXd& x) { return x.squaredNorm() + 1.0; };
  const Eigen::Vector3d x0(0.5, 0.5, 0.5);
  const Eigen::Vector3d step(-0.2, 0.2, 0.2);  // the first step improves, the others do not
  for (int budget = 1; budget <= 3; ++budget) {
    SCOPED_TRACE(budget);
    NelderMeadOptions o;
    o.max_evaluations = budget;
    const auto r = MinimiseNelderMead(f, x0, step, o);
    EXPECT_EQ(r.evaluations, budget);
    EXPECT_FALSE(r.converged);
    EXPECT_DOUBLE_EQ(r.f, f(r.x));
    EXPECT_LE(r.f, f(x0));
  }
  NelderMeadOptions one;
  one.max_evaluations = 1;
  const auto r1 = MinimiseNelderMead(f, x0, step, one);
  EXPECT_DOUBLE_EQ(r1.f, 1.75);
  EXPECT_EQ(r1.x, Eigen::VectorXd(x0));
  NelderMeadOptions two;
  two.max_evaluations = 2;
  const auto r2 = MinimiseNelderMead(f, x0, step, two);
  EXPECT_DOUBLE_EQ(r2.f, 1.0 + 0.09 + 0.25 + 0.25);  // x0 - 0.2 e_0
}

// Whatever the budget, the reported value is the function's value at the reported point.
TEST(NelderMead, ReportedValueIsTheValueAtTheReportedPointForEveryBudget) {
  auto f = [](const Eigen::VectorXd& x) { return std::pow(x(0) - 0.3, 2) + 4 * std::pow(x(1) + 0.1, 2) + 0.5; };
  for (int budget = 1; budget <= 40; ++budget) {
    SCOPED_TRACE(budget);
    NelderMeadOptions o;
    o.max_evaluations = budget;
    const auto r = MinimiseNelderMead(f, Eigen::Vector2d(1, 1), Eigen::Vector2d(0.25, 0.25), o);
    EXPECT_LE(r.evaluations, budget);
    EXPECT_DOUBLE_EQ(r.f, f(r.x));
    EXPECT_LE(r.f, f(Eigen::Vector2d(1, 1)));
  }
}

TEST(NelderMead, FlatFunctionStops) {
  auto f = [](const Eigen::VectorXd&) { return 1.0; };
  const auto r = MinimiseNelderMead(f, Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 1));
  EXPECT_TRUE(r.converged);
  EXPECT_DOUBLE_EQ(r.f, 1.0);
}

TEST(NelderMeadOptions, CheckRejectsBadValues) {
  NelderMeadOptions o;
  o.max_evaluations = 0;
  EXPECT_ANY_THROW(o.Check());
}

}  // namespace
}  // namespace glint
