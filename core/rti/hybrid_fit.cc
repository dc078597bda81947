#include "core/rti/hybrid_fit.h"

#include "core/util/error.h"
#include "core/util/parallel.h"

namespace glint {

std::vector<Eigen::Vector3d> BaseDisplay(const ImageFit& base, const LightSpec& light, PhotoEncoding encoding) {
  const std::vector<float> occlusion = FitOcclusion(base, light);
  std::vector<Eigen::Vector3d> out(base.model.size());
  for (std::size_t v = 0; v < out.size(); ++v) {
    const Eigen::Vector3d lin = RelightVertex(base, static_cast<int>(v), light, occlusion[v]);
    out[v] = Eigen::Vector3d(DisplayFromLinear(lin.x(), encoding), DisplayFromLinear(lin.y(), encoding),
                             DisplayFromLinear(lin.z(), encoding));
  }
  return out;
}

namespace {

// The base's display values under every photo of `stack` (its own occlusion maps when
// it was fitted to these photos).
std::vector<std::vector<Eigen::Vector3d>> BaseUnderPhotos(const ImageFit& base, const RtiStack& stack) {
  std::vector<std::vector<Eigen::Vector3d>> out(stack.NumPhotos());
  ParallelFor(stack.NumPhotos(), [&](std::size_t b, std::size_t e) {
    for (std::size_t k = b; k < e; ++k) out[k] = BaseDisplay(base, stack.lights[k], stack.encoding);
  }, 1);
  return out;
}

}  // namespace

HybridImageFit FitHybridImage(const RtiStack& stack, const ImageGrid& grid, const ImageFitInput& input,
                              const ImageFitOptions& options, const HybridOptions& hybrid, const ImageFit* base) {
  hybrid.Check();
  ImageFitOptions shadowed = options;
  shadowed.cast_shadows = true;
  HybridImageFit out;
  out.encoding = stack.encoding;
  out.base = base ? *base : FitImageSpace(stack, grid, input, shadowed);
  GLINT_CHECK(out.base.cast_shadows);
  const std::vector<std::vector<Eigen::Vector3d>> base_display = BaseUnderPhotos(out.base, stack);
  const int np = stack.NumPhotos();
  if (np > hybrid.refit_base_photos || np < hybrid.stack_min_photos) {  // else the choice is not used
    out.hybrid = FitHybrid(stack, grid, base_display, hybrid);
    return out;
  }
  HybridBaseWithout without(np);
  for (int j = 0; j < np; ++j) {
    const ImageFit fold = FitImageSpace(stack.WithoutPhoto(j), grid, input, shadowed);
    const std::vector<std::vector<Eigen::Vector3d>> d = BaseUnderPhotos(fold, stack);
    without[j].resize(np);
    for (int i = 0; i < np; ++i) {
      without[j][i].resize(d[i].size());
      for (std::size_t v = 0; v < d[i].size(); ++v) without[j][i][v] = d[i][v].cast<float>();
    }
  }
  out.base_refits = np;
  out.hybrid = FitHybrid(stack, grid, base_display, hybrid, &without);
  return out;
}

std::vector<Eigen::Vector3d> RelightHybrid(const HybridImageFit& fit, const LightSpec& light) {
  std::vector<Eigen::Vector3d> out = BaseDisplay(fit.base, light, fit.encoding);
  for (std::size_t v = 0; v < out.size(); ++v)
    out[v] = EvaluateHybrid(fit.hybrid, static_cast<int>(v), light.dir_rti, out[v]);
  return out;
}

}  // namespace glint
