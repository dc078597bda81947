#include "core/align/correspondences.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "core/util/error.h"

namespace glint {

// GLINT_CHECK_INPUT with the problem's kind (AlignInputError).
#define ALIGN_CHECK(cond, problem, stream_expr)                          \
  do {                                                                  \
    if (!(cond)) {                                                      \
      std::ostringstream align_error_stream_;                           \
      align_error_stream_ << stream_expr;                               \
      throw ::glint::AlignInputError(problem, align_error_stream_.str()); \
    }                                                                   \
  } while (false)

namespace {

struct PoseFit {
  cv::Mat rvec, tvec;
  double rms = std::numeric_limits<double>::infinity();
};

Camera MakeCamera(int width, int height, double f, double cx, double cy, const cv::Mat& rvec, const cv::Mat& tvec) {
  Camera c;
  c.model = CameraModel::kPinhole;
  c.width = width;
  c.height = height;
  c.fx = c.fy = f;
  c.cx = cx;
  c.cy = cy;
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  Eigen::Matrix3d r;
  cv::cv2eigen(R, r);
  c.cam_from_world.setIdentity();
  c.cam_from_world.topLeftCorner<3, 3>() = r;
  c.cam_from_world.topRightCorner<3, 1>() = Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  return c;
}

// Pose at a fixed focal length: SQPnP (global) then Levenberg-Marquardt.
PoseFit SolveAtFocal(const std::vector<cv::Point3d>& obj, const std::vector<cv::Point2d>& img, double f, double cx,
                     double cy) {
  const cv::Matx33d K(f, 0, cx, 0, f, cy, 0, 0, 1);
  PoseFit fit;
  try {
    if (!cv::solvePnP(obj, img, K, cv::noArray(), fit.rvec, fit.tvec, false, cv::SOLVEPNP_SQPNP)) return fit;
    cv::solvePnPRefineLM(obj, img, K, cv::noArray(), fit.rvec, fit.tvec);
  } catch (const cv::Exception&) {
    return fit;  // degenerate for OpenCV: rms stays infinite
  }
  std::vector<cv::Point2d> proj;
  cv::projectPoints(obj, fit.rvec, fit.tvec, K, cv::noArray(), proj);
  double ss = 0;
  for (std::size_t i = 0; i < obj.size(); ++i) {
    // A point behind the camera makes this focal length unusable.
    cv::Mat R;
    cv::Rodrigues(fit.rvec, R);
    const cv::Mat pc = R * cv::Mat(cv::Vec3d(obj[i].x, obj[i].y, obj[i].z)) + fit.tvec;
    if (!(pc.at<double>(2) > 0)) return PoseFit{fit.rvec, fit.tvec, std::numeric_limits<double>::infinity()};
    const double dx = proj[i].x - img[i].x, dy = proj[i].y - img[i].y;
    ss += dx * dx + dy * dy;
  }
  fit.rms = std::sqrt(ss / obj.size());
  return fit;
}

struct FocalFit {
  double f = 0;
  PoseFit pose;
};

// Minimises the RMS residual over log f: a grid, then golden-section search around the best sample.
// The profile cost: sum of squared residuals in units of the click error, plus the
// focal prior's (ln(f / f0) / sigma)^2 when there is one.
struct FocalPrior {
  double f0 = 0;           // 0: no prior
  double sigma = 0;
  double click_sigma = 1;
};

FocalFit SearchFocal(const std::vector<cv::Point3d>& obj, const std::vector<cv::Point2d>& img, double cx, double cy,
                     double f_lo, double f_hi, int grid, const FocalPrior& prior) {
  if (prior.f0 > 0) {  // search around the prior, still wide
    f_lo = std::max(f_lo, prior.f0 * std::exp(-6 * prior.sigma));
    f_hi = std::min(f_hi, prior.f0 * std::exp(6 * prior.sigma));
    if (!(f_hi > f_lo)) f_lo = f_hi = prior.f0;
  }
  auto cost = [&](double logf) {
    const double rms = SolveAtFocal(obj, img, std::exp(logf), cx, cy).rms;
    double c = obj.size() * rms * rms / (prior.click_sigma * prior.click_sigma);
    if (prior.f0 > 0) c += std::pow((logf - std::log(prior.f0)) / prior.sigma, 2);
    return c;
  };
  const double a = std::log(f_lo), b = std::log(std::max(f_hi, f_lo * (1 + 1e-9)));
  std::vector<double> logf(grid), rms(grid);
  int best = 0;
  for (int k = 0; k < grid; ++k) {
    logf[k] = a + (b - a) * k / (grid - 1);
    rms[k] = cost(logf[k]);
    if (rms[k] < rms[best]) best = k;
  }
  double lo = logf[std::max(best - 1, 0)], hi = logf[std::min(best + 1, grid - 1)];
  const double g = (std::sqrt(5.0) - 1) / 2;
  double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo);
  double f1 = cost(x1), f2 = cost(x2);
  for (int it = 0; it < 40 && hi - lo > 1e-7; ++it) {
    if (f1 < f2) {
      hi = x2;
      x2 = x1;
      f2 = f1;
      x1 = hi - g * (hi - lo);
      f1 = cost(x1);
    } else {
      lo = x1;
      x1 = x2;
      f1 = f2;
      x2 = lo + g * (hi - lo);
      f2 = cost(x2);
    }
  }
  FocalFit out;
  out.f = std::exp(0.5 * (lo + hi));
  out.pose = SolveAtFocal(obj, img, out.f, cx, cy);
  if (!(cost(std::log(out.f)) <= rms[best])) {  // the bracket search never does worse than the grid
    out.f = std::exp(logf[best]);
    out.pose = SolveAtFocal(obj, img, out.f, cx, cy);
  }
  return out;
}

template <int D>
double SpreadRatio(const std::vector<Eigen::Matrix<double, D, 1>>& pts) {
  Eigen::Matrix<double, D, 1> mean = Eigen::Matrix<double, D, 1>::Zero();
  for (const auto& p : pts) mean += p;
  mean /= static_cast<double>(pts.size());
  Eigen::MatrixXd A(pts.size(), D);
  for (std::size_t i = 0; i < pts.size(); ++i) A.row(i) = (pts[i] - mean).transpose();
  const Eigen::VectorXd s = Eigen::JacobiSVD<Eigen::MatrixXd>(A).singularValues();
  return s(0) > 0 ? s(1) / s(0) : 0.0;
}

}  // namespace

