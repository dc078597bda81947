// Tests of core/fit/robust_fit.h: the losses, the normal equations, the linear
// initialisation, recovery of known parameters, and the hard cases (degenerate
// cosines, shininess at its bounds, no usable data, noise, flagged bad samples).
#include "core/fit/robust_fit.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <random>

#include "core/util/error.h"
#include "tests/core/fit/synthetic_samples.h"

namespace glint {
namespace {

using glint::testing::AroundAxis;
using glint::testing::CountUsable;
using glint::testing::ExpectSane;
using glint::testing::LightSet;
using glint::testing::MakeSample;
using glint::testing::SynthGeometry;
using glint::testing::Synthesize;
using glint::testing::SynthOptions;

const PhongParams kTruth = PhongParams::FromAlbedo({0.6, 0.4, 0.2}, 0.5, 80.0);

VertexModel Fit(const std::vector<VertexSample>& s, const FitOptions& o = {}) {
  return FitVertexRobust(s, o, nullptr, o.max_cycles);
}

FitOptions WithLoss(RobustLoss loss) {
  FitOptions o;
  o.loss = loss;
  return o;
}

double RelErr(double got, double want) { return std::abs(got - want) / std::abs(want); }

// Largest relative error over kd, each colour channel, ks and shininess.
double MaxRelErr(const PhongParams& got, const PhongParams& want) {
  double e = std::max({RelErr(got.kd, want.kd), RelErr(got.ks, want.ks), RelErr(got.shininess, want.shininess)});
  for (int c = 0; c < 3; ++c) e = std::max(e, RelErr(got.Albedo()[c], want.Albedo()[c]));
  return e;
}

void ExpectSameModel(const VertexModel& a, const VertexModel& b) {
  EXPECT_NEAR(a.params.kd, b.params.kd, 1e-12);
  EXPECT_LT((a.params.color - b.params.color).norm(), 1e-12);
  EXPECT_NEAR(a.params.ks, b.params.ks, 1e-12);
  EXPECT_NEAR(a.params.shininess, b.params.shininess, 1e-9 * b.params.shininess);
  EXPECT_NEAR(a.ks_sigma, b.ks_sigma, 1e-9 * (1 + b.ks_sigma));
  EXPECT_EQ(a.determined, b.determined);
  EXPECT_EQ(a.coverage, b.coverage);
  EXPECT_EQ(a.num_usable, b.num_usable);
  EXPECT_EQ(a.num_specular, b.num_specular);
}

std::vector<VertexSample> Clean(const PhongParams& truth = kTruth) {
  const SynthGeometry g;
  return Synthesize(truth, g, LightSet(g));
}

// --- Pieces -----------------------------------------------------------------

TEST(RobustLoss, ValuesAndWeights) {
  const double s = 0.03;
  for (double r : {-0.5, -0.05, -0.01, 0.0, 0.001, 0.02, 0.03, 0.2, 3.0}) {
    EXPECT_DOUBLE_EQ(LossValue(RobustLoss::kNone, r, s), 0.5 * r * r);
    EXPECT_EQ(LossWeight(RobustLoss::kNone, r, s), 1.0);
    for (RobustLoss loss : {RobustLoss::kNone, RobustLoss::kHuber, RobustLoss::kCauchy}) {
      const double w = LossWeight(loss, r, s);
      EXPECT_GT(w, 0.0);
      EXPECT_LE(w, 1.0);
      EXPECT_GE(LossValue(loss, r, s), 0.0);
      EXPECT_LE(LossValue(loss, r, s), 0.5 * r * r + 1e-18) << "robust losses never exceed least squares";
      // IRLS: the weight times the residual is the loss's derivative.
      const double h = 1e-7;
      const double d = (LossValue(loss, r + h, s) - LossValue(loss, r - h, s)) / (2 * h);
      EXPECT_NEAR(w * r, d, 1e-6) << static_cast<int>(loss) << " r " << r;
      EXPECT_DOUBLE_EQ(LossValue(loss, r, s), LossValue(loss, -r, s));
    }
  }
  EXPECT_DOUBLE_EQ(LossWeight(RobustLoss::kCauchy, 0.03, s), 0.5);
  EXPECT_DOUBLE_EQ(LossWeight(RobustLoss::kHuber, 0.3, s), 0.1);
  EXPECT_NEAR(LossValue(RobustLoss::kHuber, s, s), 0.5 * s * s, 1e-18) << "continuous at the bend";
  EXPECT_LT(LossWeight(RobustLoss::kCauchy, 1.0, s), 1e-3) << "a gross outlier barely counts";
}

TEST(RobustParams, RoundTripAndGauge) {
  const RobustTheta t = RobustParamsFromPhong(kTruth);
  EXPECT_LT((t.head<3>() - Eigen::Vector3d(0.6, 0.4, 0.2)).norm(), 1e-15);
  EXPECT_DOUBLE_EQ(t[3], 0.5);
  EXPECT_DOUBLE_EQ(t[4], std::log(80.0));
  const PhongParams p = PhongFromRobustParams(t);
  EXPECT_LT(MaxRelErr(p, kTruth), 1e-14);
  EXPECT_DOUBLE_EQ(p.color.maxCoeff(), 1.0);
  PhongParams out_of_bounds = kTruth;
  out_of_bounds.shininess = 1e9;
  EXPECT_DOUBLE_EQ(RobustParamsFromPhong(out_of_bounds)[4], std::log(kMaxShininess));
}

TEST(NormalEquations, GradientIsMinusTheCostGradient) {
  const SynthGeometry g;
  SynthOptions so;
  so.noise = 0.05;
  const auto samples = Synthesize(kTruth, g, LightSet(g), so);
  RobustTheta theta;
  theta << 0.5, 0.45, 0.25, 0.7, std::log(40.0);
  for (RobustLoss loss : {RobustLoss::kNone, RobustLoss::kHuber, RobustLoss::kCauchy}) {
    SCOPED_TRACE(static_cast<int>(loss));
    const FitOptions o = WithLoss(loss);
    Eigen::Matrix<double, 5, 5> h;
    Eigen::Matrix<double, 5, 1> grad;
    double cost, wsse;
    int nres;
    NormalEquations(samples, theta, o, &h, &grad, &cost, &wsse, &nres);
    EXPECT_EQ(nres, 3 * CountUsable(samples));
    EXPECT_NEAR(cost, RobustCost(samples, theta, o), 1e-12);
    EXPECT_LT((h - h.transpose()).norm(), 1e-12);
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 5, 5>> es(h);
    EXPECT_GE(es.eigenvalues().minCoeff(), -1e-9);
    for (int k = 0; k < 5; ++k) {
      RobustTheta a = theta, b = theta;
      const double step = 1e-6;
      a[k] += step;
      b[k] -= step;
      const double numeric = (RobustCost(samples, a, o) - RobustCost(samples, b, o)) / (2 * step);
      EXPECT_NEAR(grad[k], -numeric, 1e-5 * (1 + std::abs(numeric))) << "parameter " << k;
    }
  }
}

TEST(SolveDiffuseAlbedo, ExactOnDiffuseData) {
  const PhongParams diffuse = PhongParams::FromAlbedo({0.3, 0.5, 0.1}, 0.0, 1.0);
  const auto samples = Clean(diffuse);
  const Eigen::Vector3d a = SolveDiffuseAlbedo(samples, FitOptions());
  EXPECT_LT((a - diffuse.Albedo()).norm(), 1e-12);
}

TEST(LinearInitialisation, ExactAtALadderShininess) {
  const PhongParams truth = PhongParams::FromAlbedo({0.6, 0.4, 0.2}, 0.5, 32.0);
  const RobustTheta t = LinearInitialisation(Clean(truth), FitOptions());
  EXPECT_NEAR(std::exp(t[4]), 32.0, 1e-9);
  EXPECT_LT(MaxRelErr(PhongFromRobustParams(t), truth), 1e-6);
}

// --- Recovery on clean data ---------------------------------------------------

TEST(FitVertexRobust, RecoversCleanDataWithEveryLoss) {
  for (RobustLoss loss : {RobustLoss::kNone, RobustLoss::kHuber, RobustLoss::kCauchy}) {
    SCOPED_TRACE(static_cast<int>(loss));
    const VertexModel m = Fit(Clean(), WithLoss(loss));
    ExpectSane(m);
    EXPECT_LT(MaxRelErr(m.params, kTruth), 0.01) << m.params.Albedo().transpose() << " ks " << m.params.ks
                                                 << " alpha " << m.params.shininess;
    EXPECT_EQ(m.determined, kAlbedoDetermined | kKsDetermined | kShininessDetermined | kLobePresent);
    EXPECT_EQ(m.coverage, Coverage::kWellDetermined);
    EXPECT_TRUE(m.converged);
    EXPECT_LT(m.rms, 1e-4);
    EXPECT_EQ(m.num_usable, CountUsable(Clean()));
    EXPECT_GT(m.num_specular, 10);
  }
}

TEST(FitVertexRobust, RecoversAcrossParameterRanges) {
  struct Case {
    Eigen::Vector3d albedo;
    double ks, alpha;
  };
  const Case cases[] = {{{0.9, 0.9, 0.9}, 0.1, 10},  {{0.05, 0.2, 0.6}, 1.0, 300},
                        {{0.3, 0.3, 0.1}, 0.3, 1500}, {{0.8, 0.1, 0.1}, 2.0, 3}};
  for (const auto& c : cases) {
    const PhongParams truth = PhongParams::FromAlbedo(c.albedo, c.ks, c.alpha);
    SCOPED_TRACE(::testing::Message() << c.albedo.transpose() << " ks " << c.ks << " alpha " << c.alpha);
    const SynthGeometry g;
    // A tight cone too: a very sharp lobe needs lights within a degree of the mirror.
    auto lights = LightSet(g);
    const auto tight = LightSet(g, 0, 16, 2.0);
    lights.insert(lights.end(), tight.begin(), tight.end());
    const VertexModel m = Fit(Synthesize(truth, g, lights));
    ExpectSane(m);
    EXPECT_LT(MaxRelErr(m.params, truth), 0.01)
        << m.params.Albedo().transpose() << " ks " << m.params.ks << " alpha " << m.params.shininess;
    EXPECT_EQ(m.coverage, Coverage::kWellDetermined);
  }
}

TEST(FitVertexRobust, CauchyResistsOutliersWhereLeastSquaresDoesNot) {
  const SynthGeometry g;
  SynthOptions so;
  so.noise = 0.002;
  auto samples = Synthesize(kTruth, g, LightSet(g), so);
  // Every tenth sample gets a large positive error (interreflection, a stray highlight).
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(0.2, 0.6);
  int outliers = 0;
  for (std::size_t i = 0; i < samples.size(); i += 10) {
    samples[i].rgb += Eigen::Vector3d::Constant(u(rng));
    ++outliers;
  }
  ASSERT_GE(outliers, 8);
  const VertexModel cauchy = Fit(samples, WithLoss(RobustLoss::kCauchy));
  const VertexModel plain = Fit(samples, WithLoss(RobustLoss::kNone));
  ExpectSane(cauchy);
  ExpectSane(plain);
  const double e_cauchy = MaxRelErr(cauchy.params, kTruth);
  const double e_plain = MaxRelErr(plain.params, kTruth);
  EXPECT_LT(e_cauchy, 0.03) << "alpha " << cauchy.params.shininess << " ks " << cauchy.params.ks;
  EXPECT_GT(e_plain, 0.10) << "least squares is visibly pulled by the outliers";
  EXPECT_GT(e_plain, 4 * e_cauchy);
}

TEST(FitVertexRobust, WarmStartReachesTheSameMinimum) {
  const auto samples = Clean();
  const VertexModel cold = Fit(samples);
  VertexModel warm = UndeterminedVertex();
  warm.fitted = true;
  warm.params = PhongParams::FromAlbedo({0.5, 0.5, 0.3}, 0.3, 150);
  const VertexModel m = FitVertexRobust(samples, FitOptions(), &warm, 100);
  ExpectSane(m);
  EXPECT_LT(MaxRelErr(m.params, cold.params), 1e-4);
  // Zero steps: no iteration, still a sane model.
  const VertexModel none = FitVertexRobust(samples, FitOptions(), &warm, 0);
  ExpectSane(none);
  EXPECT_EQ(none.iterations, 0);
}

// --- Hard cases ---------------------------------------------------------------

// Diffuse samples away from the mirror (R.E < 0) at various N.L.
std::vector<VertexSample> DiffuseOnly(const PhongParams& truth, int n = 12) {
  std::vector<VertexSample> s;
  for (int i = 0; i < n; ++i) s.push_back(MakeSample(truth, 0.2 + 0.7 * i / (n - 1), -0.2 - 0.05 * i));
  return s;
}

TEST(FitVertexRobustHard, ReDotEExactlyOne) {
  // Every specular sample sits exactly on the mirror: the lobe is 1 whatever the
  // shininess, so ks is seen but the shininess is not.
  auto samples = DiffuseOnly(kTruth);
  for (double nl : {0.4, 0.6, 0.8, 1.0}) samples.push_back(MakeSample(kTruth, nl, 1.0));
  const VertexModel m = Fit(samples);
  ExpectSane(m);
  EXPECT_NEAR(m.params.ks, kTruth.ks, 1e-3);
  EXPECT_LT((m.params.Albedo() - kTruth.Albedo()).norm(), 1e-3);
  EXPECT_TRUE(m.determined & kAlbedoDetermined);
  EXPECT_TRUE(m.determined & kKsDetermined);
  EXPECT_FALSE(m.determined & kShininessDetermined);
  EXPECT_EQ(m.coverage, Coverage::kSpecular);
  EXPECT_EQ(m.num_specular, 4);
}

TEST(FitVertexRobustHard, ReDotEZeroOrNegativeEverywhere) {
  for (double re : {0.0, -1e-300, -0.3, -1.0}) {
    SCOPED_TRACE(re);
    std::vector<VertexSample> samples;
    for (int i = 0; i < 10; ++i) samples.push_back(MakeSample(kTruth, 0.1 + 0.09 * i, re));
    const VertexModel m = Fit(samples);
    ExpectSane(m);
    EXPECT_EQ(m.params.ks, 0.0) << "no sample sees the lobe";
    EXPECT_EQ(m.params.shininess, kMinShininess);
    EXPECT_LT((m.params.Albedo() - kTruth.Albedo()).norm(), 1e-9);
    EXPECT_EQ(m.determined, kAlbedoDetermined);
    EXPECT_EQ(m.coverage, Coverage::kDiffuse);
    EXPECT_EQ(m.num_specular, 0);
  }
}

TEST(FitVertexRobustHard, ReDotEAtTheEdgesMixedIn) {
  // Clean data plus samples at R.E = 0, 1, tiny, and just below -1 and above 1 by
  // rounding: nothing breaks and the fit still recovers the truth.
  auto samples = Clean();
  for (double re : {0.0, 1.0, 1e-300, -1.0, 1.0 + 1e-12, -1.0 - 1e-12, 0.9999999})
    samples.push_back(MakeSample(kTruth, 0.7, re));
  const VertexModel m = Fit(samples);
  ExpectSane(m);
  EXPECT_LT(MaxRelErr(m.params, kTruth), 0.01);
  EXPECT_EQ(m.coverage, Coverage::kWellDetermined);
}

TEST(FitVertexRobustHard, ShininessAtTheUpperBound) {
  // (R.E)^alpha underflows to 0 for all but the lights within a degree or so.
  const PhongParams truth = PhongParams::FromAlbedo({0.3, 0.4, 0.5}, 0.8, kMaxShininess);
  const SynthGeometry g;
  auto lights = LightSet(g);
  const auto tight = LightSet(g, 0, 24, 1.5);
  lights.insert(lights.end(), tight.begin(), tight.end());
  const auto samples = Synthesize(truth, g, lights);
  const VertexModel m = Fit(samples);
  ExpectSane(m);
  EXPECT_GT(m.params.shininess, 0.9 * kMaxShininess);
  EXPECT_NEAR(m.params.ks, 0.8, 0.02);
  EXPECT_LT((m.params.Albedo() - truth.Albedo()).norm(), 1e-3);
  EXPECT_TRUE(m.determined & kAlbedoDetermined);
  EXPECT_TRUE(m.determined & kKsDetermined);
}

TEST(FitVertexRobustHard, ShininessBeyondTheBoundIsClamped) {
  // Data from alpha = 1e6: the fit must stay at the bound, finite.
  PhongParams truth = kTruth;
  truth.shininess = 1e6;
  const SynthGeometry g;
  auto lights = LightSet(g);
  const auto tight = LightSet(g, 0, 24, 0.2);
  lights.insert(lights.end(), tight.begin(), tight.end());
  const VertexModel m = Fit(Synthesize(truth, g, lights));
  ExpectSane(m);
  EXPECT_LE(m.params.shininess, kMaxShininess);
  EXPECT_LT((m.params.Albedo() - truth.Albedo()).norm(), 1e-2);
}

TEST(FitVertexRobustHard, ShininessAtTheLowerBound) {
  const PhongParams truth = PhongParams::FromAlbedo({0.3, 0.4, 0.5}, 0.3, kMinShininess);
  const VertexModel m = Fit(Clean(truth));
  ExpectSane(m);
  EXPECT_LT(MaxRelErr(m.params, truth), 0.01)
      << m.params.Albedo().transpose() << " ks " << m.params.ks << " alpha " << m.params.shininess;
}

TEST(FitVertexRobustHard, LobeUnderflowsAtEverySpecularSample) {
  // alpha at the bound but every light at least 10 degrees off the mirror: the lobe
  // is ~1e-66 or less wherever it is sampled, so the data look purely diffuse.
  const PhongParams truth = PhongParams::FromAlbedo({0.3, 0.4, 0.5}, 0.8, kMaxShininess);
  const SynthGeometry g;
  std::vector<Eigen::Vector3d> lights;
  for (const auto& l : LightSet(g))
    if (l.dot(g.Mirror()) < std::cos(10 * M_PI / 180)) lights.push_back(l);
  for (int i = 0; i < 8; ++i) lights.push_back(glint::testing::AroundAxis(g.Mirror(), 11, 45 * i));
  const auto samples = Synthesize(truth, g, lights);
  const VertexModel m = Fit(samples);
  ExpectSane(m);
  EXPECT_LT((m.params.Albedo() - truth.Albedo()).norm(), 1e-6);
  EXPECT_FALSE(m.determined & kShininessDetermined);
  EXPECT_GT(m.num_specular, 0);
}

TEST(FitVertexRobustHard, AllSamplesInShadow) {
  auto samples = Clean();
  for (auto& s : samples) s.flags |= kSampleShadowed;
  const VertexModel m = Fit(samples);
  ExpectSane(m);
  EXPECT_EQ(m.coverage, Coverage::kNone);
  EXPECT_EQ(m.determined, 0);
  EXPECT_EQ(m.num_usable, 0);
  EXPECT_EQ(m.params.kd, 0.0);
  EXPECT_EQ(m.params.ks, 0.0);
  EXPECT_TRUE(m.converged);
}

TEST(FitVertexRobustHard, NoSamplesAtAll) {
  const VertexModel m = Fit({});
  ExpectSane(m);
  EXPECT_EQ(m.coverage, Coverage::kNone);
  EXPECT_EQ(m.determined, 0);
}

TEST(FitVertexRobustHard, OnePhoto) {
  for (double re : {-0.5, 0.99, 1.0}) {
    SCOPED_TRACE(re);
    const VertexModel m = Fit({MakeSample(kTruth, 0.7, re)});
    ExpectSane(m);
    EXPECT_EQ(m.coverage, Coverage::kNone);
    EXPECT_FALSE(m.determined & kAlbedoDetermined);
    EXPECT_FALSE(m.determined & kShininessDetermined);
    EXPECT_EQ(m.num_usable, 1);
  }
}

TEST(FitVertexRobustHard, TwoIdenticalLightDirections) {
  for (double re : {-0.5, 0.98}) {
    SCOPED_TRACE(re);
    const VertexSample s = MakeSample(kTruth, 0.7, re);
    const VertexModel m = Fit({s, s});
    ExpectSane(m);
    EXPECT_EQ(m.coverage, Coverage::kNone);
    EXPECT_FALSE(m.determined & kAlbedoDetermined);
    EXPECT_FALSE(m.determined & kShininessDetermined);
  }
}

TEST(FitVertexRobustHard, ManyPhotosFromOneDirectionInTheLobe) {
  // Eight copies of one specular sample: diffuse and specular cannot be told apart.
  const VertexSample s = MakeSample(kTruth, 0.7, 0.98);
  const VertexModel m = Fit(std::vector<VertexSample>(8, s));
  ExpectSane(m);
  EXPECT_FALSE(m.determined & kAlbedoDetermined);
  EXPECT_FALSE(m.determined & kShininessDetermined);
  EXPECT_EQ(m.coverage, Coverage::kNone);
  // The prediction still fits the one direction it saw.
  EXPECT_LT((PredictSample(m.params, s) - s.rgb).norm(), 1e-3);
}

TEST(FitVertexRobustHard, OnlyGrazingSamples) {
  auto samples = Clean();
  for (auto& s : samples) s.flags |= kSampleGrazing;
  const VertexModel m = Fit(samples);
  ExpectSane(m);
  EXPECT_EQ(m.num_usable, 0);
  EXPECT_EQ(m.coverage, Coverage::kNone);
  EXPECT_EQ(m.determined, 0);
}

TEST(FitVertexRobustHard, PureDiffuse) {
  const PhongParams truth = PhongParams::FromAlbedo({0.5, 0.3, 0.7}, 0.0, 1.0);
  const VertexModel m = Fit(Clean(truth));
  ExpectSane(m);
  EXPECT_LT(m.params.ks, 1e-4);
  EXPECT_EQ(m.params.shininess, kMinShininess);
  EXPECT_FALSE(m.determined & kShininessDetermined);
  EXPECT_TRUE(m.determined & kAlbedoDetermined);
  EXPECT_TRUE(m.determined & kKsDetermined) << "ks = 0 is what the specular samples show";
  EXPECT_EQ(m.coverage, Coverage::kWellDetermined);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(m.params.Albedo()[c], truth.Albedo()[c], 1e-3 * truth.Albedo()[c]);
}

TEST(FitVertexRobustHard, PureMirror) {
  const PhongParams truth = PhongParams::FromAlbedo(Eigen::Vector3d::Zero(), 1.0, 300.0);
  const SynthGeometry g;
  auto lights = LightSet(g);
  const auto tight = LightSet(g, 0, 16, 4.0);
  lights.insert(lights.end(), tight.begin(), tight.end());
  const VertexModel m = Fit(Synthesize(truth, g, lights));
  ExpectSane(m);
  EXPECT_LT(m.params.kd, 1e-3);
  EXPECT_NEAR(m.params.ks, 1.0, 0.01);
  EXPECT_NEAR(m.params.shininess, 300.0, 3.0);
  EXPECT_TRUE(m.determined & kKsDetermined);
  EXPECT_TRUE(m.determined & kShininessDetermined);
}

TEST(FitVertexRobustHard, BlackAlbedo) {
  const PhongParams truth = PhongParams::FromAlbedo(Eigen::Vector3d::Zero(), 0.0, 1.0);
  const VertexModel m = Fit(Clean(truth));
  ExpectSane(m);
  EXPECT_LT(m.params.kd, 1e-9);
  EXPECT_LT(m.params.ks, 1e-9);
  EXPECT_EQ(m.params.shininess, kMinShininess);
  EXPECT_FALSE(m.determined & kShininessDetermined);
}

TEST(FitVertexRobustHard, SaturatedHighlightsAreFlaggedAndIgnored) {
  // A strong lobe clips at 1 near the mirror; those samples are flagged saturated.
  // Lights out to 25 degrees from the mirror leave a few unclipped specular samples.
  const PhongParams truth = PhongParams::FromAlbedo({0.6, 0.4, 0.2}, 2.0, 60.0);
  const SynthGeometry g;
  SynthOptions so;
  so.clip = true;
  const auto samples = Synthesize(truth, g, LightSet(g, 60, 24, 25.0), so);
  std::vector<VertexSample> kept;
  int saturated = 0;
  for (const auto& s : samples) {
    if (s.flags & kSampleSaturated) ++saturated;
    else kept.push_back(s);
  }
  ASSERT_GT(saturated, 5);
  const VertexModel m = Fit(samples);
  ExpectSane(m);
  ExpectSameModel(m, Fit(kept));
  EXPECT_EQ(m.num_usable, CountUsable(samples));
  EXPECT_LT(MaxRelErr(m.params, truth), 0.01);
  EXPECT_EQ(m.coverage, Coverage::kWellDetermined);
  // Were the clipped values used, the lobe would come out visibly too weak.
  auto unflagged = samples;
  for (auto& s : unflagged) s.flags &= ~kSampleSaturated;
  const VertexModel wrong = Fit(unflagged);
  ExpectSane(wrong);
  EXPECT_LT(wrong.params.ks, 0.8 * truth.ks);
}

TEST(FitVertexRobustHard, EveryHighlightSaturated) {
  // All lights near the mirror clip: what is left shows the albedo but no lobe.
  const PhongParams truth = PhongParams::FromAlbedo({0.6, 0.4, 0.2}, 2.0, 60.0);
  const SynthGeometry g;
  SynthOptions so;
  so.clip = true;
  const auto samples = Synthesize(truth, g, LightSet(g, 60, 24, 12.0), so);
  const VertexModel m = Fit(samples);
  ExpectSane(m);
  EXPECT_EQ(m.num_specular, 0);
  EXPECT_EQ(m.coverage, Coverage::kDiffuse);
  EXPECT_FALSE(m.determined & kKsDetermined);
  EXPECT_FALSE(m.determined & kShininessDetermined);
  EXPECT_LT((m.params.Albedo() - truth.Albedo()).norm(), 0.01);
}

TEST(FitVertexRobustHard, HeavyNoiseIsFiniteButNotWellDetermined) {
  const SynthGeometry g;
  for (RobustLoss loss : {RobustLoss::kCauchy, RobustLoss::kHuber, RobustLoss::kNone}) {
    for (unsigned seed = 1; seed <= 5; ++seed) {
      SCOPED_TRACE(::testing::Message() << "loss " << static_cast<int>(loss) << " seed " << seed);
      SynthOptions so;
      so.noise = 0.5;
      so.seed = seed;
      const VertexModel m = Fit(Synthesize(kTruth, g, LightSet(g), so), WithLoss(loss));
      ExpectSane(m);
      EXPECT_NE(m.coverage, Coverage::kWellDetermined);
      EXPECT_GT(m.rms, 0.2);
      // What it does claim, it claims honestly.
      if (m.determined & kShininessDetermined) {
        EXPECT_LT(std::abs(std::log(m.params.shininess / kTruth.shininess)), 3 * m.log_shininess_sigma);
      }
      if (m.determined & kAlbedoDetermined) {
        EXPECT_LT(std::abs(m.params.kd - kTruth.kd), 3 * m.kd_sigma);
      }
    }
  }
  // The same data with little noise are well determined: the test can tell.
  SynthOptions so;
  so.noise = 0.002;
  const VertexModel m = Fit(Synthesize(kTruth, g, LightSet(g), so));
  EXPECT_EQ(m.coverage, Coverage::kWellDetermined);
}

TEST(FitVertexRobustHard, SigmasMatchTheScatterOverNoiseDraws) {
  // The reported 1-sigma of each parameter should describe how far fits of
  // independent noise draws actually scatter, for the default (Cauchy) loss too,
  // and at noise well above loss_scale.
  const SynthGeometry g;
  for (double noise : {0.01, 0.08}) {
    SCOPED_TRACE(noise);
    int inside_ks = 0, inside_alpha = 0, inside_kd = 0, n = 0;
    for (unsigned seed = 1; seed <= 40; ++seed) {
      SynthOptions so;
      so.noise = noise;
      so.seed = 100 + seed;
      const VertexModel m = Fit(Synthesize(kTruth, g, LightSet(g), so));
      ++n;
      inside_kd += std::abs(m.params.kd - kTruth.kd) < 2 * m.kd_sigma;
      inside_ks += std::abs(m.params.ks - kTruth.ks) < 2 * m.ks_sigma;
      inside_alpha += std::abs(std::log(m.params.shininess / kTruth.shininess)) < 2 * m.log_shininess_sigma;
    }
    // About 95% should fall within 2 sigma; overconfident sigmas give far fewer.
    EXPECT_GE(inside_kd, 0.75 * n);
    EXPECT_GE(inside_ks, 0.75 * n);
    EXPECT_GE(inside_alpha, 0.75 * n);
  }
}

TEST(FitVertexRobustHard, NanAndInfInFlaggedSamplesDoNotLeak) {
  auto samples = Clean();
  const std::size_t clean_count = samples.size();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const Eigen::Vector3d bad[] = {{nan, nan, nan}, {inf, 0, 0}, {0.5, -inf, nan}, {1e300, 1e300, 1e300}};
  for (int i = 0; i < 4; ++i) {
    VertexSample s = samples[i * 7];
    s.rgb = bad[i];
    s.flags |= kSampleBadPixel;
    samples.push_back(s);
    // The same in the specular cone.
    VertexSample t = samples[clean_count - 1 - i];
    t.rgb = bad[i];
    t.flags |= kSampleBadPixel;
    samples.push_back(t);
  }
  const VertexModel m = Fit(samples);
  ExpectSane(m);
  ExpectSameModel(m, Fit(Clean()));
  EXPECT_LT(MaxRelErr(m.params, kTruth), 0.01);
}

TEST(FitVertexRobustHard, NonFiniteCosinesInFlaggedSamplesDoNotLeak) {
  auto samples = Clean();
  VertexSample s = samples[3];
  s.n_dot_l = std::numeric_limits<double>::quiet_NaN();
  s.r_dot_e = std::numeric_limits<double>::quiet_NaN();
  s.flags |= kSampleHidden;
  samples.push_back(s);
  const VertexModel m = Fit(samples);
  ExpectSane(m);
  ExpectSameModel(m, Fit(Clean()));
}

}  // namespace
}  // namespace glint

