#pragma once
// Finding a chrome (mirror) sphere in the image: Hough circles on a detection image,
// sub-pixel refinement from edge points along rays, and validation. With a fixed
// camera the sphere is found once (from all photos together) and reused.
#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

namespace glint {

// A circle in the image (pixel centres at integer coordinates).
struct ImageCircle {
  Eigen::Vector2d center_px = Eigen::Vector2d::Zero();
  double radius_px = 0;
};

// A sphere's outline found in the image, with the figures it was validated on.
struct DetectedSphere {
  ImageCircle circle;
  double contrast = 0;        // median |brightness step| across the rim, relative to the image's range
  double edge_rms_px = 0;     // RMS distance of the accepted edge points from the best ellipse
  double aspect = 1;          // the best ellipse's axis ratio (a sphere seen off-axis is slightly elongated)
  double edge_coverage = 0;   // fraction of rays on which an edge was accepted
  bool manual = false;        // given by the user, not detected
  std::vector<Eigen::Vector2d> rim_px;  // the accepted edge points (empty when manual): under a
                                        // pinhole camera a sphere's outline is an ellipse, and these
                                        // place it in 3D without the circle approximation
};

struct ChromeSphereOptions {
  std::optional<cv::Rect> region;     // search only inside this pixel rectangle; default: the whole image
  double min_radius_fraction = 0.03;  // smallest radius searched, fraction of the shorter image side
  double max_radius_fraction = 0.5;   // largest radius searched, fraction of the shorter image side
  int max_spheres = 1;                // how many spheres to return at most (strongest first)
  int rays = 180;                     // rays from the Hough centre on which the rim is located
  double search_fraction = 0.12;      // each ray is searched within +-this fraction of the Hough radius
  double min_contrast = 0.03;         // reject circles whose rim step is weaker than this (of the range)
  double max_edge_rms_fraction = 0.01;  // reject when the edge points' RMS (to the best ellipse) exceeds
                                        // this fraction of the radius, plus 0.3 px
  double max_aspect = 1.25;           // reject outlines more elongated than this (a sphere 37 deg off-axis)
  double min_edge_coverage = 0.5;     // reject when fewer rays than this fraction found the rim
  void Check() const;  // InputError naming the field
};

// A detection image from one or more linear photos (CV_32FC3 or CV_32F): the per-pixel
// mean of the grey value, square-rooted (so a dark chrome sphere's rim shows), 8-bit.
cv::Mat SphereDetectionImage(const std::vector<cv::Mat>& linear_photos);

struct SphereSearch {
  std::vector<DetectedSphere> spheres;  // validated, strongest first; empty when none was found
  std::string failure;                  // why nothing was found (empty on success)
};

// Finds up to options.max_spheres spheres in an 8-bit detection image. Throws
// InputError for an empty image or a region outside it.
SphereSearch FindChromeSpheres(const cv::Mat& detection_image, const ChromeSphereOptions& options = {});

// Refines a circle to sub-pixel from the rim's edge points (rays from its centre, the
// strongest step within the search band, robust least-squares circle fit), and fills
// the validation figures. nullopt when too few rays find an edge.
std::optional<DetectedSphere> RefineSphereCircle(const cv::Mat& detection_image, const ImageCircle& initial,
                                                 const ChromeSphereOptions& options = {});

// Whether a refined sphere passes the options' validation; `why` gets the reason.
bool ValidateSphere(const DetectedSphere& sphere, const ChromeSphereOptions& options, std::string* why);

// A least-squares circle through points (algebraic fit, then Gauss-Newton on the
// geometric distance). nullopt for fewer than 3 points or a degenerate configuration.
std::optional<ImageCircle> FitCircle(const std::vector<Eigen::Vector2d>& points);

}  // namespace glint
