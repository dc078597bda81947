#include "core/photo/photo.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/util/color.h"
#include "core/util/error.h"

namespace glint {

void PhotoOptions::Check() const {
  GLINT_CHECK_INPUT(saturation_fraction > 0 && saturation_fraction <= 1,
                    "photo options: saturation_fraction must be in (0, 1]");
  GLINT_CHECK_INPUT(max_pixels > 0, "photo options: max_pixels must be positive");
}

namespace {

void CheckImage(const cv::Mat& image, const PhotoOptions& options, const std::string& what) {
  options.Check();
  GLINT_CHECK_INPUT(!image.empty(), what << ": empty image");
  GLINT_CHECK_INPUT(static_cast<long long>(image.cols) * image.rows <= options.max_pixels,
                    what << ": " << image.cols << " x " << image.rows << " pixels exceeds the limit of "
                         << options.max_pixels);
  const int depth = image.depth();
  GLINT_CHECK_INPUT(depth == CV_8U || depth == CV_16U || depth == CV_32F,
                    what << ": unsupported pixel depth (use 8-bit, 16-bit or float images)");
  const int ch = image.channels();
  GLINT_CHECK_INPUT(ch == 1 || ch == 3 || ch == 4, what << ": unsupported channel count " << ch);
}

PhotoEncoding ResolveEncoding(PhotoEncoding e, int bit_depth) {
  if (e != PhotoEncoding::kAuto) return e;
  return bit_depth == 8 ? PhotoEncoding::kSrgb : PhotoEncoding::kLinear;
}

}  // namespace

Photo PhotoFromImage(const cv::Mat& image, const PhotoOptions& options, const std::string& what) {
  CheckImage(image, options, what);
  const int depth = image.depth();
  const int ch = image.channels();
  cv::Mat rgb_in;
  if (ch == 1) cv::cvtColor(image, rgb_in, cv::COLOR_GRAY2RGB);
  else if (ch == 3) cv::cvtColor(image, rgb_in, cv::COLOR_BGR2RGB);
  else cv::cvtColor(image, rgb_in, cv::COLOR_BGRA2RGB);

  Photo photo;
  photo.bit_depth = depth == CV_8U ? 8 : depth == CV_16U ? 16 : 32;
  photo.encoding = ResolveEncoding(options.encoding, photo.bit_depth);
  const double max_code = depth == CV_8U ? 255.0 : depth == CV_16U ? 65535.0 : 1.0;
  const double sat_code = options.saturation_fraction * max_code;

  cv::Mat f;
  rgb_in.convertTo(f, CV_32FC3, 1.0 / max_code);
  photo.unusable = cv::Mat::zeros(f.rows, f.cols, CV_8U);
  // Saturation is judged on the code values, before linearisation.
  cv::Mat codes;
  rgb_in.convertTo(codes, CV_32FC3);
  float lut[256];
  for (int i = 0; i < 256; ++i) lut[i] = static_cast<float>(SrgbToLinear(i / 255.0));
  for (int y = 0; y < f.rows; ++y) {
    auto* frow = f.ptr<cv::Vec3f>(y);
    const auto* crow = codes.ptr<cv::Vec3f>(y);
    auto* urow = photo.unusable.ptr<uint8_t>(y);
    for (int x = 0; x < f.cols; ++x) {
      uint8_t bad = 0;
      for (int c = 0; c < 3; ++c) {
        const float code = crow[x][c];
        if (!std::isfinite(code)) {
          bad |= kPixelNonFinite;
          frow[x][c] = 0.f;
          continue;
        }
        if (code >= sat_code) bad |= kPixelSaturated;
        if (photo.encoding == PhotoEncoding::kSrgb) {
          frow[x][c] = depth == CV_8U ? lut[static_cast<int>(code)]
                                      : static_cast<float>(SrgbToLinear(std::clamp(frow[x][c], 0.f, 1.f)));
        }
      }
      urow[x] = bad;
    }
  }
  photo.rgb = f;
  return photo;
}

Photo PhotoReadingFrame(const cv::Mat& image, const PhotoOptions& options, const std::string& what) {
  CheckImage(image, options, what);
  const int depth = image.depth();
  if (depth == CV_32F) return PhotoFromImage(image, options, what);
  Photo photo;
  photo.frame = image;
  photo.bit_depth = depth == CV_8U ? 8 : 16;
  photo.encoding = ResolveEncoding(options.encoding, photo.bit_depth);
  // PhotoFromImage's test, code >= fraction * max_code, on integer codes.
  const double max_code = depth == CV_8U ? 255.0 : 65535.0;
  photo.saturation_code = static_cast<int>(std::ceil(options.saturation_fraction * max_code));
  return photo;
}

namespace {

// One pixel of a frame as PhotoFromImage converts it: RGB, linear, and its flags.
template <typename T, int kChannels>
struct FrameReader {
  const cv::Mat& frame;
  int saturation_code;
  bool srgb;
  float scale;          // 1 / max code, as float (what convertTo multiplies by)
  const float* lut8;    // 8-bit sRGB: code -> linear

