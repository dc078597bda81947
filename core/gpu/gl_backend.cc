#include "core/gpu/gl_backend.h"

#include "core/fit/simd_fitter.h"
#include "core/gpu/gl_fitter.h"
#include "core/util/error.h"

namespace glint::gpu {
namespace {

class GlBackend : public FitBackend {
 public:
  explicit GlBackend(std::unique_ptr<GlFitter> f) : f_(std::move(f)) {}
  std::string Name() const override { return "gl (" + f_->Description() + ")"; }
  void SetGeometry(const VertexGeometry& geom) override { f_->SetGeometry(geom); }
  void AddPhotos(const SampleStore& store, std::size_t first) override { f_->AddPhotos(store, first); }
  std::vector<VertexModel> Fit(const VertexGeometry& geom, const SampleStore& store, const FitOptions& options,
                               bool warm, int max_steps) override {
    if (f_->NumPhotos() != store.NumPhotos()) f_->AddPhotos(store, 0);
    return f_->Fit(geom, options, warm, max_steps);
  }

 private:
  std::unique_ptr<GlFitter> f_;
};

}  // namespace

std::unique_ptr<FitBackend> CreateGlBackend(std::string* why) {
  auto f = GlFitter::Create(why);
  if (!f) return nullptr;
  return std::make_unique<GlBackend>(std::move(f));
}

bool IsSoftwareRenderer(const std::string& d) {
  return d.find("llvmpipe") != std::string::npos || d.find("softpipe") != std::string::npos ||
         d.find("swrast") != std::string::npos || d.find("Software Rasterizer") != std::string::npos;
}

std::unique_ptr<FitBackend> CreateBackend(Backend backend, std::string* note) {
  if (backend == Backend::kCpu) return nullptr;
  if (backend == Backend::kCpuSimd) return CreateCpuSimdBackend();
  std::string why;
  std::unique_ptr<GlFitter> f = GlFitter::Create(&why);
  if (backend == Backend::kGl) {
    if (!f) GLINT_THROW_INPUT("--backend gl: no OpenGL 4.5 context through EGL: " << why);
    return std::make_unique<GlBackend>(std::move(f));
  }
  // kAuto.
  if (f && !IsSoftwareRenderer(f->Description())) {
    if (note) *note = "auto: gl on " + f->Description();
    return std::make_unique<GlBackend>(std::move(f));
  }
  auto simd = CreateCpuSimdBackend();
  if (note)
    *note = "auto: " + simd->Name() + (f ? " (the GL context is a software rasteriser, " + f->Description() + ")"
                                          : " (no OpenGL 4.5 context: " + why + ")");
  return simd;
}

}  // namespace glint::gpu
