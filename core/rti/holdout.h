#pragma once
// Leave-one-out evaluation of image-space models: fit without photo K (normals by
// photometric stereo re-estimated without it too, when they come from the photos),
// predict photo K, and compare with the real photo. The models, side by side:
//   phong:          the image-space Phong fit (image_fit.h), no cast shadows;
//   phong+shadows:  the same normals integrated to heights, cast shadows predicted
//                   from them in the fit and in the relit photo (image_fit.h);
//   hybrid:         phong+shadows plus the residual chosen per pixel by the fit's own
//                   leave-one-out (hybrid.h), itself fitted without photo K;
//   ptm:            the classic PTM (ptm.h).
//
// Every model is compared in the photo's display values (the code values as stored,
// divided by full scale: sRGB for 8-bit files), predictions clamped to [0, 1], in two
// regions:
//   mask:  the same vertices for every model: inside the grid, photo K's cell usable
//          (not saturated, finite), and the Phong fit's albedo determined;
//   image: every cell of the photo usable in photo K, the prediction black outside the
//          grid (what a viewer shows there).
// RMSE over the three channels; PSNR = 20 log10(1 / RMSE). SSIM (image_quality.h,
// Wang et al. 2004, L = 1) of the predicted image against the photo at cell resolution:
// over the whole image, and its map's mean over the windows centred in the mask (NaN for
// a grid smaller than the 11-cell window).
#include <Eigen/Core>
#include <array>
#include <functional>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/rti/hybrid.h"
#include "core/rti/image_fit.h"
#include "core/rti/ptm.h"
#include "core/util/enum_names.h"

namespace glint {

// The models leave-one-out compares, side by side.
enum class RtiModelKind { kPhong, kPhongShadows, kHybrid, kPtm };
inline constexpr EnumName<RtiModelKind> kRtiModelKindNames[] = {{RtiModelKind::kPhong, "phong"},
                                                                {RtiModelKind::kPhongShadows, "phong+shadows"},
                                                                {RtiModelKind::kHybrid, "hybrid"},
                                                                {RtiModelKind::kPtm, "ptm"}};
inline constexpr int kNumRtiModels = 4;

struct ModelScore {
  double rmse = 0, psnr = 0;  // inside the mask
  double image_psnr = 0;      // over the whole image
  double ssim = 0;            // inside the mask
  double image_ssim = 0;      // over the whole image
};

struct HoldoutRow {
  int photo = 0;                  // index in the capture
  std::string name;               // photo path
  Eigen::Vector3d light_dir_rti;  // the held-out light
  int vertices = 0;               // vertices compared (the mask)
  int image_cells = 0;            // cells compared over the whole image
  std::array<ModelScore, kNumRtiModels> score;  // indexed by RtiModelKind
  // The hybrid's physical part over the grid's vertices: [0] the base alone, [d] the
  // base plus a residual of degree d (1..kHybridMaxDegree); and the mean weight of its
  // zero-base polynomial (HybridModel::blend).
  std::array<int, kHybridMaxDegree + 1> hybrid_choice{};
  double hybrid_blend = 0;
  const ModelScore& Of(RtiModelKind m) const { return score[static_cast<int>(m)]; }
};

// Fits every model without photo k and scores them on it. With `figure`, also the
// side-by-side quality figure: the real photo | phong | phong+shadows | hybrid | ptm,
// display values as 8-bit BGR at the grid's size each, black outside the compared
// pixels (the mask). `options.cast_shadows` is ignored: phong is fitted without,
// phong+shadows with.
HoldoutRow EvaluateHoldout(const RtiStack& stack, const ImageGrid& grid, int k, const ImageFitInput& input,
                           const ImageFitOptions& options, const HybridOptions& hybrid, cv::Mat* figure = nullptr);

// Every `stride`-th photo (0, stride, 2 stride, ...), or all for stride 1.
std::vector<int> HoldoutPhotos(int num_photos, int stride);

std::vector<HoldoutRow> EvaluateHoldouts(const RtiStack& stack, const ImageGrid& grid, const std::vector<int>& photos,
                                         const ImageFitInput& input, const ImageFitOptions& options,
                                         const HybridOptions& hybrid, const std::function<void(int done, int total)>& progress = {},
                                         std::vector<cv::Mat>* figures = nullptr);

// A markdown table, one row per held-out photo and a mean row: per model side by side
// PSNR (mask, image, dB) and SSIM (mask, image); then a line with the hybrid's worst
// photo against the PTM (mask PSNR) and how many photos it is within 1 dB of the PTM or
// better, and the hybrid's mean choice shares and blend weight.
std::string FormatHoldoutTable(const std::vector<HoldoutRow>& rows);

// Error of predicted display values against the stack's photo k over `vertices`.
void DisplayError(const RtiStack& stack, const ImageGrid& grid, int k, const std::vector<int>& vertices,
                  const std::function<Eigen::Vector3d(int v)>& predict_display, double* rmse, double* psnr);

}  // namespace glint
