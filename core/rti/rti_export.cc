#include "core/rti/rti_export.h"

#include <cstdio>  // before jpeglib.h, which uses FILE
#include <jpeglib.h>

#include <algorithm>
#include <cmath>
#include <csetjmp>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <Eigen/Dense>

#include "core/util/error.h"
#include "core/util/parallel.h"

namespace glint {

namespace fs = std::filesystem;

namespace {

// Coefficients of every texel and channel for one quantisation (code values of 255).
using CoefficientRows = std::vector<Eigen::Matrix<double, 6, 1>>;

void MakeDir(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  GLINT_CHECK_INPUT(fs::is_directory(dir), dir << ": cannot create the output folder");
}

// Scale and integer bias of coefficient i over `values`: 0 representable, every value
// within 0..255 after rounding.
void ChooseScaleBias(const CoefficientRows& values, QuantisedPtm* q) {
  for (int i = 0; i < 6; ++i) {
    double lo = 0, hi = 0;
    for (const auto& v : values) lo = std::min(lo, v[i]), hi = std::max(hi, v[i]);
    const double scale = hi > lo ? (hi - lo) / 255.0 : 1.0;
    q->scale[i] = static_cast<float>(scale);
    q->bias[i] = std::clamp(static_cast<int>(std::lround(-lo / q->scale[i])), 0, 255);
  }
}

uint8_t Quantise(double coefficient, float scale, int bias) {
  return static_cast<uint8_t>(std::clamp<long>(std::lround(coefficient / scale) + bias, 0, 255));
}

uint8_t Byte(double unit) { return static_cast<uint8_t>(std::lround(std::clamp(unit, 0.0, 1.0) * 255.0)); }

struct JpegError {
  jpeg_error_mgr mgr;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
};

void JpegErrorExit(j_common_ptr cinfo) {
  auto* err = reinterpret_cast<JpegError*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, err->message);
  std::longjmp(err->jump, 1);
}

// The JPEG bytes of `rgb` (CV_8UC3, R G B), or false with `message` set.
bool EncodeJpeg(const cv::Mat& rgb, int quality, std::vector<unsigned char>* out, std::string* message) {
  jpeg_compress_struct cinfo;
  JpegError err;
  cinfo.err = jpeg_std_error(&err.mgr);
  err.mgr.error_exit = JpegErrorExit;
  unsigned char* buffer = nullptr;
  unsigned long size = 0;
  if (setjmp(err.jump)) {
    jpeg_destroy_compress(&cinfo);  // (the partial output buffer is left: its pointer is indeterminate here)
    *message = err.message;
    return false;
  }
  jpeg_create_compress(&cinfo);
  jpeg_mem_dest(&cinfo, &buffer, &size);
  cinfo.image_width = static_cast<JDIMENSION>(rgb.cols);
  cinfo.image_height = static_cast<JDIMENSION>(rgb.rows);
  cinfo.input_components = 3;
  cinfo.in_color_space = JCS_RGB;
  jpeg_set_defaults(&cinfo);
  jpeg_set_quality(&cinfo, quality, TRUE);
  for (int c = 0; c < cinfo.num_components; ++c) cinfo.comp_info[c].h_samp_factor = cinfo.comp_info[c].v_samp_factor = 1;
  jpeg_start_compress(&cinfo, TRUE);
  while (cinfo.next_scanline < cinfo.image_height) {
    JSAMPROW row = const_cast<JSAMPROW>(rgb.ptr<uint8_t>(static_cast<int>(cinfo.next_scanline)));
    jpeg_write_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_compress(&cinfo);
  jpeg_destroy_compress(&cinfo);
  out->assign(buffer, buffer + size);
  std::free(buffer);
  return true;
}

void WriteBytes(const std::string& path, const std::string& header, const std::vector<uint8_t>& bytes) {
  std::ofstream f(path, std::ios::binary);
  GLINT_CHECK_INPUT(f, path << ": cannot write");
  f << header;
  f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  GLINT_CHECK_INPUT(f.good(), path << ": cannot write");
}

void WritePng(const std::string& path, const cv::Mat& img) {
  GLINT_CHECK_INPUT(cv::imwrite(path, img), path << ": cannot write");
}

}  // namespace

QuantisedPtm QuantisePtm(const PtmModel& ptm, const ImageGrid& grid, PtmColorLayout layout) {
  GLINT_CHECK(static_cast<int>(ptm.coeffs.size()) == grid.NumVertices());
  QuantisedPtm q;
  q.width = grid.cols;
  q.height = grid.rows;
  q.layout = layout;
  const int n = grid.NumVertices();
  const int channels = layout == PtmColorLayout::kRgb ? 3 : 1;
  // coefficients[c * n + v], code values of 255.
  CoefficientRows coefficients(static_cast<std::size_t>(channels) * n);
  std::vector<Eigen::Vector3d> colour(layout == PtmColorLayout::kLrgb ? n : 0);
  for (int v = 0; v < n; ++v) {
    const Eigen::Matrix<double, 6, 3> c = ptm.coeffs[v].cast<double>() * 255.0;
    if (layout == PtmColorLayout::kRgb) {
      for (int ch = 0; ch < 3; ++ch) coefficients[static_cast<std::size_t>(ch) * n + v] = c.col(ch);
      continue;
    }
    const Eigen::Matrix<double, 6, 1> lum = c.rowwise().mean();
    const double ll = lum.squaredNorm();
    Eigen::Vector3d ratio = Eigen::Vector3d::Ones();
    if (ll > 1e-12)
      for (int ch = 0; ch < 3; ++ch) ratio[ch] = std::max(0.0, c.col(ch).dot(lum) / ll);
    const double top = ratio.maxCoeff();
    if (top > 0) {
      colour[v] = ratio / top;  // colour = (L / 255) * rgb: L carries the largest ratio
      coefficients[v] = lum * top;
    } else {
      colour[v].setZero();
      coefficients[v].setZero();
    }
  }
  ChooseScaleBias(coefficients, &q);
  for (int ch = 0; ch < channels; ++ch)
    for (int i = 0; i < 6; ++i) q.planes[ch][i] = cv::Mat(q.height, q.width, CV_8U, cv::Scalar(q.bias[i]));
  if (layout == PtmColorLayout::kLrgb) q.rgb = cv::Mat(q.height, q.width, CV_8UC3, cv::Scalar::all(0));
  for (int v = 0; v < n; ++v) {
    const int r = grid.Row(v), col = grid.Col(v);
    for (int ch = 0; ch < channels; ++ch)
      for (int i = 0; i < 6; ++i)
        q.planes[ch][i].at<uint8_t>(r, col) =
            Quantise(coefficients[static_cast<std::size_t>(ch) * n + v][i], q.scale[i], q.bias[i]);
    if (layout == PtmColorLayout::kLrgb)
      q.rgb.at<cv::Vec3b>(r, col) = cv::Vec3b(Byte(colour[v].x()), Byte(colour[v].y()), Byte(colour[v].z()));
  }
  return q;
}

void WritePtmFile(const std::string& path, const QuantisedPtm& q) {
  std::ostringstream header;
  header << "PTM_1.2\n" << (q.layout == PtmColorLayout::kRgb ? "PTM_FORMAT_RGB" : "PTM_FORMAT_LRGB") << "\n"
         << q.width << "\n" << q.height << "\n";
  header.precision(9);
  for (int i = 0; i < 6; ++i) header << q.scale[i] << (i < 5 ? " " : "\n");
  for (int i = 0; i < 6; ++i) header << q.bias[i] << (i < 5 ? " " : "\n");
  std::vector<uint8_t> bytes;
  const int blocks = q.layout == PtmColorLayout::kRgb ? 3 : 1;
  bytes.reserve(static_cast<std::size_t>(q.width) * q.height * (blocks * 6 + 3));
  for (int ch = 0; ch < blocks; ++ch)
    for (int y = q.height - 1; y >= 0; --y)  // reversed scanline order: the bottom row first
      for (int x = 0; x < q.width; ++x)
        for (int i = 0; i < 6; ++i) bytes.push_back(q.planes[ch][i].at<uint8_t>(y, x));
  if (q.layout == PtmColorLayout::kLrgb)
    for (int y = q.height - 1; y >= 0; --y)
      for (int x = 0; x < q.width; ++x)
        for (int c = 0; c < 3; ++c) bytes.push_back(q.rgb.at<cv::Vec3b>(y, x)[c]);
  WriteBytes(path, header.str(), bytes);
}

void RelightExportOptions::Check() const {
  GLINT_CHECK_INPUT(jpeg_quality >= 1 && jpeg_quality <= 100, "--quality must be in 1..100 (got " << jpeg_quality << ")");
}

void WriteJpeg444(const std::string& path, const cv::Mat& rgb, int quality) {
  GLINT_CHECK(rgb.type() == CV_8UC3);
  std::vector<unsigned char> jpeg;
  std::string message;
  GLINT_CHECK_INPUT(EncodeJpeg(rgb.isContinuous() ? rgb : rgb.clone(), quality, &jpeg, &message),
                    path << ": JPEG encoding failed: " << message);
  WriteBytes(path, "", jpeg);
}

RelightPlanesInfo WriteRelightPlanes(const std::string& dir, const QuantisedPtm& q,
                                     const RelightExportOptions& options) {
  options.Check();
  MakeDir(dir);
  RelightPlanesInfo info;
  info.width = q.width;
  info.height = q.height;
  info.colorspace = q.layout;
  info.quality = options.jpeg_quality;
  auto jpeg = [&](int index, const cv::Mat& r, const cv::Mat& g, const cv::Mat& b) {
    cv::Mat rgb;
    cv::merge(std::vector<cv::Mat>{r, g, b}, rgb);
    WriteJpeg444((fs::path(dir) / ("plane_" + std::to_string(index) + ".jpg")).string(), rgb, options.jpeg_quality);
  };
  auto add_plane = [&](int coefficient) {
    info.scale.push_back(q.scale[coefficient]);
    info.bias.push_back(q.bias[coefficient] / 255.0);
  };
  if (q.layout == PtmColorLayout::kRgb) {
    for (int j = 0; j < 6; ++j) {
      const int a = kRelightPtmOrder[j];
      jpeg(j, q.planes[0][a], q.planes[1][a], q.planes[2][a]);
      for (int c = 0; c < 3; ++c) add_plane(a);
    }
  } else {
    std::vector<cv::Mat> rgb;
    cv::split(q.rgb, rgb);
    jpeg(0, rgb[0], rgb[1], rgb[2]);
    for (int c = 0; c < 3; ++c) info.scale.push_back(1.0), info.bias.push_back(0.0);
    for (int j = 0; j < 2; ++j) {
      const int a = kRelightPtmOrder[3 * j], b = kRelightPtmOrder[3 * j + 1], c = kRelightPtmOrder[3 * j + 2];
      jpeg(j + 1, q.planes[0][a], q.planes[0][b], q.planes[0][c]);
      add_plane(a), add_plane(b), add_plane(c);
    }
  }
  info.nplanes = static_cast<int>(info.scale.size());
  return info;
}

BrdfLayerInfo WriteBrdfLayer(const std::string& dir, const RtiStack& stack, const ImageGrid& grid,
                             const ImageFit& fit) {
  MakeDir(dir);
  BrdfLayerInfo info;
  info.width = grid.cols;
  info.height = grid.rows;
  info.output_encoding = stack.encoding;
  double max_ks = 0, max_alpha = 2;
  for (const VertexModel& m : fit.model) {
    max_ks = std::max(max_ks, m.params.ks);
    max_alpha = std::max(max_alpha, m.params.shininess);
  }
  info.ks_scale = max_ks > 0 ? max_ks : 1.0;
  info.log_gloss_scale = std::log(max_alpha);
  cv::Mat kd(grid.rows, grid.cols, CV_8UC3, cv::Scalar::all(0));
  cv::Mat ks(grid.rows, grid.cols, CV_8U, cv::Scalar(0));
  cv::Mat gloss(grid.rows, grid.cols, CV_8U, cv::Scalar(0));
  cv::Mat normals(grid.rows, grid.cols, CV_8UC3, cv::Scalar::all(0));
  for (int v = 0; v < grid.NumVertices(); ++v) {
    const VertexModel& m = fit.model[v];
    const int r = grid.Row(v), c = grid.Col(v);
    const Eigen::Vector3d a = m.params.Albedo();
    auto srgb = [](double x) { return Byte(DisplayFromLinear(x, PhotoEncoding::kSrgb)); };
    kd.at<cv::Vec3b>(r, c) = cv::Vec3b(srgb(a.z()), srgb(a.y()), srgb(a.x()));  // BGR for imwrite
    ks.at<uint8_t>(r, c) = Byte(m.params.ks / info.ks_scale);
    gloss.at<uint8_t>(r, c) = Byte(std::log(std::max(m.params.shininess, 1.0)) / info.log_gloss_scale);
    const Eigen::Vector3d n = fit.mesh.normals[v].cast<double>();
    if (n.norm() > 0.5) {
      const Eigen::Vector3d e = (n.normalized() + Eigen::Vector3d::Ones()) / 2;
      normals.at<cv::Vec3b>(r, c) = cv::Vec3b(Byte(e.z()), Byte(e.y()), Byte(e.x()));
    }
    info.fitted_pixels += (m.determined & kAlbedoDetermined) ? 1 : 0;
  }
  WritePng((fs::path(dir) / "kd.png").string(), kd);
  WritePng((fs::path(dir) / "ks.png").string(), ks);
  WritePng((fs::path(dir) / "gloss.png").string(), gloss);
  WritePng((fs::path(dir) / "normals.png").string(), normals);
  return info;
}

std::vector<Eigen::Vector3d> ProjectionLights(const RtiStack& stack, int count) {
  GLINT_CHECK_INPUT(count >= 6, "projection: at least 6 lights (got " << count << ")");
  GLINT_CHECK_INPUT(stack.NumPhotos() > 0, "projection: no photos");
  double max_polar = 0;
  for (const LightSpec& l : stack.lights)
    max_polar = std::max(max_polar, std::acos(std::clamp(l.dir_rti.normalized().z(), -1.0, 1.0)));
  max_polar = std::min(max_polar, M_PI / 2);
  const double z_min = std::cos(max_polar), golden = M_PI * (3.0 - std::sqrt(5.0));
  std::vector<Eigen::Vector3d> out;
  for (int i = 0; i < count; ++i) {
    const double z = 1.0 - (1.0 - z_min) * (i + 0.5) / count;  // equal areas of the cap
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z)), phi = golden * i;
    out.emplace_back(r * std::cos(phi), r * std::sin(phi), z);
  }
  return out;
}

