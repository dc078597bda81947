#include "core/rti/hybrid.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <random>

#include "core/rti/ptm.h"
#include "core/util/error.h"

namespace glint {
namespace {

// A linear stack of n_photos x (4 x 3) cells under a spiral of lights, photo values set
// by `value(k, v, l)`.
template <typename F>
RtiStack MakeStack(int n_photos, F value) {
  RtiStack s;
  s.cols = 4, s.rows = 3, s.image_width = 4, s.image_height = 3;
  s.encoding = PhotoEncoding::kLinear;
  for (int k = 0; k < n_photos; ++k) {
    const double az = 2.4 * k, el = 0.35 + 1.0 * k / n_photos;
    LightSpec l;
    l.dir_rti = Eigen::Vector3d(std::cos(az) * std::cos(el), std::sin(az) * std::cos(el), std::sin(el));
    l.photo_path = "p" + std::to_string(k);
    s.lights.push_back(l);
    s.rgb.emplace_back(12, Eigen::Vector3f::Zero());
    s.flags.emplace_back(12, 0);
    for (int v = 0; v < 12; ++v) s.rgb[k][v] = value(k, v, l.dir_rti).template cast<float>();
  }
  return s;
}

ImageGrid FullGrid() { return MakeImageGrid(cv::Mat(3, 4, CV_8U, cv::Scalar(255))); }

Eigen::Vector3d Base(const Eigen::Vector3d& l) { return Eigen::Vector3d(0.5, 0.4, 0.3) * std::max(0.0, l.z()); }

TEST(Hybrid, RecoversABiquadraticResidual) {
  const auto resid = [](const Eigen::Vector3d& l) { return Eigen::Vector3d::Constant(0.1 * l.x() * l.y() + 0.05 * l.x()); };
  const RtiStack s = MakeStack(40, [&](int, int, const Eigen::Vector3d& l) { return Eigen::Vector3d(Base(l) + resid(l)); });
  std::vector<std::vector<Eigen::Vector3d>> base(40, std::vector<Eigen::Vector3d>(12));
  for (int k = 0; k < 40; ++k)
    for (int v = 0; v < 12; ++v) base[k][v] = Base(s.lights[k].dir_rti);
  const HybridModel m = FitHybrid(s, FullGrid(), base, HybridOptions{});
  const Eigen::Vector3d l = Eigen::Vector3d(0.4, 0.3, 0.8).normalized();
  for (int v = 0; v < 12; ++v) {
    EXPECT_GE(m.choice[v], 1);  // a residual
    EXPECT_LT(m.blend[v], 0.05) << "the exact physical part leaves the polynomial nothing to add";
    EXPECT_LT((EvaluateHybrid(m, v, l, Base(l)) - Base(l) - resid(l)).norm(), 2e-3);
  }
}

TEST(Hybrid, ExactBaseTakesNoResidualAndAUselessBaseGivesThePtm) {
  std::mt19937 rng(1);
  std::normal_distribution<double> noise(0, 0.01);
  const RtiStack s = MakeStack(30, [&](int, int, const Eigen::Vector3d& l) {
    return Eigen::Vector3d(Base(l) + Eigen::Vector3d::Constant(noise(rng)));
  });
  std::vector<std::vector<Eigen::Vector3d>> exact(30, std::vector<Eigen::Vector3d>(12)), useless = exact;
  for (int k = 0; k < 30; ++k)
    for (int v = 0; v < 12; ++v) exact[k][v] = Base(s.lights[k].dir_rti), useless[k][v] = Eigen::Vector3d(k % 2, 0, 1);
  HybridOptions o;
  o.degrees = {2};
  const HybridModel m = FitHybrid(s, FullGrid(), exact, o);
  int plain = 0;
  for (int v = 0; v < 12; ++v) plain += m.choice[v] == 0 || m.choice[v] == o.ridge.size();
  EXPECT_GE(plain, 9) << "noise only: no residual, or the most regularised one";
  const HybridModel p = FitHybrid(s, FullGrid(), useless, o);
  const PtmModel ptm = FitPtm(s, FullGrid());
  const Eigen::Vector3d l = Eigen::Vector3d(-0.2, 0.5, 0.8).normalized();
  for (int v = 0; v < 12; ++v) {
    EXPECT_EQ(static_cast<int>(p.ptm_choice[v]), static_cast<int>(o.ridge.size()) + 1);
    EXPECT_EQ(p.blend[v], 1.f) << "the useless base gets no weight";
    EXPECT_LT((EvaluateHybrid(p, v, l, Eigen::Vector3d(1, 0, 1)) - EvaluatePtm(ptm, v, l)).norm(), 1e-5);
  }
}

// Brute-force leave-one-out: every candidate (0 the base alone) refitted without each
// photo j in turn, its gated prediction of j for vertex v. With `without`, fold j's base
// is without[j] (the nested leave-one-out), else the base of every photo.
std::vector<std::vector<Eigen::Vector3d>> BruteForcePredictions(const RtiStack& s, const HybridModel& m,
                                                                const std::vector<std::vector<Eigen::Vector3d>>& base,
                                                                const HybridBaseWithout* without, int v,
                                                                int* gated_predictions = nullptr) {
  const int np = s.NumPhotos();
  auto base_of = [&](int j, int i) { return without ? Eigen::Vector3d((*without)[j][i][v].cast<double>()) : base[i][v]; };
  std::vector<std::vector<Eigen::Vector3d>> pred(m.candidates.size() + 1, std::vector<Eigen::Vector3d>(np));
  for (int j = 0; j < np; ++j) {
    pred[0][j] = base_of(j, j);
    for (std::size_t c = 0; c < m.candidates.size(); ++c) {
      const HybridCandidate& cd = m.candidates[c];
      const int terms = HybridTerms(cd.degree);
      Eigen::MatrixXd a(np - 1, terms), y(np - 1, 3);
      for (int i = 0, r = 0; i < np; ++i) {
        if (i == j) continue;
        a.row(r) = HybridBasis(s.lights[i].dir_rti, cd.degree).head(terms).transpose();
        const Eigen::Vector3d offset = cd.zero_base ? Eigen::Vector3d::Zero() : base_of(j, i);
        y.row(r) = (s.rgb[i][v].cast<double>() - offset).transpose();
        ++r;
      }
      const Eigen::MatrixXd normal = a.transpose() * a + cd.ridge * np * Eigen::MatrixXd::Identity(terms, terms);
      const Eigen::MatrixXd coef = normal.ldlt().solve(a.transpose() * y);
      const Eigen::VectorXd bj = HybridBasis(s.lights[j].dir_rti, cd.degree).head(terms);
      const Eigen::Vector3d poly = (bj.transpose() * coef).transpose();
      // The gate at the left-out light's leverage against the other photos' fit.
      EXPECT_DOUBLE_EQ(cd.leverage_limit, HybridOptions{}.leverage_gate * terms / np);
      const double w = HybridGate(bj.dot((a.transpose() * a).ldlt().solve(bj)), cd.leverage_limit);
      if (gated_predictions) *gated_predictions += w < 1;
      pred[c + 1][j] = cd.zero_base ? Eigen::Vector3d(w * poly + (1 - w) * base_of(j, j))
                                    : Eigen::Vector3d(base_of(j, j) + w * poly);
    }
  }
  return pred;
}

// Checks vertex v's choice against the brute-force leave-one-out: the physical part
// with the least error, the zero-base one with the least, and their stacking weight.
void ExpectBruteForceChoice(const RtiStack& s, const HybridModel& m, const std::vector<std::vector<Eigen::Vector3d>>& pred,
                            int v) {
  const int np = s.NumPhotos();
  std::vector<double> loo(pred.size(), 0.0);
  for (std::size_t c = 0; c < pred.size(); ++c)
    for (int j = 0; j < np; ++j) loo[c] += (s.rgb[j][v].cast<double>() - pred[c][j]).squaredNorm();
  int best = 0, best_zero = 0;
  for (std::size_t c = 1; c < pred.size(); ++c) {
    if (m.candidates[c - 1].zero_base) {
      if (best_zero == 0 || loo[c] < loo[best_zero]) best_zero = static_cast<int>(c);
    } else if (loo[c] < loo[best]) {
      best = static_cast<int>(c);
    }
  }
  EXPECT_EQ(static_cast<int>(m.choice[v]), best) << "vertex " << v;
  EXPECT_EQ(static_cast<int>(m.ptm_choice[v]), best_zero) << "vertex " << v;
  double num = 0, den = 0;
  for (int j = 0; j < np; ++j) {
    const Eigen::Vector3d apart = pred[best_zero][j] - pred[best][j];
    num += (s.rgb[j][v].cast<double>() - pred[best][j]).dot(apart);
    den += apart.squaredNorm();
  }
  // The blend's left-out error is the least over [0, 1] (the weight itself may move
  // where the error is flat and the refits' conditioning differs from the closed form's).
  auto error_at = [&](double alpha) {
    double e = 0;
    for (int j = 0; j < np; ++j)
      e += (s.rgb[j][v].cast<double>() - (1 - alpha) * pred[best][j] - alpha * pred[best_zero][j]).squaredNorm();
    return e;
  };
  const double optimum = std::clamp(num / den, 0.0, 1.0);
  EXPECT_LE(error_at(m.blend[v]), error_at(optimum) * (1 + 1e-4) + 1e-12)
      << "vertex " << v << ": blend " << m.blend[v] << ", brute force " << optimum;
}

// The closed-form leave-one-out chooses what refitting without each photo in turn
// chooses, over every candidate (degrees 2 and 3 at three ridges, and the zero-base
// ones), and stacks the two parts with the weight the refits give.
TEST(Hybrid, ChoiceIsTheBruteForceLeaveOneOutMinimum) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 0.03);
  const int np = 44;
  const RtiStack s = MakeStack(np, [&](int, int v, const Eigen::Vector3d& l) {
    return Eigen::Vector3d(Base(l) + Eigen::Vector3d::Constant(0.02 * v * l.x() + 0.01 * v * std::pow(l.y(), 3) +
                                                                noise(rng)));
  });
  std::vector<std::vector<Eigen::Vector3d>> base(np, std::vector<Eigen::Vector3d>(12));
  for (int k = 0; k < np; ++k)
    for (int v = 0; v < 12; ++v) base[k][v] = Base(s.lights[k].dir_rti);
  HybridOptions o;
  o.ridge = {1e-4, 1e-2, 1.0};
  o.degrees = {2, 3};
  const HybridModel m = FitHybrid(s, FullGrid(), base, o);
  ASSERT_EQ(m.candidates.size(), 2 * o.ridge.size() + 2);  // 44 photos: 11 per cubic monomial, both degrees
  int gated_predictions = 0;  // left-out lights past the leverage limit
  double blend = 0;
  for (int v = 0; v < 12; ++v) {
    ExpectBruteForceChoice(s, m, BruteForcePredictions(s, m, base, nullptr, v, &gated_predictions), v);
    blend += m.blend[v];
  }
  EXPECT_GT(gated_predictions, 0) << "the spiral's outermost lights are past the limit";
  EXPECT_GT(blend, 0.0) << "some vertices lean on the polynomial";
  HybridOptions hard = o;
  hard.blend = false;
  const HybridModel h = FitHybrid(s, FullGrid(), base, hard);
  for (int v = 0; v < 12; ++v) {
    EXPECT_EQ(h.choice[v], m.choice[v]);
    EXPECT_TRUE(h.blend[v] == 0.f || h.blend[v] == 1.f) << "without blending the better part alone";
  }
}

