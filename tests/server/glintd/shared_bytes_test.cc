#include "server/glintd/shared_bytes.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <string>

namespace glint::glintd {
namespace {

TEST(SharedBytes, AppendsPastItsReserveKeepingWhatCameBefore) {
  SharedBytes b;
  EXPECT_TRUE(b.empty());
  EXPECT_EQ(b.View(), "");
  b.Reserve(3);
  std::string expected;
  for (int i = 0; i < 5000; ++i) {  // well past the reserve and one 64 KiB row of the buffer
    const std::string piece = std::to_string(i) + ",";
    b.Append(piece.data(), piece.size());
    expected += piece;
  }
  EXPECT_EQ(b.size(), expected.size());
  EXPECT_EQ(b.View(), expected);
  SharedBytes moved = std::move(b);
  EXPECT_EQ(moved.View(), expected);
  EXPECT_TRUE(b.empty());  // NOLINT(bugprone-use-after-move): a moved-from buffer is empty
  EXPECT_EQ(b.View(), "");
}

TEST(SharedBytes, AnImageAtAnOffsetIsTheBytesThemselvesAndKeepsThemAlive) {
  cv::Mat image;
  const char* begin = nullptr;
  {
    SharedBytes b;
    const uint16_t header = 0xffff;
    b.Append(reinterpret_cast<const char*>(&header), 2);
    for (uint16_t v = 0; v < 6 * 4; ++v) b.Append(reinterpret_cast<const char*>(&v), 2);
    begin = b.View().data();
    const std::optional<cv::Mat> at = b.ImageAt(2, 4, 6, CV_16UC1);
    ASSERT_TRUE(at);
    image = *at;
  }  // the SharedBytes is gone; the image still holds the buffer
  EXPECT_EQ(reinterpret_cast<const char*>(image.data), begin + 2) << "not a copy";
  ASSERT_EQ(image.type(), CV_16UC1);
  ASSERT_EQ(image.rows, 4);
  ASSERT_EQ(image.cols, 6);
  EXPECT_TRUE(image.isContinuous());
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 6; ++x) EXPECT_EQ(image.at<uint16_t>(y, x), y * 6 + x);
  const cv::Mat copy = image;  // copies share it too
  image.release();
  EXPECT_EQ(copy.at<uint16_t>(3, 5), 23);
}

TEST(SharedBytes, AnImageThatDoesNotFitOrIsMisalignedIsRefused) {
  SharedBytes b;
  EXPECT_FALSE(b.ImageAt(0, 1, 1, CV_8UC1)) << "empty";
  const std::string bytes(101, 'x');
  b.Append(bytes.data(), bytes.size());
  EXPECT_TRUE(b.ImageAt(0, 10, 10, CV_8UC1));
  EXPECT_TRUE(b.ImageAt(1, 10, 10, CV_8UC1));
  EXPECT_FALSE(b.ImageAt(2, 10, 10, CV_8UC1)) << "one byte past the end";
  EXPECT_FALSE(b.ImageAt(200, 1, 1, CV_8UC1)) << "offset past the end";
  EXPECT_TRUE(b.ImageAt(0, 5, 10, CV_16UC1));
  EXPECT_FALSE(b.ImageAt(1, 5, 10, CV_16UC1)) << "16-bit samples at an odd address";
  EXPECT_FALSE(b.ImageAt(0, 0, 10, CV_8UC1));
  EXPECT_FALSE(b.ImageAt(0, 10, -1, CV_8UC1));
}

}  // namespace
}  // namespace glint::glintd
