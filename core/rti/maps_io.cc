#include "core/rti/maps_io.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "core/rti/normal_maps.h"
#include "core/util/error.h"

namespace glint {

namespace fs = std::filesystem;

namespace {
uint16_t Code16(double unit) { return static_cast<uint16_t>(std::lround(std::clamp(unit, 0.0, 1.0) * 65535)); }
void Write(const std::string& path, const cv::Mat& img) {
  GLINT_CHECK_INPUT(cv::imwrite(path, img), path << ": cannot write");
}
}  // namespace

RtiMapsInfo WriteImageFitMaps(const std::string& dir, const RtiStack& stack, const ImageGrid& grid,
                              const ImageFit& fit) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  GLINT_CHECK_INPUT(fs::is_directory(dir), dir << ": cannot create the output folder");
  RtiMapsInfo info;
  info.cols = grid.cols;
  info.rows = grid.rows;
  info.block = stack.block;
  info.image_width = stack.image_width;
  info.image_height = stack.image_height;
  info.encoding = stack.encoding;
  info.num_photos = stack.NumPhotos();
  info.ks_scale = kMaxKs;
  info.log_shininess_scale = std::log(kMaxShininess);
  cv::Mat albedo(grid.rows, grid.cols, CV_16UC3, cv::Scalar::all(0));
  cv::Mat ks(grid.rows, grid.cols, CV_16U, cv::Scalar(0));
  cv::Mat shin(grid.rows, grid.cols, CV_16U, cv::Scalar(0));
  cv::Mat det(grid.rows, grid.cols, CV_8U, cv::Scalar(0));
  for (int v = 0; v < grid.NumVertices(); ++v) {
    const VertexModel& m = fit.model[v];
    const int r = grid.Row(v), c = grid.Col(v);
    const Eigen::Vector3d a = m.params.Albedo();
    albedo.at<cv::Vec3w>(r, c) = cv::Vec3w(Code16(a.z()), Code16(a.y()), Code16(a.x()));  // BGR
    ks.at<uint16_t>(r, c) = Code16(m.params.ks / info.ks_scale);
    shin.at<uint16_t>(r, c) = Code16(std::log(std::max(m.params.shininess, 1.0)) / info.log_shininess_scale);
    det.at<uint8_t>(r, c) = m.determined;
    info.fitted_vertices += (m.determined & kAlbedoDetermined) ? 1 : 0;
  }
  WriteNormalMap((fs::path(dir) / "normal.png").string(), grid, fit.normals);
  Write((fs::path(dir) / "albedo.png").string(), albedo);
  Write((fs::path(dir) / "ks.png").string(), ks);
  Write((fs::path(dir) / "shininess.png").string(), shin);
  Write((fs::path(dir) / "determined.png").string(), det);
  return info;
}

}  // namespace glint