// A cubic residual (a soft shadow edge's shape) is taken at degree >= 3 when the photos
// afford it, and only the biquadratic is tried with too few photos per monomial.
TEST(Hybrid, HigherDegreesWhereThePhotosAffordThem) {
  const auto resid = [](const Eigen::Vector3d& l) {
    return Eigen::Vector3d::Constant(0.2 * std::pow(l.x(), 3) - 0.1 * l.x() * l.y() * l.y());
  };
  const auto value = [&](int, int, const Eigen::Vector3d& l) { return Eigen::Vector3d(Base(l) + resid(l)); };
  for (const int np : {24, 90}) {
    const RtiStack s = MakeStack(np, value);
    std::vector<std::vector<Eigen::Vector3d>> base(np, std::vector<Eigen::Vector3d>(12));
    for (int k = 0; k < np; ++k)
      for (int v = 0; v < 12; ++v) base[k][v] = Base(s.lights[k].dir_rti);
    const HybridModel m = FitHybrid(s, FullGrid(), base, HybridOptions{});
    int max_degree = 0;
    for (const HybridCandidate& c : m.candidates) max_degree = std::max(max_degree, c.degree);
    EXPECT_EQ(max_degree, np == 24 ? 2 : 4) << np << " photos";  // 4 photos per monomial: 24 < 40, 90 >= 60
    if (np == 24) continue;
    const Eigen::Vector3d l = Eigen::Vector3d(0.5, -0.3, 0.8).normalized();
    for (int v = 0; v < 12; ++v) {
      ASSERT_GE(m.choice[v], 1);
      EXPECT_GE(m.candidates[m.choice[v] - 1].degree, 3) << "vertex " << v;
      // The smallest ridge (1e-3 x photos) shrinks the cubic by a few percent of its 0.043.
      EXPECT_LT((EvaluateHybrid(m, v, l, Base(l)) - Base(l) - resid(l)).norm(), 4e-3) << "vertex " << v;
    }
    HybridOptions biquadratic;
    biquadratic.degrees = {2};
    const HybridModel q = FitHybrid(s, FullGrid(), base, biquadratic);
    EXPECT_GT((EvaluateHybrid(q, 0, l, Base(l)) - Base(l) - resid(l)).norm(), 8e-3) << "a biquadratic misses a cubic";
  }
}

