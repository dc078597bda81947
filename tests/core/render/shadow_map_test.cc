// Tests of core/render/shadow_map.h: cast shadows where they must be, none on the
// lit side of a convex body, and the options check.
#include "core/render/shadow_map.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/util/error.h"
#include "tests/core/test_helpers.h"

namespace glint {
namespace {

using glint::testing::AppendMesh;
using glint::testing::MakeGridPlane;
using glint::testing::MakeIcosphere;

// A 4 x 4 plane at z = 0 and a 1 x 1 quad floating at z = 1 above its centre.
Mesh QuadAbovePlane() {
  Mesh m = MakeGridPlane(-2, 2, 0, 16);
  AppendMesh(&m, MakeGridPlane(-0.5, 0.5, 1, 2));
  return m;
}

TEST(ShadowMap, QuadShadowsThePlaneBelowItOnly) {
  const Mesh m = QuadAbovePlane();
  const ShadowMap sm(m, Eigen::Vector3d::UnitZ());  // light straight above
  EXPECT_TRUE(sm.Occluded({0, 0, 0}, 1.0));
  EXPECT_TRUE(sm.Occluded({0.3, -0.3, 0}, 1.0));
  EXPECT_TRUE(sm.Occluded({-0.4, 0.4, 0}, 1.0));
  EXPECT_EQ(sm.Occlusion({0, 0, 0}, 1.0), 1.0);
  EXPECT_FALSE(sm.Occluded({1.0, 0, 0}, 1.0));
  EXPECT_FALSE(sm.Occluded({-1.5, 1.5, 0}, 1.0));
  EXPECT_FALSE(sm.Occluded({0, -0.8, 0}, 1.0));
  EXPECT_EQ(sm.Occlusion({1.5, 1.5, 0}, 1.0), 0.0);
  // The occluder itself is lit.
  EXPECT_FALSE(sm.Occluded({0, 0, 1}, 1.0));
  EXPECT_FALSE(sm.Occluded({0.45, 0.45, 1}, 1.0));
}

TEST(ShadowMap, ObliqueLightMovesTheShadow) {
  const Mesh m = QuadAbovePlane();
  // Light towards +x, 45 degrees up: the shadow of the quad falls one unit towards -x.
  const Eigen::Vector3d l = Eigen::Vector3d(1, 0, 1).normalized();
  const ShadowMap sm(m, l);
  const double nl = l.z();
  EXPECT_TRUE(sm.Occluded({-1.0, 0, 0}, nl));
  EXPECT_TRUE(sm.Occluded({-1.3, 0.3, 0}, nl));
  EXPECT_FALSE(sm.Occluded({0, 0, 0}, nl)) << "directly below the quad, but the light comes from the side";
  EXPECT_FALSE(sm.Occluded({-1.0, 0.8, 0}, nl));
  EXPECT_FALSE(sm.Occluded({1.0, 0, 0}, nl));
  EXPECT_FALSE(sm.Occluded({0, 0, 1}, nl));
}

TEST(ShadowMap, OcclusionIsSoftAtTheShadowEdge) {
  const Mesh m = QuadAbovePlane();
  const ShadowMap sm(m, Eigen::Vector3d::UnitZ());
  // Walk across the shadow edge at x = 0.5: occlusion falls from 1 to 0, never outside [0, 1].
  double prev = 1.0;
  bool partial = false;
  for (double x = 0.3; x <= 0.7; x += sm.TexelSize() / 4) {
    const double o = sm.Occlusion({x, 0.1, 0}, 1.0);
    ASSERT_GE(o, 0.0);
    ASSERT_LE(o, 1.0);
    EXPECT_LE(o, prev + 1e-12) << x;
    partial |= o > 0 && o < 1;
    prev = o;
  }
  EXPECT_TRUE(partial);
  EXPECT_EQ(prev, 0.0);
}

TEST(ShadowMap, ConvexSphereIsNotSelfShadowedOnItsLitSide) {
  const Mesh m = MakeIcosphere(3, 1.5, Eigen::Vector3d(0.2, -0.1, 0.4));
  const Eigen::Vector3d lights[] = {Eigen::Vector3d::UnitZ(), Eigen::Vector3d(1, 0, 0),
                                    Eigen::Vector3d(0.3, -0.5, 0.8).normalized(),
                                    Eigen::Vector3d(-1, -1, 0.2).normalized()};
  for (const auto& l : lights) {
    for (int res : {64, 256, 1024}) {
      ShadowMapOptions o;
      o.resolution = res;
      const ShadowMap sm(m, l, o);
      int lit = 0;
      for (int i = 0; i < m.NumVertices(); ++i) {
        const double nl = m.normals[i].cast<double>().dot(l);
        if (nl <= 0.2) continue;
        ++lit;
        ASSERT_FALSE(sm.Occluded(m.positions[i].cast<double>(), nl))
            << "vertex " << i << " n.l " << nl << " light " << l.transpose() << " resolution " << res;
      }
      EXPECT_GT(lit, m.NumVertices() / 3);
      // The point facing away from the light is behind the whole sphere.
      const Eigen::Vector3d back = Eigen::Vector3d(0.2, -0.1, 0.4) - 1.5 * l;
      EXPECT_TRUE(sm.Occluded(back, -1.0)) << l.transpose() << " resolution " << res;
    }
  }
}

TEST(ShadowMap, TexelSizeFollowsResolution) {
  const Mesh m = MakeGridPlane(0, 10, 0, 1);
  ShadowMapOptions o;
  o.resolution = 103;
  const ShadowMap sm(m, Eigen::Vector3d::UnitZ(), o);
  EXPECT_NEAR(sm.TexelSize(), 0.1, 1e-9);
}

// The GL sampler rasterises the frame into a resolution x resolution target: the frame
// never asks for more (rounding in its extent once asked one texel more).
TEST(ShadowMap, FrameNeverExceedsTheResolution) {
  const Mesh meshes[] = {MakeIcosphere(2), MakeGridPlane(0, 10, 0, 1), QuadAbovePlane()};
  int checked = 0;
  for (const Mesh& m : meshes)
    for (int resolution : {16, 103, 512, 1024, 2048})
      for (int i = 0; i < 200; ++i) {
        const double az = 2 * M_PI * i / 200.0, el = 0.05 + 1.5 * ((i * 37) % 200) / 200.0;
        const Eigen::Vector3d l(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
        ShadowMapOptions o;
        o.resolution = resolution;
        const ShadowMapFrame f = MakeShadowMapFrame(m, l, o);
        ASSERT_LE(f.width, resolution) << "light " << l.transpose() << ", resolution " << resolution;
        ASSERT_LE(f.height, resolution) << "light " << l.transpose() << ", resolution " << resolution;
        ASSERT_GE(f.width, 4);
        ++checked;
      }
  EXPECT_EQ(checked, 3 * 5 * 200);
}

TEST(ShadowMapOptions, Check) {
  EXPECT_NO_THROW(ShadowMapOptions().Check());
  ShadowMapOptions o;
  o.resolution = 8;
  EXPECT_THROW(o.Check(), InputError);
  o = ShadowMapOptions();
  o.resolution = 100000;
  EXPECT_THROW(o.Check(), InputError);
  o = ShadowMapOptions();
  o.slope_bias = -1;
  EXPECT_THROW(o.Check(), InputError);
  o = ShadowMapOptions();
  o.constant_bias = 20;  // above max_bias
  EXPECT_THROW(o.Check(), InputError);
  o = ShadowMapOptions();
  o.resolution = 4;
  EXPECT_THROW(ShadowMap(MakeIcosphere(0), Eigen::Vector3d::UnitZ(), o), InputError);
}

}  // namespace
}  // namespace glint
