// Tests of core/model/phong.h as physics: energy bound, lobe symmetry, the limits of
// the shininess, the hemisphere integral of the lobe, and the light colour.
#include "core/model/phong.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <random>

namespace glint {
namespace {

Eigen::Vector3d RandomUnit(std::mt19937& rng) {
  std::normal_distribution<double> g;
  return Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
}

// A unit vector at polar angle theta from n, azimuth phi (around n).
Eigen::Vector3d AtAngle(const Eigen::Vector3d& n, double theta, double phi) {
  const Eigen::Vector3d helper = std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d u = n.cross(helper).normalized(), v = n.cross(u);
  return std::cos(theta) * n + std::sin(theta) * (std::cos(phi) * u + std::sin(phi) * v);
}

TEST(Phong, HandComputedValue) {
  PhongParams p = PhongParams::FromAlbedo({0.4, 0.2, 0.1}, 0.7, 50);
  const Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  const double t = 30 * M_PI / 180;
  const Eigen::Vector3d l(std::sin(t), 0, std::cos(t));
  const Eigen::Vector3d r = Reflect(l, n);
  EXPECT_LT((r - Eigen::Vector3d(-std::sin(t), 0, std::cos(t))).norm(), 1e-15);
  const Eigen::Vector3d s(1, 2, 0.5);
  // E on the mirror direction: the lobe is 1.
  const Eigen::Vector3d f = PhongRadiance(p, n, l, r, s);
  EXPECT_NEAR(f.x(), 1.0 * (0.4 * std::cos(t) + 0.7), 1e-12);
  EXPECT_NEAR(f.y(), 2.0 * (0.2 * std::cos(t) + 0.7), 1e-12);
  EXPECT_NEAR(f.z(), 0.5 * (0.1 * std::cos(t) + 0.7), 1e-12);
  // E straight up: R.E = cos(30 deg), the lobe cos^50.
  const Eigen::Vector3d g = PhongRadiance(p, n, l, n, s);
  EXPECT_NEAR(g.x(), 0.4 * std::cos(t) + 0.7 * std::pow(std::cos(t), 50), 1e-12);
}

TEST(Phong, NonNegativeAndBoundedForUnitLight) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(0, 1);
  for (int i = 0; i < 20000; ++i) {
    const Eigen::Vector3d albedo(u(rng), u(rng), u(rng));
    const double ks = 2 * u(rng);
    const double alpha = std::exp(u(rng) * std::log(kMaxShininess));
    const PhongParams p = PhongParams::FromAlbedo(albedo, ks, alpha);
    const Eigen::Vector3d n = RandomUnit(rng), l = RandomUnit(rng), e = RandomUnit(rng);
    const Eigen::Vector3d f = PhongRadiance(p, n, l, e, Eigen::Vector3d::Ones());
    ASSERT_TRUE(f.allFinite());
    ASSERT_GE(f.minCoeff(), 0.0);
    ASSERT_LE(f.maxCoeff(), albedo.maxCoeff() + ks + 1e-12);
    if (n.dot(l) <= 0) {
      ASSERT_EQ(f, Eigen::Vector3d::Zero()) << "light behind the surface";
    }
  }
}

TEST(Phong, BothTermsVanishBehindTheSurface) {
  const PhongParams p = PhongParams::FromAlbedo({1, 1, 1}, 1, 1);
  const Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d l = Eigen::Vector3d(0.3, 0, -0.2).normalized();
  // E on the mirror direction of L: the lobe alone would be 1.
  EXPECT_EQ(PhongRadiance(p, n, l, Reflect(l, n).normalized(), Eigen::Vector3d::Ones()), Eigen::Vector3d::Zero());
  EXPECT_EQ(PhongChannel(1.0, 1.0, 1.0, 0.0, 1.0, 1.0), 0.0) << "grazing N.L = 0";
  EXPECT_EQ(PhongChannel(1.0, 1.0, 1.0, std::nan(""), 1.0, 1.0), 0.0);
}

TEST(Phong, LobeIsSymmetricInLightAndView) {
  std::mt19937 rng(7);
  for (int i = 0; i < 5000; ++i) {
    const Eigen::Vector3d n = RandomUnit(rng), l = RandomUnit(rng), e = RandomUnit(rng);
    const double re = Reflect(l, n).dot(e);
    const double rl = Reflect(e, n).dot(l);
    ASSERT_NEAR(re, rl, 1e-12);
    for (double alpha : {1.0, 30.0, 3000.0}) {
      const double a = SpecularLobe(re, alpha), b = SpecularLobe(rl, alpha);
      ASSERT_NEAR(a, b, 1e-9 * std::max(1.0, a));
    }
  }
}

TEST(SpecularLobe, AlphaToZeroIsOneWhereverReDotEIsPositive) {
  for (double re : {1e-300, 1e-6, 0.1, 0.5, 0.999, 1.0}) {
    EXPECT_EQ(SpecularLobe(re, 0.0), 1.0) << re;
    EXPECT_NEAR(SpecularLobe(re, 1e-12), 1.0, 1e-9) << re;
    EXPECT_NEAR(SpecularLobe(re, 1e-6), std::pow(re, 1e-6), 1e-12) << re;
  }
  for (double re : {-1.0, -1e-300, 0.0}) EXPECT_EQ(SpecularLobe(re, 0.0), 0.0) << re;
}

TEST(SpecularLobe, LargeAlphaIsZeroExceptAtTheMirror) {
  const double alpha = 1e6;
  EXPECT_EQ(SpecularLobe(1.0, alpha), 1.0);
  EXPECT_NEAR(SpecularLobe(1.0 - 1e-12, alpha), 1.0, 2e-6);
  EXPECT_LT(SpecularLobe(std::cos(1.0 * M_PI / 180), alpha), 1e-60) << "one degree off";
  EXPECT_EQ(SpecularLobe(0.5, alpha), 0.0);
  // At the model's bound (10000) the lobe at 5 degrees is negligible, at 0.1 degree nearly 1.
  EXPECT_LT(SpecularLobe(std::cos(5 * M_PI / 180), kMaxShininess), 1e-15);
  EXPECT_GT(SpecularLobe(std::cos(0.1 * M_PI / 180), kMaxShininess), 0.98);
}

TEST(SpecularLobe, NeverNanOrInf) {
  const double alphas[] = {0.0, 1e-300, 1e-6, 1.0, 2.5, 100.0, 1e4, 1e6, 1e300,
                           std::numeric_limits<double>::infinity()};
  const double cosines[] = {-1.0, 0.0, 1e-300, std::numeric_limits<double>::denorm_min(), 0.5, 1.0, 1.0 + 1e-12,
                            2.0, std::numeric_limits<double>::quiet_NaN()};
  for (double a : alphas) {
    for (double re : cosines) {
      const double v = SpecularLobe(re, a);
      ASSERT_TRUE(std::isfinite(v)) << "alpha " << a << " r.e " << re;
      ASSERT_GE(v, 0.0);
      ASSERT_LE(v, 1.0);
      const float vf = SpecularLobe(static_cast<float>(re), static_cast<float>(a));
      ASSERT_TRUE(std::isfinite(vf)) << "float: alpha " << a << " r.e " << re;
      ASSERT_GE(vf, 0.f);
      ASSERT_LE(vf, 1.f);
    }
  }
  EXPECT_EQ(SpecularLobe(1.0 + 1e-12, 1e6), 1.0);
  EXPECT_EQ(SpecularLobe(1e-300, 1e6), 0.0);
  EXPECT_EQ(SpecularLobe(std::nan(""), 1.0), 0.0);
  // The full formula stays finite too.
  for (double a : alphas)
    for (double re : cosines) ASSERT_TRUE(std::isfinite(PhongChannel(0.5, 1.0, a, 0.5, re, 1.0))) << a << " " << re;
}

TEST(SpecularLobe, DecreasesWithShininess) {
  for (double re : {0.1, 0.7, 0.99}) {
    double prev = 2;
    for (double a : {0.5, 1.0, 2.0, 10.0, 100.0, 1000.0}) {
      const double v = SpecularLobe(re, a);
      EXPECT_LT(v, prev) << re << " " << a;
      EXPECT_NEAR(v, std::pow(re, a), 1e-12 + 1e-12 * std::pow(re, a));
      prev = v;
    }
  }
}

TEST(Phong, HemisphereIntegralOfTheLobeAtNormalIncidence) {
  // Integral over the hemisphere of (R.E)^alpha (N.E) dE with L = N (so R = N):
  // 2 pi / (alpha + 2). Evaluated with the model itself (kd = 0, ks = 1).
  const Eigen::Vector3d n = Eigen::Vector3d(0.2, -0.3, 0.9).normalized();
  const PhongParams base = PhongParams::FromAlbedo(Eigen::Vector3d::Zero(), 1.0, 1.0);
  for (double alpha : {1.0, 5.0, 20.0, 100.0, 1000.0}) {
    PhongParams p = base;
    p.shininess = alpha;
    const int nt = 3000, np = 16;
    const double dt = 0.5 * M_PI / nt, dp = 2 * M_PI / np;
    double sum = 0;
    for (int i = 0; i < nt; ++i) {
      const double theta = (i + 0.5) * dt;
      for (int j = 0; j < np; ++j) {
        const Eigen::Vector3d e = AtAngle(n, theta, (j + 0.5) * dp);
        const double f = PhongRadiance(p, n, n, e, Eigen::Vector3d::Ones()).x();
        sum += f * n.dot(e) * std::sin(theta) * dt * dp;
      }
    }
    EXPECT_NEAR(sum / (2 * M_PI / (alpha + 2)), 1.0, 1e-4) << "alpha " << alpha;
  }
}

TEST(Phong, HemisphereIntegralOfTheDiffuseTermIsPiTimesAlbedo) {
  // f's diffuse term times N.E is (kd C) (N.L)(N.E): integral pi * albedo * N.L.
  const Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  const PhongParams p = PhongParams::FromAlbedo({0.8, 0.4, 0.2}, 0.0, 1.0);
  const Eigen::Vector3d l = AtAngle(n, 0.6, 0.3);
  const int nt = 2000, np = 8;
  const double dt = 0.5 * M_PI / nt, dp = 2 * M_PI / np;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (int i = 0; i < nt; ++i)
    for (int j = 0; j < np; ++j) {
      const double theta = (i + 0.5) * dt;
      const Eigen::Vector3d e = AtAngle(n, theta, (j + 0.5) * dp);
      sum += PhongRadiance(p, n, l, e, Eigen::Vector3d::Ones()) * n.dot(e) * std::sin(theta) * dt * dp;
    }
  const Eigen::Vector3d expected = M_PI * p.Albedo() * n.dot(l);
  EXPECT_LT((sum - expected).norm(), 1e-5);
}

TEST(Phong, LightColourMultipliesBothTerms) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  for (int i = 0; i < 1000; ++i) {
    const PhongParams p = PhongParams::FromAlbedo({u(rng), u(rng), u(rng)}, u(rng), 1 + 100 * u(rng));
    const Eigen::Vector3d n = RandomUnit(rng), l = RandomUnit(rng);
    const Eigen::Vector3d e = (Reflect(l, n) + 0.3 * RandomUnit(rng)).normalized();  // often in the lobe
    const Eigen::Vector3d s(3 * u(rng), 3 * u(rng), 3 * u(rng));
    const Eigen::Vector3d white = PhongRadiance(p, n, l, e, Eigen::Vector3d::Ones());
    const Eigen::Vector3d coloured = PhongRadiance(p, n, l, e, s);
    ASSERT_LT((coloured - s.cwiseProduct(white)).norm(), 1e-12);
    // Each term separately.
    PhongParams diffuse = p, spec = p;
    diffuse.ks = 0;
    spec.kd = 0;
    ASSERT_LT((PhongRadiance(diffuse, n, l, e, s) - s.cwiseProduct(PhongRadiance(diffuse, n, l, e, Eigen::Vector3d::Ones())))
                  .norm(),
              1e-12);
    ASSERT_LT((PhongRadiance(spec, n, l, e, s) - s.cwiseProduct(PhongRadiance(spec, n, l, e, Eigen::Vector3d::Ones())))
                  .norm(),
              1e-12);
    // A white specular lobe: grey whatever the diffuse colour.
    const Eigen::Vector3d sw = PhongRadiance(spec, n, l, e, Eigen::Vector3d::Ones());
    ASSERT_NEAR(sw.x(), sw.y(), 1e-15);
    ASSERT_NEAR(sw.y(), sw.z(), 1e-15);
  }
}

