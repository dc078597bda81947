// Light calibration end to end: the real chrome sphere of the UW photometric-stereo
// set against its reference directions, simulated captures with the simulator's
// chrome sphere (perspective camera, near-grazing lights), and two spheres in frame.
#include "core/calib/light_calibration.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/sim/effects.h"
#include "core/sim/simulator.h"
#include "core/util/error.h"
#include "tests/core/test_helpers.h"

namespace glint {
namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

struct UwChrome {
  std::vector<Photo> photos;
  std::vector<std::string> names;
  std::vector<Eigen::Vector3d> reference;
};

UwChrome LoadUw(const std::string& lights_txt) {
  UwChrome uw;
  const std::filesystem::path dir = std::filesystem::path(lights_txt).parent_path() / "chrome";
  for (int k = 0; k < 12; ++k) {
    const std::string p = (dir / ("chrome." + std::to_string(k) + ".png")).string();
    uw.photos.push_back(LoadPhoto(p));
    uw.names.push_back("chrome." + std::to_string(k) + ".png");
  }
  uw.reference = ReadDirectionList(lights_txt);
  return uw;
}

// The UW chrome sphere under 12 lights. The reference directions were themselves
// estimated from this sphere (orthographic, the course's solution), so the
// orthographic model is the like-for-like comparison; no camera is given with the set.
// The reference is coarse: its implied highlight offsets are multiples of about 2 px,
// and the circle that best explains them has a radius of 132.7 px where the sphere's
// outline (and the set's own mask) measures 118.6-119.5 px, so its error grows with
// the highlight's distance from the centre (see docs/calibration.md).
TEST(LightCalibration, RealUwChromeSphereMatchesTheReferenceDirections) {
  GLINT_SHARED_FILE_OR_SKIP(lights, "photometric/uw/lights.txt");
  GLINT_SHARED_FILE_OR_SKIP(mask_path, "photometric/uw/chrome/chrome.mask.png");
  const UwChrome uw = LoadUw(lights);
  LightCalibrationOptions o;
  std::string failure;
  const auto cal = CalibrateLights(uw.photos, uw.names, nullptr, o, &failure);
  ASSERT_TRUE(cal) << failure;
  ASSERT_EQ(cal->spheres.size(), 1u);
  EXPECT_EQ(cal->view, ViewRayModel::kOrthographic);
  std::cout << FormatLightTable(*cal, &uw.reference);
  // The detected outline against the data set's own sphere mask.
  const cv::Mat mask = cv::imread(mask_path, cv::IMREAD_GRAYSCALE);
  double area = cv::countNonZero(mask > 127), sx = 0, sy = 0;
  for (int y = 0; y < mask.rows; ++y)
    for (int x = 0; x < mask.cols; ++x)
      if (mask.at<uint8_t>(y, x) > 127) sx += x, sy += y;
  const Eigen::Vector2d mask_center(sx / area, sy / area);
  const double mask_radius = std::sqrt(area / M_PI);
  std::cout << "mask circle: centre (" << mask_center.transpose() << "), radius " << mask_radius << "\n";
  EXPECT_LT((cal->spheres[0].circle.center_px - mask_center).norm(), 2.0);
  EXPECT_NEAR(cal->spheres[0].circle.radius_px, mask_radius, 2.0);
  std::vector<double> errors;
  for (std::size_t i = 0; i < cal->photos.size(); ++i) {
    const auto& p = cal->photos[i];
    EXPECT_TRUE(p.usable) << p.photo << ": " << p.flags;
    ASSERT_TRUE(p.light_dir_rti) << p.photo;
    errors.push_back(AngleDeg(*p.light_dir_rti, uw.reference[i]));
  }
  const double median = Median(errors), worst = *std::max_element(errors.begin(), errors.end());
  std::cout << "UW chrome: median " << median << " deg, max " << worst << " deg\n";
  EXPECT_LT(median, 2.0);  // measured 1.51
  EXPECT_LT(worst, 8.5);   // measured 7.83 (chrome.1, where the reference is 5 px from the visible highlight)
}

TEST(LightCalibration, ManualCircleOverridesDetection) {
  GLINT_SHARED_FILE_OR_SKIP(lights, "photometric/uw/lights.txt");
  const UwChrome uw = LoadUw(lights);
  LightCalibrationOptions o;
  o.manual_spheres.push_back({Eigen::Vector2d(253.27, 147.77), 119.49});  // the set's mask, as a user would click it
  std::string failure;
  const auto cal = CalibrateLights(uw.photos, uw.names, nullptr, o, &failure);
  ASSERT_TRUE(cal) << failure;
  ASSERT_EQ(cal->spheres.size(), 1u);
  EXPECT_TRUE(cal->spheres[0].manual);
  EXPECT_EQ(cal->spheres[0].circle.radius_px, 119.49);
  std::vector<double> errors;
  for (std::size_t i = 0; i < cal->photos.size(); ++i) {
    ASSERT_TRUE(cal->photos[i].light_dir_rti);
    errors.push_back(AngleDeg(*cal->photos[i].light_dir_rti, uw.reference[i]));
  }
  std::cout << FormatLightTable(*cal, &uw.reference);
  EXPECT_LT(Median(errors), 3.0);  // measured 2.15: the mask circle is about 1 px off the outline
}

// The simulated scene: a relief (not round, so the chrome sphere is the only circle),
// 640 x 480, 40 deg field of view, the simulator's chrome sphere in the lower-left
// corner (off-axis, where the orthographic approximation is visibly wrong) under a lamp
// of 3 deg apparent radius, 16-bit photos.
Scene SphereScene() {
  Scene scene;
  scene.mesh.builtin = BuiltinMesh::kConcave;
  scene.mesh.subdivisions = 3;
  scene.camera.width = 640;
  scene.camera.height = 480;
  scene.camera.hfov_deg = 40;
  ChromeSphereEffect sphere;
  sphere.light_angular_radius_deg = 3.0;
  scene.effects.chrome_sphere = sphere;
  return scene;
}

// Lights from overhead to 5 degrees above the horizon, every 60 deg of azimuth.
TEST(LightCalibration, SimulatedChromeSphereRecoversEveryLightIncludingGrazing) {
  const Scene scene = SphereScene();
  const CaptureRenderer renderer(scene);
  const SimulatedCapture& cap = renderer.Capture();
  ASSERT_TRUE(cap.chrome_sphere);
  std::vector<Eigen::Vector3d> truth;
  for (double el : {90.0, 60.0, 35.0, 15.0, 8.0, 5.0})
    for (double az = 0; az < 360; az += (el == 90 ? 360 : 60)) {
      const double e = el * M_PI / 180, a = (az + el) * M_PI / 180;
      truth.push_back(Eigen::Vector3d(std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e)));
    }
  std::vector<Photo> photos;
  std::vector<std::string> names;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    const SimulatedPhoto sp = renderer.Render(truth[i], static_cast<int>(i));
    photos.push_back(PhotoFromImage(sp.image, PhotoOptions{}, sp.light.photo_path));
    names.push_back(sp.light.photo_path);
  }
  std::string failure;
  LightCalibrationOptions o;
  const auto cal = CalibrateLights(photos, names, &cap.camera, o, &failure);
  ASSERT_TRUE(cal) << failure;
  ASSERT_EQ(cal->spheres.size(), 1u);
  EXPECT_EQ(cal->view, ViewRayModel::kPerspective);
  // The outline (an ellipse off-axis) places the sphere: its centre's direction and
  // angular radius against the simulator's sphere.
  const auto placed = SphereFromOutline(cap.camera, cal->spheres[0].rim_px);
  ASSERT_TRUE(placed);
  const Eigen::Vector3d c_cam = cap.camera.CamFromWorld(cap.chrome_sphere->center_world);
  const double half = std::asin(cap.chrome_sphere->radius / c_cam.norm());
  std::cout << "sphere centre direction error " << AngleDeg(placed->center_dir_cam, c_cam) << " deg, angular radius "
            << placed->half_angle_rad * 180 / M_PI << " deg (truth " << half * 180 / M_PI << ")\n";
  EXPECT_LT(AngleDeg(placed->center_dir_cam, c_cam), 0.02);
  EXPECT_NEAR(placed->half_angle_rad, half, 0.005 * half);
  std::cout << FormatLightTable(*cal, &truth);
  double worst = 0, worst_ortho = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    const auto& p = cal->photos[i];
    ASSERT_TRUE(p.light_dir_rti) << p.photo << ": " << p.flags;
    EXPECT_TRUE(p.usable) << p.photo << ": " << p.flags;
    const double e = AngleDeg(*p.light_dir_rti, truth[i]);
    worst = std::max(worst, e);
    const auto ortho = LightDirRtiFromHighlight(cal->spheres[0].circle, p.per_sphere[0].highlight.center_px,
                                                ViewRayModel::kOrthographic);
    ASSERT_TRUE(ortho);
    worst_ortho = std::max(worst_ortho, AngleDeg(*ortho, truth[i]));
  }
  std::cout << "simulated: worst perspective error " << worst << " deg, orthographic " << worst_ortho << " deg\n";
  EXPECT_LT(worst, 1.0);  // measured 0.75 (median 0.27); orthographic 20.4
  EXPECT_GT(worst_ortho, 2.0 * worst);  // the perspective ray matters off-axis
}

