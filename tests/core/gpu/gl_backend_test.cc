// The Fitter with the GL backend behind core/fit's FitBackend interface.
#include "core/gpu/gl_backend.h"

#include <gtest/gtest.h>

#include "core/fit/fitter.h"
#include "core/photo/photo.h"
#include "core/sim/simulator.h"
#include "core/util/error.h"

namespace glint::gpu {
namespace {

TEST(GlBackend, FitterOnGlAgreesWithTheCpuFitter) {
  std::string why;
  std::unique_ptr<FitBackend> gl = CreateGlBackend(&why);
  if (!gl) GTEST_SKIP() << "no OpenGL 4.5 context through EGL: " << why;
  Scene s;
  s.seed = 4;
  s.mesh.subdivisions = 4;
  s.camera.width = s.camera.height = 160;
  s.lights.count = 16;
  s.effects.cast_shadows = CastShadowsEffect{};
  s.effects.specular = SpecularEffect{};
  s.effects.sensor_noise = SensorNoiseEffect{0.01, 0};
  const SimulatedCapture cap = Simulate(s);
  Fitter cpu(cap.mesh, cap.camera, FitterOptions{});
  Fitter onl(cap.mesh, cap.camera, FitterOptions{});
  onl.SetBackend(gl.get());
  EXPECT_NE(onl.BackendName().find("gl"), std::string::npos);
  for (const auto& p : cap.photos) {
    const Photo photo = PhotoFromImage(p.image, PhotoOptions{}, p.light.photo_path);
    cpu.AddPhoto(photo, p.light);
    onl.AddPhoto(photo, p.light);
  }
  cpu.Converge();
  onl.Converge();
  EXPECT_EQ(onl.Version(), cpu.Version());
  int compared = 0, differ = 0;
  for (int v = 0; v < cap.mesh.NumVertices(); ++v) {
    const VertexModel &a = cpu.Model()[v], &b = onl.Model()[v];
    if (!(a.determined & kAlbedoDetermined)) continue;
    ++compared;
    differ += a.coverage != b.coverage || (a.params.Albedo() - b.params.Albedo()).cwiseAbs().maxCoeff() > 4e-3;
  }
  ASSERT_GT(compared, 200);
  EXPECT_LE(differ, compared / 25) << differ << " of " << compared;
}

TEST(GlBackend, BackendChoice) {
  std::string note;
  EXPECT_EQ(CreateBackend(Backend::kCpu, &note), nullptr);
  EXPECT_TRUE(note.empty());
  auto simd = CreateBackend(Backend::kCpuSimd, &note);
  ASSERT_NE(simd, nullptr);
  EXPECT_NE(simd->Name().find("cpu-simd"), std::string::npos);
  std::string why;
  auto gl = CreateGlBackend(&why);
  const bool hardware_gl = gl && !IsSoftwareRenderer(gl->Name());
  auto automatic = CreateBackend(Backend::kAuto, &note);
  ASSERT_NE(automatic, nullptr);  // auto always picks something and says what
  EXPECT_FALSE(note.empty());
  EXPECT_NE(automatic->Name().find(hardware_gl ? "gl" : "cpu-simd"), std::string::npos) << automatic->Name();
  if (!gl) {
    EXPECT_THROW(CreateBackend(Backend::kGl, &note), InputError);
  } else {
    EXPECT_NE(CreateBackend(Backend::kGl, &note), nullptr);
  }
}

TEST(GlBackend, SoftwareRenderersAreRecognised) {
  EXPECT_TRUE(IsSoftwareRenderer("Mesa surfaceless, 4.5 (Core Profile) Mesa 22.3.6, llvmpipe (LLVM 15.0.6, 256 bits)"));
  EXPECT_FALSE(IsSoftwareRenderer("EGL device, 4.6.0 NVIDIA 550.54.15, NVIDIA H100 80GB HBM3/PCIe/SSE2"));
}

}  // namespace
}  // namespace glint::gpu
