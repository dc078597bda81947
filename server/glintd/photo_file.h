#pragma once
// The file a camera frame is stored as: always lossless, chosen by its encode cost.
// A 12 MP 16-bit mono frame (`glint bench-daemon --store-formats`, docs/camera.md):
// uncompressed TIFF written by glintd's own writer (server/glintd/tiff_file.h) costs a
// header, the frame's rows are written as they are; deflate TIFF and PNG take hundreds
// of milliseconds (PNG at its default level about a second), so TIFF is the default and
// the others trade the wait for disk. A raw frame with a header of glintd's own would
// cost the same as that TIFF and need converting on every read, so there is none.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include <opencv2/core.hpp>

#include "core/util/enum_names.h"
#include "server/glintd/tiff_file.h"

namespace glint::glintd {

enum class PhotoFileFormat {
  kTiff,         // uncompressed TIFF: encoding is a copy (the default)
  kTiffDeflate,  // deflate-compressed TIFF: about 0.8 of the size, ~50x the encode time
  kPng,          // PNG at zlib level 1
};

inline constexpr EnumName<PhotoFileFormat> kPhotoFileFormatNames[] = {
    {PhotoFileFormat::kTiff, "tiff"}, {PhotoFileFormat::kTiffDeflate, "tiff-deflate"}, {PhotoFileFormat::kPng, "png"}};
inline const char* PhotoFileFormatName(PhotoFileFormat f) { return NameOf(kPhotoFileFormatNames, f); }
inline std::optional<PhotoFileFormat> ParsePhotoFileFormat(std::string_view s) {
  return ValueOf(kPhotoFileFormatNames, s);
}
const char* PhotoFileExt(PhotoFileFormat f);  // the stored file's extension: "tif" or "png"

// The image (8 or 16 bit, 1 or 3 channels, BGR) as a file in that format, lossless.
// InputError when OpenCV cannot encode it.
std::string EncodePhotoFile(const cv::Mat& image, PhotoFileFormat f);
// The same as pieces to write (uncompressed TIFF: a header and the frame's own rows, no
// copy of a mono frame; the others: the encoded file as the header).
FileParts EncodePhotoFileParts(const cv::Mat& image, PhotoFileFormat f);

// A stored or uploaded file decoded as cv::imdecode(IMREAD_UNCHANGED) would: an
// uncompressed TIFF by ReadUncompressedTiff (a copy of its strips), the rest by OpenCV
// (which throws cv::Exception or returns an empty image for a corrupt file).
cv::Mat DecodePhotoFile(std::string_view bytes);

// An uploaded file's width and height read from its header, without decoding it: PNG
// (IHDR), TIFF (the first IFD's ImageWidth and ImageLength) and JPEG (the first SOF
// marker). nullopt when the header is not one of those or cannot be read that far (the
// decoder then says what is wrong with it).
struct HeaderSize {
  uint32_t width = 0, height = 0;
};
std::optional<HeaderSize> ImageSizeFromHeader(std::string_view bytes);

}  // namespace glint::glintd
