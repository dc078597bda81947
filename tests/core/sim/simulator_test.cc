// Tests of core/sim/simulator.h: light patterns, automatic framing, Simulate (each
// effect changes the photos only when the scene lists it, and as stated) and
// WriteCapture. Small images (128 x 128, icosphere subdivisions 3) keep it fast.
#include "core/sim/simulator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <set>

#include "core/fit/model_io.h"
#include "core/lights/lp_file.h"
#include "core/mesh/mesh_io.h"
#include "core/photo/photo.h"
#include "core/render/renderer.h"
#include "core/sim/builtin_meshes.h"
#include "core/util/color.h"
#include "core/util/error.h"
#include "tests/core/test_helpers.h"

namespace glint {
namespace {

namespace fs = std::filesystem;

constexpr double kCode16 = 1.0 / 65535.0;

// A unit sphere, uniform default material, 128 x 128, the given RTI light list, no effects.
Scene BaseScene(std::vector<Eigen::Vector3d> lights = {Eigen::Vector3d(0, 0, 1),
                                                        Eigen::Vector3d(0.6, 0.3, 0.74).normalized()}) {
  Scene s;
  s.mesh.builtin = BuiltinMesh::kSphere;
  s.mesh.subdivisions = 3;
  s.camera.width = s.camera.height = 128;
  s.lights.pattern = LightPattern::kList;
  s.lights.directions = std::move(lights);
  return s;
}

// Linear RGB of a stored photo, read as a file would be.
cv::Mat Linear(const SimulatedPhoto& p) {
  PhotoOptions o;
  o.encoding = PhotoEncoding::kLinear;
  return PhotoFromImage(p.image, o, p.light.photo_path).rgb;
}

cv::Vec3f At(const cv::Mat& rgb, int x, int y) { return rgb.at<cv::Vec3f>(y, x); }

GBuffer Coverage(const SimulatedCapture& cap) { return RenderCameraGBuffer(cap.mesh, cap.camera); }

double MaxValue(const cv::Mat& m) {
  double lo, hi;
  cv::minMaxLoc(m.reshape(1), &lo, &hi);
  return hi;
}

// --- SceneLightDirections ------------------------------------------------------------

void ExpectUnitWithinElevations(const std::vector<Eigen::Vector3d>& dirs, double min_deg, double max_deg) {
  for (const auto& d : dirs) {
    EXPECT_NEAR(d.norm(), 1.0, 1e-12);
    const double elev = std::asin(std::clamp(d.z(), -1.0, 1.0)) * 180 / M_PI;
    EXPECT_GE(elev, min_deg - 1e-9) << d.transpose();
    EXPECT_LE(elev, max_deg + 1e-9) << d.transpose();
  }
}

TEST(SceneLightDirections, SpiralCountElevationsAndSpread) {
  LightsSpec spec;
  spec.pattern = LightPattern::kSpiral;
  spec.count = 40;
  spec.min_elevation_deg = 20;
  spec.max_elevation_deg = 70;
  const auto dirs = SceneLightDirections(spec, 1);
  ASSERT_EQ(dirs.size(), 40u);
  ExpectUnitWithinElevations(dirs, 20, 70);
  // Distinct directions spread over every azimuth quadrant; seed-independent.
  int quadrant[4] = {0, 0, 0, 0};
  for (const auto& d : dirs) ++quadrant[(d.x() >= 0 ? 0 : 1) + (d.y() >= 0 ? 0 : 2)];
  for (int q : quadrant) EXPECT_GE(q, 6);
  double min_sep = 10;
  for (std::size_t i = 0; i < dirs.size(); ++i)
    for (std::size_t j = i + 1; j < dirs.size(); ++j) min_sep = std::min(min_sep, (dirs[i] - dirs[j]).norm());
  EXPECT_GT(min_sep, 0.1);
  EXPECT_EQ(SceneLightDirections(spec, 99), dirs);
  // Default limits: up to the zenith.
  spec = LightsSpec{};
  spec.count = 7;
  const auto def = SceneLightDirections(spec, 1);
  EXPECT_EQ(def.size(), 7u);
  ExpectUnitWithinElevations(def, 15, 90);
}

TEST(SceneLightDirections, RandomIsReproducibleWithTheSeed) {
  LightsSpec spec;
  spec.pattern = LightPattern::kRandom;
  spec.count = 25;
  spec.min_elevation_deg = 30;
  spec.max_elevation_deg = 60;
  const auto a = SceneLightDirections(spec, 5), b = SceneLightDirections(spec, 5), c = SceneLightDirections(spec, 6);
  ASSERT_EQ(a.size(), 25u);
  ExpectUnitWithinElevations(a, 30, 60);
  ExpectUnitWithinElevations(c, 30, 60);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
}

TEST(SceneLightDirections, ListIsNormalisedAndValidated) {
  LightsSpec spec;
  spec.pattern = LightPattern::kList;
  spec.directions = {Eigen::Vector3d(0, 0, 2), Eigen::Vector3d(3, 0, 4)};
  const auto d = SceneLightDirections(spec, 1);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_TRUE(d[0].isApprox(Eigen::Vector3d(0, 0, 1)));
  EXPECT_TRUE(d[1].isApprox(Eigen::Vector3d(0.6, 0, 0.8)));
  spec.directions = {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0.5, 0, -0.5)};
  EXPECT_THROW(SceneLightDirections(spec, 1), InputError);
  spec.directions = {Eigen::Vector3d::Zero()};
  EXPECT_THROW(SceneLightDirections(spec, 1), InputError);
}

// --- FrameMesh ------------------------------------------------------------------------

// Every vertex projects inside the image with a margin, and the mesh spans much of it.
void ExpectFramed(const Mesh& m, const Camera& cam) {
  double lo_x = 1e9, hi_x = -1e9;
  for (const auto& p : m.positions) {
    const auto px = cam.ImgFromCam(cam.CamFromWorld(p.cast<double>()));
    ASSERT_TRUE(px.has_value());
    EXPECT_TRUE(cam.InImage(*px, 2)) << px->transpose();
    lo_x = std::min(lo_x, px->x());
    hi_x = std::max(hi_x, px->x());
  }
  EXPECT_GT(hi_x - lo_x, 0.7 * std::min(cam.width, cam.height));
}

TEST(FrameMesh, PinholeAndOrthographicFitTheMeshInTheImage) {
  MeshSpec ms;
  ms.subdivisions = 2;
  ms.radius = 2.0;
  const Mesh m = BuildSceneMesh(ms);
  CameraSpec cs;
  cs.width = 160;
  cs.height = 120;
  const Camera pin = FrameMesh(m, cs);
  ASSERT_NO_THROW(pin.Check());
  EXPECT_EQ(pin.model, CameraModel::kPinhole);
  EXPECT_EQ(pin.width, 160);
  EXPECT_EQ(pin.height, 120);
  EXPECT_NEAR(pin.fx, 80 / std::tan(15 * M_PI / 180), 1e-9);
  // Looking down -z of the world with +y up: RTI (0, 0, 1) is world +z, RTI +y is world +y.
  EXPECT_TRUE(pin.LightDirWorldFromRti(Eigen::Vector3d::UnitZ()).isApprox(Eigen::Vector3d::UnitZ(), 1e-9));
  EXPECT_TRUE(pin.LightDirWorldFromRti(Eigen::Vector3d::UnitY()).isApprox(Eigen::Vector3d::UnitY(), 1e-9));
  ExpectFramed(m, pin);
  cs.orthographic = true;
  const Camera ortho = FrameMesh(m, cs);
  ASSERT_NO_THROW(ortho.Check());
  EXPECT_EQ(ortho.model, CameraModel::kOrthographic);
  EXPECT_NEAR(ortho.pixels_per_unit, 120 / (2 * 2.0 * 1.15), 1e-6);
  ExpectFramed(m, ortho);
  // An explicit camera is used as given.
  CameraSpec explicit_spec;
  explicit_spec.camera = LookAtCamera({1, 2, 9}, {0, 0, 0}, {0, 1, 0}, 64, 48, 40);
  const Camera e = FrameMesh(m, explicit_spec);
  EXPECT_EQ(e.cam_from_world, explicit_spec.camera->cam_from_world);
  EXPECT_EQ(e.width, 64);
}

// --- Simulate: the plain capture --------------------------------------------------------

TEST(Simulate, PhotosLightsTruthAndProgress) {
  Scene s = BaseScene();
  s.lights.pattern = LightPattern::kSpiral;
  s.lights.count = 5;
  s.lights.intensity = 0.8;
  s.lights.color = Eigen::Vector3d(1.0, 0.9, 0.8);
  std::vector<std::pair<int, int>> calls;
  const SimulatedCapture cap = Simulate(s, [&](int done, int total) { calls.emplace_back(done, total); });
  EXPECT_EQ(cap.mesh.NumVertices(), 642);
  ASSERT_EQ(cap.truth.size(), 642u);
  ASSERT_EQ(cap.photos.size(), 5u);
  ASSERT_EQ(calls.size(), 5u);
  const auto dirs = SceneLightDirections(s.lights, s.seed);
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(calls[i], std::make_pair(i + 1, 5));
    const SimulatedPhoto& p = cap.photos[i];
    EXPECT_EQ(p.light.photo_path, "photos/000" + std::to_string(i) + ".png");
    EXPECT_TRUE(p.light.dir_rti.isApprox(dirs[i]));
    EXPECT_DOUBLE_EQ(p.light.intensity, 0.8);
    EXPECT_EQ(p.light.color, s.lights.color);
    EXPECT_EQ(p.image.type(), CV_16UC3);  // 16-bit linear without `quantization`
    EXPECT_EQ(p.image.cols, 128);
    EXPECT_EQ(p.image.rows, 128);
    EXPECT_GT(MaxValue(Linear(p)), 0.05) << "photo " << i << " is black";
  }
  EXPECT_FALSE(cap.chrome_sphere.has_value());
  EXPECT_FALSE(cap.color_checker.has_value());
  // Deterministic.
  const SimulatedCapture again = Simulate(s);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(cv::norm(cap.photos[i].image, again.photos[i].image, cv::NORM_INF), 0.0);
}

