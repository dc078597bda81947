// The GL sampler (rasterised shadow and camera depth maps, per-vertex compute pass)
// against the CPU reference, glint::SamplePhoto and glint::ComputeVertexGeometry, on
// identical inputs. Runs wherever an EGL context can be made (Mesa llvmpipe on
// CPU-only machines); elsewhere every test reports a skip with the reason.
//
// Tolerance (per photo): flags identical for >= 99.5% of the vertices; every
// disagreement is one the float GPU path may decide differently, i.e. either a cast
// shadow decision at a shadow-map edge (the CPU's own margin, depth - texel - bias,
// within a tenth of a texel of zero on a tap, or the GL and CPU maps differ in coverage
// on a tap: a silhouette pixel centre on a triangle edge) or an angle within 1e-5 of a
// grazing / highlight threshold. Colours equal within 1e-5 (linear, full scale 1)
// where both call the sample usable; unusable samples are 0 on both.
#include "core/gpu/gl_sampler.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/fit/fitter.h"
#include "core/fit/sampler.h"
#include "core/gpu/gl_backend.h"
#include "core/model/phong.h"
#include "core/photo/photo.h"
#include "core/render/shadow_map.h"
#include "core/sim/simulator.h"
#include "tests/core/fit/near_lamp_scene.h"
#include "tests/core/fit/parity_scenes.h"
#include "tests/core/test_helpers.h"

