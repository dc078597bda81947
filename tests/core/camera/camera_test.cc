// Tests of core/camera/camera.h: projection, the camera centre and view direction,
// LookAtCamera, the RTI light-direction convention and Check().
#include "core/camera/camera.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "core/util/error.h"

namespace glint {
namespace {

Eigen::Matrix4d Pose(const Eigen::Matrix3d& r, const Eigen::Vector3d& t) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = r;
  m.topRightCorner<3, 1>() = t;
  return m;
}

Camera TestPinhole() {
  Camera c;
  c.model = CameraModel::kPinhole;
  c.width = 640;
  c.height = 480;
  c.fx = 500;
  c.fy = 520;
  c.cx = 321.5;
  c.cy = 238.25;
  const Eigen::Matrix3d r =
      (Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized())).toRotationMatrix();
  c.cam_from_world = Pose(r, Eigen::Vector3d(0.1, -0.2, 4.0));
  return c;
}

Camera TestOrtho() {
  Camera c = TestPinhole();
  c.model = CameraModel::kOrthographic;
  c.fx = c.fy = 0;
  c.pixels_per_unit = 200;
  return c;
}

// Unprojects a pixel at camera depth z: origin + t * dir with the point's z = depth.
Eigen::Vector3d Unproject(const Camera& c, const Eigen::Vector2d& px, double depth) {
  const Eigen::Vector3d o = c.RayOriginCam(px), d = c.RayDirCam(px);
  return o + d * ((depth - o.z()) / d.z());
}

TEST(Camera, PinholeProjectUnprojectRoundTrip) {
  const Camera c = TestPinhole();
  ASSERT_NO_THROW(c.Check());
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d p_cam(u(rng), u(rng), 2.0 + 3.0 * (u(rng) + 1));
    const auto px = c.ImgFromCam(p_cam);
    ASSERT_TRUE(px.has_value());
    const Eigen::Vector3d back = Unproject(c, *px, p_cam.z());
    EXPECT_LT((back - p_cam).norm(), 1e-9) << p_cam.transpose();
    EXPECT_NEAR(c.RayDirCam(*px).norm(), 1.0, 1e-12);
    EXPECT_LT(c.RayDirCam(*px).cross(p_cam.normalized()).norm(), 1e-9) << "the ray passes through the point";
  }
  // Known values: the principal point, and a point one unit right at depth 2.
  EXPECT_LT((*c.ImgFromCam({0, 0, 5}) - Eigen::Vector2d(c.cx, c.cy)).norm(), 1e-12);
  EXPECT_LT((*c.ImgFromCam({1, 0.5, 2}) - Eigen::Vector2d(c.cx + 250, c.cy + 130)).norm(), 1e-12);
}

TEST(Camera, PinholePointsBehindHaveNoPixel) {
  const Camera c = TestPinhole();
  EXPECT_FALSE(c.ImgFromCam({0, 0, -1}).has_value());
  EXPECT_FALSE(c.ImgFromCam({1, 1, 0}).has_value());
  EXPECT_FALSE(c.ImgFromCam({0, 0, std::numeric_limits<double>::quiet_NaN()}).has_value());
}

TEST(Camera, OrthographicProjectUnprojectRoundTrip) {
  const Camera c = TestOrtho();
  ASSERT_NO_THROW(c.Check());
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d p_cam(u(rng), u(rng), 5 * u(rng));  // any depth, even negative
    const auto px = c.ImgFromCam(p_cam);
    ASSERT_TRUE(px.has_value());
    EXPECT_EQ(c.RayDirCam(*px), Eigen::Vector3d::UnitZ());
    EXPECT_NEAR(c.RayOriginCam(*px).z(), 0.0, 0.0);
    EXPECT_LT((Unproject(c, *px, p_cam.z()) - p_cam).norm(), 1e-9);
  }
  EXPECT_LT((*c.ImgFromCam({0.5, -0.25, 3}) - Eigen::Vector2d(c.cx + 100, c.cy - 50)).norm(), 1e-12);
}

TEST(Camera, WorldRoundTripAndCenter) {
  const Camera c = TestPinhole();
  const Eigen::Vector3d center = c.CenterWorld();
  EXPECT_LT(c.CamFromWorld(center).norm(), 1e-12) << "the centre is the camera-frame origin";
  const Eigen::Vector3d p(0.3, -0.7, 1.1);
  const Eigen::Vector3d pc = c.CamFromWorld(p);
  const Eigen::Vector3d back = c.RotationCamFromWorld().transpose() * (pc - c.cam_from_world.topRightCorner<3, 1>());
  EXPECT_LT((back - p).norm(), 1e-12);
  EXPECT_NEAR((p - center).norm(), pc.norm(), 1e-12) << "rigid: distances kept";
}