// With the base refitted without each photo (base_without), the choice is the nested
// leave-one-out's: fold j's base predicts photo j, and each residual is refitted to the
// other photos' photo - fold j's base. A base that fits its own photos better than it
// predicts a left-out one (here: vertices 6..11 are the base plus noise, but fold j's
// base is off by 0.05 at photo j) loses the weight it has on its own error.
TEST(Hybrid, NestedChoiceIsTheBruteForceLeaveOneOutMinimum) {
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0, 0.01);
  const int np = 16;
  const RtiStack s = MakeStack(np, [&](int, int v, const Eigen::Vector3d& l) {
    return Eigen::Vector3d(Base(l) + Eigen::Vector3d::Constant((v < 6 ? 0.01 * v * l.x() : 0.0) + noise(rng)));
  });
  std::vector<std::vector<Eigen::Vector3d>> base(np, std::vector<Eigen::Vector3d>(12));
  HybridBaseWithout without(np, std::vector<std::vector<Eigen::Vector3f>>(np, std::vector<Eigen::Vector3f>(12)));
  for (int k = 0; k < np; ++k)
    for (int v = 0; v < 12; ++v) base[k][v] = Base(s.lights[k].dir_rti);
  for (int j = 0; j < np; ++j)
    for (int i = 0; i < np; ++i)
      for (int v = 0; v < 12; ++v)
        without[j][i][v] = (base[i][v] + Eigen::Vector3d::Constant(i == j && v >= 6 ? 0.05 : 0.002 * j)).cast<float>();
  HybridOptions o;
  o.degrees = {2};
  o.stack_min_photos = 0;  // 16 photos: let the vertices choose
  const HybridModel own = FitHybrid(s, FullGrid(), base, o);
  const HybridModel m = FitHybrid(s, FullGrid(), base, o, &without);
  ASSERT_EQ(m.candidates.size(), o.ridge.size() + 1);
  for (int v = 0; v < 12; ++v) {
    ExpectBruteForceChoice(s, m, BruteForcePredictions(s, m, base, &without, v), v);
    if (v >= 6) {
      EXPECT_LT(own.blend[v], 0.5) << "on its own error the exact base wins vertex " << v;
      EXPECT_GT(m.blend[v], 0.5) << "the base mispredicts its left-out photos at vertex " << v;
    }
  }
  // The coefficients kept are the fit to every photo with the full base, as without.
  for (int v = 0; v < 12; ++v) {
    if (m.choice[v] == own.choice[v]) EXPECT_LT((m.residual[v] - own.residual[v]).norm(), 1e-6);
    EXPECT_LT((m.ptm_residual[v] - own.ptm_residual[v]).norm(), 1e-6);
  }
}

