#include "core/align/overlay.h"

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/render/renderer.h"
#include "core/util/color.h"
#include "core/util/error.h"

namespace glint {

void OverlayOptions::Check() const {
  GLINT_CHECK_INPUT(crease_deg > 0 && crease_deg < 180, "overlay: crease_deg must be in (0, 180)");
  GLINT_CHECK_INPUT(depth_jump > 0, "overlay: depth_jump must be > 0");
}

cv::Mat MeshEdgeMask(const Mesh& mesh, const Camera& camera, const OverlayOptions& options) {
  options.Check();
  const GBuffer g = RenderCameraGBuffer(mesh, camera);
  const int w = g.width, h = g.height;
  std::vector<Eigen::Vector3f> fn(mesh.NumFaces());
  for (int f = 0; f < mesh.NumFaces(); ++f) {
    const auto& t = mesh.faces[f];
    fn[f] = (mesh.positions[t[1]] - mesh.positions[t[0]]).cross(mesh.positions[t[2]] - mesh.positions[t[0]]).normalized();
  }
  const float cos_crease = static_cast<float>(std::cos(options.crease_deg * M_PI / 180.0));
  cv::Mat edges = cv::Mat::zeros(h, w, CV_8U);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const int f0 = g.FaceAt(x, y);
      const int nbr[2][2] = {{x + 1, y}, {x, y + 1}};
      for (const auto& q : nbr) {
        if (q[0] >= w || q[1] >= h) continue;
        const int f1 = g.FaceAt(q[0], q[1]);
        bool edge = false;
        if ((f0 < 0) != (f1 < 0)) {
          edge = true;  // silhouette
        } else if (f0 >= 0 && f0 != f1) {
          const float d0 = g.DepthAt(x, y), d1 = g.DepthAt(q[0], q[1]);
          edge = std::abs(d0 - d1) > options.depth_jump * std::min(d0, d1) || std::abs(fn[f0].dot(fn[f1])) < cos_crease;
        }
        if (edge) {
          // Mark the pixel on the mesh's side (the nearer surface at a depth step).
          const bool first = f0 >= 0 && (f1 < 0 || g.DepthAt(x, y) <= g.DepthAt(q[0], q[1]));
          edges.at<uint8_t>(first ? y : q[1], first ? x : q[0]) = 255;
        }
      }
    }
  }
  return edges;
}

cv::Mat MeshViewImage(const Mesh& mesh, const Camera& camera) {
  const GBuffer g = RenderCameraGBuffer(mesh, camera);
  cv::Mat out(g.height, g.width, CV_8UC3, cv::Scalar(60, 30, 20));
  const Eigen::Matrix3d r = camera.RotationCamFromWorld();
  for (int y = 0; y < g.height; ++y) {
    auto* o = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < g.width; ++x) {
      const int f = g.FaceAt(x, y);
      if (f < 0) continue;
      const auto& t = mesh.faces[f];
      const Eigen::Vector3d a = mesh.positions[t[0]].cast<double>(), b = mesh.positions[t[1]].cast<double>(),
                            c = mesh.positions[t[2]].cast<double>();
      const Eigen::Vector3d n = r * (b - a).cross(c - a).normalized();
      const Eigen::Vector3d p = camera.CamFromWorld((a + b + c) / 3.0);
      const double cosine = std::abs(n.dot(p.normalized()));
      const auto v = cv::saturate_cast<uint8_t>(40.0 + 200.0 * (std::isfinite(cosine) ? cosine : 0.0));
      o[x] = cv::Vec3b(v, v, v);
    }
  }
  return out;
}

cv::Mat AlignmentOverlay(const Mesh& mesh, const Camera& camera, const cv::Mat& photo_rgb_linear,
                         const std::vector<Eigen::Vector3d>& pair_points_world,
                         const std::vector<Eigen::Vector2d>& pair_pixels, const std::vector<PairResidual>& pair_flags,
                         const OverlayOptions& options) {
  GLINT_CHECK(photo_rgb_linear.type() == CV_32FC3 && photo_rgb_linear.cols == camera.width &&
         photo_rgb_linear.rows == camera.height);
  cv::Mat out(photo_rgb_linear.size(), CV_8UC3);
  for (int y = 0; y < out.rows; ++y) {
    const auto* in = photo_rgb_linear.ptr<cv::Vec3f>(y);
    auto* o = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < out.cols; ++x)
      for (int c = 0; c < 3; ++c) {
        const float v = std::isfinite(in[x][2 - c]) ? std::clamp(in[x][2 - c], 0.0f, 1.0f) : 0.0f;
        o[x][c] = cv::saturate_cast<uint8_t>(255.0 * LinearToSrgb(v));
      }
  }
  const cv::Mat edges = MeshEdgeMask(mesh, camera, options);
  out.setTo(cv::Scalar(0, 255, 0), edges);
  const int r = std::max(3, out.cols / 120);
  for (std::size_t i = 0; i < pair_pixels.size(); ++i) {
    const cv::Point2d click(pair_pixels[i].x(), pair_pixels[i].y());
    const bool outlier = i < pair_flags.size() && pair_flags[i].outlier;
    const cv::Scalar colour = outlier ? cv::Scalar(0, 0, 255) : cv::Scalar(0, 255, 255);
    cv::circle(out, click, r, colour, 1, cv::LINE_AA);
    if (i < pair_points_world.size()) {
      const auto px = camera.ImgFromCam(camera.CamFromWorld(pair_points_world[i]));
      if (px) {
        const cv::Point2d p(px->x(), px->y());
        cv::line(out, click, p, colour, 1, cv::LINE_AA);
        cv::drawMarker(out, p, cv::Scalar(255, 255, 0), cv::MARKER_CROSS, 2 * r, 1);
      }
    }
  }
  return out;
}

}  // namespace glint
