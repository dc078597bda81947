#include "core/gpu/gl_backend.h"

#include "core/fit/simd_fitter.h"
#include "core/gpu/gl_fitter.h"
#include "core/gpu/gl_sampler.h"
#include "core/gpu/gl_shared_solver.h"
#include "core/util/error.h"

namespace glint::gpu {
namespace {

class GlBackend : public FitBackend {
 public:
  explicit GlBackend(std::unique_ptr<GlFitter> f) : f_(std::move(f)) {}
  std::string Name() const override {
    return "gl (" + f_->Description() + ")" + (sampler_why_.empty() ? "" : "; sampling on the CPU: " + sampler_why_) +
           (shared_why_.empty() ? "" : "; shared-model solves on the CPU: " + shared_why_);
  }
  // The shared model's per-vertex solves on the fitter's context (core/gpu/gl_shared_solver.h).
  SharedLobeSolver* SharedSolver() override {
    if (!shared_ && shared_why_.empty()) {
      shared_ = GlSharedSolver::Create(&f_->Context(), &shared_why_);
      if (!shared_ && shared_why_.empty()) shared_why_ = "the GL shared solver could not be made";
    }
    return shared_.get();
  }
  void SetGeometry(const VertexGeometry& geom) override {
    f_->SetGeometry(geom);
    sampler_scene_ = false;
  }
  // Photos are sampled on the fitter's context (core/gpu/gl_sampler.h); the mesh and
  // geometry are uploaded on the first photo after SetGeometry.
  std::optional<PhotoSamples> SamplePhoto(const Mesh& mesh, const Camera& camera, const VertexGeometry& geom,
                                          const Photo& photo, const LightSpec& light,
                                          const SamplerOptions& options) override {
    if (!sampler_ && sampler_why_.empty()) {
      sampler_ = GlSampler::Create(&f_->Context(), &sampler_why_);
      if (!sampler_ && sampler_why_.empty()) sampler_why_ = "the GL sampler could not be made";
    }
    // Past the GL texture limits the CPU samples (it has none).
    if (!sampler_ || !sampler_->Fits(photo.width(), photo.height(), options)) return std::nullopt;
    if (!sampler_scene_) {
      sampler_->SetMesh(mesh, camera);
      sampler_->SetGeometry(geom);
      sampler_scene_ = true;
    }
    return sampler_->SamplePhoto(photo, light, options);
  }
  void AddPhotos(const SampleStore& store, std::size_t first) override { f_->AddPhotos(store, first); }
  std::vector<VertexModel> Fit(const VertexGeometry& geom, const SampleStore& store, const FitOptions& options,
                               bool warm, int max_steps) override {
    if (f_->NumPhotos() != store.NumPhotos()) f_->AddPhotos(store, 0);
    return f_->Fit(geom, options, warm, max_steps);
  }

 private:
  std::unique_ptr<GlFitter> f_;
  std::unique_ptr<GlSampler> sampler_;
  std::string sampler_why_;     // why photos are sampled on the CPU ("" while GL samples them)
  std::unique_ptr<GlSharedSolver> shared_;
  std::string shared_why_;      // why the shared model's solves run on the CPU ("" while GL runs them)
  bool sampler_scene_ = false;  // the sampler holds the mesh and geometry of the last SetGeometry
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
