#include "core/gpu/gl_backend.h"

#include "core/gpu/gl_fitter.h"
#include "core/util/error.h"

namespace glint::gpu {
namespace {

class GlBackend : public FitBackend {
 public:
  explicit GlBackend(std::unique_ptr<GlFitter> f) : f_(std::move(f)) {}
  std::string Name() const override { return "gl (" + f_->Description() + ")"; }
  void PrepareSamples(PhotoSamples* s) const override { QuantizeToHalf(s); }
  void SetGeometry(const VertexGeometry& geom) override { f_->SetGeometry(geom); }
  void AddPhotos(const std::vector<PhotoSamples>& photos, std::size_t first) override { f_->AddPhotos(photos, first); }
  std::vector<VertexModel> Fit(const VertexGeometry& geom, const std::vector<PhotoSamples>& photos,
                               const FitOptions& options, bool warm, int max_steps) override {
    return f_->Fit(geom, photos, options, warm, max_steps);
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

std::unique_ptr<FitBackend> CreateBackend(Backend backend, std::string* note) {
  if (backend == Backend::kCpu) return nullptr;
  std::string why;
  auto b = CreateGlBackend(&why);
  if (b) return b;
  if (backend == Backend::kGl) GLINT_THROW_INPUT("--backend gl: no OpenGL 4.5 context through EGL: " << why);
  if (note) *note = "no OpenGL 4.5 context (" + why + "): using the CPU";
  return nullptr;
}

}  // namespace glint::gpu