// Two spheres in frame: the simulator's, and a second drawn into the same photos.
TEST(LightCalibration, TwoSpheresAgreeAndTheirAgreementIsReported) {
  const Scene scene = SphereScene();
  const CaptureRenderer renderer(scene);
  const SimulatedCapture& cap = renderer.Capture();
  ASSERT_TRUE(cap.chrome_sphere);
  // The second sphere: mirrored to the image's upper-left, at the same depth.
  ChromeSphereTruth second = *cap.chrome_sphere;
  const Eigen::Vector3d c_cam = cap.camera.CamFromWorld(second.center_world);
  const Eigen::Vector3d moved_cam(c_cam.x(), -c_cam.y(), c_cam.z());
  second.center_world = cap.camera.RotationCamFromWorld().transpose() *
                        (moved_cam - cap.camera.cam_from_world.topRightCorner<3, 1>());
  second.center_px = *cap.camera.ImgFromCam(moved_cam);
  const std::vector<Eigen::Vector3d> truth = {Eigen::Vector3d(0.3, 0.4, 0.866).normalized(),
                                              Eigen::Vector3d(-0.6, 0.1, 0.5).normalized(),
                                              Eigen::Vector3d(0.1, -0.7, 0.3).normalized()};
  std::vector<Photo> photos;
  std::vector<std::string> names;
  GBuffer far;
  far.width = cap.camera.width;
  far.height = cap.camera.height;
  far.depth.assign(static_cast<std::size_t>(far.width) * far.height, std::numeric_limits<float>::infinity());
  for (std::size_t i = 0; i < truth.size(); ++i) {
    const SimulatedPhoto sp = renderer.Render(truth[i], static_cast<int>(i));
    Photo p = PhotoFromImage(sp.image, PhotoOptions{}, sp.light.photo_path);
    cv::Mat linear = p.rgb.clone();
    DrawChromeSphere(*scene.effects.chrome_sphere, second, cap.camera, cap.camera.LightDirWorldFromRti(truth[i]),
                     Eigen::Vector3d::Ones(), far, &linear);
    cv::Mat clipped;
    cv::min(linear, 1.0, clipped);
    cv::Mat bgr;
    cv::cvtColor(clipped, bgr, cv::COLOR_RGB2BGR);
    bgr.convertTo(bgr, CV_16UC3, 65535.0);
    photos.push_back(PhotoFromImage(bgr, PhotoOptions{}, sp.light.photo_path));
    names.push_back(sp.light.photo_path);
  }
  LightCalibrationOptions o;
  o.sphere.max_spheres = 2;
  std::string failure;
  const auto cal = CalibrateLights(photos, names, &cap.camera, o, &failure);
  ASSERT_TRUE(cal) << failure;
  ASSERT_EQ(cal->spheres.size(), 2u);
  std::cout << FormatLightTable(*cal, &truth);
  for (std::size_t i = 0; i < truth.size(); ++i) {
    const auto& p = cal->photos[i];
    ASSERT_TRUE(p.light_dir_rti);
    EXPECT_TRUE(p.usable) << p.flags;
    EXPECT_LT(p.disagreement_deg, 1.5);
    EXPECT_LT(AngleDeg(*p.light_dir_rti, truth[i]), 1.0);
  }
  // A sphere placed wrongly (as if it had been moved): the disagreement is flagged.
  LightCalibrationOptions moved = o;
  moved.manual_spheres = {cal->spheres[0].circle, cal->spheres[1].circle};
  moved.manual_spheres[1].center_px += Eigen::Vector2d(6, 0);
  const auto bad = CalibrateLights(photos, names, &cap.camera, moved, &failure);
  ASSERT_TRUE(bad);
  bool flagged = false;
  for (const auto& p : bad->photos) flagged = flagged || p.flags.find("spheres disagree") != std::string::npos;
  EXPECT_TRUE(flagged);
}

