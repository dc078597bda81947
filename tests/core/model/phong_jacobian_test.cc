// PhongChannelJacobian against automatic differentiation (ceres::Jet) of the model as
// phong.h writes it, and against central finite differences; the lobe's gates (light
// behind, outside the cone, R.E at 1) give the derivatives of the gated model.
#include "core/model/phong_jacobian.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/model/phong.h"

namespace glint {
namespace {

using Jet3 = ceres::Jet<double, 3>;  // d/d(a, ks, ln alpha)
using Jet1 = ceres::Jet<double, 1>;  // d/d alpha

struct Case {
  double n_dot_l, r_dot_e, albedo, ks, alpha, light;
};

std::vector<Case> Cases() {
  std::vector<Case> out;
  for (double nl : {-0.3, 0.0, 0.04, 0.35, 0.92})
    for (double re : {-0.6, 0.0, 1e-3, 0.25, 0.8, 0.995, 0.99999, 1.0, 1.2})
      for (double alpha : {1.0, 6.5, 60.0, 900.0, 9000.0})
        out.push_back({nl, re, 0.37, 0.8, alpha, 1.7});
  return out;
}

// The model of phong.h in (a, ks, ln alpha), differentiated by Jets.
Jet3 ModelInLogAlpha(const Case& c) {
  const Jet3 a(c.albedo, 0), ks(c.ks, 1), t(std::log(c.alpha), 2);
  return PhongChannel(a, ks, exp(t), Jet3(c.n_dot_l), Jet3(c.r_dot_e), Jet3(c.light));
}

TEST(PhongJacobian, MatchesAutomaticDifferentiationOfTheModel) {
  int lobes = 0;
  for (const Case& c : Cases()) {
    SCOPED_TRACE(::testing::Message() << "N.L " << c.n_dot_l << " R.E " << c.r_dot_e << " alpha " << c.alpha);
    const PhongJacobian<double> j =
        PhongChannelJacobian(PhongLobeOfSample(c.n_dot_l, c.r_dot_e, c.alpha), c.albedo, c.ks, c.light);
    const Jet3 m = ModelInLogAlpha(c);
    const double tol = 1e-12 * (1 + std::abs(m.a));
    EXPECT_NEAR(j.value, m.a, tol);
    EXPECT_NEAR(j.d_albedo, m.v[0], 1e-12);
    EXPECT_NEAR(j.d_ks, m.v[1], 1e-12);
    EXPECT_NEAR(j.d_log_alpha, m.v[2], 1e-10 * (1 + std::abs(m.v[2])));
    const Jet1 alpha(c.alpha, 0);
    const Jet1 ma = PhongChannel(Jet1(c.albedo), Jet1(c.ks), alpha, Jet1(c.n_dot_l), Jet1(c.r_dot_e), Jet1(c.light));
    EXPECT_NEAR(j.d_alpha, ma.v[0], 1e-12 * (1 + std::abs(ma.v[0])));
    lobes += j.d_log_alpha != 0;
  }
  EXPECT_GT(lobes, 50) << "the cases must exercise the lobe's derivative";
}

// The Jacobian instantiated on Jets is its own derivative: d value / d theta = the rows.
TEST(PhongJacobian, TemplatedOnJetsItsValueDifferentiatesToItsRows) {
  for (const Case& c : Cases()) {
    SCOPED_TRACE(::testing::Message() << "N.L " << c.n_dot_l << " R.E " << c.r_dot_e << " alpha " << c.alpha);
    const Jet3 t(std::log(c.alpha), 2);
    const PhongJacobian<Jet3> j = PhongChannelJacobian(PhongLobeOfSample(Jet3(c.n_dot_l), Jet3(c.r_dot_e), exp(t)),
                                                      Jet3(c.albedo, 0), Jet3(c.ks, 1), Jet3(c.light));
    EXPECT_NEAR(j.value.v[0], j.d_albedo.a, 1e-12);
    EXPECT_NEAR(j.value.v[1], j.d_ks.a, 1e-12);
    EXPECT_NEAR(j.value.v[2], j.d_log_alpha.a, 1e-10 * (1 + std::abs(j.d_log_alpha.a)));
  }
}

TEST(PhongJacobian, MatchesCentralFiniteDifferences) {
  int checked = 0;
  for (const Case& c : Cases()) {
    if (!(c.n_dot_l > 0) || !(c.r_dot_e > 0.01 && c.r_dot_e < 0.999)) continue;  // smooth there
    SCOPED_TRACE(::testing::Message() << "N.L " << c.n_dot_l << " R.E " << c.r_dot_e << " alpha " << c.alpha);
    const PhongJacobian<double> j =
        PhongChannelJacobian(PhongLobeOfSample(c.n_dot_l, c.r_dot_e, c.alpha), c.albedo, c.ks, c.light);
    auto m = [&](double a, double ks, double t) {
      return PhongChannel(a, ks, std::exp(t), c.n_dot_l, c.r_dot_e, c.light);
    };
    const double t = std::log(c.alpha), h = 1e-6;
    const double fa = (m(c.albedo + h, c.ks, t) - m(c.albedo - h, c.ks, t)) / (2 * h);
    const double fk = (m(c.albedo, c.ks + h, t) - m(c.albedo, c.ks - h, t)) / (2 * h);
    const double ft = (m(c.albedo, c.ks, t + h) - m(c.albedo, c.ks, t - h)) / (2 * h);
    const double fal = (PhongChannel(c.albedo, c.ks, c.alpha + h, c.n_dot_l, c.r_dot_e, c.light) -
                        PhongChannel(c.albedo, c.ks, c.alpha - h, c.n_dot_l, c.r_dot_e, c.light)) / (2 * h);
    EXPECT_NEAR(j.d_albedo, fa, 1e-7);
    EXPECT_NEAR(j.d_ks, fk, 1e-7);
    EXPECT_NEAR(j.d_log_alpha, ft, 1e-6 * (1 + std::abs(ft)));
    EXPECT_NEAR(j.d_alpha, fal, 1e-6 * (1 + std::abs(fal)));
    ++checked;
  }
  EXPECT_GT(checked, 40);
}

// The planner's cone: outside it the sample informs the albedo only; inside, the
// Jacobian is the ungated one.
TEST(PhongJacobian, TheConeGatesTheLobeOnly) {
  const double cone = std::cos(20.0 * 3.14159265358979323846 / 180);
  const auto outside = PhongChannelJacobian(PhongLobeOfSample(0.6, cone - 1e-3, 40.0, cone), 0.3, 0.5, 1.0);
  EXPECT_DOUBLE_EQ(outside.d_albedo, 0.6);
  EXPECT_EQ(outside.d_ks, 0.0);
  EXPECT_EQ(outside.d_log_alpha, 0.0);
  EXPECT_DOUBLE_EQ(outside.value, 0.3 * 0.6);
  const auto inside = PhongChannelJacobian(PhongLobeOfSample(0.6, cone + 1e-3, 40.0, cone), 0.3, 0.5, 1.0);
  const auto ungated = PhongChannelJacobian(PhongLobeOfSample(0.6, cone + 1e-3, 40.0), 0.3, 0.5, 1.0);
  EXPECT_GT(inside.d_ks, 0.0);
  EXPECT_EQ(inside.d_ks, ungated.d_ks);
  EXPECT_EQ(inside.d_log_alpha, ungated.d_log_alpha);
  EXPECT_LT(inside.d_log_alpha, 0.0);  // a sharper lobe is dimmer off the mirror direction
}

}  // namespace
}  // namespace glint