void PoseInitOptions::Check() const {
  GLINT_CHECK_INPUT(min_pairs_pose_only >= 4, "pose init: min_pairs_pose_only must be >= 4");
  GLINT_CHECK_INPUT(min_pairs_with_focal >= min_pairs_pose_only, "pose init: min_pairs_with_focal must be >= min_pairs_pose_only");
  GLINT_CHECK_INPUT(min_focal_factor > 0 && max_focal_factor > min_focal_factor, "pose init: focal search range is empty");
  GLINT_CHECK_INPUT(focal_grid >= 3, "pose init: focal_grid must be >= 3");
  GLINT_CHECK_INPUT(outlier_min_px > 0 && outlier_median_factor > 1, "pose init: outlier thresholds must be positive");
  GLINT_CHECK_INPUT(focal_prior_sigma >= 0 && click_sigma_px > 0, "pose init: focal_prior_sigma must be >= 0, click_sigma_px > 0");
  GLINT_CHECK_INPUT(min_spread_ratio > 0 && min_spread_ratio < 1, "pose init: min_spread_ratio must be in (0, 1)");
}

std::vector<Eigen::Vector3d> ResolvePairPoints(const Mesh& mesh, const std::vector<ClickedPair>& pairs) {
  std::vector<Eigen::Vector3d> pts;
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const ClickedPair& p = pairs[i];
    if (p.vertex >= 0) {
      ALIGN_CHECK(p.vertex < mesh.NumVertices(), AlignProblem::kVertexOutOfRange, "pair " << i << ": vertex " << p.vertex << " is out of range (the mesh has "
                                                               << mesh.NumVertices() << " vertices)");
      const Eigen::Vector3d x = mesh.positions[p.vertex].cast<double>();
      ALIGN_CHECK(x.allFinite(), AlignProblem::kVertexOutOfRange, "pair " << i << ": vertex " << p.vertex << " has a non-finite position");
      pts.push_back(x);
    } else {
      ALIGN_CHECK(p.vertex == -1, AlignProblem::kVertexOutOfRange, "pair " << i << ": vertex index " << p.vertex << " is negative");
      ALIGN_CHECK(p.point_world.allFinite(), AlignProblem::kNotFinite, "pair " << i << ": point is not finite");
      pts.push_back(p.point_world);
    }
  }
  return pts;
}

std::vector<double> ReprojectionResiduals(const Camera& camera, const std::vector<Eigen::Vector3d>& points_world,
                                          const std::vector<Eigen::Vector2d>& pixels) {
  std::vector<double> r(points_world.size(), std::numeric_limits<double>::infinity());
  for (std::size_t i = 0; i < points_world.size(); ++i) {
    const auto px = camera.ImgFromCam(camera.CamFromWorld(points_world[i]));
    if (px) r[i] = (*px - pixels[i]).norm();
  }
  return r;
}

