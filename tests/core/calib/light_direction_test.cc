// Light directions from a highlight: the orthographic formula's known cases, and the
// perspective model against a ray-traced mirror sphere off the optical axis.
#include "core/calib/light_direction.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "core/util/error.h"

namespace glint {
namespace {

TEST(LightDirection, OrthographicKnownCases) {
  const ImageCircle s{Eigen::Vector2d(50, 50), 20};
  // Highlight at the centre: the light is behind the camera (towards it).
  auto l = LightDirRtiFromHighlight(s, Eigen::Vector2d(50, 50), ViewRayModel::kOrthographic);
  ASSERT_TRUE(l);
  EXPECT_LT((*l - Eigen::Vector3d(0, 0, 1)).norm(), 1e-12);
  // Normal at 45 deg to the right: the light is on the horizon to the right.
  l = LightDirRtiFromHighlight(s, Eigen::Vector2d(50 + 20 * std::sqrt(0.5), 50), ViewRayModel::kOrthographic);
  ASSERT_TRUE(l);
  EXPECT_LT((*l - Eigen::Vector3d(1, 0, 0)).norm(), 1e-9);
  // Image up (smaller y) is RTI +y.
  l = LightDirRtiFromHighlight(s, Eigen::Vector2d(50, 40), ViewRayModel::kOrthographic);
  ASSERT_TRUE(l);
  EXPECT_GT(l->y(), 0.5);
  EXPECT_FALSE(LightDirRtiFromHighlight(s, Eigen::Vector2d(75, 50), ViewRayModel::kOrthographic));
}

// Ray-traces a unit mirror sphere at `c_cam` for a light, finds the pixel whose
// reflected ray hits the light, and checks the perspective model inverts it.
TEST(LightDirection, PerspectiveInvertsARayTracedMirrorOffAxis) {
  const Camera cam = LookAtCamera(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0, -1, 0), 640,
                                  480, 60);
  // cam_from_world is identity-like here: world = camera frame.
  const Eigen::Vector3d c_cam(2.0, 1.2, 8.0);
  const double radius = 1.0;
  // The outline circle: fit the projection of the tangent cone's rim.
  const Eigen::Vector3d axis = c_cam.normalized();
  const double half = std::asin(radius / c_cam.norm());
  Eigen::Vector3d u = axis.cross(Eigen::Vector3d::UnitY()).normalized(), v = axis.cross(u);
  std::vector<Eigen::Vector2d> rim;
  for (int k = 0; k < 36; ++k) {
    const double t = 2 * M_PI * k / 36;
    const Eigen::Vector3d d = std::cos(half) * axis + std::sin(half) * (std::cos(t) * u + std::sin(t) * v);
    rim.push_back(*cam.ImgFromCam(d));
  }
  const auto outline = FitCircle(rim);
  ASSERT_TRUE(outline);
  for (const Eigen::Vector3d& l_rti : {Eigen::Vector3d(0.3, 0.5, 0.8), Eigen::Vector3d(-0.9, 0.1, 0.15)}) {
    const Eigen::Vector3d l_cam = Eigen::Vector3d(l_rti.x(), -l_rti.y(), -l_rti.z()).normalized();
    // The mirror point: normal bisects the view (towards the camera) and the light;
    // solve by fixed-point iteration on the point's view direction.
    Eigen::Vector3d p = c_cam - radius * axis;
    for (int it = 0; it < 100; ++it) {
      const Eigen::Vector3d view = -p.normalized();
      const Eigen::Vector3d n = (view + l_cam).normalized();
      p = c_cam + radius * n;
    }
    const Eigen::Vector2d px = *cam.ImgFromCam(p);
    const auto got = LightDirRtiFromHighlight(*outline, px, ViewRayModel::kPerspective, &cam, &rim);
    ASSERT_TRUE(got);
    EXPECT_LT(AngleDeg(*got, l_rti), 1e-3) << l_rti.transpose();
    // From the circle alone (a user's click): its outline is the ellipse's best circle,
    // which misplaces the sphere (the centre's lateral error is amplified by the distance).
    const auto from_circle = LightDirRtiFromHighlight(*outline, px, ViewRayModel::kPerspective, &cam);
    ASSERT_TRUE(from_circle);
    std::printf("light %.2f %.2f %.2f: perspective with outline %.4f deg, circle only %.2f deg\n", l_rti.x(), l_rti.y(),
                l_rti.z(), AngleDeg(*got, l_rti), AngleDeg(*from_circle, l_rti));
    const auto ortho = LightDirRtiFromHighlight(*outline, px, ViewRayModel::kOrthographic);
    ASSERT_TRUE(ortho);
    EXPECT_GT(AngleDeg(*ortho, l_rti), 3.0);  // off-axis, the approximation is visibly off
    std::printf("  orthographic %.2f deg\n", AngleDeg(*ortho, l_rti));
  }
  EXPECT_THROW(LightDirRtiFromHighlight(*outline, Eigen::Vector2d(1, 1), ViewRayModel::kPerspective, nullptr),
               InputError);
}

TEST(LightDirection, ConeFitFindsTheSphereFromItsOutline) {
  const Camera cam = LookAtCamera(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0, -1, 0), 640,
                                  480, 60);
  const Eigen::Vector3d axis = Eigen::Vector3d(-1.5, 2.0, 9.0).normalized();
  const double half = 0.09;
  Eigen::Vector3d u = axis.cross(Eigen::Vector3d::UnitX()).normalized(), v = axis.cross(u);
  std::vector<Eigen::Vector2d> rim;
  for (int k = 0; k < 20; ++k) {
    const double t = 2 * M_PI * k / 20;
    rim.push_back(*cam.ImgFromCam(std::cos(half) * axis + std::sin(half) * (std::cos(t) * u + std::sin(t) * v)));
  }
  const auto s = SphereFromOutline(cam, rim);
  ASSERT_TRUE(s);
  EXPECT_LT(AngleDeg(s->center_dir_cam, axis), 1e-6);
  EXPECT_NEAR(s->half_angle_rad, half, 1e-9);
  EXPECT_FALSE(SphereFromOutline(cam, {rim[0], rim[1]}));
}

TEST(LightDirection, CombineReportsTheLargestDisagreement) {
  const auto c = CombineDirections({Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(std::sin(0.02), 0, std::cos(0.02))});
  ASSERT_TRUE(c);
  EXPECT_EQ(c->count, 2);
  EXPECT_NEAR(c->max_disagreement_deg, 0.02 * 180 / M_PI, 1e-9);
  EXPECT_NEAR(c->light_dir_rti.norm(), 1.0, 1e-12);
  EXPECT_FALSE(CombineDirections({}));
  EXPECT_NEAR(AngleDeg(Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 2, 0)), 90.0, 1e-12);
}

}  // namespace
}  // namespace glint
