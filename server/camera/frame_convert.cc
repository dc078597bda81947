#include "server/camera/frame_convert.h"

#include <cstring>
#include <opencv2/imgproc.hpp>

#include "core/util/error.h"

namespace glint {

int PixelFormatBytes(PixelFormat format) {
  switch (format) {
    case PixelFormat::kMono8:
    case PixelFormat::kBayerRg8:
    case PixelFormat::kBayerGr8:
    case PixelFormat::kBayerGb8:
    case PixelFormat::kBayerBg8: return 1;
    case PixelFormat::kMono16:
    case PixelFormat::kBayerRg16:
    case PixelFormat::kBayerGr16:
    case PixelFormat::kBayerGb16:
    case PixelFormat::kBayerBg16: return 2;
    case PixelFormat::kRgb8: return 3;
    case PixelFormat::kRgb16: return 6;
    case PixelFormat::kAuto: return 0;
  }
  return 0;
}

bool PixelFormatIsColor(PixelFormat format) {
  return format != PixelFormat::kAuto && format != PixelFormat::kMono8 && format != PixelFormat::kMono16;
}

bool PixelFormatIs16Bit(PixelFormat format) {
  return format == PixelFormat::kMono16 || format == PixelFormat::kRgb16 || format == PixelFormat::kBayerRg16 ||
         format == PixelFormat::kBayerGr16 || format == PixelFormat::kBayerGb16 || format == PixelFormat::kBayerBg16;
}

namespace {

// OpenCV names a Bayer pattern by the second row's first two pixels (its
// COLOR_BayerBG2BGR is GenICam's BayerRG): the GenICam name is the first row's.
int BayerCode(PixelFormat format) {
  switch (format) {
    case PixelFormat::kBayerRg8:
    case PixelFormat::kBayerRg16: return cv::COLOR_BayerBG2BGR;
    case PixelFormat::kBayerGr8:
    case PixelFormat::kBayerGr16: return cv::COLOR_BayerGB2BGR;
    case PixelFormat::kBayerGb8:
    case PixelFormat::kBayerGb16: return cv::COLOR_BayerGR2BGR;
    case PixelFormat::kBayerBg8:
    case PixelFormat::kBayerBg16: return cv::COLOR_BayerRG2BGR;
    default: return -1;
  }
}

}  // namespace

cv::Mat DecodeRawImage(PixelFormat format, const void* data, size_t size_bytes, int width, int height,
                       const std::string& device, size_t stride_bytes) {
  const int bpp = PixelFormatBytes(format);
  if (bpp == 0 || width <= 0 || height <= 0)
    throw CameraError(device + ": cannot decode a " + std::to_string(width) + " x " + std::to_string(height) + " " +
                      PixelFormatName(format) + " image");
  const size_t row = static_cast<size_t>(width) * bpp;
  const size_t stride = stride_bytes ? stride_bytes : row;
  if (stride < row || size_bytes < stride * (height - 1) + row)
    throw CameraError(device + ": frame buffer of " + std::to_string(size_bytes) + " bytes is too small for a " +
                      std::to_string(width) + " x " + std::to_string(height) + " " + PixelFormatName(format) +
                      " image");
  const bool wide = PixelFormatIs16Bit(format);
  const int channels = (format == PixelFormat::kRgb8 || format == PixelFormat::kRgb16) ? 3 : 1;
  const cv::Mat raw(height, width, CV_MAKETYPE(wide ? CV_16U : CV_8U, channels), const_cast<void*>(data), stride);
  cv::Mat out;
  if (channels == 3) cv::cvtColor(raw, out, cv::COLOR_RGB2BGR);
  else if (const int code = BayerCode(format); code >= 0) cv::cvtColor(raw, out, code);
  else out = raw.clone();
  return out;
}

cv::Mat ConvertFrameImage(const cv::Mat& image, PixelFormat target) {
  if (target == PixelFormat::kAuto) return image;
  GLINT_CHECK_INPUT(!PixelFormatIsColor(target) || target == PixelFormat::kRgb8 || target == PixelFormat::kRgb16,
                    "pixel format " << PixelFormatName(target) << ": cannot convert a decoded image to a Bayer mosaic");
  const bool want16 = PixelFormatIs16Bit(target);
  const bool want_color = PixelFormatIsColor(target);
  cv::Mat out = image;
  if (want_color && image.channels() == 1) cv::cvtColor(image, out, cv::COLOR_GRAY2BGR);
  else if (!want_color && image.channels() == 3) cv::cvtColor(image, out, cv::COLOR_BGR2GRAY);
  const bool is16 = out.depth() == CV_16U;
  if (want16 && !is16) out.convertTo(out, CV_16U, 257.0);
  else if (!want16 && is16) out.convertTo(out, CV_8U, 1.0 / 257.0);
  return out.data == image.data ? image.clone() : out;
}

cv::Mat MosaicBayer(const cv::Mat& bgr, PixelFormat bayer) {
  GLINT_CHECK_INPUT(BayerCode(bayer) >= 0, "pixel format " << PixelFormatName(bayer) << " is not a Bayer mosaic");
  GLINT_CHECK_INPUT(bgr.channels() == 3, "MosaicBayer: expects a BGR image");
  const cv::Mat colour = ConvertFrameImage(bgr, PixelFormatIs16Bit(bayer) ? PixelFormat::kRgb16 : PixelFormat::kRgb8);
  // The BGR channel under each of the 2x2 filters, row-major, from the GenICam name.
  int filter[4];
  switch (bayer) {
    case PixelFormat::kBayerRg8: case PixelFormat::kBayerRg16: filter[0] = 2, filter[1] = 1, filter[2] = 1, filter[3] = 0; break;
    case PixelFormat::kBayerGr8: case PixelFormat::kBayerGr16: filter[0] = 1, filter[1] = 2, filter[2] = 0, filter[3] = 1; break;
    case PixelFormat::kBayerGb8: case PixelFormat::kBayerGb16: filter[0] = 1, filter[1] = 0, filter[2] = 2, filter[3] = 1; break;
    default: filter[0] = 0, filter[1] = 1, filter[2] = 1, filter[3] = 2; break;  // BG
  }
  cv::Mat out(colour.rows, colour.cols, CV_MAKETYPE(colour.depth(), 1));
  const auto fill = [&](auto sample) {
    using T = decltype(sample);
    for (int y = 0; y < colour.rows; ++y) {
      const T* in = colour.ptr<T>(y);
      T* o = out.ptr<T>(y);
      for (int x = 0; x < colour.cols; ++x) o[x] = in[3 * x + filter[(y & 1) * 2 + (x & 1)]];
    }
  };
  if (colour.depth() == CV_16U) fill(uint16_t{});
  else fill(uint8_t{});
  return out;
}

}  // namespace glint