namespace glint::gpu {
namespace {

GlSampler* Gl() {
  static std::string why;
  static std::unique_ptr<GlSampler> s = GlSampler::Create(nullptr, &why);
  return s.get();
}

#define REQUIRE_GL()                                                \
  do {                                                              \
    if (!Gl()) {                                                    \
      std::string why;                                              \
      GlSampler::Create(nullptr, &why);                             \
      GTEST_SKIP() << "no OpenGL 4.5 context through EGL: " << why; \
    }                                                               \
  } while (false)

double CosDeg(double d) { return std::cos(d * M_PI / 180.0); }

// Why a vertex's flags may differ between GL and CPU (see the file comment); "" when
// nothing explains it.
std::string Explain(const Mesh& mesh, const VertexGeometry& geom, const PhotoSamples& cpu, const ShadowMap* cpu_map,
                    const GBuffer& gl_map, const SamplerOptions& o, int v) {
  const Eigen::Vector3d& n = geom.normal_world[v];
  const Eigen::Vector3d l = cpu.LightDirAt(v);  // a near lamp's own direction at the vertex
  const double nl = n.dot(l);
  const double re = Reflect(l, n).dot(geom.view_dir_world[v]);
  if (std::abs(nl) < 1e-5 || std::abs(nl - CosDeg(o.grazing_light_deg)) < 1e-5) return "n.l at a threshold";
  if (std::abs(re - CosDeg(o.highlight_deg)) < 1e-5) return "r.e at the highlight threshold";
  if (!cpu_map) return "";
  const ShadowMapFrame& f = cpu_map->Frame();
  const Eigen::Vector3d q = f.LightSpace(mesh.positions[v].cast<double>());
  const double depth = q.z() - f.zmin + 1.0;
  const double bias = f.Bias(nl, o.shadow);
  const GBuffer& m = cpu_map->Map();
  // Both roundings of a coordinate near .5 are taps GL may use.
  for (int y = static_cast<int>(std::floor(q.y())) - 1; y <= static_cast<int>(std::ceil(q.y())) + 1; ++y)
    for (int x = static_cast<int>(std::floor(q.x())) - 1; x <= static_cast<int>(std::ceil(q.x())) + 1; ++x) {
      if (x < 0 || y < 0 || x >= m.width || y >= m.height) continue;
      const float c = m.DepthAt(x, y), g = gl_map.DepthAt(x, y);
      if (std::isinf(c) != std::isinf(g)) return "coverage of a shadow-map texel differs";
      if (!std::isinf(c) && std::abs(depth - c - bias) < 0.1 / f.scale) return "depth within the bias of an edge";
      if (!std::isinf(c) && std::abs(c - g) > 0.1 / f.scale) return "texel depth differs (silhouette)";
    }
  return "";
}

struct Agreement {
  int compared = 0, same_flags = 0, unexplained = 0, usable_both = 0;
  double max_rgb_diff = 0;
  std::string first_unexplained;
};

// Samples every photo of `cap` on CPU and GL and accumulates the agreement.
Agreement CompareCapture(const SimulatedCapture& cap, const SamplerOptions& options,
                         const std::vector<Photo>* photos_override = nullptr) {
  Agreement a;
  const VertexGeometry geom = ComputeVertexGeometry(cap.mesh, cap.camera, options);
  GlSampler* gl = Gl();
  gl->SetMesh(cap.mesh, cap.camera);
  gl->SetGeometry(geom);
  for (std::size_t p = 0; p < cap.photos.size(); ++p) {
    const Photo photo = photos_override ? (*photos_override)[p]
                                        : PhotoFromImage(cap.photos[p].image, PhotoOptions{}, cap.photos[p].light.photo_path);
    const LightSpec& light = cap.photos[p].light;
    const PhotoSamples c = SamplePhoto(cap.mesh, cap.camera, geom, photo, light, options);
    const PhotoSamples g = gl->SamplePhoto(photo, light, options);
    EXPECT_EQ(g.name, c.name);
    EXPECT_EQ(g.light_dir_world, c.light_dir_world);
    EXPECT_EQ(g.light_rgb, c.light_rgb);
    EXPECT_EQ(g.IsNear(), c.IsNear());
    EXPECT_EQ(g.near_dir_world, c.near_dir_world);
    EXPECT_EQ(g.near_falloff, c.near_falloff);
    EXPECT_EQ(g.near_lamp.has_value(), c.near_lamp.has_value());
    std::optional<ShadowMap> cpu_map;
    GBuffer gl_map;
    if (options.cast_shadows) {
      cpu_map.emplace(cap.mesh, c.light_dir_world, options.shadow);
      gl_map = gl->ReadShadowMap();
    }
    for (int v = 0; v < cap.mesh.NumVertices(); ++v) {
      ++a.compared;
      if (g.flags[v] == c.flags[v]) {
        ++a.same_flags;
        if (!(c.flags[v] & kSampleUnusable)) {
          ++a.usable_both;
          a.max_rgb_diff = std::max<double>(a.max_rgb_diff, (g.rgb[v] - c.rgb[v]).cwiseAbs().maxCoeff());
        } else if ((c.flags[v] & (kSampleHidden | kSampleSaturated | kSampleBadPixel)) && !c.rgb[v].isZero()) {
          ADD_FAILURE() << "cpu colour of an unreadable sample is not 0";
        }
        if ((c.flags[v] & (kSampleHidden | kSampleSaturated | kSampleBadPixel))) {
          EXPECT_TRUE(g.rgb[v].isZero()) << "vertex " << v;
        }
        continue;
      }
      const std::string why = Explain(cap.mesh, geom, c, cpu_map ? &*cpu_map : nullptr, gl_map, options, v);
      if (why.empty()) {
        if (a.unexplained++ == 0)
          a.first_unexplained = "photo " + std::to_string(p) + " vertex " + std::to_string(v) + ": cpu flags " +
                                std::to_string(c.flags[v]) + ", gl " + std::to_string(g.flags[v]);
      }
    }
  }
  return a;
}

void ExpectAgreement(const Agreement& a, const std::string& what) {
  ASSERT_GT(a.compared, 0);
  EXPECT_GE(a.same_flags, 0.995 * a.compared) << what << ": " << a.same_flags << " of " << a.compared;
  EXPECT_EQ(a.unexplained, 0) << what << ": first: " << a.first_unexplained;
  EXPECT_GT(a.usable_both, a.compared / 10) << what;
  EXPECT_LE(a.max_rgb_diff, 1e-5) << what;
  std::cerr << what << ": flags equal for " << a.same_flags << " of " << a.compared << " vertex-photos, max |rgb| diff "
            << a.max_rgb_diff << "\n";
}

class GlSamplerParity : public ::testing::TestWithParam<const char*> {};

TEST_P(GlSamplerParity, FlagsAndColoursEqualTheCpu) {
  REQUIRE_GL();
  std::vector<testing::ParityCase> cases = testing::ParityCases({GetParam()});
  ASSERT_EQ(cases.size(), 1u);
  cases[0].scene.lights.count = 6;
  const SimulatedCapture cap = Simulate(cases[0].scene);
  ExpectAgreement(CompareCapture(cap, SamplerOptions{}), GetParam());
}

INSTANTIATE_TEST_SUITE_P(Scenes, GlSamplerParity,
                         ::testing::Values("sphere", "bumpy_shadowed", "concave_shadowed", "saturated", "grazing"));

// Near lamps: each vertex's flags from its own direction to the lamp (the attached
// shadow, grazing and highlight tests), the per-vertex light arrays the CPU's.
TEST(GlSampler, NearLampsEqualTheCpu) {
  REQUIRE_GL();
  const SimulatedCapture cap = Simulate(testing::NearLampScene(8));
  ASSERT_TRUE(cap.photos[0].light.IsNear());
  ExpectAgreement(CompareCapture(cap, SamplerOptions{}), "near lamps");
}

TEST(GlSampler, BunnyEqualsTheCpu) {
  REQUIRE_GL();
  if (testing::SharedDataFile("meshes/stanford-bunny.obj").empty())
    GTEST_SKIP() << "shared data meshes/stanford-bunny.obj not found (set GLINT_SHARED_DATA_DIR)";
  Scene s = testing::ParityBaseScene();
  s.mesh.builtin = BuiltinMesh::kBunny;
  s.mesh.data_dir = testing::SharedDataDir();
  s.lights.count = 8;
  const SimulatedCapture cap = Simulate(s);
  ExpectAgreement(CompareCapture(cap, SamplerOptions{}), "bunny");
}

TEST(GlSampler, WithoutCastShadowsAndWithOtherLimits) {
  REQUIRE_GL();
  Scene s = testing::ParityCases({"bumpy_shadowed"})[0].scene;
  s.lights.count = 3;
  const SimulatedCapture cap = Simulate(s);
  SamplerOptions o;
  o.cast_shadows = false;
  o.grazing_light_deg = 70;
  o.highlight_deg = 30;
  ExpectAgreement(CompareCapture(cap, o), "no cast shadows");
  SamplerOptions fine;
  fine.shadow.resolution = 2048;
  fine.shadow.slope_bias = 0.5;
  ExpectAgreement(CompareCapture(cap, fine), "2048 shadow map, small bias");
}

TEST(GlSampler, NanAndInfinitePixelsAreFlaggedAsTheCpuDoes) {
  REQUIRE_GL();
  Scene s = testing::ParityBaseScene();
  s.lights.count = 4;
  const SimulatedCapture cap = Simulate(s);
  std::vector<Photo> photos;
  for (const auto& sp : cap.photos) {
    cv::Mat f;
    sp.image.convertTo(f, CV_32FC3, sp.image.depth() == CV_16U ? 1.0 / 65535 : 1.0 / 255);
    for (int y = 60; y < 90; ++y)
      for (int x = 40; x < 160; ++x) {
        const float bad = (x % 3 == 0) ? std::numeric_limits<float>::quiet_NaN() : std::numeric_limits<float>::infinity();
        if ((x + y) % 4 == 0) f.at<cv::Vec3f>(y, x)[(x + y) % 3] = bad;
      }
    PhotoOptions po;
    po.encoding = PhotoEncoding::kLinear;
    photos.push_back(PhotoFromImage(f, po, sp.light.photo_path));
  }
  const VertexGeometry geom = ComputeVertexGeometry(cap.mesh, cap.camera, SamplerOptions{});
  const PhotoSamples c = SamplePhoto(cap.mesh, cap.camera, geom, photos[0], cap.photos[0].light, SamplerOptions{});
  int bad = 0;
  for (uint8_t f : c.flags) bad += (f & kSampleBadPixel) != 0;
  ASSERT_GT(bad, 20) << "the scene must put vertices on the broken pixels";
  ExpectAgreement(CompareCapture(cap, SamplerOptions{}, &photos), "nan pixels");
}

TEST(GlSampler, OrthographicCameraEqualsTheCpu) {
  REQUIRE_GL();
  Scene s = testing::ParityCases({"concave_shadowed"})[0].scene;
  s.camera.orthographic = true;
  s.lights.count = 6;
  const SimulatedCapture cap = Simulate(s);
  ExpectAgreement(CompareCapture(cap, SamplerOptions{}), "orthographic");
}

TEST(GlSampler, ShadowMapRasterEqualsTheCpuRaster) {
  REQUIRE_GL();
  Scene s = testing::ParityCases({"concave_shadowed"})[0].scene;
  s.lights.count = 3;
  const SimulatedCapture cap = Simulate(s);
  const SamplerOptions o;
  const VertexGeometry geom = ComputeVertexGeometry(cap.mesh, cap.camera, o);
  Gl()->SetMesh(cap.mesh, cap.camera);
  Gl()->SetGeometry(geom);
  for (const auto& sp : cap.photos) {
    const Photo photo = PhotoFromImage(sp.image, PhotoOptions{}, sp.light.photo_path);
    const PhotoSamples g = Gl()->SamplePhoto(photo, sp.light, o);
    const ShadowMap cpu(cap.mesh, g.light_dir_world, o.shadow);
    const GBuffer gm = Gl()->ReadShadowMap();
    ASSERT_EQ(gm.width, cpu.Map().width);
    ASSERT_EQ(gm.height, cpu.Map().height);
    int covered = 0, coverage_differs = 0, depth_differs = 0;
    double max_depth_diff = 0;
    for (int y = 0; y < gm.height; ++y)
      for (int x = 0; x < gm.width; ++x) {
        const float c = cpu.Map().DepthAt(x, y), d = gm.DepthAt(x, y);
        covered += !std::isinf(c);
        if (std::isinf(c) != std::isinf(d)) ++coverage_differs;
        else if (!std::isinf(c)) {
          max_depth_diff = std::max<double>(max_depth_diff, std::abs(c - d));
          depth_differs += std::abs(c - d) > 1e-3 * cpu.TexelSize();
        }
      }
    ASSERT_GT(covered, gm.width * gm.height / 4);
    // Only texel centres on a silhouette edge may be decided differently (the GL
    // fill rule against the CPU's inclusive edges).
    EXPECT_LE(coverage_differs, covered / 200) << sp.light.photo_path;
    EXPECT_LE(depth_differs, covered / 200) << sp.light.photo_path << ": max depth difference " << max_depth_diff
                                            << " (texel " << cpu.TexelSize() << ")";
    std::cerr << sp.light.photo_path << ": " << covered << " texels covered, coverage differs on "
              << coverage_differs << ", depth by more than 1e-3 texel on " << depth_differs << ", max "
              << max_depth_diff / cpu.TexelSize() << " texel\n";
  }
}

TEST(GlSampler, VisibilityFromTheGlDepthMapEqualsTheCpu) {
  REQUIRE_GL();
  for (const char* name : {"bumpy_shadowed", "concave_shadowed", "concave_orthographic"}) {
    const bool ortho = std::string(name) == "concave_orthographic";
    Scene s = testing::ParityCases({ortho ? "concave_shadowed" : name})[0].scene;
    s.camera.orthographic = ortho;
    s.lights.count = 1;
    const SimulatedCapture cap = Simulate(s);
    // The four-pixel depth test (the rim's moved reads are the CPU's, after it).
    SamplerOptions o;
    o.sample_rim = false;
    const VertexGeometry c = ComputeVertexGeometry(cap.mesh, cap.camera, o);
    Gl()->SetMesh(cap.mesh, cap.camera);
    const VertexGeometry g = Gl()->ComputeVertexGeometry(o);
    ASSERT_EQ(g.NumVertices(), c.NumVertices());
    int same = 0, seen = 0;
    for (int v = 0; v < c.NumVertices(); ++v) {
      EXPECT_EQ(g.pixel[v], c.pixel[v]);
      EXPECT_EQ(g.normal_world[v], c.normal_world[v]);
      same += g.visible[v] == c.visible[v];
      seen += c.visible[v];
    }
    EXPECT_GT(seen, c.NumVertices() / 4) << name;
    EXPECT_GE(same, 0.995 * c.NumVertices()) << name << ": " << same << " of " << c.NumVertices();
  }
}

TEST(GlSampler, WrongPhotoSizeAndBadLightAreTheCpuInputErrors) {
  REQUIRE_GL();
  Scene s = testing::ParityBaseScene();
  s.lights.count = 1;
  const SimulatedCapture cap = Simulate(s);
  const SamplerOptions o;
  const VertexGeometry geom = ComputeVertexGeometry(cap.mesh, cap.camera, o);
  Gl()->SetMesh(cap.mesh, cap.camera);
  Gl()->SetGeometry(geom);
  Photo small;
  small.rgb = cv::Mat(50, 60, CV_32FC3, cv::Scalar(0.5, 0.5, 0.5));
  small.unusable = cv::Mat(50, 60, CV_8U, cv::Scalar(0));
  const LightSpec& light = cap.photos[0].light;
  const std::string cpu_size = testing::InputErrorOf([&] { SamplePhoto(cap.mesh, cap.camera, geom, small, light, o); });
  EXPECT_NE(cpu_size.find("60 x 50"), std::string::npos) << cpu_size;
  EXPECT_EQ(testing::InputErrorOf([&] { Gl()->SamplePhoto(small, light, o); }), cpu_size);
  const Photo photo = PhotoFromImage(cap.photos[0].image, PhotoOptions{}, light.photo_path);
  LightSpec nan_light = light;
  nan_light.dir_rti = Eigen::Vector3d(std::nan(""), 0, 1);
  const std::string cpu_light = testing::InputErrorOf([&] { SamplePhoto(cap.mesh, cap.camera, geom, photo, nan_light, o); });
  EXPECT_FALSE(cpu_light.empty());
  EXPECT_EQ(testing::InputErrorOf([&] { Gl()->SamplePhoto(photo, nan_light, o); }), cpu_light);
  LightSpec dark = light;
  dark.intensity = -1;
  const std::string cpu_dark = testing::InputErrorOf([&] { SamplePhoto(cap.mesh, cap.camera, geom, photo, dark, o); });
  EXPECT_EQ(testing::InputErrorOf([&] { Gl()->SamplePhoto(photo, dark, o); }), cpu_dark);
  // Past GL's texture limits the sampler says so (the GL backend then samples on the CPU).
  EXPECT_TRUE(Gl()->Fits(cap.camera.width, cap.camera.height, o));
  EXPECT_FALSE(Gl()->Fits(1 << 20, 16, o));
  SamplerOptions huge_map;
  huge_map.shadow.resolution = 1 << 20;  // (not a valid option either; Fits only looks at GL)
  EXPECT_FALSE(Gl()->Fits(cap.camera.width, cap.camera.height, huge_map));
  // The sampler still works after the errors.
  const PhotoSamples ok = Gl()->SamplePhoto(photo, light, o);
  EXPECT_EQ(static_cast<int>(ok.flags.size()), cap.mesh.NumVertices());
}

TEST(GlSampler, FitterOnTheGlBackendSamplesOnGl) {
  std::string why;
  std::unique_ptr<FitBackend> backend = CreateGlBackend(&why);
  if (!backend) GTEST_SKIP() << "no OpenGL 4.5 context through EGL: " << why;
  Scene s = testing::ParityCases({"bumpy_shadowed"})[0].scene;
  s.lights.count = 4;
  const SimulatedCapture cap = Simulate(s);
  Fitter cpu(cap.mesh, cap.camera, FitterOptions{});
  Fitter gl(cap.mesh, cap.camera, FitterOptions{});
  gl.SetBackend(backend.get());
  for (const auto& sp : cap.photos) {
    const Photo photo = PhotoFromImage(sp.image, PhotoOptions{}, sp.light.photo_path);
    const PhotoSamples c = cpu.SamplePhotoOnly(photo, sp.light);
    const PhotoSamples g = gl.SamplePhotoOnly(photo, sp.light);
    const std::optional<PhotoSamples> direct =
        backend->SamplePhoto(cap.mesh, cap.camera, gl.Geometry(), photo, sp.light, gl.Options().sampler);
    ASSERT_TRUE(direct.has_value()) << backend->Name();
    EXPECT_EQ(direct->flags, g.flags);  // the Fitter took the backend's samples
    int same = 0;
    for (std::size_t v = 0; v < c.flags.size(); ++v) same += c.flags[v] == g.flags[v];
    EXPECT_GE(same, 0.995 * c.flags.size());
    // A wrong-sized photo is the same InputError on both, and nothing is added.
    Photo small;
    small.rgb = cv::Mat(10, 12, CV_32FC3, cv::Scalar(0, 0, 0));
    small.unusable = cv::Mat(10, 12, CV_8U, cv::Scalar(0));
    EXPECT_EQ(testing::InputErrorOf([&] { gl.AddPhoto(small, sp.light); }),
              testing::InputErrorOf([&] { cpu.AddPhoto(small, sp.light); }));
    gl.AddPhoto(photo, sp.light);
  }
  EXPECT_EQ(gl.Photos().size(), cap.photos.size());
  EXPECT_EQ(backend->Name().find("sampling on the CPU"), std::string::npos) << backend->Name();
}

}  // namespace
}  // namespace glint::gpu
