#include "core/align/refine.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <optional>
#include <opencv2/imgproc.hpp>

#include "core/util/error.h"

namespace glint {
namespace {

constexpr double kDegToRad = M_PI / 180.0;

// The search's coordinates, relative to the camera it starts from (`initial`): a
// rotation (axis-angle, radians) about the object's centre in that camera's frame,
// then a translation across the view axis in units of the object's distance, then
// along it, then the focal length:
//  - kJoint: p(5) moves the camera along its axis by that fraction of the distance,
//    p(6) is the log of the focal length's factor;
//  - kDolly (and kDollyLine's line search and polish): p(5) is the log of the
//    distance's factor (the image scale at the object's centre changes by exp(-p(5))),
//    p(6) the dolly: focal length and distance both scale by exp(p(6)), which keeps the
//    image scale at the centre and changes only the perspective, the direction in which
//    the objective is flattest.
struct PoseParam {
  Camera initial;
  Eigen::Vector3d center_cam;  // object centre in the initial camera frame
  double distance = 1;         // its depth
  bool dolly = true;           // kDolly coordinates (else kJoint)

  Camera Apply(const Eigen::VectorXd& p) const {
    const Eigen::Vector3d w = p.head<3>();
    const double angle = w.norm();
    const Eigen::Matrix3d dr =
        angle > 0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
    const Eigen::Matrix3d r0 = initial.RotationCamFromWorld();
    const Eigen::Vector3d t0 = initial.cam_from_world.topRightCorner<3, 1>();
    Camera c = initial;
    c.cam_from_world.topLeftCorner<3, 3>() = dr * r0;
    Eigen::Vector3d t = dr * (t0 - center_cam) + center_cam;
    const double d = p.size() > 6 ? p(6) : 0.0;
    t.x() += distance * p(3);
    t.y() += distance * p(4);
    t.z() += dolly ? distance * std::expm1(p(5) + d) : distance * p(5);
    c.cam_from_world.topRightCorner<3, 1>() = t;
    if (p.size() > 6) {
      const double s = std::exp(d);
      c.fx = initial.fx * s;
      c.fy = initial.fy * s;
    }
    return c;
  }
};

// The Jacobian (2n x dims) of the front-facing shape points' pixels (those inside the
// image) with respect to the search's coordinates, photo pixels per unit; empty with
// fewer than 8 such points.
Eigen::MatrixXd ShapeJacobian(const PoseParam& param, const RefineInput& in, int dims) {
  std::vector<Eigen::Vector3d> pts;
  const Eigen::Vector3d eye = param.initial.CenterWorld();
  for (std::size_t i = 0; i < in.shape_points_world.size(); ++i) {
    const Eigen::Vector3d& p = in.shape_points_world[i];
    if (i < in.shape_normals_world.size() && in.shape_normals_world[i].dot(eye - p) <= 0) continue;
    const auto px = param.initial.ImgFromCam(param.initial.CamFromWorld(p));
    if (px && param.initial.InImage(*px)) pts.push_back(p);
  }
  if (pts.size() < 8) return {};
  const int n = static_cast<int>(pts.size());
  Eigen::MatrixXd j(2 * n, dims);
  const double h = 1e-5;
  for (int k = 0; k < dims; ++k) {
    Eigen::VectorXd a = Eigen::VectorXd::Zero(dims), b = Eigen::VectorXd::Zero(dims);
    a(k) = h;
    b(k) = -h;
    const Camera ca = param.Apply(a), cb = param.Apply(b);
    for (int i = 0; i < n; ++i) {
      const auto pa = ca.ImgFromCam(ca.CamFromWorld(pts[i]));
      const auto pb = cb.ImgFromCam(cb.CamFromWorld(pts[i]));
      if (!pa || !pb) return {};
      j.block<2, 1>(2 * i, k) = (*pa - *pb) / (2 * h);
    }
  }
  return j;
}

// The other six coordinates' change per unit of dolly that keeps the shape points'
// image (the front-facing ones, in the least-squares sense) where it is: the line
// search then follows the valley floor instead of crossing it. nullopt without enough
// shape points in view.
std::optional<Eigen::VectorXd> DollyCompensation(const PoseParam& param, const RefineInput& in) {
  const Eigen::MatrixXd j = ShapeJacobian(param, in, 7);
  if (j.size() == 0) return std::nullopt;
  const Eigen::VectorXd c = j.leftCols<6>().colPivHouseholderQr().solve(-j.col(6));
  if (!c.allFinite()) return std::nullopt;
  Eigen::VectorXd u(7);
  u << c, 1.0;
  return u;
}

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
  GLINT_CHECK_INPUT(rotation_step_deg > 0 && translation_step > 0 && depth_step > 0 && focal_step > 0 && dolly_step > 0,
                    "align: simplex steps must be > 0");
  GLINT_CHECK_INPUT(dolly_range > 0 && dolly_range <= 1, "align: dolly_range must be in (0, 1]");
  GLINT_CHECK_INPUT(dolly_points >= 3 && dolly_points <= 101, "align: dolly_points must be in [3, 101]");
  GLINT_CHECK_INPUT(polish_evaluations >= 0, "align: polish_evaluations must be >= 0");
}

void SampleShapePoints(const Mesh& mesh, int max_points, RefineInput* input) {
  GLINT_CHECK(max_points > 0);
  input->shape_points_world.clear();
  input->shape_normals_world.clear();
  std::vector<int> usable;
  for (int i = 0; i < mesh.NumVertices(); ++i) {
    if (!mesh.valid.empty() && !mesh.valid[i]) continue;
    if (i >= static_cast<int>(mesh.normals.size()) || !(mesh.normals[i].squaredNorm() > 0)) continue;
    if (!mesh.positions[i].allFinite() || !mesh.normals[i].allFinite()) continue;
    usable.push_back(i);
  }
  const double stride = std::max(1.0, static_cast<double>(usable.size()) / max_points);
  for (double k = 0; k < usable.size(); k += stride) {
    const int i = usable[static_cast<std::size_t>(k)];
    input->shape_points_world.push_back(mesh.positions[i].cast<double>());
    input->shape_normals_world.push_back(mesh.normals[i].cast<double>());
  }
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
  int n = 2 + levels_run * (3 + (options.restarts + 1) * options.evaluations_per_level);
  if (options.refine_focal && options.focal_search == FocalSearch::kDollyLine)
    n += options.dolly_points + 2 + options.polish_evaluations;  // the line, 0 and the parabola's vertex, the polish
  return n;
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
  GLINT_CHECK(input.pair_points_world.size() == input.pair_pixels.size());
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
    // kDollyLine keeps kJoint's coordinates in the pyramid: on nearly flat objects the
    // dolly coordinate lets the simplex wander along the flat valley (measured).
    param.dolly = options.focal_search == FocalSearch::kDolly;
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
    if (dims == 7) step(6) = (param.dolly ? options.dolly_step : options.focal_step) * shrink;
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
  std::optional<Eigen::VectorXd> dolly_dir;
  PoseParam line_param;
  if (dims == 7 && options.focal_search == FocalSearch::kDollyLine) {
    line_param.initial = current;
    line_param.center_cam = current.CamFromWorld(input.object_center_world);
    line_param.distance = std::max(std::abs(line_param.center_cam.z()), 1e-9);
    dolly_dir = DollyCompensation(line_param, input);
  }
  if (dolly_dir) {
    // The focal length and the distance trade off along a long, shallow, curved valley
    // that the simplex crosses rather than follows: search along it directly at the
    // finest level, the other parameters moved with the dolly so the mesh's image stays.
    const PoseParam& param = line_param;
    const Eigen::VectorXd& u = *dolly_dir;
    auto objective = [&](const Eigen::VectorXd& p, double* mi) {
      const Camera c = param.Apply(p);
      *mi = mi_at(c, finest_level);
      double cost = -*mi;
      if (weight > 0) cost += weight * PairLoss(c, input, options.click_sigma_px);
      return cost;
    };
    // Finest-level simplex steps.
    const double shrink = std::pow(0.5, static_cast<double>(sizes.size() - 1));
    Eigen::VectorXd step(7);
    step << Eigen::Vector3d::Constant(options.rotation_step_deg * kDegToRad * shrink),
        options.translation_step * shrink, options.translation_step * shrink, options.depth_step * shrink,
        options.dolly_step * shrink;
    NelderMeadOptions nm;
    nm.x_tolerance = 0.02;
    nm.f_tolerance = 1e-6;
    // The samples of the line and their coordinates.
    std::vector<DollySample> line;
    std::vector<Eigen::VectorXd> xs;
    auto sample = [&](double d) {
      DollySample ds;
      ds.log_focal_change = d;
      xs.push_back(d * u);
      ds.objective = objective(xs.back(), &ds.mi);
      res.dolly_line.push_back(ds);
      line.push_back(ds);
      return ds;
    };
    for (int k = 0; k < options.dolly_points; ++k)
      sample(options.dolly_range * (2.0 * k / (options.dolly_points - 1) - 1.0));
    if (options.dolly_points % 2 == 0) sample(0.0);
    std::vector<int> order(line.size());  // by dolly
    for (std::size_t k = 0; k < order.size(); ++k) order[k] = static_cast<int>(k);
    std::sort(order.begin(), order.end(),
              [&](int a, int b) { return line[a].log_focal_change < line[b].log_focal_change; });
    // The objective along the line is shallow and a little noisy (pixel coverage): a
    // parabola through the best sample and its neighbours locates the minimum better
    // than the best sample alone; it is taken only where it scores better.
    int best = 0;
    for (std::size_t k = 1; k < order.size(); ++k)
      if (line[order[k]].objective < line[order[best]].objective) best = static_cast<int>(k);
    const int lo = std::max(0, best - 3), hi = std::min(static_cast<int>(order.size()) - 1, best + 3);
    Eigen::VectorXd x = xs[order[best]];
    double f_best = line[order[best]].objective;
    if (hi - lo >= 2) {
      Eigen::MatrixXd a(hi - lo + 1, 3);
      Eigen::VectorXd b(hi - lo + 1);
      for (int k = lo; k <= hi; ++k) {
        const double d = line[order[k]].log_focal_change;
        a.row(k - lo) << 1, d, d * d;
        b(k - lo) = line[order[k]].objective;
      }
      const Eigen::Vector3d q = a.colPivHouseholderQr().solve(b);
      if (q(2) > 0) {
        const double d = std::clamp(-q(1) / (2 * q(2)), line[order[lo]].log_focal_change,
                                    line[order[hi]].log_focal_change);
        const DollySample v = sample(d);
        if (v.objective < f_best) {
          f_best = v.objective;
          x = xs.back();
        }
      }
    }
    if (options.polish_evaluations > 0) {
      // A short simplex over all seven from there, half the finest level's steps.
      nm.max_evaluations = options.polish_evaluations;
      double mi = 0;
      const NelderMeadResult nmr =
          MinimiseNelderMead([&](const Eigen::VectorXd& p) { return objective(p, &mi); }, x, step * 0.5, nm);
      if (nmr.f < f_best) x = nmr.x;
    }
    current = param.Apply(x);
  }
  res.camera = current;
  res.mi_final = mi_at(current, finest_level);
  return res;
}

}  // namespace glint