TEST(Simulate, RejectsABadScene) {
  Scene s = BaseScene();
  s.camera.width = 2;
  EXPECT_THROW(Simulate(s), InputError);
}

TEST(Simulate, WithoutSpecularTheTruthHasNoLobeAndNoPixelExceedsTheDiffuseMaximum) {
  Scene s = BaseScene();
  const double max_albedo = s.material.uniform.Albedo().maxCoeff();
  const SimulatedCapture cap = Simulate(s);
  for (const auto& p : cap.truth) {
    EXPECT_EQ(p.ks, 0.0);
    EXPECT_EQ(p.shininess, kMinShininess);
    EXPECT_DOUBLE_EQ(p.kd, s.material.uniform.kd);
  }
  for (const auto& p : cap.photos) EXPECT_LE(MaxValue(Linear(p)), max_albedo + kCode16);

  s.effects.specular = SpecularEffect{};
  const SimulatedCapture spec = Simulate(s);
  for (const auto& p : spec.truth) {
    EXPECT_DOUBLE_EQ(p.ks, s.material.uniform.ks);
    EXPECT_DOUBLE_EQ(p.shininess, s.material.uniform.shininess);
  }
  // The frontal light's highlight sits near the centre of the sphere.
  EXPECT_GT(MaxValue(Linear(spec.photos[0])), max_albedo + 0.1);
}