TEST(LightCalibration, NoSphereIsAnExpectedFailureWithAReason) {
  std::vector<Photo> photos(2);
  for (auto& p : photos) {
    p.rgb = cv::Mat(120, 160, CV_32FC3, cv::Scalar(0.2, 0.2, 0.2));
    p.unusable = cv::Mat::zeros(120, 160, CV_8U);
  }
  std::string failure;
  const auto cal = CalibrateLights(photos, {"a.png", "b.png"}, nullptr, LightCalibrationOptions{}, &failure);
  EXPECT_FALSE(cal);
  EXPECT_NE(failure.find("no chrome sphere found"), std::string::npos) << failure;
}

TEST(LightCalibration, BadInputIsNamed) {
  std::vector<Photo> photos(2);
  photos[0].rgb = cv::Mat(120, 160, CV_32FC3, cv::Scalar(0.2, 0.2, 0.2));
  photos[1].rgb = cv::Mat(100, 160, CV_32FC3, cv::Scalar(0.2, 0.2, 0.2));
  std::string failure;
  try {
    CalibrateLights(photos, {"a.png", "b.png"}, nullptr, LightCalibrationOptions{}, &failure);
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("b.png"), std::string::npos) << e.what();
  }
  LightCalibrationOptions o;
  o.manual_spheres.push_back({Eigen::Vector2d(NAN, 0), 10});
  EXPECT_THROW(o.Check(), InputError);
}

