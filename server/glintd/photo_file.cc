#include "server/glintd/photo_file.h"

#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "core/util/error.h"

namespace glint::glintd {
namespace {

// OpenCV's TIFF compression tags (libtiff's COMPRESSION_NONE and COMPRESSION_ADOBE_DEFLATE).
constexpr int kTiffNone = 1;
constexpr int kTiffDeflate = 8;

}  // namespace

const char* PhotoFileExt(PhotoFileFormat f) {
  switch (f) {
    case PhotoFileFormat::kTiff:
    case PhotoFileFormat::kTiffDeflate: return "tif";
    case PhotoFileFormat::kPng: return "png";
  }
  throw std::logic_error("unknown PhotoFileFormat " + std::to_string(static_cast<int>(f)));  // a programmer bug
}

std::string EncodePhotoFile(const cv::Mat& image, PhotoFileFormat f) { return EncodePhotoFileParts(image, f).Joined(); }

FileParts EncodePhotoFileParts(const cv::Mat& image, PhotoFileFormat f) {
  if (f == PhotoFileFormat::kTiff && (image.depth() == CV_8U || image.depth() == CV_16U) &&
      (image.channels() == 1 || image.channels() == 3))
    return UncompressedTiff(image);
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
    ok = cv::imencode(std::string(".") + PhotoFileExt(f), image, buf, params);
  } catch (const cv::Exception& e) {
    why = std::string(": ") + e.what();
  }
  GLINT_CHECK_INPUT(ok, "image: cannot encode a " << image.cols << "x" << image.rows << " frame of OpenCV type "
                                                   << image.type() << " as " << PhotoFileFormatName(f) << why);
  FileParts parts;
  parts.header.assign(buf.begin(), buf.end());
  return parts;
}

cv::Mat DecodePhotoFile(std::string_view bytes) {
  if (std::optional<cv::Mat> tiff = ReadUncompressedTiff(bytes)) return *tiff;
  return cv::imdecode(cv::Mat(1, static_cast<int>(bytes.size()), CV_8U, const_cast<char*>(bytes.data())),
                      cv::IMREAD_UNCHANGED);
}

namespace {

// Reads n bytes at `at` as an unsigned integer in the given byte order; false past the end.
bool ReadUint(std::string_view b, std::size_t at, int n, bool big_endian, uint32_t* v) {
  if (at > b.size() || b.size() - at < static_cast<std::size_t>(n)) return false;
  *v = 0;
  for (int i = 0; i < n; ++i) {
    const uint32_t byte = static_cast<uint8_t>(b[at + (big_endian ? i : n - 1 - i)]);
    *v = (*v << 8) | byte;
  }
  return true;
}

std::optional<HeaderSize> TiffSize(std::string_view b) {
  const bool be = b[0] == 'M';
  uint32_t ifd = 0, count = 0;
  if (!ReadUint(b, 4, 4, be, &ifd) || !ReadUint(b, ifd, 2, be, &count)) return std::nullopt;
  std::optional<uint32_t> width, height;
  for (uint32_t e = 0; e < count; ++e) {
    const std::size_t at = static_cast<std::size_t>(ifd) + 2 + 12 * static_cast<std::size_t>(e);
    uint32_t tag = 0, type = 0, n = 0, value = 0;
    if (!ReadUint(b, at, 2, be, &tag) || !ReadUint(b, at + 2, 2, be, &type) || !ReadUint(b, at + 4, 4, be, &n))
      return std::nullopt;
    if ((tag != 256 && tag != 257) || n != 1) continue;
    if (type == 3) {  // SHORT: in the first two bytes of the value field
      if (!ReadUint(b, at + 8, 2, be, &value)) return std::nullopt;
    } else if (type == 4) {  // LONG
      if (!ReadUint(b, at + 8, 4, be, &value)) return std::nullopt;
    } else {
      return std::nullopt;
    }
    (tag == 256 ? width : height) = value;
  }
  if (!width || !height) return std::nullopt;
  return HeaderSize{*width, *height};
}

std::optional<HeaderSize> JpegSize(std::string_view b) {
  std::size_t at = 2;
  while (at + 4 <= b.size()) {
    if (static_cast<uint8_t>(b[at]) != 0xff) return std::nullopt;
    const uint8_t marker = static_cast<uint8_t>(b[at + 1]);
    if (marker == 0xff) {  // fill byte
      ++at;
      continue;
    }
    if (marker == 0x01 || (marker >= 0xd0 && marker <= 0xd7)) {  // no length
      at += 2;
      continue;
    }
    uint32_t length = 0;
    if (!ReadUint(b, at + 2, 2, true, &length) || length < 2) return std::nullopt;
    const bool sof = marker >= 0xc0 && marker <= 0xcf && marker != 0xc4 && marker != 0xc8 && marker != 0xcc;
    if (sof) {
      uint32_t h = 0, w = 0;
      if (!ReadUint(b, at + 5, 2, true, &h) || !ReadUint(b, at + 7, 2, true, &w)) return std::nullopt;
      return HeaderSize{w, h};
    }
    if (marker == 0xda || marker == 0xd9) return std::nullopt;  // scan data or the end before any frame header
    at += 2 + length;
  }
  return std::nullopt;
}

}  // namespace

std::optional<HeaderSize> ImageSizeFromHeader(std::string_view b) {
  auto starts = [&](const char* magic, std::size_t n) { return b.size() >= n && b.compare(0, n, magic, n) == 0; };
  if (starts("\x89PNG\r\n\x1a\n", 8)) {
    uint32_t w = 0, h = 0;
    if (b.size() < 24 || b.compare(12, 4, "IHDR") != 0 || !ReadUint(b, 16, 4, true, &w) ||
        !ReadUint(b, 20, 4, true, &h))
      return std::nullopt;
    return HeaderSize{w, h};
  }
  if (starts("II*\0", 4) || starts("MM\0*", 4)) return TiffSize(b);
  if (starts("\xff\xd8\xff", 3)) return JpegSize(b);
  return std::nullopt;
}

}  // namespace glint::glintd
