#include "server/glintd/tiff_file.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "core/util/error.h"

namespace glint::glintd {
namespace {

cv::Mat OpenCvDecode(const std::string& bytes) {
  return cv::imdecode(cv::Mat(1, int(bytes.size()), CV_8U, const_cast<char*>(bytes.data())), cv::IMREAD_UNCHANGED);
}

std::string OpenCvTiff(const cv::Mat& image, int compression) {
  std::vector<uchar> buf;
  EXPECT_TRUE(cv::imencode(".tif", image, buf, {cv::IMWRITE_TIFF_COMPRESSION, compression}));
  return std::string(buf.begin(), buf.end());
}

cv::Mat RandomFrame(int rows, int cols, int type, uint64_t seed) {
  cv::Mat frame(rows, cols, type);
  cv::RNG rng(seed);
  rng.fill(frame, cv::RNG::UNIFORM, 0, CV_MAT_DEPTH(type) == CV_16U ? 65536 : 256);
  return frame;
}

TEST(UncompressedTiff, EveryLayoutReadsBackExactlyThroughOpenCvAndTheOwnReader) {
  // Small odd frames (one strip) and frames of several strips with a short last one.
  for (const cv::Size size : {cv::Size(53, 37), cv::Size(1, 1), cv::Size(611, 523)}) {
    for (int type : {CV_8UC1, CV_16UC1, CV_8UC3, CV_16UC3}) {
      SCOPED_TRACE(std::to_string(size.width) + "x" + std::to_string(size.height) + " type " + std::to_string(type));
      const cv::Mat frame = RandomFrame(size.height, size.width, type, 11 + type);
      const FileParts parts = UncompressedTiff(frame);
      const std::string file = parts.Joined();
      EXPECT_EQ(file.size(), parts.Size());
      EXPECT_EQ(parts.header.size() % 16, 0u) << "the pixels start aligned";
      EXPECT_EQ(parts.Size(), parts.header.size() + frame.total() * frame.elemSize()) << "uncompressed";
      const cv::Mat by_opencv = OpenCvDecode(file);
      ASSERT_EQ(by_opencv.type(), frame.type());
      ASSERT_EQ(by_opencv.size(), frame.size());
      EXPECT_EQ(cv::norm(by_opencv, frame, cv::NORM_INF), 0);
      const std::optional<cv::Mat> own = ReadUncompressedTiff(file);
      ASSERT_TRUE(own);
      ASSERT_EQ(own->type(), frame.type());
      EXPECT_EQ(cv::norm(*own, frame, cv::NORM_INF), 0);
    }
  }
}

TEST(UncompressedTiff, AMonoFrameIsWrittenFromItsOwnRowsAndAViewIsCopiedFirst) {
  const cv::Mat frame = RandomFrame(40, 30, CV_16UC1, 3);
  const FileParts parts = UncompressedTiff(frame);
  EXPECT_EQ(parts.pixels.data, frame.data) << "no copy of a continuous mono frame";
  const cv::Mat view = RandomFrame(50, 50, CV_8UC1, 4)(cv::Rect(3, 5, 21, 17));  // rows with a stride
  const std::string file = UncompressedTiff(view).Joined();
  EXPECT_EQ(cv::norm(OpenCvDecode(file), view, cv::NORM_INF), 0);
}

SharedBytes Shared(std::string_view bytes) {
  SharedBytes b;
  b.Append(bytes.data(), bytes.size());
  return b;
}

// From a shared buffer, a mono file with its strips in row order (this writer's,
// OpenCV's) is read where its pixels lie; an RGB one (to BGR) is copied; both read as
// OpenCV reads them, and the image keeps the buffer alive.
TEST(ReadUncompressedTiff, AMonoFileFromASharedBufferIsItsOwnImage) {
  for (const bool opencv : {false, true}) {
    for (int type : {CV_8UC1, CV_16UC1, CV_16UC3}) {
      SCOPED_TRACE(std::string(opencv ? "OpenCV's" : "glintd's") + " TIFF, type " + std::to_string(type));
      const cv::Mat frame = RandomFrame(523, 611, type, 5 + type);
      const std::string file = opencv ? OpenCvTiff(frame, 1) : UncompressedTiff(frame).Joined();
      std::optional<cv::Mat> image;
      const char* begin = nullptr;
      {
        SharedBytes shared = Shared(file);
        begin = shared.View().data();
        image = ReadUncompressedTiff(shared);
      }  // the buffer now lives in the image alone
      ASSERT_TRUE(image);
      ASSERT_EQ(image->type(), frame.type());
      EXPECT_EQ(cv::norm(*image, frame, cv::NORM_INF), 0);
      EXPECT_EQ(cv::norm(*image, OpenCvDecode(file), cv::NORM_INF), 0);
      const bool inside = reinterpret_cast<const char*>(image->data) >= begin &&
                          reinterpret_cast<const char*>(image->data) < begin + file.size();
      EXPECT_EQ(inside, frame.channels() == 1) << "mono: the file's bytes; RGB: a BGR copy";
    }
  }
}

TEST(ReadUncompressedTiff, StripsOutOfOrderAreCopied) {
  const cv::Mat frame = RandomFrame(858, 611, CV_16UC1, 9);  // two strips of 429 rows
  const FileParts parts = UncompressedTiff(frame);
  // The strips swapped on disk (the offsets say where each one is): read as a copy.
  const std::string in_order = parts.Joined();
  std::string swapped = in_order;
  const std::optional<cv::Mat> copy = ReadUncompressedTiff(in_order);
  ASSERT_TRUE(copy);
  {
    // This writer's strips are about 512 KiB: two of the same size here, swapped.
    const std::size_t row_bytes = frame.cols * 2, rows_per_strip = (512 << 10) / row_bytes;
    const std::size_t strip = rows_per_strip * row_bytes, at = parts.header.size();
    ASSERT_EQ(frame.rows, int(2 * rows_per_strip));
    std::string a = swapped.substr(at, strip), b = swapped.substr(at + strip, strip);
    swapped.replace(at, strip, b);
    swapped.replace(at + strip, strip, a);
    // ... and the offsets: find the two little-endian values in the header and swap them.
    auto le32 = [](uint32_t v) { return std::string{char(v), char(v >> 8), char(v >> 16), char(v >> 24)}; };
    const std::size_t first = swapped.find(le32(uint32_t(at)) + le32(uint32_t(at + strip)));
    ASSERT_NE(first, std::string::npos);
    ASSERT_LT(first, parts.header.size());
    swapped.replace(first, 8, le32(uint32_t(at + strip)) + le32(uint32_t(at)));
  }
  const SharedBytes shared = Shared(swapped);
  const std::optional<cv::Mat> image = ReadUncompressedTiff(shared);
  ASSERT_TRUE(image);
  EXPECT_EQ(cv::norm(*image, frame, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(*image, OpenCvDecode(swapped), cv::NORM_INF), 0);
  EXPECT_TRUE(reinterpret_cast<const char*>(image->data) < shared.View().data() ||
              reinterpret_cast<const char*>(image->data) >= shared.View().data() + swapped.size())
      << "copied";
}

TEST(UncompressedTiff, OtherImagesAreInputErrors) {
  EXPECT_THROW(UncompressedTiff(cv::Mat(4, 4, CV_32FC1, cv::Scalar(0.5))), InputError);
  EXPECT_THROW(UncompressedTiff(cv::Mat(4, 4, CV_8UC4, cv::Scalar::all(1))), InputError);
  EXPECT_THROW(UncompressedTiff(cv::Mat()), InputError);
}

TEST(ReadUncompressedTiff, ReadsOpenCvsUncompressedTiffsAsOpenCvDoes) {
  for (int type : {CV_8UC1, CV_16UC1, CV_8UC3, CV_16UC3}) {
    SCOPED_TRACE("type " + std::to_string(type));
    const cv::Mat frame = RandomFrame(301, 257, type, 5 + type);  // OpenCV writes several strips
    const std::string file = OpenCvTiff(frame, 1);
    const std::optional<cv::Mat> own = ReadUncompressedTiff(file);
    ASSERT_TRUE(own);
    ASSERT_EQ(own->type(), frame.type());
    EXPECT_EQ(cv::norm(*own, OpenCvDecode(file), cv::NORM_INF), 0);
  }
}

TEST(ReadUncompressedTiff, LeavesEverythingElseToOpenCv) {
  const cv::Mat frame = RandomFrame(64, 48, CV_16UC1, 9);
  EXPECT_FALSE(ReadUncompressedTiff(OpenCvTiff(frame, 8))) << "deflate";
  std::vector<uchar> png;
  ASSERT_TRUE(cv::imencode(".png", frame, png));
  EXPECT_FALSE(ReadUncompressedTiff(std::string(png.begin(), png.end())));
  EXPECT_FALSE(ReadUncompressedTiff(std::string("MM\0*\0\0\0\x08", 8))) << "big-endian";
  EXPECT_FALSE(ReadUncompressedTiff(""));
  // Four channels (an alpha plane, ExtraSamples): OpenCV's.
  EXPECT_FALSE(ReadUncompressedTiff(OpenCvTiff(cv::Mat(8, 8, CV_8UC4, cv::Scalar::all(7)), 1)));
}

TEST(ReadUncompressedTiff, ATruncatedOrCorruptHeaderIsNeverReadPastTheFile) {
  const cv::Mat frame = RandomFrame(23, 19, CV_16UC3, 13);
  const std::string file = UncompressedTiff(frame).Joined();
  // Every cut: the strips no longer fit (or the IFD is gone), so nothing is returned.
  for (std::size_t cut = 0; cut < file.size(); cut += (cut < 600 ? 1 : 97))
    EXPECT_FALSE(ReadUncompressedTiff(std::string_view(file).substr(0, cut))) << "cut at " << cut;
  // Every single byte of the header set to 0xff: either refused or read in bounds
  // (an image of the header's own size), never a crash.
  const std::size_t header = UncompressedTiff(frame).header.size();
  for (std::size_t at = 0; at < header; ++at) {
    std::string bad = file;
    bad[at] = '\xff';
    const std::optional<cv::Mat> m = ReadUncompressedTiff(bad);
    if (m) EXPECT_LE(m->total() * m->elemSize(), bad.size()) << "byte " << at;
  }
}

}  // namespace
}  // namespace glint::glintd
