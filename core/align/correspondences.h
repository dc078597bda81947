#pragma once
// Clicked correspondences (a mesh vertex or 3-D point and its pixel in the photo) and
// the camera they determine: pose and focal length from OpenCV's PnP with a 1-D
// search over the focal length, and per-pair residuals so a wrong click stands out.
#include <Eigen/Core>
#include <optional>
#include <vector>

#include "core/camera/camera.h"
#include "core/mesh/mesh.h"
#include "core/util/error.h"

namespace glint {

// What is wrong with a set of clicked pairs (the daemon turns each into a stable error
// code; the CLI prints the message).
enum class AlignProblem {
  kTooFewPairs,          // fewer pairs than the pose (or pose and focal length) needs
  kVertexOutOfRange,     // a vertex index beyond the mesh, or a vertex without a finite position
  kPixelOutsideImage,    // a clicked pixel outside the photo
  kNotFinite,            // a NaN/Inf point or pixel
  kRepeatedPoint,        // two pairs name the same 3-D point
  kCollinearPoints,      // the 3-D points lie on a line
  kCollinearPixels,      // the clicked pixels lie on a line
  kNoCameraFits,         // no camera puts every clicked point in front of it
  kMeshNotInPhoto,       // the mesh does not project into the photo with the clicks' camera
  kCameraMismatch,       // the initial camera is not pinhole or not the photo's size
};

// Bad clicked pairs: an InputError that also says which problem it is.
class AlignInputError : public InputError {
 public:
  AlignInputError(AlignProblem problem, const std::string& message) : InputError(message), problem_(problem) {}
  AlignProblem Problem() const { return problem_; }

 private:
  AlignProblem problem_;
};

// One clicked pair. Either `vertex` (an index into the mesh) or `point_world`.
struct ClickedPair {
  int vertex = -1;                                   // mesh vertex index; -1: use point_world
  Eigen::Vector3d point_world = Eigen::Vector3d::Zero();  // world frame (mesh units), when vertex < 0
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();   // photo pixel (integer = pixel centre)
};

// The pairs' 3-D points in the world frame. InputError naming the pair when a vertex
// index is out of range or invalid (NaN), or a point is not finite.
std::vector<Eigen::Vector3d> ResolvePairPoints(const Mesh& mesh, const std::vector<ClickedPair>& pairs);

struct PoseInitOptions {
  int min_pairs_with_focal = 6;     // pairs needed to estimate the focal length as well (default 6)
  int min_pairs_pose_only = 4;      // pairs needed for the pose at a known focal length (default 4)
  bool estimate_focal = true;       // search the focal length (default true; false: keep the initial camera's)
  double min_focal_factor = 0.25;   // focal search from this times max(width, height) (default 0.25: ~127 deg hfov)
  double max_focal_factor = 8.0;    // ... to this times max(width, height) (default 8: ~7 deg hfov)
  int focal_grid = 48;              // log-spaced focal samples before the golden-section search (default 48)
  double outlier_min_px = 8.0;      // a pair is flagged when its leave-one-out residual exceeds this (default 8 px)
  double outlier_median_factor = 4.0;  // ... and this times the RMS residual of the fit without it (default 4)
  bool refit_without_outliers = true;  // refit once without flagged pairs when enough remain (default true)
  double focal_prior_sigma = 0.15;  // with an initial camera: its focal length as a log-normal prior of this relative width (default 15%; 0: none)
  double click_sigma_px = 3.0;      // expected click error, weighs the prior against the residuals (default 3 px)
  double min_spread_ratio = 1e-3;   // second/first singular value of the centred points below this: collinear (default 1e-3)
  void Check() const;
};

struct PairResidual {
  double residual_px = 0;            // |projection - click| with the fitted camera
  double loo_residual_px = 0;        // the same with the camera fitted without this pair, and (for kept pairs)
                                     // without the flagged ones (0 when not computed)
  bool outlier = false;              // flagged as a likely wrong click (excluded from the fit when refit)
};

struct PoseInit {
  Camera camera;                     // pinhole, fx = fy, principal point fixed
  std::vector<PairResidual> pairs;   // per input pair, same order
  double rms_px = 0;                 // RMS residual over the pairs used in the fit
  int pairs_used = 0;                // pairs in the final fit (outliers removed when refit)
  bool focal_estimated = false;      // false: the initial camera's focal length was kept
};

// The camera from clicked pairs for a photo of width x height pixels. `initial`, when
// given, supplies the principal point (else the image centre) and the focal length
// used when it is not estimated (fewer than min_pairs_with_focal pairs, or
// estimate_focal false); when the focal length is estimated, the initial camera's is a
// prior (focal_prior_sigma), since clicks alone often leave focal length and distance
// trading off. InputError for: too few pairs, a pixel outside the image,
// non-finite values, repeated points, collinear points or pixels, and a fit that puts
// a clicked point behind the camera.
PoseInit InitialisePose(const std::vector<Eigen::Vector3d>& points_world, const std::vector<Eigen::Vector2d>& pixels,
                        int width, int height, const std::optional<Camera>& initial, const PoseInitOptions& options = {});

// Reprojection residuals (pixels) of points under a camera; +inf for a point behind it.
std::vector<double> ReprojectionResiduals(const Camera& camera, const std::vector<Eigen::Vector3d>& points_world,
                                          const std::vector<Eigen::Vector2d>& pixels);
// RMS of the finite residuals over the selected pairs (all when `use` is empty).
double RmsResidual(const std::vector<double>& residuals, const std::vector<uint8_t>& use = {});

}  // namespace glint
