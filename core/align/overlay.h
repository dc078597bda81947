#pragma once
// The overlay a person checks an alignment by: the mesh's silhouette and crease
// edges drawn over the photo, with each clicked pixel and where its point lands.
#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <vector>

#include "core/align/correspondences.h"
#include "core/camera/camera.h"
#include "core/mesh/mesh.h"

namespace glint {

struct OverlayOptions {
  double crease_deg = 35.0;      // a normal change above this between neighbouring pixels is an edge (default 35 deg)
  double depth_jump = 0.02;      // a relative depth step above this is an (occluding) edge (default 2%)
  void Check() const;
};

// 8-bit BGR (cv::imwrite-ready): the photo (linear RGB, CV_32FC3, shown as sRGB) with
// edges in green, clicked pixels as circles (red for flagged outliers, yellow
// otherwise) joined to their points' projections (cyan crosses).
cv::Mat AlignmentOverlay(const Mesh& mesh, const Camera& camera, const cv::Mat& photo_rgb_linear,
                         const std::vector<Eigen::Vector3d>& pair_points_world,
                         const std::vector<Eigen::Vector2d>& pair_pixels, const std::vector<PairResidual>& pair_flags,
                         const OverlayOptions& options = {});

// The mesh alone as `camera` sees it, for a person to click vertices on: 8-bit BGR,
// grey shaded by the angle between the face and the view ray (headlight), over a dark
// blue background; same size as the camera.
cv::Mat MeshViewImage(const Mesh& mesh, const Camera& camera);

// The edge mask alone (CV_8U, 255 on edges) of the mesh seen by the camera.
cv::Mat MeshEdgeMask(const Mesh& mesh, const Camera& camera, const OverlayOptions& options = {});

}  // namespace glint
