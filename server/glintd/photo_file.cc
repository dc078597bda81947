#include "server/glintd/photo_file.h"

#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "core/util/error.h"

namespace glint::glintd {
namespace {

struct FormatEntry {
  PhotoFileFormat format;
  const char* name;
  const char* ext;
};

const FormatEntry kFormats[] = {
    {PhotoFileFormat::kTiff, "tiff", "tif"},
    {PhotoFileFormat::kTiffDeflate, "tiff-deflate", "tif"},
    {PhotoFileFormat::kPng, "png", "png"},
};

const FormatEntry& Entry(PhotoFileFormat f) {
  for (const FormatEntry& e : kFormats)
    if (e.format == f) return e;
  throw std::logic_error("unknown PhotoFileFormat " + std::to_string(static_cast<int>(f)));  // a programmer bug
}

// OpenCV's TIFF compression tags (libtiff's COMPRESSION_NONE and COMPRESSION_ADOBE_DEFLATE).
constexpr int kTiffNone = 1;
constexpr int kTiffDeflate = 8;

}  // namespace

const char* PhotoFileFormatName(PhotoFileFormat f) { return Entry(f).name; }
const char* PhotoFileExt(PhotoFileFormat f) { return Entry(f).ext; }

std::optional<PhotoFileFormat> ParsePhotoFileFormat(const std::string& s) {
  for (const FormatEntry& e : kFormats)
    if (s == e.name) return e.format;
  return std::nullopt;
}

std::string EncodePhotoFile(const cv::Mat& image, PhotoFileFormat f) {
  std::vector<int> params;
  switch (f) {
    case PhotoFileFormat::kTiff: params = {cv::IMWRITE_TIFF_COMPRESSION, kTiffNone}; break;
    case PhotoFileFormat::kTiffDeflate: params = {cv::IMWRITE_TIFF_COMPRESSION, kTiffDeflate}; break;
    case PhotoFileFormat::kPng: params = {cv::IMWRITE_PNG_COMPRESSION, 1}; break;
  }
  std::vector<uchar> buf;
  bool ok = false;
  std::string why;
  try {
    ok = cv::imencode(std::string(".") + Entry(f).ext, image, buf, params);
  } catch (const cv::Exception& e) {
    why = std::string(": ") + e.what();
  }
  GLINT_CHECK_INPUT(ok, "image: cannot encode a " << image.cols << "x" << image.rows << " frame of OpenCV type "
                                                   << image.type() << " as " << Entry(f).name << why);
  return std::string(buf.begin(), buf.end());
}

}  // namespace glint::glintd