PtmModel ProjectOntoPtm(const std::vector<Eigen::Vector3d>& lights_rti,
                        const std::vector<std::vector<Eigen::Vector3d>>& display, PhotoEncoding encoding) {
  const int nl = static_cast<int>(lights_rti.size());
  GLINT_CHECK(static_cast<int>(display.size()) == nl && nl >= 6);
  const int n = static_cast<int>(display[0].size());
  Eigen::MatrixXd a(nl, 6);
  for (int i = 0; i < nl; ++i) a.row(i) = PtmBasis(lights_rti[i]).transpose();
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd sv = svd.singularValues();
  GLINT_CHECK_INPUT(sv(5) > 1e-6 * sv(0), "projection: the lights do not determine a biquadratic");
  const Eigen::MatrixXd pinv = svd.matrixV() * sv.cwiseInverse().asDiagonal() * svd.matrixU().transpose();
  PtmModel m;
  m.encoding = encoding;
  m.coeffs.resize(n);
  ParallelFor(n, [&](std::size_t b, std::size_t e) {
    Eigen::MatrixXd values(nl, 3);
    for (std::size_t v = b; v < e; ++v) {
      for (int i = 0; i < nl; ++i) values.row(i) = display[i][v].cwiseMax(0.0).cwiseMin(1.0).transpose();
      m.coeffs[v] = (pinv * values).cast<float>();
    }
  });
  return m;
}

double ProjectionPsnr(const PtmModel& ptm, const std::vector<Eigen::Vector3d>& lights_rti,
                      const std::vector<std::vector<Eigen::Vector3d>>& display) {
  GLINT_CHECK(display.size() == lights_rti.size());
  double sse = 0, count = 0;
  for (std::size_t i = 0; i < lights_rti.size(); ++i)
    for (std::size_t v = 0; v < display[i].size(); ++v) {
      const Eigen::Vector3d d =
          EvaluatePtm(ptm, static_cast<int>(v), lights_rti[i]) - display[i][v].cwiseMax(0.0).cwiseMin(1.0);
      sse += d.squaredNorm(), count += 3;
    }
  const double rmse = count > 0 ? std::sqrt(sse / count) : 0;
  return rmse > 0 ? 20 * std::log10(1.0 / rmse) : INFINITY;
}

}  // namespace glint
