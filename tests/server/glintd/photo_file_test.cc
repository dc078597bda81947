#include "server/glintd/photo_file.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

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

}  // namespace
}  // namespace glint::glintd
