#include "core/rti/image_grid.h"


#include "core/photo/photo.h"
#include "core/util/error.h"

namespace glint {

void MaskFromPhotosOptions::Check() const {
  GLINT_CHECK_INPUT(lit_level >= 0 && lit_level < 1, "rti mask: lit_level must be in [0, 1)");
  GLINT_CHECK_INPUT(min_lit_photos >= 1, "rti mask: min_lit_photos must be >= 1");
}

cv::Mat CellMaskFromPhotos(const RtiStack& stack, const MaskFromPhotosOptions& options) {
  options.Check();
  cv::Mat mask(stack.rows, stack.cols, CV_8U, cv::Scalar(0));
  for (int cell = 0; cell < stack.NumCells(); ++cell) {
    if (!stack.cell_mask.data[cell]) continue;
    int lit = 0;
    for (int k = 0; k < stack.NumPhotos(); ++k) {
      const Eigen::Vector3f& c = stack.rgb[k][cell];
      if (!stack.flags[k][cell] && c.mean() > options.lit_level) ++lit;
    }
    if (lit >= options.min_lit_photos) mask.data[cell] = 255;
  }
  return mask;
}

ImageGrid MakeImageGrid(const cv::Mat& cell_mask) {
  GLINT_CHECK_INPUT(cell_mask.type() == CV_8U && cell_mask.isContinuous() && !cell_mask.empty(),
                    "rti: the cell mask must be a non-empty 8-bit image");
  ImageGrid g;
  g.cols = cell_mask.cols;
  g.rows = cell_mask.rows;
  g.vertex_of_cell.assign(static_cast<std::size_t>(g.cols) * g.rows, -1);
  for (int cell = 0; cell < g.cols * g.rows; ++cell) {
    if (!cell_mask.data[cell]) continue;
    g.vertex_of_cell[cell] = g.NumVertices();
    g.cell_of_vertex.push_back(cell);
  }
  GLINT_CHECK_INPUT(g.NumVertices() > 0, "rti: the mask is empty (no pixel inside it)");
  return g;
}

Camera ImageGridCamera(const ImageGrid& grid) {
  Camera cam;
  cam.model = CameraModel::kOrthographic;
  cam.width = grid.cols;
  cam.height = grid.rows;
  cam.pixels_per_unit = 1.0;
  cam.cx = 0;
  cam.cy = 0;
  // cam = (x, -y, D - z): the camera looks down the world's -z (the RTI frame's
  // z points at the camera), D keeps every height in front of it.
  cam.cam_from_world = Eigen::Matrix4d::Identity();
  cam.cam_from_world(1, 1) = -1;
  cam.cam_from_world(2, 2) = -1;
  cam.cam_from_world(2, 3) = 1e6;
  return cam;
}

Mesh MakeGridMesh(const ImageGrid& grid, const std::vector<Eigen::Vector3d>& normal_world,
                  const std::vector<float>& height) {
  const int n = grid.NumVertices();
  GLINT_CHECK(static_cast<int>(normal_world.size()) == n);
  GLINT_CHECK(height.empty() || static_cast<int>(height.size()) == n);
  Mesh m;
  m.positions.resize(n);
  m.normals.resize(n);
  m.valid.assign(n, 1);
  for (int v = 0; v < n; ++v) {
    m.positions[v] = Eigen::Vector3f(grid.Col(v), -grid.Row(v), height.empty() ? 0.f : height[v]);
    const Eigen::Vector3d& nv = normal_world[v];
    const double len = nv.norm();
    if (nv.allFinite() && len > 0.5) {
      m.normals[v] = (nv / len).cast<float>();
    } else {
      m.normals[v].setZero();
      m.valid[v] = 0;
    }
  }
  auto at = [&](int c, int r) { return grid.vertex_of_cell[static_cast<std::size_t>(r) * grid.cols + c]; };
  for (int r = 0; r + 1 < grid.rows; ++r)
    for (int c = 0; c + 1 < grid.cols; ++c) {
      const int a = at(c, r), b = at(c + 1, r), d = at(c, r + 1), e = at(c + 1, r + 1);
      // Counter-clockwise seen from +z (world y runs against the row index).
      if (a >= 0 && d >= 0 && b >= 0) m.faces.emplace_back(a, d, b);
      if (b >= 0 && d >= 0 && e >= 0) m.faces.emplace_back(b, d, e);
    }
  return m;
}

cv::Mat GridImage(const ImageGrid& grid, const std::vector<float>& value, float fill) {
  GLINT_CHECK(static_cast<int>(value.size()) == grid.NumVertices());
  cv::Mat img(grid.rows, grid.cols, CV_32F, cv::Scalar(fill));
  for (int v = 0; v < grid.NumVertices(); ++v) img.at<float>(grid.Row(v), grid.Col(v)) = value[v];
  return img;
}

}  // namespace glint