  uint8_t Read(int x, int y, Eigen::Vector3f* rgb) const {
    const T* p = frame.ptr<T>(y) + static_cast<std::ptrdiff_t>(x) * kChannels;
    int codes[3];
    if (kChannels == 1) codes[0] = codes[1] = codes[2] = p[0];
    else codes[0] = p[2], codes[1] = p[1], codes[2] = p[0];  // BGR(A) -> RGB
    uint8_t bad = 0;
    for (int c = 0; c < 3; ++c) {
      if (codes[c] >= saturation_code) bad |= kPixelSaturated;
      float v = static_cast<float>(codes[c]) * scale;
      if (srgb) {
        v = sizeof(T) == 1 ? lut8[codes[c]] : static_cast<float>(SrgbToLinear(std::clamp(v, 0.f, 1.f)));
      }
      (*rgb)[c] = v;
    }
    return bad;
  }
};

const float* Srgb8Lut() {
  static const auto* lut = [] {
    auto* t = new float[256];
    for (int i = 0; i < 256; ++i) t[i] = static_cast<float>(SrgbToLinear(i / 255.0));
    return t;
  }();
  return lut;
}

template <typename T, int kChannels>
bool SampleFrame(const Photo& photo, const BilinearFootprint& f, Eigen::Vector3f* rgb, uint8_t* pixel_flags) {
  const FrameReader<T, kChannels> reader{photo.frame, photo.saturation_code, photo.encoding == PhotoEncoding::kSrgb,
                                         static_cast<float>(1.0 / (sizeof(T) == 1 ? 255.0 : 65535.0)), Srgb8Lut()};
  Eigen::Vector3f acc = Eigen::Vector3f::Zero();
  for (int k = 0; k < 4; ++k) {
    if (f.weight[k] == 0) continue;
    Eigen::Vector3f v;
    *pixel_flags |= reader.Read(f.x0 + (k & 1), f.y0 + (k >> 1), &v);
    acc += f.weight[k] * v;
  }
  *rgb = acc;
  return *pixel_flags == 0;
}

template <typename T>
bool SampleFrameChannels(const Photo& photo, const BilinearFootprint& f, Eigen::Vector3f* rgb, uint8_t* flags) {
  switch (photo.frame.channels()) {
    case 1: return SampleFrame<T, 1>(photo, f, rgb, flags);
    case 3: return SampleFrame<T, 3>(photo, f, rgb, flags);
    case 4: return SampleFrame<T, 4>(photo, f, rgb, flags);
  }
  GLINT_CHECK(false && "PhotoReadingFrame admits 1, 3 or 4 channels");
  return false;
}

}  // namespace

Photo ConvertedPhoto(const Photo& photo) {
  if (!photo.ReadsFrame()) return photo;
  Photo out;
  out.rgb.create(photo.height(), photo.width(), CV_32FC3);
  out.unusable.create(photo.height(), photo.width(), CV_8U);
  out.bit_depth = photo.bit_depth;
  out.encoding = photo.encoding;
  // Through SampleBilinear's own reads (a pixel centre is one tap), so both agree.
  for (int y = 0; y < photo.height(); ++y) {
    auto* rgb = out.rgb.ptr<cv::Vec3f>(y);
    auto* bad = out.unusable.ptr<uint8_t>(y);
    for (int x = 0; x < photo.width(); ++x) {
      BilinearFootprint f;
      f.x0 = x;
      f.y0 = y;
      f.weight[0] = 1;
      Eigen::Vector3f v;
      uint8_t flags = 0;
      if (photo.frame.depth() == CV_8U) SampleFrameChannels<uint8_t>(photo, f, &v, &flags);
      else SampleFrameChannels<uint16_t>(photo, f, &v, &flags);
      rgb[x] = cv::Vec3f(v[0], v[1], v[2]);
      bad[x] = flags;
    }
  }
  return out;
}

Photo LoadPhoto(const std::string& path, const PhotoOptions& options) {
  if (!std::filesystem::exists(path)) GLINT_THROW_INPUT(path << ": photo file does not exist");
  cv::Mat img;
  try {
    img = cv::imread(path, cv::IMREAD_UNCHANGED | cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR);
  } catch (const cv::Exception& e) {
    GLINT_THROW_INPUT(path << ": photo could not be decoded (" << e.what() << ")");
  }
  if (img.empty()) GLINT_THROW_INPUT(path << ": photo could not be decoded (corrupt or unsupported format)");
  return PhotoFromImage(img, options, path);
}

std::optional<BilinearFootprint> BilinearFootprintAt(int w, int h, const Eigen::Vector2d& px) {
  // Range check before the int casts: a huge coordinate must not overflow them.
  if (!px.allFinite() || px.x() < -1 || px.y() < -1 || px.x() > w || px.y() > h) return std::nullopt;
  BilinearFootprint f;
  f.x0 = static_cast<int>(std::floor(px.x()));
  f.y0 = static_cast<int>(std::floor(px.y()));
  const double fx = px.x() - f.x0, fy = px.y() - f.y0;
  if (f.x0 < 0 || f.y0 < 0 || f.x0 + 1 >= w || f.y0 + 1 >= h) {
    // On the last row/column accept an exact hit on the pixel centre.
    if (f.x0 >= 0 && f.y0 >= 0 && f.x0 < w && f.y0 < h && fx == 0 && fy == 0) {
      f.weight[0] = 1;
      return f;
    }
    return std::nullopt;
  }
  const double wts[4] = {(1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy};
  for (int k = 0; k < 4; ++k) f.weight[k] = static_cast<float>(wts[k]);
  return f;
}

bool SampleBilinear(const Photo& photo, const Eigen::Vector2d& px, Eigen::Vector3f* rgb, uint8_t* pixel_flags) {
  *pixel_flags = 0;
  const std::optional<BilinearFootprint> f = BilinearFootprintAt(photo.width(), photo.height(), px);
  if (!f) return false;
  if (photo.ReadsFrame()) {
    return photo.frame.depth() == CV_8U ? SampleFrameChannels<uint8_t>(photo, *f, rgb, pixel_flags)
                                        : SampleFrameChannels<uint16_t>(photo, *f, rgb, pixel_flags);
  }
  Eigen::Vector3f acc = Eigen::Vector3f::Zero();
  for (int k = 0; k < 4; ++k) {
    if (f->weight[k] == 0) continue;
    const int x = f->x0 + (k & 1), y = f->y0 + (k >> 1);
    *pixel_flags |= photo.unusable.at<uint8_t>(y, x);
    const auto& v = photo.rgb.at<cv::Vec3f>(y, x);
    acc += f->weight[k] * Eigen::Vector3f(v[0], v[1], v[2]);
  }
  *rgb = acc;
  return *pixel_flags == 0;
}

void WriteLinearImage(const std::string& path, const cv::Mat& rgb_linear, bool srgb8) {
  GLINT_CHECK(rgb_linear.type() == CV_32FC3);
  cv::Mat out(rgb_linear.rows, rgb_linear.cols, srgb8 ? CV_8UC3 : CV_16UC3);
  for (int y = 0; y < rgb_linear.rows; ++y) {
    const auto* in = rgb_linear.ptr<cv::Vec3f>(y);
    for (int x = 0; x < rgb_linear.cols; ++x) {
      for (int c = 0; c < 3; ++c) {
        float v = in[x][2 - c];  // RGB -> BGR
        if (!std::isfinite(v)) v = 0;
        v = std::clamp(v, 0.f, 1.f);
        if (srgb8) out.at<cv::Vec3b>(y, x)[c] = static_cast<uint8_t>(std::lround(255.0 * LinearToSrgb(v)));
        else out.at<cv::Vec3w>(y, x)[c] = static_cast<uint16_t>(std::lround(65535.0 * v));
      }
    }
  }
  const std::string tmp = path + ".tmp" + std::filesystem::path(path).extension().string();
  bool ok = false;
  try {
    ok = cv::imwrite(tmp, out);
  } catch (const cv::Exception& e) {
    GLINT_THROW_INPUT(path << ": could not write image (" << e.what() << ")");
  }
  GLINT_CHECK_INPUT(ok, path << ": could not write image");
  std::filesystem::rename(tmp, path);
}

}  // namespace glint
