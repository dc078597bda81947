#include "server/glintd/photo_file.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <utility>
#include <vector>

#include "core/util/error.h"

namespace glint::glintd {
namespace {

TEST(PhotoFile, NamesParseBackAndUnknownOnesAreRefused) {
  for (PhotoFileFormat f : {PhotoFileFormat::kTiff, PhotoFileFormat::kTiffDeflate, PhotoFileFormat::kPng})
    EXPECT_EQ(ParsePhotoFileFormat(PhotoFileFormatName(f)), f);
  EXPECT_FALSE(ParsePhotoFileFormat("jpeg"));
  EXPECT_FALSE(ParsePhotoFileFormat("TIFF"));
  EXPECT_STREQ(PhotoFileExt(PhotoFileFormat::kTiff), "tif");
  EXPECT_STREQ(PhotoFileExt(PhotoFileFormat::kTiffDeflate), "tif");
  EXPECT_STREQ(PhotoFileExt(PhotoFileFormat::kPng), "png");
}

TEST(PhotoFile, EveryFormatIsLosslessForEveryFrameLayout) {
  cv::RNG rng(7);
  for (int type : {CV_8UC1, CV_16UC1, CV_8UC3, CV_16UC3}) {
    cv::Mat frame(37, 53, type);  // odd sizes: no row padding hides a stride bug
    rng.fill(frame, cv::RNG::UNIFORM, 0, CV_MAT_DEPTH(type) == CV_16U ? 65536 : 256);
    for (PhotoFileFormat f : {PhotoFileFormat::kTiff, PhotoFileFormat::kTiffDeflate, PhotoFileFormat::kPng}) {
      SCOPED_TRACE(std::string(PhotoFileFormatName(f)) + " type " + std::to_string(type));
      const std::string bytes = EncodePhotoFile(frame, f);
      const cv::Mat back = cv::imdecode(cv::Mat(1, int(bytes.size()), CV_8U, const_cast<char*>(bytes.data())),
                                        cv::IMREAD_UNCHANGED);
      ASSERT_EQ(back.type(), frame.type());
      EXPECT_EQ(cv::norm(back, frame, cv::NORM_INF), 0);
    }
  }
  // Uncompressed TIFF is the frame plus a header; deflate makes a smooth frame smaller.
  cv::Mat smooth(256, 256, CV_16UC1);
  for (int y = 0; y < smooth.rows; ++y)
    for (int x = 0; x < smooth.cols; ++x) smooth.at<uint16_t>(y, x) = static_cast<uint16_t>(100 * x + y);
  const size_t raw = smooth.total() * smooth.elemSize();
  EXPECT_GE(EncodePhotoFile(smooth, PhotoFileFormat::kTiff).size(), raw);
  EXPECT_LT(EncodePhotoFile(smooth, PhotoFileFormat::kTiffDeflate).size(), raw);
}

TEST(PhotoFile, AnUnencodableImageIsAnInputError) {
  const cv::Mat doubles(4, 4, CV_64FC2, cv::Scalar(0.5, 0.5));
  EXPECT_THROW(EncodePhotoFile(doubles, PhotoFileFormat::kPng), InputError);
}

TEST(ImageSizeFromHeader, ReadsPngTiffAndJpegSizesWithoutDecoding) {
  for (int type : {CV_8UC1, CV_16UC1, CV_8UC3, CV_16UC3}) {
    const cv::Mat frame(37, 53, type, cv::Scalar::all(9));
    for (const auto& [ext, params] : std::vector<std::pair<std::string, std::vector<int>>>{
             {".png", {}}, {".tif", {cv::IMWRITE_TIFF_COMPRESSION, 1}}, {".tif", {}}, {".jpg", {}}}) {
      if (ext == ".jpg" && CV_MAT_DEPTH(type) != CV_8U) continue;
      SCOPED_TRACE(ext + " type " + std::to_string(type));
      std::vector<uchar> buf;
      ASSERT_TRUE(cv::imencode(ext, frame, buf, params));
      const std::string bytes(buf.begin(), buf.end());
      const auto size = ImageSizeFromHeader(bytes);
      ASSERT_TRUE(size);
      EXPECT_EQ(size->width, 53u);
      EXPECT_EQ(size->height, 37u);
      // Cut before the size: nothing is read past the end, and no size is made up.
      const std::size_t cut = ext == ".png" ? 20 : ext == ".jpg" ? 4 : 6;
      EXPECT_FALSE(ImageSizeFromHeader(bytes.substr(0, cut)));
    }
  }
  // A big-endian TIFF with LONG width and SHORT length, written by hand.
  std::string be("MM\0*\0\0\0\x08\0\x02", 10);
  be += std::string("\x01\x00\0\x04\0\0\0\x01\0\x01\x86\xa0", 12);  // ImageWidth LONG 100000
  be += std::string("\x01\x01\0\x03\0\0\0\x01\x0b\xb8\0\0", 12);   // ImageLength SHORT 3000
  const auto size = ImageSizeFromHeader(be);
  ASSERT_TRUE(size);
  EXPECT_EQ(size->width, 100000u);
  EXPECT_EQ(size->height, 3000u);
  EXPECT_FALSE(ImageSizeFromHeader(be.substr(0, 30)));  // the second entry cut short
  EXPECT_FALSE(ImageSizeFromHeader(std::string("II*\0\xff\xff\xff\x7f", 8)));  // IFD past the end
  EXPECT_FALSE(ImageSizeFromHeader("GIF89a......"));
  EXPECT_FALSE(ImageSizeFromHeader(""));
}

}  // namespace
}  // namespace glint::glintd
