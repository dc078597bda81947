// The shared model over the GL backend: the per-vertex fit runs in the compute shader (float,
// half samples), the shared stage on the CPU from what it left. It agrees with the double CPU
// reference as the vectorised backend does (tests/core/fit/shared_lobes_test.cc,
// TheVectorisedBackendAgreesWithTheReference): materials within 2% in shininess and 0.01 in
// ks; >= 97% of the covered vertices the same class, ks within 0.01 + 2%, albedo within 0.01.
// Runs on llvmpipe in CI; skips with the reason where no EGL context can be made.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "core/fit/fitter.h"
#include "core/gpu/gl_backend.h"
#include "tests/core/fit/shared_lobes_scenes.h"

namespace glint {
namespace {

using testing::Covered;
using testing::FitAll;
using testing::Options;
using testing::RenderCapture;

TEST(GlSharedLobes, TheGlBackendAgreesWithTheReference) {
  std::string why;
  auto gl = gpu::CreateGlBackend(&why);
  if (!gl) GTEST_SKIP() << "no OpenGL 4.5 context through EGL: " << why;
  const PhongParams shiny = PhongParams::FromAlbedo({0.3, 0.25, 0.2}, 0.4, 200.0);
  const PhongParams broad = PhongParams::FromAlbedo({0.3, 0.3, 0.3}, 0.3, 25.0);
  const testing::SharedCapture c =
      RenderCapture([&](const Eigen::Vector3f& p) { return p.y() > 0 ? shiny : broad; }, 24, 0.005, 9);
  const Fitter ref = FitAll(c, ReflectanceModel::kShared);
  const Fitter fast = testing::FitAllOver(c, gl.get());
  ASSERT_GE(ref.SharedFit().materials.size(), 2u);
  testing::ExpectMaterialsAgree(fast, ref);
  const testing::BackendAgreement a = testing::AgreeOnCovered(fast, ref);
  ASSERT_GT(a.compared, 500);
  EXPECT_GE(a.agree, 0.97 * a.compared) << a.agree << " of " << a.compared << " covered vertices agree";
}

}  // namespace
}  // namespace glint