namespace glint {
namespace {

// 40 lights over the hemisphere none of which is within 15 degrees of the mirror
// direction, and one more `offset_deg` from it: a vertex that sees its lobe once.
std::vector<Eigen::Vector3d> OneHighlightLights(const SynthGeometry& g, double offset_deg) {
  std::vector<Eigen::Vector3d> out;
  for (const auto& l : LightSet(g, 60, 0))
    if (std::acos(std::min(1.0, Reflect(l, g.n).dot(g.e))) > 15 * M_PI / 180 && out.size() < 40) out.push_back(l);
  out.push_back(AroundAxis(g.Mirror(), offset_deg, 30));
  return out;
}

// One highlight sample cannot separate ks from the shininess, so the lobe's marginal
// sigma often fails the significance test; the lobe still explains that sample far
// beyond the noise, so it stays, flagged present, with ks and the shininess not both
// determined; its value at the sample is what the data fix. With the marginal rule
// alone (an unreachable likelihood-ratio threshold) about half of these vertices lost
// their lobe (11 of 20 here).
TEST(LobePresence, ASingleHighlightSampleKeepsItsLobe) {
  const SynthGeometry g;
  const PhongParams truth = PhongParams::FromAlbedo({0.3, 0.3, 0.3}, 0.4, 500.0);
  FitOptions marginal_only;
  marginal_only.lobe_lr_threshold = 1e300;
  int removed_before = 0;
  for (int seed = 0; seed < 20; ++seed) {
    SCOPED_TRACE(seed);
    SynthOptions so;
    so.noise = 0.005;
    so.seed = seed;
    const auto samples = Synthesize(truth, g, OneHighlightLights(g, 1.0), so);
    const VertexModel m = Fit(samples);
    ExpectSane(m);
    ASSERT_TRUE(m.determined & kLobePresent);
    EXPECT_GT(m.params.ks, 0.0);
    EXPECT_FALSE((m.determined & kKsDetermined) && (m.determined & kShininessDetermined) &&
                 std::abs(m.params.ks - truth.ks) > 0.1 * truth.ks)
        << "a wrong ks may not be reported as determined";
    const VertexSample& h = samples.back();
    EXPECT_NEAR(PredictSample(m.params, h)[0], h.rgb[0], 0.02) << "the lobe's value at the highlight sample";
    EXPECT_NEAR(m.params.kd, truth.kd, 0.01);
    const VertexModel old = Fit(samples, marginal_only);
    removed_before += old.params.ks == 0;
  }
  EXPECT_GE(removed_before, 5) << "the case must be one the marginal rule got wrong";
}

// No lobe, only noise: the likelihood-ratio test keeps almost no false lobes.
TEST(LobePresence, NoiseAloneRarelyMakesALobe) {
  const SynthGeometry g;
  const PhongParams matte = PhongParams::FromAlbedo({0.4, 0.35, 0.3}, 0.0, 1.0);
  const auto lights = LightSet(g, 40, 8, 10);
  int lobes = 0;
  const int trials = 1000;
  for (int t = 0; t < trials; ++t) {
    SynthOptions so;
    so.noise = 0.01;
    so.seed = 100 + t;
    const VertexModel m = Fit(Synthesize(matte, g, lights, so));
    lobes += (m.determined & kLobePresent) != 0;
  }
  EXPECT_LE(lobes, trials / 100) << lobes << " false lobes in " << trials;
}

TEST(LobePresence, LikelihoodRatio) {
  EXPECT_DOUBLE_EQ(LobeLikelihoodRatio(10.0, 8.0, 0.5, 1.0), 8.0);
  EXPECT_DOUBLE_EQ(LobeLikelihoodRatio(8.0, 10.0, 0.5, 1.0), 0.0) << "never negative";
  EXPECT_EQ(LobeLikelihoodRatio(10.0, 8.0, std::numeric_limits<double>::infinity(), 1.0), 0.0);
  FitOptions o;
  EXPECT_FALSE(LobeExplainsSamples(o, 10.0, 8.0, 0.5, 1.0));
  EXPECT_TRUE(LobeExplainsSamples(o, 10.0, 5.0, 0.5, 1.0));
  o.lobe_lr_threshold = 0;
  EXPECT_THROW(o.Check(), InputError);
}

}  // namespace
}  // namespace glint