TEST(LightCalibration, OverrideTypesADirectionIn) {
  LightCalibration cal;
  PhotoLightResult p;
  p.photo = "dir/a.png";
  p.flags = "several_highlights";
  cal.photos = {p};
  OverrideLightDirection(&cal, "a.png", Eigen::Vector3d(0, 3, 4));
  ASSERT_TRUE(cal.photos[0].light_dir_rti);
  EXPECT_LT((*cal.photos[0].light_dir_rti - Eigen::Vector3d(0, 0.6, 0.8)).norm(), 1e-12);
  EXPECT_TRUE(cal.photos[0].usable);
  EXPECT_EQ(cal.photos[0].flags, "given (was: several_highlights)");
  EXPECT_THROW(OverrideLightDirection(&cal, "b.png", Eigen::Vector3d(0, 0, 1)), InputError);
  EXPECT_THROW(OverrideLightDirection(&cal, "a.png", Eigen::Vector3d(0, 0, -1)), InputError);
  EXPECT_THROW(OverrideLightDirection(&cal, "a.png", Eigen::Vector3d(NAN, 0, 1)), InputError);
}

TEST(LightCalibration, ReadDirectionListChecksItsInput) {
  glint::testing::TempDir tmp;
  glint::testing::WriteTextFile(tmp.File("ok.txt"), "2\n0 0 2\n1 0 0\n");
  const auto d = ReadDirectionList(tmp.File("ok.txt"));
  ASSERT_EQ(d.size(), 2u);
  EXPECT_NEAR(d[0].z(), 1.0, 1e-12);
  glint::testing::WriteTextFile(tmp.File("short.txt"), "3\n0 0 1\n1 0 0\n");
  EXPECT_THROW(ReadDirectionList(tmp.File("short.txt")), InputError);
  glint::testing::WriteTextFile(tmp.File("bad.txt"), "1\n0 zero 1\n");
  try {
    ReadDirectionList(tmp.File("bad.txt"));
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.txt:2"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace glint
