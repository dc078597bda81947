#pragma once
// Leave-one-out evaluation of image-space models: fit without photo K (normals by
// photometric stereo re-estimated without it too, when they come from the photos),
// predict photo K, and compare with the real photo.
//
// Both models are compared in the photo's display values (the code values as stored,
// divided by full scale: sRGB for 8-bit files), predictions clamped to [0, 1], over the
// same vertices: inside the grid, photo K's cell usable (not saturated, finite), and the
// Phong fit's albedo determined. RMSE over the three channels; PSNR = 20 log10(1 / RMSE).
#include <Eigen/Core>
#include <functional>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/rti/image_fit.h"
#include "core/rti/ptm.h"

namespace glint {

struct HoldoutRow {
  int photo = 0;                  // index in the capture
  std::string name;               // photo path
  Eigen::Vector3d light_dir_rti;  // the held-out light
  int vertices = 0;               // vertices compared
  double phong_rmse = 0, phong_psnr = 0;
  double ptm_rmse = 0, ptm_psnr = 0;
};

// Fits both models without photo k and scores them on it. With `figure`, also the
// side-by-side quality figure: the real photo | Phong relit | PTM relit, display values
// as 8-bit BGR at the grid's size each, black outside the compared pixels.
HoldoutRow EvaluateHoldout(const RtiStack& stack, const ImageGrid& grid, int k, const ImageFitInput& input,
                           const ImageFitOptions& options, cv::Mat* figure = nullptr);

// Every `stride`-th photo (0, stride, 2 stride, ...), or all for stride 1.
std::vector<int> HoldoutPhotos(int num_photos, int stride);

std::vector<HoldoutRow> EvaluateHoldouts(const RtiStack& stack, const ImageGrid& grid, const std::vector<int>& photos,
                                         const ImageFitInput& input, const ImageFitOptions& options,
                                         const std::function<void(int done, int total)>& progress = {});

// A markdown table, one row per held-out photo and a mean row.
std::string FormatHoldoutTable(const std::vector<HoldoutRow>& rows);

// Error of predicted display values against the stack's photo k over `vertices`.
void DisplayError(const RtiStack& stack, const ImageGrid& grid, int k, const std::vector<int>& vertices,
                  const std::function<Eigen::Vector3d(int v)>& predict_display, double* rmse, double* psnr);

}  // namespace glint