// Below stack_min_photos no vertex chooses: the hybrid is the PTM where the light is
// as well surrounded by the photos' lights as a typical one, and fades to the base past
// the leverage limit, whatever the leave-one-out errors say.
TEST(Hybrid, SparseSetsTakeTheGatedPolynomial) {
  const int np = 16;
  const RtiStack s = MakeStack(np, [&](int, int v, const Eigen::Vector3d& l) {
    return Eigen::Vector3d(Base(l) + Eigen::Vector3d::Constant(0.01 * v * l.x()));
  });
  std::vector<std::vector<Eigen::Vector3d>> base(np, std::vector<Eigen::Vector3d>(12));
  for (int k = 0; k < np; ++k)
    for (int v = 0; v < 12; ++v) base[k][v] = Base(s.lights[k].dir_rti);
  const HybridModel m = FitHybrid(s, FullGrid(), base, HybridOptions{});
  HybridOptions choosing;
  choosing.stack_min_photos = 0;
  const HybridModel c = FitHybrid(s, FullGrid(), base, choosing);
  const PtmModel ptm = FitPtm(s, FullGrid());
  const HybridCandidate& zero = m.candidates.back();
  ASSERT_TRUE(zero.zero_base);
  EXPECT_EQ(zero.degree, 2);  // 16 photos: the biquadratic alone, at lambda 0: the PTM
  const Eigen::Vector3d inside = Eigen::Vector3d(0.1, 0.1, 1).normalized();
  EXPECT_EQ(HybridGate(zero, inside), 1.0);
  Eigen::Vector3d grazing;  // the rim light the polynomial is least trusted at
  double w = 2;
  for (int i = 0; i < 72; ++i) {
    const Eigen::Vector3d l(std::cos(i * M_PI / 36), std::sin(i * M_PI / 36), 0.05);
    if (HybridGate(zero, l) < w) w = HybridGate(zero, l), grazing = l.normalized();
  }
  EXPECT_LT(w, 0.9) << "beyond the spiral's lights";
  double chosen_blend = 0;
  for (int v = 0; v < 12; ++v) {
    EXPECT_EQ(m.blend[v], 1.f);
    EXPECT_EQ(static_cast<int>(m.ptm_choice[v]), static_cast<int>(m.candidates.size()));
    EXPECT_LT((EvaluateHybrid(m, v, inside, Base(inside)) - EvaluatePtm(ptm, v, inside)).norm(), 1e-5);
    const Eigen::Vector3d poly = (PtmBasis(grazing).transpose() * ptm.coeffs[v].cast<double>()).transpose();
    const Eigen::Vector3d want = (w * poly + (1 - w) * Base(grazing)).cwiseMax(0.0).cwiseMin(1.0);
    EXPECT_LT((EvaluateHybrid(m, v, grazing, Base(grazing)) - want).norm(), 1e-5);
    chosen_blend += c.blend[v] / 12;
  }
  EXPECT_LT(chosen_blend, 0.5) << "left to choose, the vertices lean on the (nearly exact) base";
}

