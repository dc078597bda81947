#pragma once
// Robust photometric stereo (Lambertian, distant lights) per vertex of an image grid:
// I_k = rho (n . l_k) over the lit, unsaturated samples, solved for b = rho n by
// iteratively reweighted least squares (Tukey biweight on residuals in robust-sigma
// units), so cast shadows (darker than the model) and highlights (brighter) are
// rejected. Samples darker than a fraction of the vertex's brighter values are left
// out from the start (shadows) and rejoin only when the final model agrees with them.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/rti/image_grid.h"
#include "core/rti/rti_stack.h"

namespace glint {

struct PhotometricStereoOptions {
  double dark_fraction = 0.1;    // a sample below this fraction of the vertex's 75th-percentile grey is a shadow candidate
  double dark_floor = 1e-3;      // and any sample below this linear grey
  double tukey_c = 4.685;        // residuals beyond c robust sigmas get weight 0 (outliers; 95% efficiency)
  // Robust sigma is at least this fraction of the albedo: real surfaces are not exactly
  // Lambertian, and with 12 lights the residuals' MAD understates the scale (measured on
  // the UW Buddha: 0.02 rejected so much that the median error rose from 1.7 to 4.3 deg).
  double sigma_floor_fraction = 0.1;
  int max_iterations = 20;       // IRLS iterations
  int min_inliers = 3;           // fewer: the vertex has no normal
  double min_light_spread = 3e-3;  // smallest eigenvalue of the inliers' mean l l^T; below: degenerate
  void Check() const;
};

// How photometric stereo classed each sample.
enum class StereoSample : uint8_t {
  kInlier = 0,
  kShadow = 1,     // darker than the Lambertian model (cast or attached shadow)
  kHighlight = 2,  // brighter than the model (specular)
  kUnusable = 3,   // saturated, bad pixel, or the vertex has no normal
};

struct PhotometricStereoResult {
  std::vector<Eigen::Vector3d> normal;  // per vertex, RTI frame, unit; zero when undetermined
  std::vector<float> albedo;            // grey |b|, linear
  std::vector<float> rms;               // inlier residual RMS (linear grey)
  std::vector<uint16_t> num_inliers;
  std::vector<std::vector<StereoSample>> sample;  // [photo][vertex]
  int NumDetermined() const;
};

// Runs on every vertex of `grid` over every photo of `stack` (multithreaded).
PhotometricStereoResult RunPhotometricStereo(const RtiStack& stack, const ImageGrid& grid,
                                             const PhotometricStereoOptions& options);

}  // namespace glint
