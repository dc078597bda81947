#pragma once
// The simulator's effects that act on a rendered image or add objects to it.
#include <Eigen/Core>
#include <array>
#include <opencv2/core.hpp>
#include <random>

#include "core/camera/camera.h"
#include "core/render/raster.h"
#include "core/sim/scene.h"

namespace glint {

// A mirror sphere in the scene, and where it lands in the image.
struct ChromeSphereTruth {
  Eigen::Vector3d center_world;
  double radius = 0;             // world units
  Eigen::Vector2d center_px;     // projection of the centre
  double radius_px = 0;          // approximate image radius (pinhole: at the centre's depth)
};

// A 24-patch ColorChecker (4 rows x 6 columns) facing the camera.
struct ColorCheckerTruth {
  Eigen::Vector3d center_world;
  Eigen::Vector3d right_world, down_world;  // unit axes of the chart's plane
  double width = 0, height = 0;             // world units
  std::array<Eigen::Vector2d, 4> corners_px;  // top-left, top-right, bottom-right, bottom-left
  std::array<Eigen::Vector3d, 24> patch_linear_rgb;  // the albedos rendered, A01..D06
};

// The standard 24 ColorChecker patches as linear sRGB albedos (D65), row-major.
const std::array<Eigen::Vector3d, 24>& ColorCheckerLinearSrgb();

// Draws the chrome sphere over `image` where it is nearer than the mesh (`gbuffer`).
// `light_dir_world` is the distant light; `light_rgb` its radiance scale.
void DrawChromeSphere(const ChromeSphereEffect& fx, const ChromeSphereTruth& sphere, const Camera& camera,
                      const Eigen::Vector3d& light_dir_world, const Eigen::Vector3d& light_rgb, const GBuffer& gbuffer,
                      cv::Mat* image);

// Draws the Lambertian chart over `image` where it is nearer than the mesh.
void DrawColorChecker(const ColorCheckerTruth& chart, const Camera& camera, const Eigen::Vector3d& light_dir_world,
                      const Eigen::Vector3d& light_rgb, const GBuffer& gbuffer, cv::Mat* image);

// Sensor-side effects on a linear image, in this order: vignetting, colour cast,
// noise, clipping at full scale (1.0). Quantization happens when encoding.
void ApplySensorEffects(const Effects& effects, const Camera& camera, std::mt19937_64* rng, cv::Mat* image);

// Encodes a linear image as it would be stored: 16-bit linear by default, or per
// the quantization effect (8-bit sRGB/linear, 12-bit in 16-bit containers). BGR order.
cv::Mat EncodeImage(const Effects& effects, const cv::Mat& linear_rgb);

}  // namespace glint