TEST(Simulate, CastShadowsOnlyWhenListed) {
  Scene s = BaseScene({Eigen::Vector3d(0.9, 0.2, 0.3).normalized()});
  s.mesh.builtin = BuiltinMesh::kConcave;
  s.mesh.subdivisions = 3;
  const cv::Mat plain = Linear(Simulate(s).photos[0]);
  s.effects.cast_shadows = CastShadowsEffect{};
  const cv::Mat shadowed = Linear(Simulate(s).photos[0]);
  int darker = 0;
  for (int y = 0; y < 128; ++y)
    for (int x = 0; x < 128; ++x)
      for (int c = 0; c < 3; ++c) {
        const float a = At(plain, x, y)[c], b = At(shadowed, x, y)[c];
        EXPECT_LE(b, a + kCode16) << x << "," << y;
        if (c == 0 && b < 0.5 * a - 0.01) ++darker;
      }
  EXPECT_GT(darker, 50) << "the ridge and the dent cast no shadow";
}

TEST(Simulate, NoSeedDependenceWithoutRandomEffects) {
  Scene s = BaseScene();
  s.effects.specular = SpecularEffect{};
  s.effects.cast_shadows = CastShadowsEffect{};
  const SimulatedCapture a = Simulate(s);
  s.seed = 12345;
  const SimulatedCapture b = Simulate(s);
  for (std::size_t i = 0; i < a.photos.size(); ++i)
    EXPECT_EQ(cv::norm(a.photos[i].image, b.photos[i].image, cv::NORM_INF), 0.0) << "photo " << i;
}

