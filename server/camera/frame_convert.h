#pragma once
// Conversions from what a device delivers to Frame images (CV_8UC1 / CV_16UC1 mono,
// CV_8UC3 / CV_16UC3 BGR), shared by the drivers. Bayer is demosaiced with OpenCV.
#include <cstddef>
#include <opencv2/core.hpp>
#include <string>

#include "server/camera/camera_device.h"

namespace glint {

// Bytes of one pixel of a packed format (Bayer and mono: 1 or 2; RGB8: 3; RGB16: 6).
int PixelFormatBytes(PixelFormat format);
bool PixelFormatIsColor(PixelFormat format);   // RGB and Bayer
bool PixelFormatIs16Bit(PixelFormat format);

// Decodes a tightly packed raw image (rows of width * PixelFormatBytes bytes, or
// `stride_bytes` when non-zero). CameraError naming `device` when the buffer is
// smaller than the image. The result owns its memory.
cv::Mat DecodeRawImage(PixelFormat format, const void* data, size_t size_bytes, int width, int height,
                       const std::string& device, size_t stride_bytes = 0);

// Re-expresses a Frame image (mono or BGR, 8 or 16 bit) in `target` (kMono8, kMono16,
// kRgb8, kRgb16; kAuto returns it unchanged). 8 <-> 16 bit scales by 257. InputError
// for a Bayer target.
cv::Mat ConvertFrameImage(const cv::Mat& image, PixelFormat target);

// The Bayer mosaic a sensor with colour filter `bayer` (kBayerRg8 ... kBayerBg16) would
// read from a BGR image (8 or 16 bit, scaled by 257 to the format's container): CV_8UC1 /
// CV_16UC1, the GenICam name giving the first row's first two filters. DecodeRawImage of
// its bytes demosaics it again. InputError for a format that is not Bayer.
cv::Mat MosaicBayer(const cv::Mat& bgr, PixelFormat bayer);

}  // namespace glint
