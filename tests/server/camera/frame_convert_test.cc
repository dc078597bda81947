// Tests of server/camera/frame_convert.h: raw decoding (mono, RGB, each Bayer
// pattern against a mosaic built from its GenICam definition), strides, short
// buffers, and depth/channel conversion.
#include "server/camera/frame_convert.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

#include "core/util/error.h"

namespace glint {
namespace {

TEST(DecodeRawImage, Mono8AndMono16KeepValues) {
  std::vector<uint8_t> m8 = {1, 2, 3, 4, 5, 6};
  const cv::Mat a = DecodeRawImage(PixelFormat::kMono8, m8.data(), m8.size(), 3, 2, "dev");
  ASSERT_EQ(a.type(), CV_8UC1);
  EXPECT_EQ(a.at<uint8_t>(1, 2), 6);
  std::vector<uint16_t> m16 = {100, 4095, 65535, 7};
  const cv::Mat b = DecodeRawImage(PixelFormat::kMono16, m16.data(), m16.size() * 2, 2, 2, "dev");
  ASSERT_EQ(b.type(), CV_16UC1);
  EXPECT_EQ(b.at<uint16_t>(0, 1), 4095);
  EXPECT_EQ(b.at<uint16_t>(1, 0), 65535);
}

TEST(DecodeRawImage, Rgb8BecomesBgr) {
  std::vector<uint8_t> rgb = {10, 20, 30, 40, 50, 60};
  const cv::Mat m = DecodeRawImage(PixelFormat::kRgb8, rgb.data(), rgb.size(), 2, 1, "dev");
  ASSERT_EQ(m.type(), CV_8UC3);
  EXPECT_EQ(m.at<cv::Vec3b>(0, 0), cv::Vec3b(30, 20, 10));
  EXPECT_EQ(m.at<cv::Vec3b>(0, 1), cv::Vec3b(60, 50, 40));
}

TEST(DecodeRawImage, HonoursTheStride) {
  std::vector<uint8_t> m = {1, 2, 99, 99, 3, 4, 99, 99};
  const cv::Mat a = DecodeRawImage(PixelFormat::kMono8, m.data(), m.size(), 2, 2, "dev", 4);
  EXPECT_EQ(a.at<uint8_t>(1, 0), 3);
  EXPECT_EQ(a.at<uint8_t>(1, 1), 4);
}

TEST(DecodeRawImage, ShortBufferIsACameraErrorNamingTheDevice) {
  std::vector<uint8_t> m(10);
  try {
    DecodeRawImage(PixelFormat::kMono16, m.data(), m.size(), 4, 4, "GV01@127.0.0.1");
    FAIL() << "no error";
  } catch (const CameraError& e) {
    EXPECT_NE(std::string(e.what()).find("GV01@127.0.0.1"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("Mono16"), std::string::npos) << e.what();
  }
}

// Mosaics a uniform colour by the GenICam pattern name: the first row starts with
// the first two letters, the second row with the other two (RG -> R G / G B).
template <typename T>
std::vector<T> Mosaic(const std::string& pattern, int w, int h, T r, T g, T b) {
  const std::string second = pattern == "RG" ? "GB" : pattern == "GR" ? "BG" : pattern == "GB" ? "RG" : "GR";
  const std::string rows[2] = {pattern, second};
  std::vector<T> out(static_cast<size_t>(w) * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const char c = rows[y % 2][x % 2];
      out[y * w + x] = c == 'R' ? r : c == 'G' ? g : b;
    }
  return out;
}

TEST(DecodeRawImage, EachBayerPatternDemosaicsToItsColour) {
  const std::pair<PixelFormat, const char*> p8[] = {{PixelFormat::kBayerRg8, "RG"},
                                                    {PixelFormat::kBayerGr8, "GR"},
                                                    {PixelFormat::kBayerGb8, "GB"},
                                                    {PixelFormat::kBayerBg8, "BG"}};
  for (const auto& [format, name] : p8) {
    const auto raw = Mosaic<uint8_t>(name, 8, 8, 200, 100, 30);
    const cv::Mat m = DecodeRawImage(format, raw.data(), raw.size(), 8, 8, "dev");
    ASSERT_EQ(m.type(), CV_8UC3) << name;
    const cv::Vec3b px = m.at<cv::Vec3b>(4, 4);
    EXPECT_EQ(px, cv::Vec3b(30, 100, 200)) << PixelFormatName(format);
  }
  const std::pair<PixelFormat, const char*> p16[] = {{PixelFormat::kBayerRg16, "RG"},
                                                     {PixelFormat::kBayerGr16, "GR"},
                                                     {PixelFormat::kBayerGb16, "GB"},
                                                     {PixelFormat::kBayerBg16, "BG"}};
  for (const auto& [format, name] : p16) {
    const auto raw = Mosaic<uint16_t>(name, 8, 8, 60000, 3000, 12);
    const cv::Mat m = DecodeRawImage(format, raw.data(), raw.size() * 2, 8, 8, "dev");
    ASSERT_EQ(m.type(), CV_16UC3) << name;
    EXPECT_EQ(m.at<cv::Vec3w>(3, 5), cv::Vec3w(12, 3000, 60000)) << PixelFormatName(format);
  }
}

TEST(MosaicBayer, EachPatternIsItsGenICamMosaicAndDemosaicsBack) {
  const std::pair<PixelFormat, const char*> p16[] = {{PixelFormat::kBayerRg16, "RG"},
                                                     {PixelFormat::kBayerGr16, "GR"},
                                                     {PixelFormat::kBayerGb16, "GB"},
                                                     {PixelFormat::kBayerBg16, "BG"}};
  const cv::Mat bgr(6, 8, CV_16UC3, cv::Scalar(12, 3000, 60000));
  for (const auto& [format, name] : p16) {
    const cv::Mat m = MosaicBayer(bgr, format);
    ASSERT_EQ(m.type(), CV_16UC1) << name;
    const auto expected = Mosaic<uint16_t>(name, 8, 6, 60000, 3000, 12);
    EXPECT_TRUE(std::equal(expected.begin(), expected.end(), m.ptr<uint16_t>(0))) << name;
    const cv::Mat back = DecodeRawImage(format, m.data, m.total() * 2, 8, 6, "dev");
    EXPECT_EQ(back.at<cv::Vec3w>(3, 4), cv::Vec3w(12, 3000, 60000)) << name;
  }
  // 8-bit from a 16-bit render: scaled by 1/257.
  const cv::Mat m8 = MosaicBayer(cv::Mat(4, 4, CV_16UC3, cv::Scalar(257 * 10, 257 * 20, 257 * 30)), PixelFormat::kBayerRg8);
  ASSERT_EQ(m8.type(), CV_8UC1);
  EXPECT_EQ(m8.at<uint8_t>(0, 0), 30);  // R
  EXPECT_EQ(m8.at<uint8_t>(0, 1), 20);  // G
  EXPECT_EQ(m8.at<uint8_t>(1, 1), 10);  // B
  EXPECT_THROW(MosaicBayer(bgr, PixelFormat::kMono16), InputError);
}

TEST(ConvertFrameImage, DepthAndChannels) {
  cv::Mat bgr16(2, 2, CV_16UC3, cv::Scalar(257 * 10, 257 * 20, 257 * 30));
  const cv::Mat rgb8 = ConvertFrameImage(bgr16, PixelFormat::kRgb8);
  ASSERT_EQ(rgb8.type(), CV_8UC3);
  EXPECT_EQ(rgb8.at<cv::Vec3b>(1, 1), cv::Vec3b(10, 20, 30));
  const cv::Mat mono16 = ConvertFrameImage(bgr16, PixelFormat::kMono16);
  ASSERT_EQ(mono16.type(), CV_16UC1);
  const cv::Mat mono8 = ConvertFrameImage(rgb8, PixelFormat::kMono8);
  ASSERT_EQ(mono8.type(), CV_8UC1);
  EXPECT_NEAR(mono8.at<uint8_t>(0, 0), 0.299 * 30 + 0.587 * 20 + 0.114 * 10, 1.0);
  const cv::Mat back = ConvertFrameImage(mono8, PixelFormat::kRgb16);
  ASSERT_EQ(back.type(), CV_16UC3);
  EXPECT_EQ(back.at<cv::Vec3w>(0, 0)[0], mono8.at<uint8_t>(0, 0) * 257);
  EXPECT_EQ(ConvertFrameImage(bgr16, PixelFormat::kAuto).type(), CV_16UC3);
  EXPECT_THROW(ConvertFrameImage(bgr16, PixelFormat::kBayerRg8), InputError);
}

}  // namespace
}  // namespace glint
