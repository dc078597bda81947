#include "core/camera/camera.h"

#include <cmath>

#include "core/util/error.h"

namespace glint {

void Camera::Check() const {
  GLINT_CHECK_INPUT(width > 0 && height > 0 && width <= 65536 && height <= 65536,
                    "camera: width and height must be in 1..65536 (got " << width << " x " << height << ")");
  GLINT_CHECK_INPUT(std::isfinite(cx) && std::isfinite(cy), "camera: cx, cy must be finite");
  if (model == CameraModel::kPinhole) {
    GLINT_CHECK_INPUT(std::isfinite(fx) && std::isfinite(fy) && fx > 0 && fy > 0,
                      "camera: fx and fy must be positive (got " << fx << ", " << fy << ")");
  } else {
    GLINT_CHECK_INPUT(std::isfinite(pixels_per_unit) && pixels_per_unit > 0,
                      "camera: pixels_per_unit must be positive (got " << pixels_per_unit << ")");
  }
  GLINT_CHECK_INPUT(cam_from_world.allFinite(), "camera: cam_from_world has non-finite entries");
  const Eigen::Matrix3d r = RotationCamFromWorld();
  GLINT_CHECK_INPUT((r * r.transpose() - Eigen::Matrix3d::Identity()).norm() < 1e-4 && r.determinant() > 0,
                    "camera: cam_from_world's 3x3 block is not a rotation");
  GLINT_CHECK_INPUT((cam_from_world.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() < 1e-9,
                    "camera: cam_from_world's last row must be 0 0 0 1");
}

Eigen::Vector3d Camera::CamFromWorld(const Eigen::Vector3d& p_world) const {
  return RotationCamFromWorld() * p_world + cam_from_world.topRightCorner<3, 1>();
}

Eigen::Vector3d Camera::CenterWorld() const {
  return -RotationCamFromWorld().transpose() * cam_from_world.topRightCorner<3, 1>();
}

std::optional<Eigen::Vector2d> Camera::ImgFromCam(const Eigen::Vector3d& p_cam) const {
  if (model == CameraModel::kOrthographic) {
    return Eigen::Vector2d(cx + pixels_per_unit * p_cam.x(), cy + pixels_per_unit * p_cam.y());
  }
  if (!(p_cam.z() > 1e-12)) return std::nullopt;
  return Eigen::Vector2d(cx + fx * p_cam.x() / p_cam.z(), cy + fy * p_cam.y() / p_cam.z());
}

Eigen::Vector3d Camera::RayDirCam(const Eigen::Vector2d& px) const {
  if (model == CameraModel::kOrthographic) return Eigen::Vector3d::UnitZ();
  return Eigen::Vector3d((px.x() - cx) / fx, (px.y() - cy) / fy, 1.0).normalized();
}

Eigen::Vector3d Camera::RayOriginCam(const Eigen::Vector2d& px) const {
  if (model == CameraModel::kOrthographic)
    return Eigen::Vector3d((px.x() - cx) / pixels_per_unit, (px.y() - cy) / pixels_per_unit, 0.0);
  return Eigen::Vector3d::Zero();
}

Eigen::Vector3d Camera::ViewDirWorld(const Eigen::Vector3d& p_world) const {
  if (model == CameraModel::kOrthographic) {
    // Towards the camera: minus the camera's forward axis, in the world frame.
    return -RotationCamFromWorld().transpose().col(2);
  }
  return (CenterWorld() - p_world).normalized();
}

Eigen::Vector3d Camera::LightDirWorldFromRti(const Eigen::Vector3d& d) const {
  const Eigen::Vector3d d_cam(d.x(), -d.y(), -d.z());
  return (RotationCamFromWorld().transpose() * d_cam).normalized();
}

Eigen::Vector3d Camera::RtiFromLightDirWorld(const Eigen::Vector3d& d_world) const {
  const Eigen::Vector3d d_cam = RotationCamFromWorld() * d_world;
  return Eigen::Vector3d(d_cam.x(), -d_cam.y(), -d_cam.z()).normalized();
}

Camera LookAtCamera(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, const Eigen::Vector3d& up,
                    int width, int height, double hfov_deg) {
  const Eigen::Vector3d z = (target - eye).normalized();      // forward
  const Eigen::Vector3d x = z.cross(up).normalized();          // right (y down)
  const Eigen::Vector3d y = z.cross(x);                        // down
  Eigen::Matrix3d r;
  r.row(0) = x.transpose();
  r.row(1) = y.transpose();
  r.row(2) = z.transpose();
  Camera cam;
  cam.model = CameraModel::kPinhole;
  cam.width = width;
  cam.height = height;
  cam.fx = cam.fy = 0.5 * width / std::tan(0.5 * hfov_deg * M_PI / 180.0);
  cam.cx = 0.5 * (width - 1);
  cam.cy = 0.5 * (height - 1);
  cam.cam_from_world.setIdentity();
  cam.cam_from_world.topLeftCorner<3, 3>() = r;
  cam.cam_from_world.topRightCorner<3, 1>() = -r * eye;
  return cam;
}

}  // namespace glint
