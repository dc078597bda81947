#include "core/align/refine.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/util/error.h"

namespace glint {
namespace {

constexpr double kDegToRad = M_PI / 180.0;

// The pose parameters: a rotation (axis-angle, radians) about the object's centre
// in the initial camera frame, a translation in that frame in units of the object's
// distance, and the log of the focal length's scale.
struct PoseParam {
  Camera initial;
  Eigen::Vector3d center_cam;  // object centre in the initial camera frame
  double distance = 1;         // its depth

  Camera Apply(const Eigen::VectorXd& p) const {
    const Eigen::Vector3d w = p.head<3>();
    const double angle = w.norm();
    const Eigen::Matrix3d dr =
        angle > 0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
    const Eigen::Matrix3d r0 = initial.RotationCamFromWorld();
    const Eigen::Vector3d t0 = initial.cam_from_world.topRightCorner<3, 1>();
    Camera c = initial;
    c.cam_from_world.topLeftCorner<3, 3>() = dr * r0;
    c.cam_from_world.topRightCorner<3, 1>() = dr * (t0 - center_cam) + center_cam + distance * p.segment<3>(3);
    if (p.size() > 6) {
      const double s = std::exp(p(6));
      c.fx = initial.fx * s;
      c.fy = initial.fy * s;
    }
    return c;
  }
};

struct Level {
  cv::Mat grey;
  cv::Mat unusable;
};

// The finest level's size: the photo, reduced to max_working_width.
cv::Size WorkingSize(const Camera& camera, const RefineOptions& options) {
  if (camera.width <= options.max_working_width) return {camera.width, camera.height};
  const double s = static_cast<double>(options.max_working_width) / camera.width;
  return {options.max_working_width, std::max(1, static_cast<int>(std::lround(camera.height * s)))};
}

Level MakeLevel(const cv::Mat& grey_full, const cv::Mat& unusable_full, cv::Size size) {
  Level l;
  if (size == grey_full.size()) {
    l.grey = grey_full;
    l.unusable = unusable_full;
    return l;
  }
  cv::resize(grey_full, l.grey, size, 0, 0, cv::INTER_AREA);
  if (!unusable_full.empty()) {
    cv::Mat bad;
    cv::Mat f;
    unusable_full.convertTo(f, CV_32F);
    cv::resize(f, bad, size, 0, 0, cv::INTER_AREA);
    l.unusable = bad > 0;
  }
  return l;
}

double PairLoss(const Camera& camera, const RefineInput& in, double sigma) {
  double sum = 0;
  int n = 0;
  for (std::size_t i = 0; i < in.pair_points_world.size(); ++i) {
    if (!in.pair_use.empty() && !in.pair_use[i]) continue;
    const auto px = camera.ImgFromCam(camera.CamFromWorld(in.pair_points_world[i]));
    if (!px) return std::numeric_limits<double>::infinity();
    const double r2 = (*px - in.pair_pixels[i]).squaredNorm() / (sigma * sigma);
    sum += std::log1p(r2);  // Cauchy: a wrong click pulls with bounded force
    ++n;
  }
  return n ? sum / n : 0.0;
}

}  // namespace

void RefineOptions::Check() const {
  mi.Check();
  GLINT_CHECK_INPUT(levels >= 1 && levels <= 8, "align: levels must be in [1, 8]");
  GLINT_CHECK_INPUT(max_working_width >= 16, "align: max_working_width must be >= 16");
  GLINT_CHECK_INPUT(min_level_width >= 8, "align: min_level_width must be >= 8");
  GLINT_CHECK_INPUT(supersample >= 1 && supersample <= 4, "align: supersample must be in [1, 4]");
  GLINT_CHECK_INPUT(correspondence_weight >= 0 && std::isfinite(correspondence_weight),
                    "align: correspondence_weight must be >= 0");
  GLINT_CHECK_INPUT(click_sigma_px > 0, "align: click_sigma_px must be > 0");
  GLINT_CHECK_INPUT(evaluations_per_level >= 10, "align: evaluations_per_level must be >= 10");
  GLINT_CHECK_INPUT(restarts >= 0, "align: restarts must be >= 0");
  GLINT_CHECK_INPUT(rotation_step_deg > 0 && translation_step > 0 && depth_step > 0 && focal_step > 0,
                    "align: simplex steps must be > 0");
}

double MutualInformationAt(AlignRenderer& renderer, const Camera& camera, const RefineInput& input,
                           const RefineOptions& options) {
  options.Check();
  const cv::Mat grey = PhotoGreyForMi(input.photo_rgb);
  const cv::Size size = WorkingSize(camera, options);
  const Level l = MakeLevel(grey, input.unusable, size);
  const Camera c = ResizedCamera(camera, size.width, size.height);
  return AlignmentMutualInformation(renderer.Render(c, options.supersample), l.grey, l.unusable, options.mi);
}

int MaxRefineEvaluations(const RefineOptions& options, int levels_run) {
  if (options.method == AlignRefinement::kNone) return 1;
  // Per level: the start MI, the objective at the start, each restart's budget, the end MI;
  // then the first and the last MI at the finest level.
  return 2 + levels_run * (3 + (options.restarts + 1) * options.evaluations_per_level);
}

RefineResult RefineCamera(AlignRenderer& renderer, const Camera& initial, const RefineInput& input,
                          const RefineOptions& options, const RefineMonitor& monitor) {
  options.Check();
  initial.Check();
  GLINT_CHECK_INPUT(initial.model == CameraModel::kPinhole, "align: the camera must be pinhole");
  GLINT_CHECK_INPUT(input.photo_rgb.type() == CV_32FC3 && input.photo_rgb.cols == initial.width &&
                        input.photo_rgb.rows == initial.height,
                    "align: photo " << input.photo_rgb.cols << "x" << input.photo_rgb.rows << " differs from the camera's "
                                    << initial.width << "x" << initial.height);
  assert(input.pair_points_world.size() == input.pair_pixels.size());
  RefineResult res;
  res.camera = initial;
  const cv::Mat grey = PhotoGreyForMi(input.photo_rgb);
  const cv::Size finest = WorkingSize(initial, options);
  std::vector<cv::Size> sizes;
  for (int l = 0; l < options.levels; ++l) {
    const int div = 1 << (options.levels - 1 - l);
    const cv::Size s(std::max(1, finest.width / div), std::max(1, finest.height / div));
    if (s.width < options.min_level_width && l + 1 < options.levels) continue;
    sizes.push_back(s);
  }
  const Level finest_level = MakeLevel(grey, input.unusable, finest);
  RefineProgress progress;
  progress.levels = static_cast<int>(sizes.size());
  progress.max_evaluations = MaxRefineEvaluations(options, progress.levels);
  auto mi_at = [&](const Camera& cam, const Level& level) {
    const Camera c = ResizedCamera(cam, level.grey.cols, level.grey.rows);
    ++res.evaluations;
    const double mi =
        AlignmentMutualInformation(renderer.Render(c, options.supersample), level.grey, level.unusable, options.mi);
    progress.evaluations = res.evaluations;
    if (monitor && !monitor(progress)) throw AlignCancelled();
    return mi;
  };
  res.mi_initial = mi_at(initial, finest_level);
  res.mi_final = res.mi_initial;
  if (options.method == AlignRefinement::kNone) return res;
  const double weight = options.method == AlignRefinement::kMutualCorrespondences ? options.correspondence_weight : 0.0;
  const int dims = options.refine_focal ? 7 : 6;
  Camera current = initial;
  for (std::size_t li = 0; li < sizes.size(); ++li) {
    progress.level = static_cast<int>(li);
    const Level level = MakeLevel(grey, input.unusable, sizes[li]);
    PoseParam param;
    param.initial = current;
    param.center_cam = current.CamFromWorld(input.object_center_world);
    param.distance = std::max(std::abs(param.center_cam.z()), 1e-9);
    auto objective = [&](const Eigen::VectorXd& p) {
      const Camera c = param.Apply(p);
      double cost = -mi_at(c, level);
      if (weight > 0) cost += weight * PairLoss(c, input, options.click_sigma_px);
      return cost;
    };
    // Steps shrink with the level: a pixel at this level is 2^(levels-1-li) finest pixels.
    const double shrink = std::pow(0.5, static_cast<double>(li));
    Eigen::VectorXd step(dims);
    step << Eigen::Vector3d::Constant(options.rotation_step_deg * kDegToRad * shrink),
        options.translation_step * shrink, options.translation_step * shrink, options.depth_step * shrink;
    if (dims == 7) step(6) = options.focal_step * shrink;
    NelderMeadOptions nm;
    nm.max_evaluations = options.evaluations_per_level;
    nm.x_tolerance = 0.02;
    nm.f_tolerance = 1e-6;
    RefineLevel rl;
    rl.width = level.grey.cols;
    rl.height = level.grey.rows;
    const int before = res.evaluations;
    Eigen::VectorXd x = Eigen::VectorXd::Zero(dims);
    rl.mi_start = mi_at(current, level);
    double fbest = objective(x);
    for (int r = 0; r <= options.restarts; ++r) {
      const NelderMeadResult nmr = MinimiseNelderMead(objective, x, r == 0 ? step : Eigen::VectorXd(step * 0.5), nm);
      if (nmr.f < fbest) {
        fbest = nmr.f;
        x = nmr.x;
      }
    }
    current = param.Apply(x);
    rl.mi_end = mi_at(current, level);
    rl.evaluations = res.evaluations - before;
    res.levels.push_back(rl);
  }
  res.camera = current;
  res.mi_final = mi_at(current, finest_level);
  return res;
}

}  // namespace glint