TEST(Hybrid, BasisOfDegreeTwoIsThePtmsAndHigherDegreesNest) {
  const Eigen::Vector3d l = Eigen::Vector3d(0.3, -0.6, 0.7).normalized();
  EXPECT_LT((HybridBasis(l, 2).head<6>() - PtmBasis(l)).norm(), 1e-15);
  EXPECT_EQ(HybridBasis(l, 2).tail<9>().norm(), 0.0);
  EXPECT_LT((HybridBasis(l, 4).head<10>() - HybridBasis(l, 3).head<10>()).norm(), 1e-15);
  EXPECT_NEAR(HybridBasis(l, 3)(6), std::pow(l.x(), 3), 1e-15);
  EXPECT_NEAR(HybridBasis(l, 4)(14), std::pow(l.y(), 4), 1e-15);
  EXPECT_EQ(HybridTerms(1), 3);
  EXPECT_EQ(HybridTerms(4), kHybridMaxTerms);
}

TEST(Hybrid, BadInput) {
  const RtiStack s = MakeStack(6, [](int, int, const Eigen::Vector3d& l) { return Base(l); });
  std::vector<std::vector<Eigen::Vector3d>> base(6, std::vector<Eigen::Vector3d>(12, Eigen::Vector3d::Zero()));
  EXPECT_THROW(FitHybrid(s, FullGrid(), base, HybridOptions{}), InputError);  // 6 photos: LOO undefined
  HybridOptions bad;
  bad.ridge = {-1};
  EXPECT_THROW(bad.Check(), InputError);
  HybridOptions degree;
  degree.degrees = {5};
  EXPECT_THROW(degree.Check(), InputError);
  degree.degrees = {};
  EXPECT_THROW(degree.Check(), InputError);
  HybridOptions refit;
  refit.refit_base_photos = -1;
  EXPECT_THROW(refit.Check(), InputError);
  HybridOptions stack;
  stack.stack_min_photos = -1;
  EXPECT_THROW(stack.Check(), InputError);
}

}  // namespace
}  // namespace glint