// --- Simulate: sensor effects ------------------------------------------------------------

TEST(Simulate, SensorNoiseHasTheStatedSigma) {
  Scene s = BaseScene({Eigen::Vector3d(0, 0, 1)});
  s.camera.margin = 0.6;  // the sphere fills the frame: every pixel is lit
  const cv::Mat clean = Linear(Simulate(s).photos[0]);
  s.effects.sensor_noise = SensorNoiseEffect{0.015, 0.0};
  const cv::Mat noisy = Linear(Simulate(s).photos[0]);
  double sum = 0, sum2 = 0;
  int n = 0;
  for (int y = 0; y < 128; ++y)
    for (int x = 0; x < 128; ++x) {
      const float c = At(clean, x, y)[1];
      if (c < 0.1f || c > 0.9f) continue;  // away from clipping
      const double d = At(noisy, x, y)[1] - c;
      sum += d;
      sum2 += d * d;
      ++n;
    }
  ASSERT_GT(n, 5000);
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(sd, 0.015, 0.015 * 0.06);
  EXPECT_NEAR(mean, 0.0, 0.001);
  // Another seed gives other noise of the same size.
  s.seed = 2;
  const cv::Mat other = Linear(Simulate(s).photos[0]);
  EXPECT_GT(cv::norm(other, noisy, cv::NORM_INF), 0.01);
}

TEST(Simulate, QuantizationEightAndTwelveBits) {
  Scene s = BaseScene();
  const SimulatedCapture lin16 = Simulate(s);
  s.effects.quantization = QuantizationEffect{8, true};
  const SimulatedCapture srgb8 = Simulate(s);
  s.effects.quantization = QuantizationEffect{12, true};
  const SimulatedCapture q12 = Simulate(s);
  for (std::size_t i = 0; i < lin16.photos.size(); ++i) {
    const cv::Mat& a = lin16.photos[i].image;
    const cv::Mat& b = srgb8.photos[i].image;
    const cv::Mat& c = q12.photos[i].image;
    ASSERT_EQ(a.type(), CV_16UC3);
    ASSERT_EQ(b.type(), CV_8UC3);
    ASSERT_EQ(c.type(), CV_16UC3);
    std::set<int> levels;
    for (int y = 0; y < 128; ++y)
      for (int x = 0; x < 128; ++x)
        for (int ch = 0; ch < 3; ++ch) {
          const double v = a.at<cv::Vec3w>(y, x)[ch] / 65535.0;
          ASSERT_NEAR(b.at<cv::Vec3b>(y, x)[ch] / 255.0, LinearToSrgb(v), 0.5 / 255 + 1e-3);
          const int code = c.at<cv::Vec3w>(y, x)[ch];
          const double k = code * 4095.0 / 65535.0;
          ASSERT_NEAR(k, std::round(k), 0.04) << "code " << code;
          ASSERT_NEAR(code / 65535.0, v, 0.5 / 4095 + 1e-4);
          levels.insert(code);
        }
    EXPECT_GT(levels.size(), 200u);
  }
}

TEST(Simulate, SaturationClipsAndTheLightsCarryTheExposure) {
  Scene s = BaseScene();
  const SimulatedCapture base = Simulate(s);
  s.effects.saturation = SaturationEffect{3.0};
  const SimulatedCapture sat = Simulate(s);
  for (std::size_t i = 0; i < base.photos.size(); ++i) {
    EXPECT_DOUBLE_EQ(base.photos[i].light.intensity, 1.0);
    EXPECT_DOUBLE_EQ(sat.photos[i].light.intensity, 3.0);
    const cv::Mat& a = base.photos[i].image;
    const cv::Mat& b = sat.photos[i].image;
    int clipped_base = 0, clipped_sat = 0;
    for (int y = 0; y < 128; ++y)
      for (int x = 0; x < 128; ++x)
        for (int ch = 0; ch < 3; ++ch) {
          clipped_base += a.at<cv::Vec3w>(y, x)[ch] == 65535;
          clipped_sat += b.at<cv::Vec3w>(y, x)[ch] == 65535;
          const double want = std::min(1.0, 3.0 * a.at<cv::Vec3w>(y, x)[ch] / 65535.0);
          ASSERT_NEAR(b.at<cv::Vec3w>(y, x)[ch] / 65535.0, want, 3.5 * kCode16);
        }
    EXPECT_EQ(clipped_base, 0);
    EXPECT_GT(clipped_sat, 100);
  }
}

