// Headless EGL contexts: several in one process (the fit backend, the sampler, the
// alignment renderer) share one EGL display; destroying one must leave the others
// working. Skips with the reason where no context can be made.
#include "core/gpu/gl_context.h"

#include <gtest/gtest.h>

#include "core/fit/sampler.h"
#include "core/gpu/gl_fitter.h"
#include "core/gpu/gl_sampler.h"
#include "tests/core/test_helpers.h"

namespace glint::gpu {
namespace {

TEST(GlContext, DestroyingOneContextLeavesTheOthersCurrentable) {
  std::string why;
  std::unique_ptr<GlContext> a = GlContext::Create(&why);
  if (!a) GTEST_SKIP() << "no OpenGL 4.5 context through EGL: " << why;
  EXPECT_FALSE(a->Description().empty());
  {
    std::unique_ptr<GlContext> b = GlContext::Create(&why);
    ASSERT_NE(b, nullptr) << why;
    EXPECT_TRUE(b->MakeCurrent());
  }
  EXPECT_TRUE(a->MakeCurrent());  // the shared display was not terminated with b
  std::unique_ptr<GlContext> c = GlContext::Create(&why);
  ASSERT_NE(c, nullptr) << why;
  a.reset();
  EXPECT_TRUE(c->MakeCurrent());
}

TEST(GlContext, ASamplerKeepsSamplingAfterAFitterIsDestroyed) {
  std::string why;
  std::unique_ptr<GlSampler> s = GlSampler::Create(nullptr, &why);
  if (!s) GTEST_SKIP() << "no OpenGL 4.5 context through EGL: " << why;
  { auto f = GlFitter::Create(&why); ASSERT_NE(f, nullptr) << why; }
  Mesh mesh = testing::MakeIcosphere(3);
  Camera cam = LookAtCamera({0, 0, 4}, {0, 0, 0}, {0, 1, 0}, 96, 96, 40);
  const SamplerOptions o;
  const VertexGeometry geom = ComputeVertexGeometry(mesh, cam, o);
  s->SetMesh(mesh, cam);
  s->SetGeometry(geom);
  Photo photo;
  photo.rgb = cv::Mat(96, 96, CV_32FC3, cv::Scalar(0.25, 0.5, 0.75));
  photo.unusable = cv::Mat(96, 96, CV_8U, cv::Scalar(0));
  LightSpec light;
  light.photo_path = "uniform";
  const PhotoSamples g = s->SamplePhoto(photo, light, o);
  const PhotoSamples c = SamplePhoto(mesh, cam, geom, photo, light, o);
  EXPECT_EQ(g.flags, c.flags);
  int usable = 0;
  for (std::size_t v = 0; v < g.rgb.size(); ++v) {
    if (g.flags[v] & kSampleUnusable) continue;
    ++usable;
    EXPECT_NEAR(g.rgb[v].y(), 0.5f, 1e-6f);
  }
  EXPECT_GT(usable, 100);
}

}  // namespace
}  // namespace glint::gpu
