#pragma once
// Uncompressed baseline TIFF written and read without a codec: the fast way in and out
// of the store for camera frames, raw uploads and uncompressed TIFF uploads.
//
// Writing: the frame's rows are the file's pixels (a 12 MP Mono16 frame is its 24 MB
// plus a header of a few hundred bytes), so a frame is stored without being copied into
// an encoder's buffer: the header, then the rows straight from the frame (mono) or from
// one RGB copy (colour: TIFF's sample order is RGB, OpenCV's BGR). Little-endian, 8 or
// 16 bits per sample, 1 or 3 samples, strips of about 512 KiB. Any TIFF reader takes it
// (libtiff, OpenCV, ImageMagick).
//
// Reading: a TIFF as that writer and most cameras' software write it (little-endian,
// uncompressed, chunky, 8 or 16 bits, 1 or 3 samples, BlackIsZero or RGB, strips) is
// read as cv::imdecode would return it (BGR), without libtiff: a mono file whose strips
// lie in row order, one after the other, is its own image (shared, not copied), any
// other is copied; anything else (compressed, tiled, big-endian, planar, palette,
// float ...) is left to OpenCV.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "server/glintd/shared_bytes.h"

namespace glint::glintd {

// A file as the pieces to write in order: `header` (for a TIFF: its header, IFD and
// strip tables; for an encoded file: all of it), then `pixels`' bytes (continuous rows;
// RGB order for colour; empty for an encoded file).
struct FileParts {
  std::string header;
  cv::Mat pixels;
  uint64_t Size() const { return header.size() + pixels.total() * pixels.elemSize(); }
  // header, then the pixel bytes (views into this object: keep it alive while they are used).
  std::vector<std::string_view> Pieces() const;
  std::string Joined() const;  // the whole file in one string (a copy)
};

// InputError for an image that is not 8/16-bit with 1 or 3 channels, or is empty.
FileParts UncompressedTiff(const cv::Mat& image);

// The image when `bytes` is a TIFF of the kind described above; nullopt otherwise
// (including any header that does not hold together: truncated, strips outside the
// file). The caller then decodes with cv::imdecode, which says what is wrong.
std::optional<cv::Mat> ReadUncompressedTiff(std::string_view bytes);
// The same from a shared buffer: one sample per pixel with the strips in row order, one
// after the other (as this writer, libtiff and so OpenCV write them) and aligned for the
// samples, the image is the file's own bytes (no copy: it shares `file`, which must not
// be written to again); else a copy as above.
std::optional<cv::Mat> ReadUncompressedTiff(const SharedBytes& file);

}  // namespace glint::glintd