TEST(Simulate, AmbientLiftsEveryMeshPixelByAmbientTimesAlbedo) {
  Scene s = BaseScene({Eigen::Vector3d(0.95, 0, 0.31).normalized()});  // a side light: half the sphere dark
  s.effects.cast_shadows = CastShadowsEffect{};
  const SimulatedCapture base = Simulate(s);
  s.effects.ambient = AmbientEffect{Eigen::Vector3d(0.05, 0.04, 0.03)};
  const SimulatedCapture amb = Simulate(s);
  const cv::Mat a = Linear(base.photos[0]), b = Linear(amb.photos[0]);
  const GBuffer g = Coverage(base);
  const Eigen::Vector3d lift = s.effects.ambient->rgb.cwiseProduct(s.material.uniform.Albedo());
  int dark_lifted = 0;
  for (int y = 0; y < 128; ++y)
    for (int x = 0; x < 128; ++x)
      for (int c = 0; c < 3; ++c) {
        const double d = At(b, x, y)[c] - At(a, x, y)[c];
        if (g.Covered(x, y)) {
          ASSERT_NEAR(d, lift[c], 1.5 * kCode16) << x << "," << y;
          if (c == 0 && At(a, x, y)[0] == 0.0f) ++dark_lifted;
        } else {
          ASSERT_EQ(d, 0.0) << "background at " << x << "," << y;
        }
      }
  EXPECT_GT(dark_lifted, 500);
}

TEST(Simulate, VignettingDarkensTheCornersQuadratically) {
  Scene s = BaseScene({Eigen::Vector3d(0, 0, 1)});
  s.camera.margin = 0.6;
  const cv::Mat a = Linear(Simulate(s).photos[0]);
  s.effects.vignetting = VignettingEffect{0.4};
  const cv::Mat b = Linear(Simulate(s).photos[0]);
  const double c = 63.5, r2c = 2 * c * c;
  for (int y = 0; y < 128; y += 3)
    for (int x = 0; x < 128; x += 3) {
      ASSERT_GT(At(a, x, y)[0], 0.05f) << "the sphere should fill the frame";
      const double r2 = ((x - c) * (x - c) + (y - c) * (y - c)) / r2c;
      EXPECT_NEAR(At(b, x, y)[0] / At(a, x, y)[0], 1 - 0.4 * r2, 1e-3) << x << "," << y;
    }
  EXPECT_LT(At(b, 0, 0)[0], 0.62 * At(a, 0, 0)[0]);
  EXPECT_NEAR(At(b, 64, 64)[0], At(a, 64, 64)[0], 1e-4);
}

TEST(Simulate, ColorCastScalesChannels) {
  Scene s = BaseScene();
  const SimulatedCapture base = Simulate(s);
  const Eigen::Vector3d gain(1.1, 1.0, 0.7);
  s.effects.color_cast = ColorCastEffect{gain};
  const SimulatedCapture cast = Simulate(s);
  const cv::Mat a = Linear(base.photos[1]), b = Linear(cast.photos[1]);
  int n = 0;
  for (int y = 0; y < 128; ++y)
    for (int x = 0; x < 128; ++x) {
      if (At(a, x, y)[2] < 0.05f) continue;
      ++n;
      for (int ch = 0; ch < 3; ++ch) ASSERT_NEAR(At(b, x, y)[ch] / At(a, x, y)[ch], gain[ch], 2e-3) << x << "," << y;
    }
  EXPECT_GT(n, 1000);
}

// --- Simulate: scene effects -------------------------------------------------------------

