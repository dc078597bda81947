#pragma once
// The hybrid model fitted to a capture (hybrid.h): its physical base, Phong with cast
// shadows predicted from the heights (image_fit.h, cast_shadows on), and the residual
// FitHybrid chooses per vertex. With few photos (HybridOptions::refit_base_photos) the
// base is refitted without each photo in turn (normals by photometric stereo too, when
// they come from the photos), so the choice's leave-one-out scores the base on photos
// it never saw.
#include <Eigen/Core>
#include <vector>

#include "core/rti/hybrid.h"
#include "core/rti/image_fit.h"

namespace glint {

struct HybridImageFit {
  ImageFit base;        // phong+shadows on every photo
  HybridModel hybrid;
  PhotoEncoding encoding = PhotoEncoding::kLinear;  // of the photos (display values)
  int base_refits = 0;  // folds the base was refitted for (0: its own fit stood in)
};

// `base`: the phong+shadows fit on `stack` when already made (else fitted here with
// `input` and options.cast_shadows on). `input` is what the refits use: empty normals
// re-run photometric stereo without the photo.
HybridImageFit FitHybridImage(const RtiStack& stack, const ImageGrid& grid, const ImageFitInput& input,
                              const ImageFitOptions& options, const HybridOptions& hybrid,
                              const ImageFit* base = nullptr);

// The base's display RGB of every vertex under a light (RTI frame): Phong with the
// cast shadows the base's heights predict, not clamped.
std::vector<Eigen::Vector3d> BaseDisplay(const ImageFit& base, const LightSpec& light, PhotoEncoding encoding);

// The hybrid's display RGB of every vertex under a light, clamped to [0, 1].
std::vector<Eigen::Vector3d> RelightHybrid(const HybridImageFit& fit, const LightSpec& light);

}  // namespace glint
