#pragma once
// Height-field meshes from real depth maps (DiLiGenT's depth_gt.npz): real relief
// geometry for simulated captures and alignment tests.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/mesh/mesh.h"

namespace glint {

// A 2-D float array read from a numpy file.
struct DepthMap {
  int width = 0, height = 0;
  std::vector<float> depth;  // row-major, row 0 the top; 0 or NaN where undefined
  float At(int x, int y) const { return depth[static_cast<std::size_t>(y) * width + x]; }
};

// Reads a 2-D float32/float64 array `key` from a .npz (zip of .npy, stored or
// deflated) or a plain .npy file. InputError naming the file on anything else.
DepthMap ReadNpyDepth(const std::string& path, const std::string& key = "depth_gt");

struct DepthReliefOptions {
  int stride = 4;                  // take every stride-th pixel (default 4: 612x512 -> 153x128 vertices)
  double max_depth_jump = 0.05;    // relative depth step between grid neighbours that cuts a face (default 5%)
  void Check() const;
};

// Back-projects the depth map through the intrinsics K (pixel (u, v), depth z along
// the optical axis) into a mesh in that camera's frame (x right, y down, z forward),
// keeping pixels where depth > 0 (and `mask`, when not empty, is non-zero); faces
// join grid neighbours without a depth jump. Normals computed. InputError when
// fewer than 3 faces remain.
Mesh MeshFromDepthMap(const DepthMap& depth, const Eigen::Matrix3d& K, const std::vector<uint8_t>& mask,
                      const DepthReliefOptions& options = {});

// Reads a DiLiGenT object folder (depth_gt.npz, K.txt, mask.png) into a relief mesh.
Mesh ReadDiligentRelief(const std::string& folder, const DepthReliefOptions& options = {});

}  // namespace glint