TEST(Simulate, LightFalloffBrightensTheSideNearerTheLight) {
  Scene s = BaseScene({Eigen::Vector3d(0.8, 0, 0.6)});  // from the right (+x, world +x)
  const cv::Mat a = Linear(Simulate(s).photos[0]);
  s.effects.light_falloff = LightFalloffEffect{4.0};
  const cv::Mat b = Linear(Simulate(s).photos[0]);
  double near_sum = 0, far_sum = 0, near_max = 0;
  int near_n = 0, far_n = 0;
  for (int y = 0; y < 128; ++y)
    for (int x = 0; x < 128; ++x) {
      if (At(a, x, y)[0] < 0.05f || At(b, x, y)[0] < 0.05f) continue;
      const double ratio = At(b, x, y)[0] / At(a, x, y)[0];
      if (x > 84) {
        near_sum += ratio;
        ++near_n;
        near_max = std::max(near_max, ratio);
      } else if (x < 64) {
        far_sum += ratio;
        ++far_n;
      }
    }
  ASSERT_GT(near_n, 100);
  ASSERT_GT(far_n, 100);
  EXPECT_GT(near_sum / near_n, 1.2);
  EXPECT_LT(far_sum / far_n, near_sum / near_n - 0.2);
  EXPECT_GT(near_max, 1.5);   // (4 / 3)^2 = 1.78 at the point nearest the light
  EXPECT_LT(near_max, 1.85);
}

TEST(Simulate, MisalignmentMovesTheRendersButNotTheReportedCamera) {
  Scene s = BaseScene();
  s.effects.specular = SpecularEffect{};
  const SimulatedCapture a = Simulate(s);
  s.effects.misalignment = MisalignmentEffect{0.5, 0.005};
  const SimulatedCapture b = Simulate(s);
  EXPECT_EQ(b.camera.cam_from_world, a.camera.cam_from_world);
  EXPECT_EQ(b.camera.fx, a.camera.fx);
  EXPECT_EQ(b.camera.cx, a.camera.cx);
  for (std::size_t i = 0; i < a.photos.size(); ++i) {
    const cv::Mat x = Linear(a.photos[i]), y = Linear(b.photos[i]);
    int changed = 0;
    for (int r = 0; r < 128; ++r)
      for (int c = 0; c < 128; ++c) changed += std::abs(At(x, c, r)[1] - At(y, c, r)[1]) > 0.01f;
    EXPECT_GT(changed, 100) << "photo " << i;
  }
  // Each photo gets its own jitter: the two silhouettes differ from each other's shift.
  const cv::Mat d0 = Linear(b.photos[0]) - Linear(a.photos[0]);
  const cv::Mat d1 = Linear(b.photos[1]) - Linear(a.photos[1]);
  EXPECT_GT(cv::norm(d0, d1, cv::NORM_L1), 1.0);
}

TEST(Simulate, ChromeSphereHighlightWhereTheMirrorFormulaPredicts) {
  Scene s = BaseScene({Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0.5, 0.4, 0.77).normalized(),
                       Eigen::Vector3d(-0.3, -0.5, 0.81).normalized(), Eigen::Vector3d(0.7, -0.2, 0.68).normalized()});
  s.camera.width = s.camera.height = 160;
  ChromeSphereEffect fx;
  fx.radius = 0.3;
  fx.center = Eigen::Vector3d(-0.35, -0.3, 1.4);
  fx.light_angular_radius_deg = 2.0;
  fx.highlight = 0.8;  // below full scale, so the brightest pixel is not a clipped plateau
  s.effects.chrome_sphere = fx;
  const SimulatedCapture cap = Simulate(s);
  ASSERT_TRUE(cap.chrome_sphere.has_value());
  const ChromeSphereTruth& t = *cap.chrome_sphere;
  EXPECT_EQ(t.center_world, *fx.center);
  EXPECT_DOUBLE_EQ(t.radius, 0.3);
  const Eigen::Vector2d c_px = *cap.camera.ImgFromCam(cap.camera.CamFromWorld(t.center_world));
  EXPECT_LT((c_px - t.center_px).norm(), 1e-9);
  const Eigen::Vector3d eye = cap.camera.CenterWorld();
  // The disc's radius: the silhouette's tangent ray from the eye.
  const double dist = (t.center_world - eye).norm();
  EXPECT_NEAR(t.radius_px, cap.camera.fx * std::tan(std::asin(t.radius / dist)), 0.05 * t.radius_px);
  for (const auto& photo : cap.photos) {
    const Eigen::Vector3d l = cap.camera.LightDirWorldFromRti(photo.light.dir_rti);
    Eigen::Vector3d n = (l + (eye - t.center_world).normalized()).normalized();
    for (int i = 0; i < 50; ++i) n = (l + (eye - (t.center_world + t.radius * n)).normalized()).normalized();
    const Eigen::Vector2d want = *cap.camera.ImgFromCam(cap.camera.CamFromWorld(t.center_world + t.radius * n));
    const cv::Mat img = Linear(photo);
    double best = -1;
    Eigen::Vector2d got(-1, -1);
    for (int y = 0; y < 160; ++y)
      for (int x = 0; x < 160; ++x) {
        if ((Eigen::Vector2d(x, y) - t.center_px).norm() > 0.95 * t.radius_px) continue;
        const cv::Vec3f v = At(img, x, y);
        if (v[0] + v[1] + v[2] > best) {
          best = v[0] + v[1] + v[2];
          got = Eigen::Vector2d(x, y);
        }
      }
    EXPECT_LT((got - want).norm(), 1.5) << "light " << photo.light.dir_rti.transpose() << ": brightest "
                                        << got.transpose() << ", predicted " << want.transpose();
    EXPECT_GT(best, 3 * 0.3) << "no highlight";
  }
}

