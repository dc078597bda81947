#pragma once
// The image-space mesh: one vertex per cell of an RtiStack inside a mask, on a grid
// seen by an orthographic camera from straight above.
//
// Frames: the world frame is the RTI frame (x right, y up, z towards the camera), so
// light directions from an .lp file are world directions unchanged, normal maps
// (n = rgb*2-1) are world normals, and the view direction is +z everywhere. Cell
// (col, row) sits at world (col, -row, height), height in cell units; the camera
// (Camera::model orthographic, 1 pixel per unit) sees it at pixel (col, row).
#include <Eigen/Core>
#include <vector>

#include <opencv2/core.hpp>

#include "core/camera/camera.h"
#include "core/mesh/mesh.h"
#include "core/rti/rti_stack.h"

namespace glint {

struct MaskFromPhotosOptions {
  double lit_level = 0.02;  // a cell is lit in a photo when its linear grey value exceeds this
  int min_lit_photos = 3;   // inside the mask when lit and unsaturated in at least this many photos
  void Check() const;
};

struct ImageGrid {
  int cols = 0, rows = 0;                    // cells
  std::vector<int> vertex_of_cell;           // row-major, -1 outside the mask
  std::vector<int> cell_of_vertex;           // row * cols + col
  int NumVertices() const { return static_cast<int>(cell_of_vertex.size()); }
  int Col(int v) const { return cell_of_vertex[v] % cols; }
  int Row(int v) const { return cell_of_vertex[v] / cols; }
};

// Cells lit in enough photos, within the stack's own cell_mask.
cv::Mat CellMaskFromPhotos(const RtiStack& stack, const MaskFromPhotosOptions& options);

// The grid of the nonzero cells of `cell_mask` (CV_8U cols x rows). InputError when empty.
ImageGrid MakeImageGrid(const cv::Mat& cell_mask);

// The orthographic camera of the grid (width cols, height rows, world = RTI frame).
Camera ImageGridCamera(const ImageGrid& grid);

// The grid mesh: vertex v at (col, -row, height[v]) with normal[v] (zero: invalid,
// not fitted), two triangles per 2 x 2 block of grid vertices. `height` may be empty (flat).
Mesh MakeGridMesh(const ImageGrid& grid, const std::vector<Eigen::Vector3d>& normal_world,
                  const std::vector<float>& height);

// Scatters per-vertex values into a cols x rows image (`fill` outside the grid).
cv::Mat GridImage(const ImageGrid& grid, const std::vector<float>& value, float fill = 0.f);

}  // namespace glint