TEST(Camera, ViewDirWorldPointsTowardsTheCamera) {
  const Camera c = TestPinhole();
  const Eigen::Vector3d p(0.3, -0.7, 1.1);
  const Eigen::Vector3d e = c.ViewDirWorld(p);
  EXPECT_NEAR(e.norm(), 1.0, 1e-12);
  EXPECT_LT((e - (c.CenterWorld() - p).normalized()).norm(), 1e-12);
  // In the camera frame it points back along the ray: negative z.
  EXPECT_LT((c.RotationCamFromWorld() * e).z(), 0);

  const Camera o = TestOrtho();
  const Eigen::Vector3d eo = o.ViewDirWorld(p);
  EXPECT_LT((o.RotationCamFromWorld() * eo - Eigen::Vector3d(0, 0, -1)).norm(), 1e-12);
  EXPECT_LT((eo - o.ViewDirWorld(Eigen::Vector3d(5, 5, 5))).norm(), 1e-12) << "the same everywhere";
}

TEST(LookAtCamera, TargetAtPrincipalPointAndUpIsImageUp) {
  const Eigen::Vector3d eye(1, 2, 5), target(0.2, -0.1, 0.3), up(0, 1, 0);
  const Camera c = LookAtCamera(eye, target, up, 320, 240, 60.0);
  ASSERT_NO_THROW(c.Check());
  EXPECT_LT((c.CenterWorld() - eye).norm(), 1e-12);
  const auto px = c.ImgFromCam(c.CamFromWorld(target));
  ASSERT_TRUE(px.has_value());
  EXPECT_LT((*px - Eigen::Vector2d(c.cx, c.cy)).norm(), 1e-9);
  EXPECT_DOUBLE_EQ(c.cx, 159.5);
  EXPECT_DOUBLE_EQ(c.cy, 119.5);
  // Horizontal field of view: the image's left and right edges are 30 degrees off axis.
  EXPECT_NEAR(std::atan(0.5 * c.width / c.fx) * 180 / M_PI, 30.0, 1e-9);
  EXPECT_DOUBLE_EQ(c.fx, c.fy);
  // A point above the target (world up) appears higher in the image (smaller row).
  const auto above = c.ImgFromCam(c.CamFromWorld(target + 0.1 * up));
  ASSERT_TRUE(above.has_value());
  EXPECT_LT(above->y(), px->y());
  // The camera's right axis is horizontal (no roll).
  const Eigen::Vector3d right_world = c.RotationCamFromWorld().row(0).transpose();
  EXPECT_NEAR(right_world.dot(up), 0.0, 1e-12);
}

TEST(LookAtCamera, RightInTheWorldIsRightInTheImage) {
  // Looking down -z with y up, world +x is image right.
  const Camera c = LookAtCamera({0, 0, 3}, {0, 0, 0}, {0, 1, 0}, 100, 100, 45.0);
  const auto px = c.ImgFromCam(c.CamFromWorld({0.1, 0, 0}));
  ASSERT_TRUE(px.has_value());
  EXPECT_GT(px->x(), c.cx);
  EXPECT_NEAR(px->y(), c.cy, 1e-9);
}

TEST(Camera, RtiConvention) {
  // Camera looking down world -z, y up: camera frame x = world x, y = -world y, z = -world z.
  const Camera c = LookAtCamera({0, 0, 3}, {0, 0, 0}, {0, 1, 0}, 100, 100, 45.0);
  const Eigen::Matrix3d r = c.RotationCamFromWorld();
  // RTI +z is the direction towards the camera: camera frame -z.
  EXPECT_LT((r * c.LightDirWorldFromRti({0, 0, 1}) - Eigen::Vector3d(0, 0, -1)).norm(), 1e-12);
  EXPECT_LT((c.LightDirWorldFromRti({0, 0, 1}) - c.ViewDirWorld({0, 0, 0})).norm(), 1e-12);
  // RTI +y is image up: camera frame -y (OpenCV y points down).
  EXPECT_LT((r * c.LightDirWorldFromRti({0, 1, 0}) - Eigen::Vector3d(0, -1, 0)).norm(), 1e-12);
  EXPECT_LT((c.LightDirWorldFromRti({0, 1, 0}) - Eigen::Vector3d(0, 1, 0)).norm(), 1e-12);
  // RTI +x is image right: camera frame +x.
  EXPECT_LT((r * c.LightDirWorldFromRti({1, 0, 0}) - Eigen::Vector3d(1, 0, 0)).norm(), 1e-12);
  // A light at RTI up lights the top of the object: the projection of a point moved
  // towards the light goes up in the image.
  const Eigen::Vector3d l = c.LightDirWorldFromRti(Eigen::Vector3d(0, 1, 1).normalized());
  const auto p0 = c.ImgFromCam(c.CamFromWorld({0, 0, 0}));
  const auto p1 = c.ImgFromCam(c.CamFromWorld(0.1 * l));
  EXPECT_LT(p1->y(), p0->y());
}