TEST(Simulate, ColorCheckerPatchesAreAlbedoTimesCosineTimesLight) {
  Scene s = BaseScene({Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0.4, 0.3, 0.87).normalized()});
  s.lights.intensity = 0.9;
  s.lights.color = Eigen::Vector3d(1.0, 0.95, 0.9);
  ColorCheckerEffect fx;
  fx.width = 0.6;
  fx.center = Eigen::Vector3d(0.45, -0.5, 1.2);
  s.effects.color_checker = fx;
  const SimulatedCapture cap = Simulate(s);
  ASSERT_TRUE(cap.color_checker.has_value());
  const ColorCheckerTruth& t = *cap.color_checker;
  EXPECT_DOUBLE_EQ(t.width, 0.6);
  EXPECT_DOUBLE_EQ(t.height, 0.4);
  const Eigen::Vector3d to_cam = (cap.camera.CenterWorld() - t.center_world).normalized();
  for (const auto& photo : cap.photos) {
    const Eigen::Vector3d l = cap.camera.LightDirWorldFromRti(photo.light.dir_rti);
    const double nl = -cap.camera.RotationCamFromWorld().row(2).dot(l);  // chart normal: towards the camera
    ASSERT_GT(nl, 0.8);
    (void)to_cam;
    const cv::Mat img = Linear(photo);
    for (int row = 0; row < 4; ++row)
      for (int col = 0; col < 6; ++col) {
        const double u = (col + 0.5) / 6.0, v = (row + 0.5) / 4.0;
        const Eigen::Vector2d top = (1 - u) * t.corners_px[0] + u * t.corners_px[1];
        const Eigen::Vector2d bottom = (1 - u) * t.corners_px[3] + u * t.corners_px[2];
        const Eigen::Vector2d px = (1 - v) * top + v * bottom;
        ASSERT_TRUE(cap.camera.InImage(px, 1)) << px.transpose();
        const cv::Vec3f got = At(img, static_cast<int>(std::lround(px.x())), static_cast<int>(std::lround(px.y())));
        const Eigen::Vector3d want = t.patch_linear_rgb[row * 6 + col].cwiseProduct(photo.light.Rgb()) * nl;
        for (int ch = 0; ch < 3; ++ch)
          EXPECT_NEAR(got[ch], want[ch], 0.02 * want[ch] + 2 * kCode16)
              << "patch " << row * 6 + col << " channel " << ch << " light " << photo.light.dir_rti.transpose();
      }
  }
}

TEST(Simulate, CalibrationObjectsOnlyWhenListed) {
  Scene s = BaseScene();
  const SimulatedCapture plain = Simulate(s);
  EXPECT_FALSE(plain.chrome_sphere.has_value());
  EXPECT_FALSE(plain.color_checker.has_value());
  s.effects.chrome_sphere = ChromeSphereEffect{};
  s.effects.color_checker = ColorCheckerEffect{};
  const SimulatedCapture both = Simulate(s);
  ASSERT_TRUE(both.chrome_sphere.has_value());
  ASSERT_TRUE(both.color_checker.has_value());
  // Default placement: both inside the image, in its lower corners, clear of each other.
  const ChromeSphereTruth& cs = *both.chrome_sphere;
  const int w = both.camera.width, h = both.camera.height;
  EXPECT_NEAR(cs.radius_px, 0.09 * std::min(w, h), 0.02 * std::min(w, h));
  EXPECT_GT(cs.center_px.x() - cs.radius_px, 0);
  EXPECT_LT(cs.center_px.y() + cs.radius_px, h);
  EXPECT_GT(cs.center_px.y(), 0.5 * h);
  for (const auto& c : both.color_checker->corners_px) {
    EXPECT_GT(c.x(), cs.center_px.x() + cs.radius_px);
    EXPECT_LT(c.x(), w);
    EXPECT_GT(c.y(), 0.5 * h);
    EXPECT_LT(c.y(), h);
  }
  // In front of the whole object, so the mesh never hides them.
  for (const auto& p : both.mesh.positions)
    EXPECT_LT(both.camera.CamFromWorld(cs.center_world).z(), both.camera.CamFromWorld(p.cast<double>()).z());
  EXPECT_GT(cv::norm(Linear(plain.photos[0]), Linear(both.photos[0]), cv::NORM_L1), 1.0);
}

