#include "core/rti/normal_maps.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "core/util/error.h"

namespace glint {

cv::Mat ReadNormalMapImage(const std::string& path, int width, int height) {
  const cv::Mat img = cv::imread(path, cv::IMREAD_UNCHANGED);
  GLINT_CHECK_INPUT(!img.empty(), path << ": cannot read the normal map");
  GLINT_CHECK_INPUT(img.channels() == 3 || img.channels() == 4, path << ": a normal map needs 3 channels (RGB)");
  GLINT_CHECK_INPUT(img.cols == width && img.rows == height, path << ": normal map is " << img.cols << " x "
                                                                  << img.rows << " but the photos are " << width
                                                                  << " x " << height);
  const int depth = img.depth();
  GLINT_CHECK_INPUT(depth == CV_8U || depth == CV_16U || depth == CV_32F,
                    path << ": normal map must be 8-bit, 16-bit or float");
  const double scale = depth == CV_8U ? 255.0 : depth == CV_16U ? 65535.0 : 1.0;
  cv::Mat f;
  img.convertTo(f, CV_32F);
  cv::Mat out(height, width, CV_32FC3);
  const int ch = img.channels();
  for (int y = 0; y < height; ++y) {
    const float* row = f.ptr<float>(y);
    for (int x = 0; x < width; ++x) {
      const float b = row[x * ch], g = row[x * ch + 1], r = row[x * ch + 2];  // OpenCV order: BGR
      Eigen::Vector3d n;
      if (depth == CV_32F) {
        n = Eigen::Vector3d(r, g, b);
      } else if (r == 0 && g == 0 && b == 0) {
        n.setZero();
      } else {
        n = Eigen::Vector3d(r / scale * 2 - 1, g / scale * 2 - 1, b / scale * 2 - 1);
      }
      const double len = n.norm();
      n = (n.allFinite() && len > 0.5) ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
      out.at<cv::Vec3f>(y, x) = cv::Vec3f(n.x(), n.y(), n.z());
    }
  }
  return out;
}

cv::Mat ReadUwNormalsDat(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  GLINT_CHECK_INPUT(in, path << ": cannot open");
  int32_t wh[2] = {0, 0};
  in.read(reinterpret_cast<char*>(wh), sizeof(wh));
  GLINT_CHECK_INPUT(in && wh[0] > 0 && wh[1] > 0 && wh[0] <= 100000 && wh[1] <= 100000,
                    path << ": bad header (width, height)");
  in.seekg(0, std::ios::end);
  const long long size = in.tellg();
  const long long want = 8 + 12LL * wh[0] * wh[1];
  GLINT_CHECK_INPUT(size == want, path << ": " << size << " bytes, but " << wh[0] << " x " << wh[1]
                                       << " normals need " << want);
  in.seekg(8);
  cv::Mat out(wh[1], wh[0], CV_32FC3);
  for (int r = 0; r < wh[1]; ++r) in.read(reinterpret_cast<char*>(out.ptr<float>(wh[1] - 1 - r)), 12LL * wh[0]);
  GLINT_CHECK_INPUT(in, path << ": truncated");
  for (int y = 0; y < out.rows; ++y)
    for (int x = 0; x < out.cols; ++x) {
      cv::Vec3f& v = out.at<cv::Vec3f>(y, x);
      Eigen::Vector3d n(v[0], v[1], v[2]);
      const double len = n.norm();
      n = (n.allFinite() && len > 0.5) ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
      v = cv::Vec3f(n.x(), n.y(), n.z());
    }
  return out;
}

std::vector<Eigen::Vector3d> NormalsFromImage(const cv::Mat& normals, const ImageGrid& grid, int block) {
  GLINT_CHECK(normals.type() == CV_32FC3);
  std::vector<Eigen::Vector3d> out(grid.NumVertices(), Eigen::Vector3d::Zero());
  for (int v = 0; v < grid.NumVertices(); ++v) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (int y = grid.Row(v) * block; y < std::min((grid.Row(v) + 1) * block, normals.rows); ++y)
      for (int x = grid.Col(v) * block; x < std::min((grid.Col(v) + 1) * block, normals.cols); ++x) {
        const cv::Vec3f n = normals.at<cv::Vec3f>(y, x);
        sum += Eigen::Vector3d(n[0], n[1], n[2]);
      }
    if (sum.norm() > 1e-6) out[v] = sum.normalized();
  }
  return out;
}

void DepthNormalsOptions::Check() const {
  GLINT_CHECK_INPUT(std::isfinite(height_per_unit) && height_per_unit > 0, "--depth-scale must be positive");
}

