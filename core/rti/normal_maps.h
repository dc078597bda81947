#pragma once
// Normals of an image grid from a given normal map or a depth (height) map, normal
// maps written as 16-bit PNG, reference normals read, and angular error against them.
// Every normal here is in the RTI frame (x right, y up, z towards the camera), unit;
// a zero vector marks a cell without a usable normal.
#include <Eigen/Core>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/rti/image_grid.h"

namespace glint {

// Reads a normal map image (8/16-bit RGB PNG/TIFF, n = rgb / max * 2 - 1, the DiLiGenT
// and common RTI convention; or a 3-channel float TIFF holding n itself) as CV_32FC3
// (x, y, z) at the photo size. Black pixels (0, 0, 0) are "no normal".
cv::Mat ReadNormalMapImage(const std::string& path, int width, int height);

// Reads the UW photometric-stereo reference normals (`NAME.normals.dat`: int32 width,
// int32 height, then float32 H x W x 3, rows stored bottom-up) as CV_32FC3, top row first.
cv::Mat ReadUwNormalsDat(const std::string& path);

// Per-vertex normals from a CV_32FC3 normal image at the photo size (cell mean of the
// valid normals, renormalised). `block` is the stack's cell size.
std::vector<Eigen::Vector3d> NormalsFromImage(const cv::Mat& normals, const ImageGrid& grid, int block);

struct DepthNormalsOptions {
  // Height units per depth code value, in photo pixels (e.g. a 16-bit height map of a
  // 40 mm coin at 20 px/mm: 40 * 20 / 65535). Depth grows towards the camera.
  double height_per_unit = 1.0;
  void Check() const;
};

// Heights (cell units) and normals from a depth image (any single-channel depth,
// larger = nearer the camera; read with ReadDepthImage) by central differences over
// the cells (one-sided at the mask edge; a cell with no neighbour in x or y has none).
void NormalsFromDepth(const cv::Mat& depth, const ImageGrid& grid, int block, const DepthNormalsOptions& options,
                      std::vector<Eigen::Vector3d>* normals, std::vector<float>* heights);
// Reads a depth image (16-bit PNG, float TIFF; one channel) as CV_64F at the photo size.
cv::Mat ReadDepthImage(const std::string& path, int width, int height);

// Writes per-vertex normals as a 16-bit RGB PNG (rgb = (n + 1) / 2 * 65535; black outside).
void WriteNormalMap(const std::string& path, const ImageGrid& grid, const std::vector<Eigen::Vector3d>& normals);

struct AngularErrorStats {
  int count = 0;              // vertices where both normals exist
  double mean_deg = 0;
  double median_deg = 0;
  double p90_deg = 0;         // 90th percentile
  double within_10deg = 0;    // fraction
};
// Angle between estimated and reference normals over the vertices where both exist.
AngularErrorStats AngularError(const std::vector<Eigen::Vector3d>& estimated,
                               const std::vector<Eigen::Vector3d>& reference);

}  // namespace glint
