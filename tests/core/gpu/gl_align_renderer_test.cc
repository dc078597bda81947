// The GL alignment renderer against the CPU reference. Runs wherever an EGL context
// can be made (Mesa llvmpipe on CPU-only machines); elsewhere every test reports a
// skip with the reason, never a pass.
#include "core/gpu/gl_align_renderer.h"

#include <gtest/gtest.h>

#include "core/align/mutual_information.h"
#include "core/render/renderer.h"
#include "core/sim/builtin_meshes.h"

namespace glint::gpu {
namespace {

#define REQUIRE_GL_RENDERER(var, mesh, ao)                                       \
  std::string why_##var;                                                         \
  auto var = CreateGlAlignRenderer(mesh, ao, &why_##var);                        \
  if (!var) GTEST_SKIP() << "no OpenGL 4.5 context through EGL: " << why_##var;

struct Parity {
  double coverage_agreement = 0;  // of the union of covered pixels
  double normal_agreement = 0;    // of the pixels both cover: |n_gl - n_cpu| < 0.02
  double occlusion_agreement = 0; // ... |ao_gl - ao_cpu| < 0.02
};

Parity Compare(const AlignRender& a, const AlignRender& b) {
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  int uni = 0, both = 0, normal_ok = 0, ao_ok = 0;
  for (std::size_t i = 0; i < a.covered.size(); ++i) {
    if (!a.covered[i] && !b.covered[i]) continue;
    ++uni;
    if (!(a.covered[i] && b.covered[i])) continue;
    ++both;
    normal_ok += (a.normal_cam[i] - b.normal_cam[i]).norm() < 0.02f;
    ao_ok += std::abs(a.occlusion[i] - b.occlusion[i]) < 0.02f;
  }
  Parity p;
  p.coverage_agreement = uni ? static_cast<double>(both) / uni : 1.0;
  p.normal_agreement = both ? static_cast<double>(normal_ok) / both : 1.0;
  p.occlusion_agreement = both ? static_cast<double>(ao_ok) / both : 1.0;
  return p;
}

TEST(GlAlignRenderer, MatchesTheCpuReference) {
  const Mesh meshes[] = {MakeBumpySphere(4, 1.0, 0.1, 5), MakeConcaveRelief(61, 1.0)};
  const Camera cams[] = {LookAtCamera({1.5, 1.0, 4.0}, {0, 0, 0}, {0, 1, 0}, 160, 120, 40),
                         LookAtCamera({0.8, -1.2, 3.5}, {0, 0, 0.2}, {0, 1, 0}, 160, 120, 45)};
  for (int k = 0; k < 2; ++k) {
    const Mesh& mesh = meshes[k];
    const std::vector<float> ao = VertexAmbientOcclusion(mesh, {16, 128});
    REQUIRE_GL_RENDERER(gl, mesh, ao);
    auto cpu = MakeCpuAlignRenderer(mesh, ao);
    for (int ss : {1, 2}) {
      const AlignRender a = cpu->Render(cams[k], ss);
      const AlignRender b = gl->Render(cams[k], ss);
      ASSERT_GT(a.CoveredCount(), 1000);
      const Parity p = Compare(a, b);
      EXPECT_GE(p.coverage_agreement, 0.98) << "mesh " << k << " supersample " << ss;
      EXPECT_GE(p.normal_agreement, 0.98) << "mesh " << k << " supersample " << ss;
      EXPECT_GE(p.occlusion_agreement, 0.98) << "mesh " << k << " supersample " << ss;
      // The MI the refinement sees agrees too.
      cv::Mat grey(cams[k].height, cams[k].width, CV_32F);
      for (int y = 0; y < grey.rows; ++y)
        for (int x = 0; x < grey.cols; ++x) grey.at<float>(y, x) = 0.5f + 0.5f * std::sin(0.1f * x + 0.07f * y);
      const GBuffer g = RenderCameraGBuffer(mesh, cams[k]);
      for (int y = 0; y < grey.rows; ++y)
        for (int x = 0; x < grey.cols; ++x)
          if (!g.Covered(x, y)) grey.at<float>(y, x) = 0;
      MiOptions mo;
      mo.feature = MiFeature::kNormalsAndOcclusion;
      const double mi_cpu = AlignmentMutualInformation(a, grey, cv::Mat(), mo);
      const double mi_gl = AlignmentMutualInformation(b, grey, cv::Mat(), mo);
      EXPECT_NEAR(mi_gl, mi_cpu, 0.01 * mi_cpu) << "mesh " << k;
    }
    EXPECT_NE(gl->Name().find("gl ("), std::string::npos);
  }
}

TEST(GlAlignRenderer, EmptyViewRendersNothing) {
  const Mesh mesh = MakeIcosphere(3, 1.0);
  const std::vector<float> ao(mesh.NumVertices(), 1.0f);
  REQUIRE_GL_RENDERER(gl, mesh, ao);
  // Looking away from the mesh.
  const AlignRender r = gl->Render(LookAtCamera({0, 0, 5}, {0, 0, 10}, {0, 1, 0}, 64, 48, 40), 1);
  EXPECT_EQ(r.CoveredCount(), 0);
}

TEST(CreateAlignRenderer, CpuAlwaysAndAutoFallsBack) {
  const Mesh mesh = MakeIcosphere(2, 1.0);
  const std::vector<float> ao(mesh.NumVertices(), 1.0f);
  std::string note;
  EXPECT_EQ(CreateAlignRenderer(Backend::kCpu, mesh, ao, &note)->Name(), "cpu");
  auto a = CreateAlignRenderer(Backend::kAuto, mesh, ao, &note);
  ASSERT_TRUE(a);
  // Auto takes hardware GL only: software GL (llvmpipe) and no context both give the CPU, saying why.
  if (a->Name() == "cpu") EXPECT_TRUE(note.find("no OpenGL") != std::string::npos || note.find("software") != std::string::npos) << note;
  else EXPECT_EQ(a->Name().find("llvmpipe"), std::string::npos);
}

}  // namespace
}  // namespace glint::gpu
