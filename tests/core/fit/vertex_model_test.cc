// Tests of core/fit/vertex_model.h: options, sample predicates, the prediction, and
// FinishVertexModel's sigmas, determined bits and coverage classes.
#include "core/fit/vertex_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "core/util/error.h"
#include "tests/core/fit/synthetic_samples.h"

namespace glint {
namespace {

using glint::testing::ExpectSane;
using glint::testing::LightSet;
using glint::testing::MakeSample;
using glint::testing::SynthGeometry;
using glint::testing::Synthesize;
using glint::testing::SynthOptions;

const PhongParams kTruth = PhongParams::FromAlbedo({0.6, 0.4, 0.2}, 0.5, 80.0);

VertexModel Finish(const std::vector<VertexSample>& s, const PhongParams& p, const FitOptions& o = {},
                   bool zero_ks = true) {
  VertexModel m = UndeterminedVertex();
  m.params = p;
  m.fitted = true;
  FinishVertexModel(s, o, zero_ks, &m);
  return m;
}

TEST(FitOptions, Check) {
  EXPECT_NO_THROW(FitOptions().Check());
  auto bad = [](auto mutate) {
    FitOptions o;
    mutate(o);
    EXPECT_THROW(o.Check(), InputError);
  };
  bad([](FitOptions& o) { o.max_cycles = -1; });
  bad([](FitOptions& o) { o.tolerance = 1.0; });
  bad([](FitOptions& o) { o.tolerance = -1e-3; });
  bad([](FitOptions& o) { o.loss_scale = 0; });
  bad([](FitOptions& o) { o.loss_scale = std::numeric_limits<double>::infinity(); });
  bad([](FitOptions& o) { o.seed_initial_kd = 0; });
  bad([](FitOptions& o) { o.seed_initial_shininess = 0.5; });
  bad([](FitOptions& o) { o.seed_initial_shininess = 2e4; });
  bad([](FitOptions& o) { o.specular_cone_deg = 0; });
  bad([](FitOptions& o) { o.specular_cone_deg = 90; });
  bad([](FitOptions& o) { o.min_diffuse_samples = 0; });
  bad([](FitOptions& o) { o.min_specular_samples = 0; });
  bad([](FitOptions& o) { o.determined_rel_sigma = 0; });
  bad([](FitOptions& o) { o.determined_floor = -1; });
  bad([](FitOptions& o) { o.determined_log_sigma = 0; });
  bad([](FitOptions& o) { o.ks_significance = 0; });
  bad([](FitOptions& o) { o.noise_sigma_prior = 0; });
}

TEST(IsUsable, EveryExclusionFlag) {
  VertexSample s;
  EXPECT_TRUE(IsUsable(s));
  s.flags = kSampleHighlight;
  EXPECT_TRUE(IsUsable(s)) << "a highlight is kept out of the seed's diffuse step only";
  for (uint8_t f : {kSampleHidden, kSampleShadowed, kSampleGrazing, kSampleSaturated, kSampleBadPixel}) {
    s.flags = f;
    EXPECT_FALSE(IsUsable(s)) << int(f);
    s.flags = f | kSampleHighlight;
    EXPECT_FALSE(IsUsable(s)) << int(f);
  }
}

TEST(IsSpecular, ConeBoundary) {
  FitOptions o;
  const double c = std::cos(o.specular_cone_deg * M_PI / 180);
  VertexSample s;
  s.r_dot_e = c + 1e-9;
  EXPECT_TRUE(IsSpecular(s, o));
  s.r_dot_e = c - 1e-9;
  EXPECT_FALSE(IsSpecular(s, o));
  s.r_dot_e = 1.0;
  EXPECT_TRUE(IsSpecular(s, o));
  s.flags = kSampleSaturated;
  EXPECT_FALSE(IsSpecular(s, o)) << "only usable samples count";
  o.specular_cone_deg = 30;
  s.flags = 0;
  s.r_dot_e = std::cos(25 * M_PI / 180);
  EXPECT_TRUE(IsSpecular(s, o));
}

TEST(PredictSample, IsThePhongFormula) {
  const SynthGeometry g;
  const Eigen::Vector3d l = glint::testing::AroundAxis(g.Mirror(), 5, 30);
  VertexSample s;
  s.light = Eigen::Vector3d(0.9, 1.1, 0.7);
  s.n_dot_l = g.n.dot(l);
  s.r_dot_e = Reflect(l, g.n).dot(g.e);
  const Eigen::Vector3d want = PhongRadiance(kTruth, g.n, l, g.e, s.light);
  EXPECT_LT((PredictSample(kTruth, s) - want).norm(), 1e-14);
  s.n_dot_l = -0.1;
  EXPECT_EQ(PredictSample(kTruth, s), Eigen::Vector3d::Zero());
}

TEST(UndeterminedVertex, FiniteAndNothingDetermined) {
  const VertexModel m = UndeterminedVertex();
  EXPECT_EQ(m.params.kd, 0);
  EXPECT_EQ(m.params.ks, 0);
  EXPECT_EQ(m.params.shininess, kMinShininess);
  EXPECT_DOUBLE_EQ(m.params.color.maxCoeff(), 1.0);
  EXPECT_EQ(m.determined, 0);
  EXPECT_EQ(m.coverage, Coverage::kNone);
  EXPECT_FALSE(m.fitted);
  EXPECT_TRUE(m.albedo_sigma.allFinite());
  EXPECT_TRUE(std::isfinite(m.kd_sigma) && std::isfinite(m.ks_sigma) && std::isfinite(m.log_shininess_sigma));
}

TEST(FinishVertexModel, TruthOnCleanDataIsWellDetermined) {
  const SynthGeometry g;
  const auto samples = Synthesize(kTruth, g, LightSet(g));
  const VertexModel m = Finish(samples, kTruth);
  ExpectSane(m);
  EXPECT_EQ(m.determined, kAlbedoDetermined | kKsDetermined | kShininessDetermined | kLobePresent);
  EXPECT_EQ(m.coverage, Coverage::kWellDetermined);
  EXPECT_LT(m.rms, 1e-12);
  EXPECT_EQ(m.kd_sigma, m.albedo_sigma[0]) << "kd's sigma is the sigma of the largest albedo channel";
  EXPECT_GT(m.num_specular, 0);
}

TEST(FinishVertexModel, SigmasScaleWithTheNoise) {
  const SynthGeometry g;
  SynthOptions so;
  so.noise = 0.01;
  const auto noisy = Synthesize(kTruth, g, LightSet(g), so);
  const auto clean = Synthesize(kTruth, g, LightSet(g));
  // The same noise pattern, twice as large.
  auto twice = noisy;
  for (std::size_t i = 0; i < twice.size(); ++i) twice[i].rgb = clean[i].rgb + 2.0 * (noisy[i].rgb - clean[i].rgb);
  for (RobustLoss loss : {RobustLoss::kNone, RobustLoss::kCauchy}) {
    FitOptions o;
    o.loss = loss;
    const VertexModel a = Finish(noisy, kTruth, o);
    const VertexModel b = Finish(twice, kTruth, o);
    ExpectSane(a);
    ExpectSane(b);
    const double tol = loss == RobustLoss::kNone ? 1e-9 : 0.25;
    EXPECT_NEAR(b.kd_sigma / a.kd_sigma, 2.0, 2.0 * tol) << static_cast<int>(loss);
    EXPECT_NEAR(b.ks_sigma / a.ks_sigma, 2.0, 2.0 * tol) << static_cast<int>(loss);
    EXPECT_NEAR(b.log_shininess_sigma / a.log_shininess_sigma, 2.0, 2.0 * tol) << static_cast<int>(loss);
    // With noise of 0.01 and ~80 samples, kd is known to about 0.01 / sqrt(80) / N.L.
    EXPECT_GT(a.kd_sigma, 0.0005);
    EXPECT_LT(a.kd_sigma, 0.005);
  }
}

TEST(FinishVertexModel, FewResidualsUseTheNoisePrior) {
  // Two samples: 6 residuals for 5 parameters, too few to estimate the noise.
  const std::vector<VertexSample> s = {MakeSample(kTruth, 0.8, 0.99), MakeSample(kTruth, 0.5, -0.3)};
  FitOptions o;
  o.noise_sigma_prior = 0.01;
  const VertexModel a = Finish(s, kTruth, o, false);
  o.noise_sigma_prior = 0.04;
  const VertexModel b = Finish(s, kTruth, o, false);
  ExpectSane(a);
  ExpectSane(b);
  EXPECT_FALSE(a.determined & kAlbedoDetermined) << "fewer than min_diffuse_samples";
  EXPECT_EQ(a.coverage, Coverage::kNone);
  for (int c = 0; c < 3; ++c) {
    ASSERT_LT(a.albedo_sigma[c], 1e3) << "sample 2 alone fixes the albedo";
    EXPECT_NEAR(b.albedo_sigma[c] / a.albedo_sigma[c], 4.0, 1e-6) << c;
  }
}

TEST(FinishVertexModel, InsignificantLobeIsRemovedOnlyWhenAsked) {
  const PhongParams diffuse = PhongParams::FromAlbedo({0.5, 0.3, 0.7}, 0.0, 1.0);
  const SynthGeometry g;
  SynthOptions so;
  so.noise = 0.01;
  const auto samples = Synthesize(diffuse, g, LightSet(g), so);
  PhongParams faint = diffuse;
  faint.ks = 1e-4;
  faint.shininess = 50;
  const VertexModel zeroed = Finish(samples, faint, FitOptions(), true);
  ExpectSane(zeroed);
  EXPECT_EQ(zeroed.params.ks, 0.0);
  EXPECT_EQ(zeroed.params.shininess, kMinShininess);
  EXPECT_FALSE(zeroed.determined & kShininessDetermined);
  EXPECT_LT((zeroed.params.Albedo() - diffuse.Albedo()).norm(), 0.01) << "albedo re-solved without the lobe";
  const VertexModel kept = Finish(samples, faint, FitOptions(), false);
  ExpectSane(kept);
  EXPECT_EQ(kept.params.ks, 1e-4);
  EXPECT_EQ(kept.params.shininess, 50);
  EXPECT_FALSE(kept.determined & kShininessDetermined);
}

TEST(FinishVertexModel, OneSpecularSampleDoesNotDetermineShininess) {
  // Plenty of diffuse samples and a single specular one.
  std::vector<VertexSample> s;
  for (int i = 0; i < 12; ++i) s.push_back(MakeSample(kTruth, 0.2 + 0.06 * i, 0.5 + 0.03 * i));
  s.push_back(MakeSample(kTruth, 0.9, 0.995));
  FitOptions o;
  const VertexModel m = Finish(s, kTruth, o);
  ExpectSane(m);
  EXPECT_EQ(m.num_specular, 1);
  EXPECT_FALSE(m.determined & kShininessDetermined);
  EXPECT_NE(m.coverage, Coverage::kWellDetermined);
  EXPECT_NE(m.coverage, Coverage::kNone);
  // (One specular sample shows only ks * lobe: ks and alpha trade off.) A second one
  // at another angle separates them.
  s.push_back(MakeSample(kTruth, 0.8, 0.985));
  const VertexModel n = Finish(s, kTruth, o);
  ExpectSane(n);
  EXPECT_EQ(n.num_specular, 2);
  EXPECT_EQ(n.determined & kShininessDetermined, kShininessDetermined);
  EXPECT_EQ(n.coverage, Coverage::kWellDetermined);
  // ...unless two are not enough by the options.
  o.min_specular_samples = 3;
  EXPECT_FALSE(Finish(s, kTruth, o).determined & kShininessDetermined);
}

TEST(FinishVertexModel, NoSpecularSamplesIsDiffuseCoverage) {
  std::vector<VertexSample> s;
  for (int i = 0; i < 10; ++i) s.push_back(MakeSample(kTruth, 0.2 + 0.08 * i, -0.5));
  PhongParams p = kTruth;
  p.ks = 0;
  const VertexModel m = Finish(s, p);
  ExpectSane(m);
  EXPECT_EQ(m.coverage, Coverage::kDiffuse);
  EXPECT_EQ(m.determined, kAlbedoDetermined);
}

TEST(FinishVertexModel, UnusableSamplesAreNotCounted) {
  const SynthGeometry g;
  auto samples = Synthesize(kTruth, g, LightSet(g));
  int usable = 0;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    if (i % 3 == 0) {
      samples[i].flags |= kSampleBadPixel;
      samples[i].rgb = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
    }
    usable += IsUsable(samples[i]);
  }
  const VertexModel m = Finish(samples, kTruth);
  ExpectSane(m);
  EXPECT_EQ(m.num_usable, usable);
  EXPECT_LT(m.rms, 1e-12);
}


// J^T J of 15 residuals whose Jacobian has the given rank (null directions mixing the
// parameters at random), optionally with parameter `zero_row` unmoved by any sample,
// or with its null direction in (ks, ln shininess) alone (one specular sample).
Eigen::Matrix<double, 5, 5> TestNormalMatrix(std::mt19937* rng, int rank, int zero_row, bool lobe_null) {
  std::normal_distribution<double> nd;
  Eigen::Matrix<double, 15, 5> j;
  for (int r = 0; r < 15; ++r)
    for (int c = 0; c < 5; ++c) j(r, c) = nd(*rng);
  if (lobe_null) {
    j.col(4) = 0.37 * j.col(3);  // d/d ln(alpha) proportional to d/dks
  } else if (rank < 5) {
    Eigen::Matrix<double, 5, 5> mix = Eigen::Matrix<double, 5, 5>::Zero();
    for (int r = 0; r < rank; ++r)
      for (int c = 0; c < 5; ++c) mix(r, c) = nd(*rng);
    j = (j * mix).eval();
  }
  if (zero_row >= 0) j.col(zero_row).setZero();
  return j.transpose() * j;
}

TEST(ParameterVariances, FastPathsGiveTheEigenPathsValues) {
  // The Cholesky path (conditioned), the null-space path (singular with a clean gap)
  // against the eigen-decomposition (cholesky_when_conditioned = false): the same
  // infinite entries and the same finite ones up to rounding.
  std::mt19937 rng(7);
  int singular = 0;
  for (int t = 0; t < 400; ++t) {
    const int rank = 1 + t % 5;
    const int zero_row = t % 3 == 0 ? (t / 3) % 5 : -1;
    const bool lobe_null = t % 10 == 9;
    Eigen::Matrix<double, 5, 5> h = TestNormalMatrix(&rng, rank, zero_row, lobe_null);
    if (t % 13 == 0) h *= 1e-6;  // the cut is relative
    const Eigen::Matrix<double, 5, 1> fast = ParameterVariances(h, true), eigen = ParameterVariances(h, false);
    singular += rank < 5 || zero_row >= 0 || lobe_null;
    for (int k = 0; k < 5; ++k) {
      SCOPED_TRACE(::testing::Message() << "case " << t << " rank " << rank << " zero row " << zero_row << " k " << k);
      ASSERT_EQ(std::isinf(fast[k]), std::isinf(eigen[k])) << fast[k] << " vs " << eigen[k];
      if (!std::isinf(eigen[k])) {
        EXPECT_NEAR(fast[k], eigen[k], 1e-7 * std::abs(eigen[k]));
      }
    }
    if (lobe_null && zero_row < 0) {
      // One specular sample: ks and the shininess are not identifiable, the albedo is.
      EXPECT_TRUE(std::isinf(fast[3]) && std::isinf(fast[4]));
      EXPECT_TRUE(std::isfinite(fast[0]) && std::isfinite(fast[1]) && std::isfinite(fast[2]));
    }
  }
  EXPECT_GT(singular, 300);
}

// Q diag(lambda) Q^T with Q's first column along (a, a, a, cos t, sin t) (a lobe
// direction with a trace of albedo, as one specular sample leaves it) and the others
// random, orthonormalised; lambda[0] is the small eigenvalue, the others in [0.2, 12].
Eigen::Matrix<double, 5, 5> MatrixWithSmallEigenvalue(std::mt19937* rng, double small) {
  std::normal_distribution<double> nd;
  std::uniform_real_distribution<double> ud(0.2, 12.0);
  Eigen::Matrix<double, 5, 5> q;
  const double t = ud(*rng);
  q.col(0) << 1e-10, 1e-10, 1e-10, std::cos(t), std::sin(t);
  for (int c = 1; c < 5; ++c)
    for (int r = 0; r < 5; ++r) q(r, c) = nd(*rng);
  for (int c = 0; c < 5; ++c) {
    for (int u = 0; u < c; ++u) q.col(c) -= q.col(u).dot(q.col(c)) * q.col(u);
    q.col(c).normalize();
  }
  Eigen::Matrix<double, 5, 1> lambda;
  lambda << small, ud(*rng), ud(*rng), ud(*rng), 12.0;
  return q * lambda.asDiagonal() * q.transpose();
}

TEST(ParameterVariances, FastPathsDecideUpToAFactorTwoFromTheCut) {
  // A small eigenvalue on either side of the eigen path's cut (1e-10 * the largest, 12):
  // the fast paths decide wherever their bounds put it a factor 2 clear, which for these
  // matrices is every case at least a factor 10 away, with the eigen path's values. The
  // positive ones above the cut take the Cholesky, the rest the null space.
  std::mt19937 rng(5);
  const double cut = 1e-10 * 12.0;
  for (const double ratio : {-1e3, -10.0, -1e-3, 0.0, 1e-3, 1e-2, 0.1, 0.5, 2.0, 10.0, 100.0, 1e4}) {
    for (int t = 0; t < 20; ++t) {
      SCOPED_TRACE(::testing::Message() << "small eigenvalue " << ratio << " * the cut, case " << t);
      const Eigen::Matrix<double, 5, 5> h = MatrixWithSmallEigenvalue(&rng, ratio * cut);
      VariancePath path;
      const Eigen::Matrix<double, 5, 1> fast = ParameterVariances(h, true, &path), eigen = ParameterVariances(h, false);
      if (std::abs(ratio) >= 10 || std::abs(ratio) <= 0.1) {
        EXPECT_EQ(path, ratio >= 10 ? VariancePath::kCholesky : VariancePath::kNullSpace);
      }
      // Finite values agree to the rounding of h itself, relative eps * 12 / lambda
      // along the small direction (1e-7 at 10x the cut).
      const double tolerance = std::max(1e-7, 1e-15 * 12.0 / std::abs(ratio * cut));
      for (int k = 0; k < 5; ++k) {
        ASSERT_EQ(std::isinf(fast[k]), std::isinf(eigen[k])) << "k " << k << ": " << fast[k] << " vs " << eigen[k];
        if (!std::isinf(eigen[k])) {
          EXPECT_NEAR(fast[k], eigen[k], tolerance * std::abs(eigen[k])) << "k " << k;
        }
      }
      // Below the cut the lobe is not identifiable, the albedo is.
      if (ratio <= 0.1) {
        EXPECT_TRUE(std::isinf(fast[3]) && std::isinf(fast[4]) && std::isfinite(fast[0]));
      }
    }
  }
}

TEST(ParameterVariances, BatchIsTheOneByOneValueBitForBit) {
  // Conditioned, singular, zero-row (one or two: a diffuse vertex's lobe) and scaled
  // matrices, and ones with an eigenvalue near the cut, mixed in one batch whose size
  // is not a multiple of the interleaved lanes.
  std::mt19937 rng(11);
  std::vector<Eigen::Matrix<double, 5, 5>> h;
  for (int t = 0; t < 61; ++t) {
    if (t % 9 == 4) {
      h.push_back(MatrixWithSmallEigenvalue(&rng, (t % 2 ? 1.0 : -1.0) * 1.2e-9 * (1 + t % 4)));
      continue;
    }
    h.push_back(TestNormalMatrix(&rng, t % 4 == 0 ? 3 : 5, t % 5 == 0 ? t % 3 + 2 : -1, t % 7 == 0) *
                (t % 3 ? 1.0 : 1e4));
    if (t % 6 == 1) {
      h.back().row(3).setZero();
      h.back().col(3).setZero();
    }
  }
  h[5].setZero();
  std::vector<Eigen::Matrix<double, 5, 1>> batch(h.size());
  ParameterVariancesBatch(h.data(), static_cast<int>(h.size()), batch.data());
  for (std::size_t i = 0; i < h.size(); ++i) {
    const Eigen::Matrix<double, 5, 1> one = ParameterVariances(h[i], true);
    for (int k = 0; k < 5; ++k) EXPECT_EQ(batch[i][k], one[k]) << "matrix " << i << " k " << k;
  }
}

}  // namespace
}  // namespace glint