// --- WriteCapture ----------------------------------------------------------------------

TEST(WriteCapture, WritesPhotosLightsMeshAndTruth) {
  Scene s = BaseScene();
  s.mesh.subdivisions = 2;
  s.camera.width = s.camera.height = 64;
  s.effects.specular = SpecularEffect{};
  s.material.kind = MaterialKind::kPatches;
  s.material.patches = {PhongParams::FromAlbedo({0.5, 0.3, 0.2}, 0.4, 30),
                        PhongParams::FromAlbedo({0.2, 0.3, 0.5}, 0.1, 300)};
  s.material.bands = 2;
  const SimulatedCapture cap = Simulate(s);
  glint::testing::TempDir tmp;
  const std::string dir = (tmp.path() / "capture" / "nested").string();
  WriteCapture(cap, dir);
  for (const char* f : {"lights.lp", "mesh.ply", "truth.ply", "photos"})
    EXPECT_TRUE(fs::exists(fs::path(dir) / f)) << f;
  const auto lights = ReadLpFile((fs::path(dir) / "lights.lp").string());
  ASSERT_EQ(lights.size(), cap.photos.size());
  for (std::size_t i = 0; i < lights.size(); ++i) {
    EXPECT_TRUE(fs::equivalent(lights[i].photo_path, fs::path(dir) / cap.photos[i].light.photo_path));
    EXPECT_TRUE(lights[i].dir_rti.isApprox(cap.photos[i].light.dir_rti, 1e-7));
    const Photo photo = LoadPhoto(lights[i].photo_path);
    EXPECT_EQ(photo.bit_depth, 16);
    EXPECT_EQ(cv::norm(photo.rgb, Linear(cap.photos[i]), cv::NORM_INF), 0.0) << "photo " << i;
  }
  const Mesh mesh = ReadMesh((fs::path(dir) / "mesh.ply").string());
  EXPECT_EQ(mesh.NumVertices(), cap.mesh.NumVertices());
  EXPECT_EQ(mesh.NumFaces(), cap.mesh.NumFaces());
  const ModelFile truth = ReadModelPly((fs::path(dir) / "truth.ply").string());
  ASSERT_EQ(truth.model.size(), cap.truth.size());
  std::set<double> ks_values;
  for (std::size_t i = 0; i < cap.truth.size(); ++i) {
    const PhongParams& a = truth.model[i].params;
    const PhongParams& b = cap.truth[i];
    EXPECT_NEAR(a.kd, b.kd, 1e-6);
    EXPECT_NEAR(a.ks, b.ks, 1e-6);
    EXPECT_NEAR(a.shininess, b.shininess, 1e-3);
    EXPECT_TRUE(a.color.isApprox(b.color, 1e-6));
    ks_values.insert(std::round(a.ks * 100));
  }
  EXPECT_EQ(ks_values.size(), 2u);  // both bands made it to the file
}

TEST(WriteCapture, UnwritableFolderIsInputError) {
  Scene s = BaseScene({Eigen::Vector3d(0, 0, 1)});
  s.mesh.subdivisions = 1;
  s.camera.width = s.camera.height = 16;
  const SimulatedCapture cap = Simulate(s);
  glint::testing::TempDir tmp;
  const std::string file = tmp.File("a_file");
  glint::testing::WriteTextFile(file, "x");
  EXPECT_THROW(WriteCapture(cap, file + "/sub"), InputError);
}

}  // namespace
}  // namespace glint
