#pragma once
#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <optional>
#include <string>

#include "core/util/enum_names.h"

namespace glint {

enum class PhotoEncoding {
  kAuto,    // 16-bit (and float) files are linear, 8-bit files are sRGB
  kLinear,  // code values are proportional to radiance
  kSrgb,    // code values carry the sRGB transfer curve
};
inline constexpr EnumName<PhotoEncoding> kPhotoEncodingNames[] = {
    {PhotoEncoding::kAuto, "auto"}, {PhotoEncoding::kLinear, "linear"}, {PhotoEncoding::kSrgb, "srgb"}};
inline const char* PhotoEncodingName(PhotoEncoding e) { return NameOf(kPhotoEncodingNames, e); }
inline std::optional<PhotoEncoding> ParsePhotoEncoding(std::string_view s) { return ValueOf(kPhotoEncodingNames, s); }

struct PhotoOptions {
  PhotoEncoding encoding = PhotoEncoding::kAuto;
  // A pixel is saturated when any channel's code value is at or above this fraction
  // of the format's maximum (255 or 65535). Saturated pixels are never fitted.
  double saturation_fraction = 0.995;
  // Upper bound on width*height, so a corrupt or hostile header cannot exhaust memory.
  long long max_pixels = 200'000'000;
  void Check() const;
};

enum PixelFlag : uint8_t {
  kPixelSaturated = 1,  // a channel at or above the saturation level
  kPixelNonFinite = 2,  // NaN or Inf in the file
};

// A photo as linear RGB in [0, 1] (float), with a mask of pixels that must not be
// fitted (saturated, NaN or Inf in the file). Either converted whole (`rgb` and
// `unusable`, from PhotoFromImage) or reading its 8/16-bit frame where it is sampled
// (`frame`, from PhotoReadingFrame): the fit reads a few pixels per vertex, so a 12 MP
// frame need not be converted to float whole. SampleBilinear gives the same values
// either way; code that reads `rgb` directly takes ConvertedPhoto(photo) first.
struct Photo {
  cv::Mat rgb;       // CV_32FC3, RGB order, linear; empty while reading `frame`
  cv::Mat unusable;  // CV_8U, bits: kPixelSaturated, kPixelNonFinite; 0 where usable; empty with `rgb`
  // The decoded image itself (BGR order, CV_8U or CV_16U, 1/3/4 channels), shared, not
  // copied, and never written; empty for a converted photo.
  cv::Mat frame;
  int saturation_code = 0;  // with `frame`: a channel at or above this code value is saturated
  int bit_depth = 8; // 8, 16 or 32 (float) in the file
  PhotoEncoding encoding = PhotoEncoding::kLinear;  // as resolved from kAuto

  bool ReadsFrame() const { return !frame.empty(); }
  int width() const { return ReadsFrame() ? frame.cols : rgb.cols; }
  int height() const { return ReadsFrame() ? frame.rows : rgb.rows; }
};

// Reads PNG/TIFF/JPEG (8/16 bit, grey or RGB, float TIFF) via OpenCV. Throws
// InputError naming the file when it cannot be decoded.
Photo LoadPhoto(const std::string& path, const PhotoOptions& options = {});

// Converts an image already in memory (as cv::imread would return it: BGR order,
// CV_8U/CV_16U/CV_32F, 1/3/4 channels). `what` names it in error messages.
Photo PhotoFromImage(const cv::Mat& image, const PhotoOptions& options, const std::string& what);

// The same photo as PhotoFromImage gives, reading `image` (shared, which the caller must
// not modify afterwards) at each sample instead of converting it: the same checks and
// InputErrors; O(1) for 8- and 16-bit images. A float image is converted whole
// (PhotoFromImage: it must be scanned for NaN and Inf anyway).
Photo PhotoReadingFrame(const cv::Mat& image, const PhotoOptions& options, const std::string& what);

// `photo` converted whole (rgb and unusable), for code that reads `rgb` directly; a
// converted photo is returned as it is (sharing its pixels).
Photo ConvertedPhoto(const Photo& photo);

// The taps of a bilinear read at a pixel position (integer = pixel centre): pixel
// (x0 + k % 2, y0 + k / 2) with weight[k]; a zero-weight tap is not read (it may lie
// outside the image). nullopt when the 2x2 footprint leaves the image (an exact hit
// on a pixel centre of the last row or column is one tap). Shared by SampleBilinear
// and core/gpu's sampler.
struct BilinearFootprint {
  int x0 = 0, y0 = 0;
  float weight[4] = {0, 0, 0, 0};
};
std::optional<BilinearFootprint> BilinearFootprintAt(int width, int height, const Eigen::Vector2d& px);

// Bilinear read at a pixel position (integer = pixel centre). Returns false when the
// 2x2 footprint leaves the image or touches an unusable pixel; *pixel_flags gets the
// PixelFlag bits of the footprint.
bool SampleBilinear(const Photo& photo, const Eigen::Vector2d& px, Eigen::Vector3f* rgb, uint8_t* pixel_flags);

// Asks the CPU to start loading the pixels SampleBilinear(photo, px, ...) reads, so that
// a loop over vertices can ask a few vertices ahead of its reads (a 2x2's two rows are a
// frame's stride apart, and the next vertex's often on other rows). Changes no value;
// nothing for a position outside the image.
inline void PrefetchBilinear(const Photo& photo, const Eigen::Vector2d& px) {
  const cv::Mat& m = photo.ReadsFrame() ? photo.frame : photo.rgb;
  if (!(px.x() >= 0 && px.y() >= 0 && px.x() < m.cols - 1 && px.y() < m.rows - 1)) return;
  const int x = static_cast<int>(px.x()), y = static_cast<int>(px.y());
  const std::size_t offset = static_cast<std::size_t>(x) * m.elemSize();
  __builtin_prefetch(m.ptr(y) + offset);
  __builtin_prefetch(m.ptr(y + 1) + offset);
}

// Writes linear RGB as 16-bit linear PNG (or 8-bit sRGB when `srgb8` is true).
void WriteLinearImage(const std::string& path, const cv::Mat& rgb_linear, bool srgb8 = false);

}  // namespace glint