TEST(Camera, RtiAndWorldDirectionsAreInverse) {
  const Camera c = TestPinhole();
  std::mt19937 rng(3);
  std::normal_distribution<double> g;
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d d = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
    const Eigen::Vector3d w = c.LightDirWorldFromRti(d);
    EXPECT_NEAR(w.norm(), 1.0, 1e-12);
    EXPECT_LT((c.RtiFromLightDirWorld(w) - d).norm(), 1e-12);
    EXPECT_LT((c.LightDirWorldFromRti(c.RtiFromLightDirWorld(d)) - d).norm(), 1e-12);
  }
  // Non-unit input comes back unit.
  EXPECT_NEAR(c.LightDirWorldFromRti({0, 0, 7}).norm(), 1.0, 1e-12);
  // The orthographic camera uses the same convention.
  const Camera o = TestOrtho();
  EXPECT_LT((o.LightDirWorldFromRti({0, 0, 1}) - o.ViewDirWorld({0, 0, 0})).norm(), 1e-12);
}

TEST(Camera, InImage) {
  Camera c = TestPinhole();
  EXPECT_TRUE(c.InImage({0, 0}));
  EXPECT_TRUE(c.InImage({-0.5, -0.5}));
  EXPECT_TRUE(c.InImage({639.5, 479.5}));
  EXPECT_FALSE(c.InImage({639.6, 10}));
  EXPECT_FALSE(c.InImage({10, -0.6}));
  EXPECT_FALSE(c.InImage({0, 0}, 1.0));
  EXPECT_TRUE(c.InImage({0.5, 0.5}, 1.0));
}

TEST(CameraCheck, RejectsBadIntrinsics) {
  auto expect_bad = [](const Camera& c, const char* what) {
    EXPECT_THROW(c.Check(), InputError) << what;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  Camera c = TestPinhole();
  c.width = 0;
  expect_bad(c, "zero width");
  c = TestPinhole();
  c.height = -3;
  expect_bad(c, "negative height");
  c = TestPinhole();
  c.width = 100000;
  expect_bad(c, "huge width");
  c = TestPinhole();
  c.fx = 0;
  expect_bad(c, "zero fx");
  c = TestPinhole();
  c.fy = -10;
  expect_bad(c, "negative fy");
  c = TestPinhole();
  c.fx = nan;
  expect_bad(c, "NaN fx");
  c = TestPinhole();
  c.fy = inf;
  expect_bad(c, "Inf fy");
  c = TestPinhole();
  c.cx = nan;
  expect_bad(c, "NaN cx");
  c = TestOrtho();
  c.pixels_per_unit = 0;
  expect_bad(c, "zero pixels_per_unit");
  c = TestOrtho();
  c.pixels_per_unit = nan;
  expect_bad(c, "NaN pixels_per_unit");
  // The orthographic camera ignores fx, fy.
  c = TestOrtho();
  EXPECT_NO_THROW(c.Check());
}

TEST(CameraCheck, RejectsNonRigidOrNonFinitePoses) {
  Camera c = TestPinhole();
  c.cam_from_world(0, 0) *= 1.1;  // scaled
  EXPECT_THROW(c.Check(), InputError);
  c = TestPinhole();
  c.cam_from_world.topLeftCorner<3, 3>() = Eigen::Vector3d(1, 1, -1).asDiagonal();  // a reflection
  EXPECT_THROW(c.Check(), InputError);
  c = TestPinhole();
  c.cam_from_world(0, 1) += 0.2;  // sheared
  EXPECT_THROW(c.Check(), InputError);
  c = TestPinhole();
  c.cam_from_world(3, 0) = 0.5;  // projective last row
  EXPECT_THROW(c.Check(), InputError);
  c = TestPinhole();
  c.cam_from_world(1, 3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(c.Check(), InputError);
  c = TestPinhole();
  c.cam_from_world(2, 2) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(c.Check(), InputError);
  c = TestPinhole();
  c.cam_from_world.topRightCorner<3, 1>() << 1e6, -1e6, 3;  // any translation is rigid
  EXPECT_NO_THROW(c.Check());
}

}  // namespace
}  // namespace glint
