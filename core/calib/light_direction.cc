#include "core/calib/light_direction.h"

#include <algorithm>
#include <cmath>
#include <Eigen/Dense>

#include "core/util/error.h"

namespace glint {

namespace {

constexpr double kPi = 3.14159265358979323846;

// RTI frame from the camera frame (x right, y down, z forward).
Eigen::Vector3d RtiFromCam(const Eigen::Vector3d& d_cam) { return Eigen::Vector3d(d_cam.x(), -d_cam.y(), -d_cam.z()); }

}  // namespace

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double c = a.normalized().dot(b.normalized());
  const double s = a.normalized().cross(b.normalized()).norm();
  return std::atan2(s, c) * 180.0 / kPi;
}

std::optional<SphereInCamera> SphereFromOutline(const Camera& camera, const std::vector<Eigen::Vector2d>& rim_px) {
  if (rim_px.size() < 5 || camera.model != CameraModel::kPinhole) return std::nullopt;
  std::vector<Eigen::Vector3d> rays;
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();
  for (const auto& p : rim_px) {
    rays.push_back(camera.RayDirCam(p));
    axis += rays.back();
  }
  axis.normalize();
  double half = 0;
  for (const auto& r : rays) half += std::acos(std::clamp(r.dot(axis), -1.0, 1.0));
  half /= static_cast<double>(rays.size());
  // Gauss-Newton on (angle(ray, axis) - half), the axis perturbed in its tangent plane.
  for (int it = 0; it < 50; ++it) {
    Eigen::Vector3d e1 = axis.cross(Eigen::Vector3d::UnitX());
    if (e1.norm() < 0.5) e1 = axis.cross(Eigen::Vector3d::UnitY());
    e1.normalize();
    const Eigen::Vector3d e2 = axis.cross(e1);
    Eigen::Matrix3d jtj = Eigen::Matrix3d::Zero();
    Eigen::Vector3d jtr = Eigen::Vector3d::Zero();
    for (const auto& r : rays) {
      const double c = std::clamp(r.dot(axis), -1.0, 1.0);
      const double ang = std::acos(c), s = std::max(std::sin(ang), 1e-12);
      const Eigen::Vector3d j(-r.dot(e1) / s, -r.dot(e2) / s, -1.0);
      jtj += j * j.transpose();
      jtr += j * (ang - half);
    }
    const Eigen::Vector3d d = jtj.ldlt().solve(-jtr);
    if (!d.allFinite()) return std::nullopt;
    axis = (axis + d[0] * e1 + d[1] * e2).normalized();
    half += d[2];
    if (d.norm() < 1e-12) break;
  }
  if (!(half > 1e-9 && half < 0.5 * kPi)) return std::nullopt;
  return SphereInCamera{axis, half};
}

std::optional<Eigen::Vector3d> LightDirRtiFromHighlight(const SphereInCamera& sphere, const Eigen::Vector2d& px,
                                                        const Camera& camera) {
  if (!px.allFinite()) return std::nullopt;
  // Unit radius: the centre at 1/sin(half-angle) along its direction.
  const Eigen::Vector3d c = sphere.center_dir_cam.normalized() / std::sin(sphere.half_angle_rad);
  const Eigen::Vector3d d = camera.RayDirCam(px);
  const double b = d.dot(c);
  double disc = b * b - (c.squaredNorm() - 1.0);
  // A pixel just outside the fitted outline (sub-pixel): clamp to the tangent point.
  if (disc < 0) {
    if (disc < -1e-3) return std::nullopt;
    disc = 0;
  }
  const double t = b - std::sqrt(disc);
  const Eigen::Vector3d n = (t * d - c).normalized();
  const Eigen::Vector3d v = -d;  // towards the camera
  const Eigen::Vector3d l_cam = (2.0 * n.dot(v) * n - v).normalized();
  return RtiFromCam(l_cam).normalized();
}

std::optional<Eigen::Vector3d> LightDirRtiFromHighlight(const ImageCircle& sphere, const Eigen::Vector2d& px,
                                                        ViewRayModel model, const Camera* camera,
                                                        const std::vector<Eigen::Vector2d>* rim_px) {
  GLINT_CHECK_INPUT(sphere.radius_px > 0 && sphere.center_px.allFinite(), "light direction: invalid sphere circle");
  if (!px.allFinite()) return std::nullopt;
  if (model == ViewRayModel::kOrthographic || (camera && camera->model == CameraModel::kOrthographic)) {
    // Normal from the image offset (image y down, RTI y up); view (0, 0, 1).
    const double nx = (px.x() - sphere.center_px.x()) / sphere.radius_px;
    const double ny = -(px.y() - sphere.center_px.y()) / sphere.radius_px;
    const double r2 = nx * nx + ny * ny;
    if (r2 > 1.0) return std::nullopt;
    const Eigen::Vector3d n(nx, ny, std::sqrt(1.0 - r2));
    const Eigen::Vector3d v(0, 0, 1);
    return (2.0 * n.dot(v) * n - v).normalized();
  }
  GLINT_CHECK_INPUT(camera != nullptr, "light direction: the perspective view ray needs a pinhole camera");
  std::vector<Eigen::Vector2d> circle_pts;
  if (!rim_px || rim_px->size() < 5) {
    for (int i = 0; i < 72; ++i) {
      const double th = 2 * kPi * i / 72;
      circle_pts.push_back(sphere.center_px + sphere.radius_px * Eigen::Vector2d(std::cos(th), std::sin(th)));
    }
    rim_px = &circle_pts;
  }
  const auto placed = SphereFromOutline(*camera, *rim_px);
  if (!placed) return std::nullopt;
  return LightDirRtiFromHighlight(*placed, px, *camera);
}

std::optional<CombinedDirection> CombineDirections(const std::vector<Eigen::Vector3d>& dirs) {
  if (dirs.empty()) return std::nullopt;
  CombinedDirection out;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& d : dirs) sum += d.normalized();
  if (!(sum.norm() > 1e-9)) return std::nullopt;
  out.light_dir_rti = sum.normalized();
  out.count = static_cast<int>(dirs.size());
  for (std::size_t i = 0; i < dirs.size(); ++i)
    for (std::size_t j = i + 1; j < dirs.size(); ++j)
      out.max_disagreement_deg = std::max(out.max_disagreement_deg, AngleDeg(dirs[i], dirs[j]));
  return out;
}

}  // namespace glint
