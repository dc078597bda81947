// Tests of core/fit/seed_fit.h: the seed method on the robust fit's data and its
// hard cases: finite, gauge-normalised output, flagged samples ignored.
#include "core/fit/seed_fit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/fit/robust_fit.h"
#include "tests/core/fit/synthetic_samples.h"

namespace glint {
namespace {

using glint::testing::CountUsable;
using glint::testing::ExpectSane;

// The seed method has no upper bound on ks.
void ExpectSaneSeed(const VertexModel& m) { ExpectSane(m, /*ks_capped=*/false); }
using glint::testing::LightSet;
using glint::testing::MakeSample;
using glint::testing::SynthGeometry;
using glint::testing::Synthesize;
using glint::testing::SynthOptions;

const PhongParams kTruth = PhongParams::FromAlbedo({0.6, 0.4, 0.2}, 0.5, 80.0);

FitOptions SeedOptions() {
  FitOptions o;
  o.method = FitMethod::kSeed;
  return o;
}

std::vector<VertexSample> Clean(const PhongParams& truth = kTruth) {
  const SynthGeometry g;
  return Synthesize(truth, g, LightSet(g));
}

TEST(FitVertexSeed, RunsOnTheRobustFitsDataAndIsGaugeNormalised) {
  const auto samples = Clean();
  const VertexModel seed = FitVertexSeed(samples, SeedOptions());
  ExpectSaneSeed(seed);
  EXPECT_DOUBLE_EQ(seed.params.color.maxCoeff(), 1.0);
  EXPECT_EQ(seed.num_usable, CountUsable(samples));
  EXPECT_GT(seed.iterations, 0);
  EXPECT_LE(seed.iterations, SeedOptions().max_cycles);
  // On clean data it lands near the truth, like the robust fit.
  const VertexModel robust = FitVertexRobust(samples, FitOptions(), nullptr, 40);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(seed.params.Albedo()[c], kTruth.Albedo()[c], 0.02) << c;
  EXPECT_NEAR(seed.params.ks, kTruth.ks, 0.05);
  EXPECT_NEAR(std::log(seed.params.shininess), std::log(kTruth.shininess), 0.1);
  EXPECT_LE(seed.rms, 0.01);
  EXPECT_NEAR(robust.params.kd, kTruth.kd, 1e-3);
}

TEST(FitVertexSeed, PureDiffuse) {
  const PhongParams truth = PhongParams::FromAlbedo({0.5, 0.3, 0.7}, 0.0, 1.0);
  const VertexModel m = FitVertexSeed(Clean(truth), SeedOptions());
  ExpectSaneSeed(m);
  EXPECT_LT((m.params.Albedo() - truth.Albedo()).norm(), 0.01);
  EXPECT_LT(m.params.ks, 0.01);
  EXPECT_FALSE(m.determined & kShininessDetermined);
}

TEST(FitVertexSeed, GaugeIsFixedWhateverTheInitialKd) {
  for (double kd0 : {0.05, 0.5, 3.0}) {
    FitOptions o = SeedOptions();
    o.seed_initial_kd = kd0;
    const VertexModel m = FitVertexSeed(Clean(), o);
    ExpectSaneSeed(m);
    EXPECT_DOUBLE_EQ(m.params.color.maxCoeff(), 1.0) << kd0;
    EXPECT_NEAR(m.params.kd, kTruth.kd, 0.02) << "kd * C is what the data fix, not kd0 = " << kd0;
  }
}

TEST(FitVertexSeedHard, AllShadowedEmptyAndOnePhoto) {
  auto shadowed = Clean();
  for (auto& s : shadowed) s.flags |= kSampleShadowed;
  for (const auto& samples : {shadowed, std::vector<VertexSample>{}, std::vector<VertexSample>{MakeSample(kTruth, 0.7, 0.99)}}) {
    const VertexModel m = FitVertexSeed(samples, SeedOptions());
    ExpectSaneSeed(m);
    EXPECT_EQ(m.coverage, Coverage::kNone);
    EXPECT_FALSE(m.determined & kAlbedoDetermined);
  }
}

TEST(FitVertexSeedHard, OnlyGrazingAndOnlyHighlights) {
  auto grazing = Clean();
  for (auto& s : grazing) s.flags |= kSampleGrazing;
  const VertexModel g = FitVertexSeed(grazing, SeedOptions());
  ExpectSaneSeed(g);
  EXPECT_EQ(g.coverage, Coverage::kNone);
  // Every sample a highlight: step (1) has nothing to average; still finite.
  auto highlights = Clean();
  for (auto& s : highlights) s.flags |= kSampleHighlight;
  ExpectSaneSeed(FitVertexSeed(highlights, SeedOptions()));
}

TEST(FitVertexSeedHard, FlaggedNanAndSaturatedSamplesDoNotLeak) {
  const auto clean = Clean();
  auto samples = clean;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int i = 0; i < 6; ++i) {
    VertexSample s = clean[i * 13];
    s.rgb = i % 2 ? Eigen::Vector3d(nan, 0, nan) : Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
    s.flags |= i % 3 ? kSampleBadPixel : kSampleSaturated;
    samples.push_back(s);
  }
  const VertexModel a = FitVertexSeed(samples, SeedOptions());
  const VertexModel b = FitVertexSeed(clean, SeedOptions());
  ExpectSaneSeed(a);
  EXPECT_NEAR(a.params.kd, b.params.kd, 1e-12);
  EXPECT_NEAR(a.params.ks, b.params.ks, 1e-12);
  EXPECT_NEAR(a.params.shininess, b.params.shininess, 1e-9);
  EXPECT_EQ(a.determined, b.determined);
}

TEST(FitVertexSeedHard, ShininessBoundsAndDegenerateCosines) {
  auto samples = Clean(PhongParams::FromAlbedo({0.3, 0.4, 0.5}, 0.8, kMaxShininess));
  for (double re : {0.0, 1.0, 1e-300, -1.0, 1.0 + 1e-12}) samples.push_back(MakeSample(kTruth, 0.5, re));
  for (double alpha0 : {kMinShininess, 10.0, kMaxShininess}) {
    FitOptions o = SeedOptions();
    o.seed_initial_shininess = alpha0;
    ExpectSaneSeed(FitVertexSeed(samples, o));
  }
  ExpectSaneSeed(FitVertexSeed(Clean(PhongParams::FromAlbedo({0.3, 0.4, 0.5}, 0.3, kMinShininess)), SeedOptions()));
}

TEST(FitVertexSeedHard, HeavyNoiseStaysFinite) {
  const SynthGeometry g;
  for (unsigned seed = 1; seed <= 5; ++seed) {
    SynthOptions so;
    so.noise = 0.5;
    so.seed = seed;
    const VertexModel m = FitVertexSeed(Synthesize(kTruth, g, LightSet(g), so), SeedOptions());
    ExpectSaneSeed(m);
    EXPECT_NE(m.coverage, Coverage::kWellDetermined) << seed;
  }
}

TEST(FitVertexSeedHard, ZeroCycles) {
  FitOptions o = SeedOptions();
  o.max_cycles = 0;
  const VertexModel m = FitVertexSeed(Clean(), o);
  ExpectSaneSeed(m);
  EXPECT_EQ(m.iterations, 0);
}

TEST(FitVertexSeedHard, LightWithoutOneColour) {
  // A light with no blue (S = (1, 0.8, 0)): blue's albedo is unobservable, but
  // nothing may turn into NaN and red and green still come out right.
  const SynthGeometry g;
  SynthOptions so;
  so.light = Eigen::Vector3d(1, 0.8, 0);
  const auto samples = Synthesize(kTruth, g, LightSet(g), so);
  const VertexModel m = FitVertexSeed(samples, SeedOptions());
  ExpectSaneSeed(m);
  EXPECT_NEAR(m.params.Albedo().x(), kTruth.Albedo().x(), 0.02);
  EXPECT_NEAR(m.params.Albedo().y(), kTruth.Albedo().y(), 0.02);
  EXPECT_FALSE(m.determined & kAlbedoDetermined) << "blue is not seen";
  const VertexModel r = FitVertexRobust(samples, FitOptions(), nullptr, 40);
  ExpectSane(r);
  EXPECT_NEAR(r.params.Albedo().x(), kTruth.Albedo().x(), 1e-3);
  EXPECT_FALSE(r.determined & kAlbedoDetermined) << "blue is not seen";
}

}  // namespace
}  // namespace glint
