#pragma once
// The fitted image-space model as images a viewer can relight (16-bit PNG, lossless):
//   normal.png     RGB16  n = v / 65535 * 2 - 1 (RTI frame: x right, y up, z to the camera); black: none
//   albedo.png     RGB16  kd * C = v / 65535, linear
//   ks.png         grey16 ks = v / 65535 * kMaxKs (4)
//   shininess.png  grey16 alpha = exp(v / 65535 * ln 10000)
//   determined.png grey8  DeterminedBit mask (1 albedo, 2 ks, 4 shininess); 0 outside the grid
// Relighting a pixel for a light l (RTI frame, unit), view e = (0, 0, 1):
//   f = kd C (n.l) + ks (r.e)^alpha with r = 2 (n.l) n - l, both terms 0 when n.l <= 0,
//   the lobe 0 when r.e <= 0; display value = sRGB(f) for 8-bit sRGB captures. The
//   manifest (proto/rti_manifest.h) names the files and writes this formula out.
#include <string>

#include "core/rti/image_fit.h"

namespace glint {

struct RtiMapsInfo {
  int cols = 0, rows = 0;        // map size (cells)
  int block = 1;                 // pixels per cell side
  int image_width = 0, image_height = 0;
  PhotoEncoding encoding = PhotoEncoding::kLinear;  // of the captured photos (the viewer's output)
  int num_photos = 0;
  int fitted_vertices = 0;       // albedo determined
  double ks_scale = 0;           // ks = v / 65535 * ks_scale
  double log_shininess_scale = 0;  // alpha = exp(v / 65535 * log_shininess_scale)
};

// Writes the maps above into `dir` (created) and returns what a manifest needs.
RtiMapsInfo WriteImageFitMaps(const std::string& dir, const RtiStack& stack, const ImageGrid& grid,
                              const ImageFit& fit);

}  // namespace glint