cv::Mat ReadDepthImage(const std::string& path, int width, int height) {
  const cv::Mat img = cv::imread(path, cv::IMREAD_UNCHANGED);
  GLINT_CHECK_INPUT(!img.empty(), path << ": cannot read the depth map");
  GLINT_CHECK_INPUT(img.channels() == 1, path << ": a depth map needs one channel (got " << img.channels() << ")");
  GLINT_CHECK_INPUT(img.cols == width && img.rows == height, path << ": depth map is " << img.cols << " x "
                                                                  << img.rows << " but the photos are " << width
                                                                  << " x " << height);
  cv::Mat d;
  img.convertTo(d, CV_64F);
  return d;
}

void NormalsFromDepth(const cv::Mat& depth, const ImageGrid& grid, int block, const DepthNormalsOptions& options,
                      std::vector<Eigen::Vector3d>* normals, std::vector<float>* heights) {
  options.Check();
  GLINT_CHECK(depth.type() == CV_64F);
  const int n = grid.NumVertices();
  // Cell heights in cell units: mean depth * height_per_unit (photo pixels) / block.
  std::vector<double> h(n, NAN);
  for (int v = 0; v < n; ++v) {
    double sum = 0;
    int count = 0;
    for (int y = grid.Row(v) * block; y < std::min((grid.Row(v) + 1) * block, depth.rows); ++y)
      for (int x = grid.Col(v) * block; x < std::min((grid.Col(v) + 1) * block, depth.cols); ++x) {
        const double d = depth.at<double>(y, x);
        if (std::isfinite(d)) sum += d, ++count;
      }
    if (count) h[v] = sum / count * options.height_per_unit / block;
  }
  auto height_at = [&](int c, int r) -> double {
    if (c < 0 || r < 0 || c >= grid.cols || r >= grid.rows) return NAN;
    const int v = grid.vertex_of_cell[static_cast<std::size_t>(r) * grid.cols + c];
    return v < 0 ? NAN : h[v];
  };
  // Derivative along one axis: central where both neighbours exist, else one-sided.
  auto deriv = [](double minus, double centre, double plus) -> double {
    if (std::isfinite(minus) && std::isfinite(plus)) return (plus - minus) / 2;
    if (std::isfinite(plus)) return plus - centre;
    if (std::isfinite(minus)) return centre - minus;
    return NAN;
  };
  normals->assign(n, Eigen::Vector3d::Zero());
  heights->assign(n, 0.f);
  for (int v = 0; v < n; ++v) {
    const int c = grid.Col(v), r = grid.Row(v);
    if (!std::isfinite(h[v])) continue;
    (*heights)[v] = static_cast<float>(h[v]);
    const double dx = deriv(height_at(c - 1, r), h[v], height_at(c + 1, r));
    // World y is up: one row down is y - 1.
    const double dy = -deriv(height_at(c, r - 1), h[v], height_at(c, r + 1));
    if (!std::isfinite(dx) || !std::isfinite(dy)) continue;
    (*normals)[v] = Eigen::Vector3d(-dx, -dy, 1.0).normalized();
  }
}

void WriteNormalMap(const std::string& path, const ImageGrid& grid, const std::vector<Eigen::Vector3d>& normals) {
  GLINT_CHECK(static_cast<int>(normals.size()) == grid.NumVertices());
  cv::Mat img(grid.rows, grid.cols, CV_16UC3, cv::Scalar(0, 0, 0));
  for (int v = 0; v < grid.NumVertices(); ++v) {
    const Eigen::Vector3d& n = normals[v];
    if (!(n.norm() > 0.5)) continue;
    auto code = [](double c) { return static_cast<uint16_t>(std::lround(std::clamp((c + 1) / 2, 0.0, 1.0) * 65535)); };
    img.at<cv::Vec3w>(grid.Row(v), grid.Col(v)) = cv::Vec3w(code(n.z()), code(n.y()), code(n.x()));  // BGR
  }
  GLINT_CHECK_INPUT(cv::imwrite(path, img), path << ": cannot write the normal map");
}

AngularErrorStats AngularError(const std::vector<Eigen::Vector3d>& estimated,
                               const std::vector<Eigen::Vector3d>& reference) {
  GLINT_CHECK(estimated.size() == reference.size());
  std::vector<double> deg;
  for (std::size_t i = 0; i < estimated.size(); ++i) {
    if (!(estimated[i].norm() > 0.5) || !(reference[i].norm() > 0.5)) continue;
    const double c = std::clamp(estimated[i].normalized().dot(reference[i].normalized()), -1.0, 1.0);
    deg.push_back(std::acos(c) * 180.0 / M_PI);
  }
  AngularErrorStats s;
  s.count = static_cast<int>(deg.size());
  if (deg.empty()) return s;
  double sum = 0;
  int within = 0;
  for (double d : deg) sum += d, within += d <= 10.0;
  s.mean_deg = sum / deg.size();
  s.within_10deg = static_cast<double>(within) / deg.size();
  std::sort(deg.begin(), deg.end());
  s.median_deg = deg[deg.size() / 2];
  s.p90_deg = deg[std::min(deg.size() - 1, static_cast<std::size_t>(0.9 * deg.size()))];
  return s;
}

}  // namespace glint