double RmsResidual(const std::vector<double>& residuals, const std::vector<uint8_t>& use) {
  double ss = 0;
  int n = 0;
  for (std::size_t i = 0; i < residuals.size(); ++i) {
    if (!use.empty() && !use[i]) continue;
    if (!std::isfinite(residuals[i])) return std::numeric_limits<double>::infinity();
    ss += residuals[i] * residuals[i];
    ++n;
  }
  return n ? std::sqrt(ss / n) : 0.0;
}

PoseInit InitialisePose(const std::vector<Eigen::Vector3d>& points_world, const std::vector<Eigen::Vector2d>& pixels,
                        int width, int height, const std::optional<Camera>& initial, const PoseInitOptions& options) {
  options.Check();
  GLINT_CHECK(points_world.size() == pixels.size());
  GLINT_CHECK_INPUT(width > 0 && height > 0, "pose init: photo size " << width << "x" << height << " is empty");
  if (initial) {
    initial->Check();
    ALIGN_CHECK(initial->model == CameraModel::kPinhole, AlignProblem::kCameraMismatch, "initial camera: alignment needs a pinhole camera");
    ALIGN_CHECK(initial->width == width && initial->height == height, AlignProblem::kCameraMismatch,
                      "initial camera: " << initial->width << "x" << initial->height << " differs from the photo's "
                                         << width << "x" << height);
  }
  const int n = static_cast<int>(points_world.size());
  const bool can_estimate = options.estimate_focal && n >= options.min_pairs_with_focal;
  if (!initial) {
    ALIGN_CHECK(n >= options.min_pairs_with_focal, AlignProblem::kTooFewPairs,
                      "too few pairs: " << n << " given, " << options.min_pairs_with_focal
                                        << " needed to find the pose and focal length (or give an initial camera and at least "
                                        << options.min_pairs_pose_only << ")");
  } else {
    ALIGN_CHECK(n >= options.min_pairs_pose_only, AlignProblem::kTooFewPairs,
                      "too few pairs: " << n << " given, at least " << options.min_pairs_pose_only << " needed for the pose");
  }
  Camera bounds;
  bounds.width = width;
  bounds.height = height;
  for (int i = 0; i < n; ++i) {
    ALIGN_CHECK(pixels[i].allFinite(), AlignProblem::kNotFinite, "pair " << i << ": pixel is not finite");
    ALIGN_CHECK(bounds.InImage(pixels[i]), AlignProblem::kPixelOutsideImage, "pair " << i << ": pixel (" << pixels[i].x() << ", " << pixels[i].y()
                                                         << ") is outside the " << width << "x" << height << " photo");
    ALIGN_CHECK(points_world[i].allFinite(), AlignProblem::kNotFinite, "pair " << i << ": point is not finite");
  }
  double scale = 0;
  for (int i = 0; i < n; ++i) scale = std::max(scale, (points_world[i] - points_world[0]).norm());
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j)
      ALIGN_CHECK((points_world[i] - points_world[j]).norm() > 1e-9 * std::max(scale, 1e-30), AlignProblem::kRepeatedPoint,
                        "pairs " << i << " and " << j << " name the same 3-D point");
  ALIGN_CHECK(SpreadRatio<3>(points_world) >= options.min_spread_ratio, AlignProblem::kCollinearPoints,
                    "the pairs' 3-D points are collinear (or nearly): click points spread over the object, not along a line");
  ALIGN_CHECK(SpreadRatio<2>(pixels) >= options.min_spread_ratio, AlignProblem::kCollinearPixels,
                    "the clicked pixels are collinear (or nearly): click points spread over the photo, not along a line");

  const double cx = initial ? initial->cx : 0.5 * (width - 1);
  const double cy = initial ? initial->cy : 0.5 * (height - 1);
  const double size = std::max(width, height);
  std::vector<uint8_t> use(n, 1);
  auto fit_subset = [&](const std::vector<uint8_t>& sel, double fallback_f, double* f_out, PoseFit* pose_out) {
    std::vector<cv::Point3d> obj;
    std::vector<cv::Point2d> img;
    for (int i = 0; i < n; ++i) {
      if (!sel[i]) continue;
      obj.emplace_back(points_world[i].x(), points_world[i].y(), points_world[i].z());
      img.emplace_back(pixels[i].x(), pixels[i].y());
    }
    if (can_estimate && static_cast<int>(obj.size()) >= options.min_pairs_with_focal) {
      FocalPrior prior;
      if (initial && options.focal_prior_sigma > 0) {
        prior.f0 = initial->fx;
        prior.sigma = options.focal_prior_sigma;
      }
      prior.click_sigma = options.click_sigma_px;
      const FocalFit ff = SearchFocal(obj, img, cx, cy, options.min_focal_factor * size, options.max_focal_factor * size,
                                      options.focal_grid, prior);
      *f_out = ff.f;
      *pose_out = ff.pose;
    } else {
      *f_out = fallback_f;
      *pose_out = SolveAtFocal(obj, img, *f_out, cx, cy);
    }
  };
  double f = 0;
  PoseFit pose;
  fit_subset(use, initial ? initial->fx : 0.0, &f, &pose);  // without initial, the focal is always estimated here
  ALIGN_CHECK(std::isfinite(pose.rms), AlignProblem::kNoCameraFits,
                    "no camera fits the pairs with every clicked point in front of it (check that the pairs name this mesh's "
                    "points and this photo's pixels)");
  PoseInit out;
  out.focal_estimated = can_estimate;
  out.camera = MakeCamera(width, height, f, cx, cy, pose.rvec, pose.tvec);
  out.pairs.resize(n);

  // Leave-one-out residuals (the camera, focal length included when enough pairs
  // remain, fitted without the pair), so one wrong click cannot hide by dragging the
  // fit towards itself. Wrong clicks are removed one at a time: the worst pair is
  // flagged while its leave-one-out residual exceeds max(outlier_min_px,
  // outlier_median_factor x the RMS residual of the fit without it).
  const int required = can_estimate ? options.min_pairs_with_focal : options.min_pairs_pose_only;
  auto loo_residuals = [&](const std::vector<uint8_t>& active, std::vector<double>* loo, std::vector<double>* rms_without) {
    loo->assign(n, 0.0);
    rms_without->assign(n, 0.0);
    for (int i = 0; i < n; ++i) {
      if (!active[i]) continue;
      std::vector<uint8_t> sel = active;
      sel[i] = 0;
      double fi = 0;
      PoseFit p;
      fit_subset(sel, f, &fi, &p);  // the focal length too, when enough pairs remain
      if (!std::isfinite(p.rms)) {
        (*loo)[i] = std::numeric_limits<double>::infinity();
        continue;
      }
      const Camera c = MakeCamera(width, height, fi, cx, cy, p.rvec, p.tvec);
      (*loo)[i] = ReprojectionResiduals(c, {points_world[i]}, {pixels[i]})[0];
      (*rms_without)[i] = p.rms;
    }
  };
  if (n - 1 >= options.min_pairs_pose_only + 1) {
    std::vector<uint8_t> active(n, 1);
    std::vector<double> loo, rms_without;
    loo_residuals(active, &loo, &rms_without);
    for (int i = 0; i < n; ++i) out.pairs[i].loo_residual_px = loo[i];
    int outliers = 0;
    while (n - outliers - 1 >= std::max(required, options.min_pairs_pose_only + 1) && 2 * (outliers + 1) < n) {
      int worst = -1;
      for (int i = 0; i < n; ++i)
        if (active[i] && (worst < 0 || !(loo[i] <= loo[worst]))) worst = i;
      const double threshold = std::max(options.outlier_min_px, options.outlier_median_factor * rms_without[worst]);
      if (loo[worst] <= threshold) break;
      out.pairs[worst].outlier = true;
      active[worst] = 0;
      ++outliers;
      loo_residuals(active, &loo, &rms_without);
      // The kept pairs' leave-one-out residuals, now without the wrong click pulling.
      for (int i = 0; i < n; ++i)
        if (active[i]) out.pairs[i].loo_residual_px = loo[i];
    }
    if (options.refit_without_outliers && outliers > 0) {
      double f2 = 0;
      PoseFit pose2;
      fit_subset(active, f, &f2, &pose2);
      if (std::isfinite(pose2.rms)) {
        use = active;
        out.camera = MakeCamera(width, height, f2, cx, cy, pose2.rvec, pose2.tvec);
      }
    }
  }
  const std::vector<double> r = ReprojectionResiduals(out.camera, points_world, pixels);
  for (int i = 0; i < n; ++i) out.pairs[i].residual_px = r[i];
  out.rms_px = RmsResidual(r, use);
  out.pairs_used = static_cast<int>(std::count(use.begin(), use.end(), 1));
  ALIGN_CHECK(std::isfinite(out.rms_px), AlignProblem::kNoCameraFits, "the fitted camera puts a clicked point behind it (inconsistent pairs)");
  out.camera.Check();
  return out;
}

}  // namespace glint
