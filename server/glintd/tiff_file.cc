#include "server/glintd/tiff_file.h"

#include <algorithm>
#include <cstring>

#include <opencv2/imgproc.hpp>

#include "core/util/error.h"

// 16-bit samples are written and read as they lie in memory, tagged little-endian.
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "glintd's TIFF writer and reader assume a little-endian host");

namespace glint::glintd {
namespace {

// TIFF 6.0 tags and field types used here.
enum Tag : uint16_t {
  kImageWidth = 256,
  kImageLength = 257,
  kBitsPerSample = 258,
  kCompression = 259,
  kPhotometric = 262,
  kStripOffsets = 273,
  kOrientation = 274,
  kSamplesPerPixel = 277,
  kRowsPerStrip = 278,
  kStripByteCounts = 279,
  kXResolution = 282,
  kYResolution = 283,
  kPlanarConfiguration = 284,
  kResolutionUnit = 296,
  kPredictor = 317,
  kTileWidth = 322,
  kExtraSamples = 338,
  kSampleFormat = 339,
};
enum FieldType : uint16_t { kShort = 3, kLong = 4, kRational = 5 };
constexpr uint32_t kPhotometricBlackIsZero = 1, kPhotometricRgb = 2;
constexpr std::size_t kStripBytes = 512 << 10;  // the writer's strip size (about)

void Put16(std::string* s, std::size_t at, uint16_t v) {
  (*s)[at] = static_cast<char>(v & 0xff);
  (*s)[at + 1] = static_cast<char>(v >> 8);
}
void Put32(std::string* s, std::size_t at, uint32_t v) {
  for (int i = 0; i < 4; ++i) (*s)[at + i] = static_cast<char>((v >> (8 * i)) & 0xff);
}

// One IFD entry being written: its value inline (at most 4 bytes) or at `offset`.
struct Entry {
  uint16_t tag, type;
  uint32_t count;
  uint32_t value;  // inline value, or the offset of the values
};

}  // namespace

std::vector<std::string_view> FileParts::Pieces() const {
  std::vector<std::string_view> out{header};
  if (!pixels.empty())
    out.emplace_back(reinterpret_cast<const char*>(pixels.data), pixels.total() * pixels.elemSize());
  return out;
}

std::string FileParts::Joined() const {
  std::string out;
  out.reserve(Size());
  for (std::string_view p : Pieces()) out.append(p);
  return out;
}

FileParts UncompressedTiff(const cv::Mat& image) {
  const int depth = image.depth();
  const int spp = image.channels();
  GLINT_CHECK_INPUT(!image.empty() && (depth == CV_8U || depth == CV_16U) && (spp == 1 || spp == 3),
                    "image: an uncompressed TIFF takes 8- or 16-bit frames with 1 or 3 channels (got OpenCV type "
                        << image.type() << ", " << image.cols << "x" << image.rows << ")");
  FileParts parts;
  if (spp == 3) {
    cv::cvtColor(image, parts.pixels, cv::COLOR_BGR2RGB);
  } else {
    parts.pixels = image.isContinuous() ? image : image.clone();
  }
  const uint16_t bits = depth == CV_16U ? 16 : 8;
  const uint64_t row_bytes = uint64_t(image.cols) * spp * (bits / 8);
  const uint64_t total = row_bytes * image.rows;
  GLINT_CHECK_INPUT(total < (uint64_t(1) << 32) - (1 << 20), "image: " << total << " bytes is too large for a TIFF");
  const uint32_t rows_per_strip =
      static_cast<uint32_t>(std::clamp<uint64_t>(kStripBytes / row_bytes, 1, uint64_t(image.rows)));
  const uint32_t strips = (uint32_t(image.rows) + rows_per_strip - 1) / rows_per_strip;

  constexpr int kEntries = 13;
  const std::size_t ifd_at = 8;
  std::size_t extra_at = ifd_at + 2 + 12 * kEntries + 4;
  auto take = [&](std::size_t bytes) {
    const std::size_t at = extra_at;
    extra_at += bytes;
    return static_cast<uint32_t>(at);
  };
  const uint32_t bps_at = spp > 1 ? take(2 * spp) : 0;
  const uint32_t xres_at = take(8), yres_at = take(8);
  const uint32_t offsets_at = strips > 1 ? take(4 * strips) : 0;
  const uint32_t counts_at = strips > 1 ? take(4 * strips) : 0;
  const std::size_t header_size = (extra_at + 15) / 16 * 16;  // the pixels start 16-byte aligned

  auto strip_bytes = [&](uint32_t k) {
    const uint32_t rows = std::min<uint32_t>(rows_per_strip, image.rows - k * rows_per_strip);
    return static_cast<uint32_t>(rows * row_bytes);
  };
  const Entry entries[kEntries] = {
      {kImageWidth, kLong, 1, uint32_t(image.cols)},
      {kImageLength, kLong, 1, uint32_t(image.rows)},
      {kBitsPerSample, kShort, uint32_t(spp), spp > 1 ? bps_at : bits},
      {kCompression, kShort, 1, 1},
      {kPhotometric, kShort, 1, spp == 3 ? kPhotometricRgb : kPhotometricBlackIsZero},
      {kStripOffsets, kLong, strips, strips > 1 ? offsets_at : uint32_t(header_size)},
      {kSamplesPerPixel, kShort, 1, uint32_t(spp)},
      {kRowsPerStrip, kLong, 1, rows_per_strip},
      {kStripByteCounts, kLong, strips, strips > 1 ? counts_at : strip_bytes(0)},
      {kXResolution, kRational, 1, xres_at},
      {kYResolution, kRational, 1, yres_at},
      {kPlanarConfiguration, kShort, 1, 1},
      {kResolutionUnit, kShort, 1, 1},  // no absolute unit
  };
  std::string& h = parts.header;
  h.assign(header_size, '\0');
  h[0] = 'I';
  h[1] = 'I';
  Put16(&h, 2, 42);
  Put32(&h, 4, ifd_at);
  Put16(&h, ifd_at, kEntries);
  for (int e = 0; e < kEntries; ++e) {
    const std::size_t at = ifd_at + 2 + 12 * e;
    Put16(&h, at, entries[e].tag);
    Put16(&h, at + 2, entries[e].type);
    Put32(&h, at + 4, entries[e].count);
    if (entries[e].type == kShort && entries[e].count == 1) {
      Put16(&h, at + 8, static_cast<uint16_t>(entries[e].value));
    } else {
      Put32(&h, at + 8, entries[e].value);
    }
  }
  Put32(&h, ifd_at + 2 + 12 * kEntries, 0);  // no further IFD
  for (int c = 0; spp > 1 && c < spp; ++c) Put16(&h, bps_at + 2 * c, bits);
  for (uint32_t at : {xres_at, yres_at}) {
    Put32(&h, at, 1);  // 1/1 pixel per unit
    Put32(&h, at + 4, 1);
  }
  uint32_t offset = static_cast<uint32_t>(header_size);
  for (uint32_t k = 0; strips > 1 && k < strips; ++k) {
    Put32(&h, offsets_at + 4 * k, offset);
    Put32(&h, counts_at + 4 * k, strip_bytes(k));
    offset += strip_bytes(k);
  }
  return parts;
}

namespace {

// Little-endian reads that fail (false) past the end instead of reading there.
bool Read16(std::string_view b, uint64_t at, uint32_t* v) {
  if (at + 2 > b.size()) return false;
  *v = uint32_t(uint8_t(b[at])) | uint32_t(uint8_t(b[at + 1])) << 8;
  return true;
}
bool Read32(std::string_view b, uint64_t at, uint32_t* v) {
  if (at + 4 > b.size()) return false;
  *v = 0;
  for (int i = 3; i >= 0; --i) *v = (*v << 8) | uint8_t(b[at + i]);
  return true;
}

// The values of one IFD entry of type SHORT or LONG (inline or at their offset).
bool ReadValues(std::string_view b, uint64_t entry_at, std::vector<uint32_t>* out) {
  uint32_t type = 0, count = 0;
  if (!Read16(b, entry_at + 2, &type) || !Read32(b, entry_at + 4, &count)) return false;
  if (type != kShort && type != kLong) return false;
  const uint64_t size = type == kShort ? 2 : 4;
  if (count == 0 || uint64_t(count) * size > b.size()) return false;
  uint64_t at = entry_at + 8;
  if (count * size > 4) {
    uint32_t offset = 0;
    if (!Read32(b, entry_at + 8, &offset)) return false;
    at = offset;
  }
  out->resize(count);
  for (uint32_t i = 0; i < count; ++i)
    if (!(type == kShort ? Read16(b, at + size * i, &(*out)[i]) : Read32(b, at + size * i, &(*out)[i]))) return false;
  return true;
}

// An uncompressed TIFF's pixels: its size and OpenCV type, and where its strips are.
struct TiffLayout {
  int width = 0, height = 0, type = 0;
  uint64_t rows_per_strip = 0, row_bytes = 0;
  std::vector<uint32_t> offsets;  // of each strip, in row order
};

// Where an uncompressed TIFF of the kind ReadUncompressedTiff reads keeps its pixels;
// nullopt for any other file, or one whose header does not hold together.
std::optional<TiffLayout> ParseUncompressedTiff(std::string_view b) {
  if (b.size() < 8 || b.compare(0, 4, std::string_view("II*\0", 4)) != 0) return std::nullopt;
  uint32_t ifd = 0, count = 0;
  if (!Read32(b, 4, &ifd) || !Read16(b, ifd, &count) || count == 0) return std::nullopt;
  uint32_t width = 0, height = 0, spp = 1, compression = 1, photometric = ~0u, planar = 1, rows_per_strip = ~0u;
  std::vector<uint32_t> bps, offsets, counts, v;
  for (uint32_t e = 0; e < count; ++e) {
    const uint64_t at = uint64_t(ifd) + 2 + 12 * uint64_t(e);
    uint32_t tag = 0;
    if (!Read16(b, at, &tag)) return std::nullopt;
    switch (tag) {
      case kImageWidth:
      case kImageLength:
      case kSamplesPerPixel:
      case kCompression:
      case kPhotometric:
      case kPlanarConfiguration:
      case kRowsPerStrip:
      case kOrientation:
      case kPredictor:
      case kSampleFormat:
        if (!ReadValues(b, at, &v)) return std::nullopt;
        if (tag == kSampleFormat) {  // one per sample: unsigned integers only
          if (std::any_of(v.begin(), v.end(), [](uint32_t x) { return x != 1; })) return std::nullopt;
          break;
        }
        if (v.size() != 1) return std::nullopt;
        if (tag == kImageWidth) width = v[0];
        if (tag == kImageLength) height = v[0];
        if (tag == kSamplesPerPixel) spp = v[0];
        if (tag == kCompression) compression = v[0];
        if (tag == kPhotometric) photometric = v[0];
        if (tag == kPlanarConfiguration) planar = v[0];
        if (tag == kRowsPerStrip) rows_per_strip = v[0];
        if ((tag == kOrientation || tag == kPredictor) && v[0] != 1) return std::nullopt;
        break;
      case kBitsPerSample:
        if (!ReadValues(b, at, &bps)) return std::nullopt;
        break;
      case kStripOffsets:
        if (!ReadValues(b, at, &offsets)) return std::nullopt;
        break;
      case kStripByteCounts:
        if (!ReadValues(b, at, &counts)) return std::nullopt;
        break;
      case kTileWidth:
      case kExtraSamples:
        return std::nullopt;  // tiles, alpha: OpenCV's
      default: break;         // resolution, software, dates ...: nothing the pixels need
    }
  }
  if (width == 0 || height == 0 || width > 65535 || height > 65535 || compression != 1 || planar != 1) return std::nullopt;
  if (!((spp == 1 && photometric == kPhotometricBlackIsZero) || (spp == 3 && photometric == kPhotometricRgb)))
    return std::nullopt;
  if (bps.empty()) return std::nullopt;
  if (bps.size() != spp && bps.size() != 1) return std::nullopt;
  const uint32_t bits = bps[0];
  if ((bits != 8 && bits != 16) || std::any_of(bps.begin(), bps.end(), [&](uint32_t x) { return x != bits; }))
    return std::nullopt;
  rows_per_strip = std::min(rows_per_strip, height);
  if (rows_per_strip == 0) return std::nullopt;
  const uint64_t strips = (uint64_t(height) + rows_per_strip - 1) / rows_per_strip;
  if (offsets.size() != strips || counts.size() != strips) return std::nullopt;
  const uint64_t row_bytes = uint64_t(width) * spp * (bits / 8);
  // The pixels, and every strip with its rows, inside the file: nothing is allocated past
  // the file's size (strips that overlap to claim more are refused).
  if (row_bytes * height > b.size()) return std::nullopt;
  for (uint64_t k = 0; k < strips; ++k) {
    const uint64_t rows = std::min<uint64_t>(rows_per_strip, height - k * rows_per_strip);
    if (counts[k] < rows * row_bytes || uint64_t(offsets[k]) + rows * row_bytes > b.size()) return std::nullopt;
  }
  TiffLayout layout;
  layout.width = int(width);
  layout.height = int(height);
  layout.type = CV_MAKETYPE(bits == 16 ? CV_16U : CV_8U, int(spp));
  layout.rows_per_strip = rows_per_strip;
  layout.row_bytes = row_bytes;
  layout.offsets = std::move(offsets);
  return layout;
}

}  // namespace

std::optional<cv::Mat> ReadUncompressedTiff(std::string_view b) {
  const std::optional<TiffLayout> t = ParseUncompressedTiff(b);
  if (!t) return std::nullopt;
  cv::Mat image(t->height, t->width, t->type);
  for (std::size_t k = 0; k < t->offsets.size(); ++k) {
    const uint64_t rows = std::min<uint64_t>(t->rows_per_strip, t->height - k * t->rows_per_strip);
    std::memcpy(image.ptr(int(k * t->rows_per_strip)), b.data() + t->offsets[k], rows * t->row_bytes);
  }
  if (image.channels() == 3) cv::cvtColor(image, image, cv::COLOR_RGB2BGR);
  return image;
}

std::optional<cv::Mat> ReadUncompressedTiff(const SharedBytes& file) {
  const std::optional<TiffLayout> t = ParseUncompressedTiff(file.View());
  if (!t) return std::nullopt;
  // One sample per pixel (no RGB to BGR to do) and the strips one after the other in
  // row order: the pixels are one run of the file, read where they lie.
  bool in_order = CV_MAT_CN(t->type) == 1;
  for (std::size_t k = 1; in_order && k < t->offsets.size(); ++k)
    in_order = t->offsets[k] == uint64_t(t->offsets[0]) + k * t->rows_per_strip * t->row_bytes;
  if (in_order)
    if (std::optional<cv::Mat> image = file.ImageAt(t->offsets[0], t->height, t->width, t->type)) return image;
  return ReadUncompressedTiff(file.View());
}

}  // namespace glint::glintd