TEST(PhongParams, FromAlbedoGauge) {
  PhongParams p = PhongParams::FromAlbedo({0.2, 0.6, 0.3}, 0.5, 20);
  EXPECT_DOUBLE_EQ(p.kd, 0.6);
  EXPECT_DOUBLE_EQ(p.color.maxCoeff(), 1.0);
  EXPECT_LT((p.Albedo() - Eigen::Vector3d(0.2, 0.6, 0.3)).norm(), 1e-15);
  EXPECT_EQ(p.ks, 0.5);
  EXPECT_EQ(p.shininess, 20);
  // Black albedo: kd 0 and a finite colour in the gauge.
  p = PhongParams::FromAlbedo(Eigen::Vector3d::Zero(), 0, 1);
  EXPECT_EQ(p.kd, 0);
  EXPECT_TRUE(p.color.allFinite());
  EXPECT_DOUBLE_EQ(p.color.maxCoeff(), 1.0);
  EXPECT_EQ(p.Albedo(), Eigen::Vector3d::Zero());
  // Negative parts clamp to zero; shininess clamps to the bounds.
  p = PhongParams::FromAlbedo({-0.1, 0.5, 0.25}, -1, 0.1);
  EXPECT_DOUBLE_EQ(p.kd, 0.5);
  EXPECT_EQ(p.color, Eigen::Vector3d(0, 1, 0.5));
  EXPECT_EQ(p.ks, 0);
  EXPECT_EQ(p.shininess, kMinShininess);
  p = PhongParams::FromAlbedo({-1, -2, -3}, 0, 1e9);
  EXPECT_EQ(p.kd, 0);
  EXPECT_DOUBLE_EQ(p.color.maxCoeff(), 1.0);
  EXPECT_EQ(p.shininess, kMaxShininess);
  // Bright albedo above one keeps the gauge.
  p = PhongParams::FromAlbedo({3, 1.5, 0}, 0, 1);
  EXPECT_DOUBLE_EQ(p.kd, 3);
  EXPECT_EQ(p.color, Eigen::Vector3d(1, 0.5, 0));
}

}  // namespace
}  // namespace glint
