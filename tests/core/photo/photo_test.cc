// Tests of core/photo/photo.h: decoding to linear RGB, the unusable-pixel mask,
// bilinear sampling and WriteLinearImage.
#include "core/photo/photo.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "core/util/color.h"
#include "core/util/error.h"
#include "tests/core/test_helpers.h"

namespace glint {
namespace {

using glint::testing::TempDir;

Eigen::Vector3f Rgb(const Photo& p, int x, int y) {
  const cv::Vec3f v = p.rgb.at<cv::Vec3f>(y, x);
  return Eigen::Vector3f(v[0], v[1], v[2]);
}

void ExpectLoadInputError(const std::string& path) {
  try {
    LoadPhoto(path);
    ADD_FAILURE() << "LoadPhoto(" << path << ") did not throw";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "non-InputError: " << e.what();
  }
}

TEST(LoadPhoto, Srgb8BitPngToLinear) {
  TempDir dir;
  cv::Mat img(4, 5, CV_8UC3, cv::Scalar(0, 0, 0));
  img.at<cv::Vec3b>(1, 2) = cv::Vec3b(10, 128, 255);  // B, G, R
  img.at<cv::Vec3b>(3, 4) = cv::Vec3b(64, 200, 5);
  const std::string path = dir.File("srgb.png");
  ASSERT_TRUE(cv::imwrite(path, img));
  const Photo p = LoadPhoto(path);
  EXPECT_EQ(p.width(), 5);
  EXPECT_EQ(p.height(), 4);
  EXPECT_EQ(p.rgb.type(), CV_32FC3);
  EXPECT_EQ(p.unusable.type(), CV_8U);
  EXPECT_EQ(p.bit_depth, 8);
  EXPECT_EQ(p.encoding, PhotoEncoding::kSrgb);
  const Eigen::Vector3f v = Rgb(p, 2, 1);
  EXPECT_NEAR(v.x(), 1.0f, 1e-6f) << "red comes first";
  EXPECT_NEAR(v.y(), 0.2158605f, 1e-6f) << "code 128 in sRGB";
  EXPECT_NEAR(v.z(), 10.0 / 255.0 / 12.92, 1e-7) << "the linear toe of the curve";
  EXPECT_EQ(p.unusable.at<uint8_t>(1, 2), kPixelSaturated) << "red at 255";
  const Eigen::Vector3f w = Rgb(p, 4, 3);
  EXPECT_NEAR(w.x(), SrgbToLinear(5 / 255.0), 1e-7);
  EXPECT_NEAR(w.y(), SrgbToLinear(200 / 255.0), 1e-6);
  EXPECT_NEAR(w.z(), SrgbToLinear(64 / 255.0), 1e-6);
  EXPECT_EQ(p.unusable.at<uint8_t>(3, 4), 0);
  EXPECT_EQ(Rgb(p, 0, 0), Eigen::Vector3f::Zero());
}

TEST(LoadPhoto, Linear16BitPng) {
  TempDir dir;
  cv::Mat img(3, 3, CV_16UC3, cv::Scalar(0, 0, 0));
  img.at<cv::Vec3w>(1, 1) = cv::Vec3w(1000, 32768, 65000);
  img.at<cv::Vec3w>(2, 0) = cv::Vec3w(0, 65535, 0);
  const std::string path = dir.File("lin16.png");
  ASSERT_TRUE(cv::imwrite(path, img));
  const Photo p = LoadPhoto(path);
  EXPECT_EQ(p.bit_depth, 16);
  EXPECT_EQ(p.encoding, PhotoEncoding::kLinear);
  const Eigen::Vector3f v = Rgb(p, 1, 1);
  EXPECT_NEAR(v.x(), 65000 / 65535.0, 1e-6);
  EXPECT_NEAR(v.y(), 32768 / 65535.0, 1e-6);
  EXPECT_NEAR(v.z(), 1000 / 65535.0, 1e-7);
  EXPECT_EQ(p.unusable.at<uint8_t>(1, 1), 0) << "65000 is below 0.995 * 65535";
  EXPECT_EQ(p.unusable.at<uint8_t>(2, 0), kPixelSaturated);
}

TEST(LoadPhoto, GreyImagesBecomeRgb) {
  TempDir dir;
  cv::Mat g8(2, 2, CV_8UC1, cv::Scalar(128));
  cv::Mat g16(2, 2, CV_16UC1, cv::Scalar(20000));
  ASSERT_TRUE(cv::imwrite(dir.File("g8.png"), g8));
  ASSERT_TRUE(cv::imwrite(dir.File("g16.png"), g16));
  const Photo p8 = LoadPhoto(dir.File("g8.png"));
  EXPECT_EQ(p8.rgb.type(), CV_32FC3);
  EXPECT_LT((Rgb(p8, 1, 1) - Eigen::Vector3f::Constant(0.2158605f)).norm(), 1e-6f);
  const Photo p16 = LoadPhoto(dir.File("g16.png"));
  EXPECT_EQ(p16.rgb.type(), CV_32FC3);
  EXPECT_LT((Rgb(p16, 0, 1) - Eigen::Vector3f::Constant(20000 / 65535.0f)).norm(), 1e-6f);
}

TEST(LoadPhoto, AlphaChannelIsDropped) {
  TempDir dir;
  cv::Mat img(2, 2, CV_8UC4, cv::Scalar(0, 0, 128, 7));  // B G R A
  ASSERT_TRUE(cv::imwrite(dir.File("rgba.png"), img));
  const Photo p = LoadPhoto(dir.File("rgba.png"));
  EXPECT_LT((Rgb(p, 0, 0) - Eigen::Vector3f(0.2158605f, 0, 0)).norm(), 1e-6f);
}

TEST(LoadPhoto, Jpeg) {
  TempDir dir;
  cv::Mat img(16, 16, CV_8UC3, cv::Scalar(200, 150, 100));
  const std::string path = dir.File("flat.jpg");
  ASSERT_TRUE(cv::imwrite(path, img, {cv::IMWRITE_JPEG_QUALITY, 100}));
  const Photo p = LoadPhoto(path);
  EXPECT_EQ(p.bit_depth, 8);
  EXPECT_EQ(p.encoding, PhotoEncoding::kSrgb);
  const Eigen::Vector3f v = Rgb(p, 8, 8);
  // A flat JPEG decodes to within a couple of code values.
  EXPECT_NEAR(v.x(), SrgbToLinear(100 / 255.0), 0.01);
  EXPECT_NEAR(v.y(), SrgbToLinear(150 / 255.0), 0.01);
  EXPECT_NEAR(v.z(), SrgbToLinear(200 / 255.0), 0.01);
}

TEST(LoadPhoto, Tiff8And16Bit) {
  TempDir dir;
  cv::Mat i8(2, 3, CV_8UC3, cv::Scalar(0, 128, 0));
  cv::Mat i16(2, 3, CV_16UC3, cv::Scalar(0, 0, 30000));
  ASSERT_TRUE(cv::imwrite(dir.File("i8.tif"), i8));
  ASSERT_TRUE(cv::imwrite(dir.File("i16.tiff"), i16));
  const Photo p8 = LoadPhoto(dir.File("i8.tif"));
  EXPECT_EQ(p8.bit_depth, 8);
  EXPECT_NEAR(Rgb(p8, 2, 1).y(), 0.2158605f, 1e-6f);
  const Photo p16 = LoadPhoto(dir.File("i16.tiff"));
  EXPECT_EQ(p16.bit_depth, 16);
  EXPECT_NEAR(Rgb(p16, 2, 1).x(), 30000 / 65535.0, 1e-6);
}

TEST(LoadPhoto, FloatTiffWithNonFinitePixels) {
  TempDir dir;
  cv::Mat img(3, 4, CV_32FC3, cv::Scalar(0.25f, 0.5f, 0.75f));  // B G R
  img.at<cv::Vec3f>(1, 1)[0] = std::numeric_limits<float>::quiet_NaN();
  img.at<cv::Vec3f>(2, 3)[2] = std::numeric_limits<float>::infinity();
  img.at<cv::Vec3f>(0, 0) = cv::Vec3f(0.1f, 0.2f, 1.0f);  // at the float maximum (1.0)
  const std::string path = dir.File("float.tif");
  // Uncompressed: OpenCV's default for float RGB TIFF is the lossy SGILOG encoding.
  ASSERT_TRUE(cv::imwrite(path, img, {cv::IMWRITE_TIFF_COMPRESSION, 1}));
  const Photo p = LoadPhoto(path);
  EXPECT_EQ(p.bit_depth, 32);
  EXPECT_EQ(p.encoding, PhotoEncoding::kLinear);
  EXPECT_EQ(Rgb(p, 2, 2), Eigen::Vector3f(0.75f, 0.5f, 0.25f)) << "float values are kept exactly";
  EXPECT_EQ(p.unusable.at<uint8_t>(1, 1) & kPixelNonFinite, kPixelNonFinite);
  EXPECT_EQ(p.unusable.at<uint8_t>(2, 3) & kPixelNonFinite, kPixelNonFinite);
  EXPECT_TRUE(Rgb(p, 1, 1).allFinite()) << "non-finite values are replaced";
  EXPECT_TRUE(Rgb(p, 3, 2).allFinite());
  EXPECT_EQ(p.unusable.at<uint8_t>(2, 2), 0);
  EXPECT_EQ(p.unusable.at<uint8_t>(0, 0), kPixelSaturated);
  int bad = 0;
  for (int y = 0; y < p.height(); ++y)
    for (int x = 0; x < p.width(); ++x) bad += p.unusable.at<uint8_t>(y, x) != 0;
  EXPECT_EQ(bad, 3);
}

TEST(LoadPhoto, EncodingOverride) {
  TempDir dir;
  cv::Mat i8(2, 2, CV_8UC3, cv::Scalar(128, 128, 128));
  cv::Mat i16(2, 2, CV_16UC3, cv::Scalar(32768, 32768, 32768));
  ASSERT_TRUE(cv::imwrite(dir.File("i8.png"), i8));
  ASSERT_TRUE(cv::imwrite(dir.File("i16.png"), i16));
  PhotoOptions lin;
  lin.encoding = PhotoEncoding::kLinear;
  const Photo p8 = LoadPhoto(dir.File("i8.png"), lin);
  EXPECT_EQ(p8.encoding, PhotoEncoding::kLinear);
  EXPECT_NEAR(Rgb(p8, 0, 0).x(), 128 / 255.0, 1e-6);
  PhotoOptions srgb;
  srgb.encoding = PhotoEncoding::kSrgb;
  const Photo p16 = LoadPhoto(dir.File("i16.png"), srgb);
  EXPECT_EQ(p16.encoding, PhotoEncoding::kSrgb);
  EXPECT_NEAR(Rgb(p16, 1, 1).z(), SrgbToLinear(32768 / 65535.0), 1e-6);
}

TEST(PhotoFromImage, SaturationThreshold) {
  cv::Mat img(1, 4, CV_8UC3, cv::Scalar(0, 0, 0));
  img.at<cv::Vec3b>(0, 0) = cv::Vec3b(253, 0, 0);
  img.at<cv::Vec3b>(0, 1) = cv::Vec3b(0, 254, 0);
  img.at<cv::Vec3b>(0, 2) = cv::Vec3b(0, 0, 255);
  const Photo p = PhotoFromImage(img, {}, "mem");
  // 0.995 * 255 = 253.7: 254 and 255 are saturated, 253 is not.
  EXPECT_EQ(p.unusable.at<uint8_t>(0, 0), 0);
  EXPECT_EQ(p.unusable.at<uint8_t>(0, 1), kPixelSaturated);
  EXPECT_EQ(p.unusable.at<uint8_t>(0, 2), kPixelSaturated);
  EXPECT_EQ(p.unusable.at<uint8_t>(0, 3), 0);
  PhotoOptions strict;
  strict.saturation_fraction = 1.0;
  const Photo q = PhotoFromImage(img, strict, "mem");
  EXPECT_EQ(q.unusable.at<uint8_t>(0, 1), 0);
  EXPECT_EQ(q.unusable.at<uint8_t>(0, 2), kPixelSaturated);
  PhotoOptions loose;
  loose.saturation_fraction = 0.5;
  const Photo r = PhotoFromImage(img, loose, "mem");
  EXPECT_EQ(r.unusable.at<uint8_t>(0, 0), kPixelSaturated);
}

TEST(PhotoFromImage, RejectsBadInputAndOptions) {
  EXPECT_THROW(PhotoFromImage(cv::Mat(), {}, "empty"), InputError);
  EXPECT_THROW(PhotoFromImage(cv::Mat(2, 2, CV_64FC3, cv::Scalar(0)), {}, "double"), InputError);
  EXPECT_THROW(PhotoFromImage(cv::Mat(2, 2, CV_8UC2, cv::Scalar(0)), {}, "two channels"), InputError);
  EXPECT_THROW(PhotoFromImage(cv::Mat(2, 2, CV_16SC3, cv::Scalar(0)), {}, "signed"), InputError);
  PhotoOptions small;
  small.max_pixels = 3;
  try {
    PhotoFromImage(cv::Mat(2, 2, CV_8UC3, cv::Scalar(0)), small, "big.png");
    ADD_FAILURE() << "no exception";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("big.png"), std::string::npos) << e.what();
  }
  for (double f : {0.0, -0.5, 1.5, std::numeric_limits<double>::quiet_NaN()}) {
    PhotoOptions o;
    o.saturation_fraction = f;
    EXPECT_THROW(o.Check(), InputError) << f;
  }
  PhotoOptions o;
  o.max_pixels = 0;
  EXPECT_THROW(o.Check(), InputError);
}

TEST(LoadPhoto, CorruptMissingAndTruncatedFiles) {
  TempDir dir;
  ExpectLoadInputError(dir.File("missing.png"));
  std::mt19937 rng(11);
  std::vector<unsigned char> bytes(2048);
  for (auto& b : bytes) b = static_cast<unsigned char>(rng());
  glint::testing::WriteBinaryFile(dir.File("random.png"), bytes);
  ExpectLoadInputError(dir.File("random.png"));
  // A PNG signature followed by garbage.
  std::vector<unsigned char> fake = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  fake.insert(fake.end(), bytes.begin(), bytes.begin() + 100);
  glint::testing::WriteBinaryFile(dir.File("fake.png"), fake);
  ExpectLoadInputError(dir.File("fake.png"));
  glint::testing::WriteBinaryFile(dir.File("empty.png"), {});
  ExpectLoadInputError(dir.File("empty.png"));
  // The first bytes of a real PNG.
  cv::Mat noise(64, 64, CV_8UC3);
  cv::randu(noise, 0, 255);
  std::vector<unsigned char> png;
  ASSERT_TRUE(cv::imencode(".png", noise, png));
  png.resize(60);
  glint::testing::WriteBinaryFile(dir.File("truncated.png"), png);
  ExpectLoadInputError(dir.File("truncated.png"));
}

// A 4 x 3 linear float photo with value v(x, y) = (x + 10 y, 2x, 0.5) in each pixel.
Photo GradientPhoto() {
  cv::Mat img(3, 4, CV_32FC3);
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 4; ++x) img.at<cv::Vec3f>(y, x) = cv::Vec3f(0.5f, 2.f * x, x + 10.f * y);  // B G R
  PhotoOptions o;
  o.saturation_fraction = 1.0;
  Photo p = PhotoFromImage(img, o, "gradient");
  p.unusable.setTo(0);  // the values exceed 1 on purpose: here only interpolation matters
  return p;
}

TEST(SampleBilinear, InterpolatesLinearly) {
  const Photo p = GradientPhoto();
  Eigen::Vector3f rgb;
  uint8_t flags = 99;
  ASSERT_TRUE(SampleBilinear(p, {1.25, 0.5}, &rgb, &flags));
  EXPECT_EQ(flags, 0);
  EXPECT_NEAR(rgb.x(), 1.25f + 5.f, 1e-5f);
  EXPECT_NEAR(rgb.y(), 2.5f, 1e-5f);
  EXPECT_NEAR(rgb.z(), 0.5f, 1e-6f);
  ASSERT_TRUE(SampleBilinear(p, {2, 1}, &rgb, &flags));
  EXPECT_NEAR(rgb.x(), 12.f, 1e-6f) << "a pixel centre reads that pixel";
}

TEST(SampleBilinear, Edges) {
  const Photo p = GradientPhoto();
  Eigen::Vector3f rgb;
  uint8_t flags = 0;
  EXPECT_TRUE(SampleBilinear(p, {0, 0}, &rgb, &flags));
  EXPECT_TRUE(SampleBilinear(p, {3, 2}, &rgb, &flags)) << "the last pixel centre is inside";
  EXPECT_NEAR(rgb.x(), 23.f, 1e-6f);
  EXPECT_TRUE(SampleBilinear(p, {2.5, 1.5}, &rgb, &flags));
  EXPECT_FALSE(SampleBilinear(p, {3.25, 1}, &rgb, &flags)) << "the footprint leaves the image";
  EXPECT_FALSE(SampleBilinear(p, {1, 2.01}, &rgb, &flags));
  EXPECT_FALSE(SampleBilinear(p, {-0.01, 1}, &rgb, &flags));
  EXPECT_FALSE(SampleBilinear(p, {1, -0.5}, &rgb, &flags));
  EXPECT_FALSE(SampleBilinear(p, {std::nan(""), 1}, &rgb, &flags));
  EXPECT_FALSE(SampleBilinear(p, {1e300, 1}, &rgb, &flags));
  EXPECT_EQ(flags, 0) << "leaving the image is not a pixel flag";
}

TEST(SampleBilinear, UnusableNeighboursFlagTheSample) {
  Photo p = GradientPhoto();
  p.unusable.at<uint8_t>(1, 2) = kPixelSaturated;
  p.unusable.at<uint8_t>(2, 0) = kPixelNonFinite;
  Eigen::Vector3f rgb;
  uint8_t flags = 0;
  EXPECT_FALSE(SampleBilinear(p, {1.5, 0.5}, &rgb, &flags));
  EXPECT_EQ(flags, kPixelSaturated);
  EXPECT_FALSE(SampleBilinear(p, {0.5, 1.5}, &rgb, &flags));
  EXPECT_EQ(flags, kPixelNonFinite);
  EXPECT_FALSE(SampleBilinear(p, {1.5, 1.5}, &rgb, &flags));
  EXPECT_EQ(flags, kPixelSaturated);
  EXPECT_FALSE(SampleBilinear(p, {2, 1}, &rgb, &flags)) << "the saturated pixel itself";
  // A neighbour with zero weight does not count.
  EXPECT_TRUE(SampleBilinear(p, {1, 0.5}, &rgb, &flags));
  EXPECT_EQ(flags, 0);
}

TEST(WriteLinearImage, SixteenBitRoundTrip) {
  TempDir dir;
  cv::Mat rgb(5, 7, CV_32FC3);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.f, 0.99f);
  for (int y = 0; y < rgb.rows; ++y)
    for (int x = 0; x < rgb.cols; ++x) rgb.at<cv::Vec3f>(y, x) = cv::Vec3f(u(rng), u(rng), u(rng));
  rgb.at<cv::Vec3f>(0, 0) = cv::Vec3f(std::nanf(""), 2.f, -1.f);
  const std::string path = dir.File("out.png");
  WriteLinearImage(path, rgb);
  EXPECT_FALSE(std::filesystem::exists(dir.File("out.png.tmp.png")));
  const Photo p = LoadPhoto(path);
  ASSERT_EQ(p.width(), 7);
  ASSERT_EQ(p.height(), 5);
  EXPECT_EQ(p.bit_depth, 16);
  for (int y = 0; y < rgb.rows; ++y)
    for (int x = 0; x < rgb.cols; ++x) {
      if (x == 0 && y == 0) continue;
      const cv::Vec3f in = rgb.at<cv::Vec3f>(y, x);
      const Eigen::Vector3f out = Rgb(p, x, y);
      for (int c = 0; c < 3; ++c) ASSERT_NEAR(out[c], in[c], 0.51f / 65535) << x << "," << y;
    }
  // NaN -> 0, above 1 -> 1 (and so saturated), below 0 -> 0.
  EXPECT_EQ(Rgb(p, 0, 0), Eigen::Vector3f(0, 1, 0));
  EXPECT_EQ(p.unusable.at<uint8_t>(0, 0), kPixelSaturated);
}

TEST(WriteLinearImage, Srgb8RoundTrip) {
  TempDir dir;
  cv::Mat rgb(1, 3, CV_32FC3);
  rgb.at<cv::Vec3f>(0, 0) = cv::Vec3f(0.2158605f, 0.f, 0.5f);
  rgb.at<cv::Vec3f>(0, 1) = cv::Vec3f(0.001f, 0.05f, 0.9f);
  rgb.at<cv::Vec3f>(0, 2) = cv::Vec3f(0.3f, 0.6f, 0.7f);
  const std::string path = dir.File("out8.png");
  WriteLinearImage(path, rgb, /*srgb8=*/true);
  const cv::Mat raw = cv::imread(path, cv::IMREAD_UNCHANGED);
  ASSERT_EQ(raw.type(), CV_8UC3);
  EXPECT_EQ(raw.at<cv::Vec3b>(0, 0)[2], 128) << "linear 0.2158605 is sRGB code 128 (red, stored BGR)";
  const Photo p = LoadPhoto(path);
  EXPECT_EQ(p.encoding, PhotoEncoding::kSrgb);
  for (int x = 0; x < 3; ++x) {
    const cv::Vec3f in = rgb.at<cv::Vec3f>(0, x);
    for (int c = 0; c < 3; ++c) {
      // Half a code step of the sRGB curve, in linear terms.
      const double code = LinearToSrgb(in[c]);
      const double tol = std::abs(SrgbToLinear(std::min(1.0, code + 0.5 / 255)) - SrgbToLinear(code)) + 1e-6;
      EXPECT_NEAR(Rgb(p, x, 0)[c], in[c], tol) << x << " " << c;
    }
  }
}

TEST(WriteLinearImage, UnwritablePathIsInputError) {
  TempDir dir;
  cv::Mat rgb(2, 2, CV_32FC3, cv::Scalar(0.5, 0.5, 0.5));
  EXPECT_THROW(WriteLinearImage(dir.File("no/such/dir/out.png"), rgb), InputError);
}


// PhotoReadingFrame against PhotoFromImage: every bilinear read (random positions, pixel
// centres, the last row and column, outside) and the whole conversion are bit-identical,
// with saturated codes, over 8/16 bit, mono/BGR/BGRA and each encoding.
struct FrameCase {
  int type;
  PhotoEncoding encoding;
};

cv::Mat NoisyImage(int type, int w, int h, std::mt19937* rng) {
  cv::Mat img(h, w, type);
  const bool b8 = CV_MAT_DEPTH(type) == CV_8U;
  const int top = b8 ? 255 : 65535;
  std::uniform_int_distribution<int> code(0, top), pick(0, 9);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w * img.channels(); ++x) {
      const int c = pick(*rng) == 0 ? top - pick(*rng) % 3 : code(*rng);  // some at or near saturation
      if (b8) img.ptr<uint8_t>(y)[x] = static_cast<uint8_t>(c);
      else img.ptr<uint16_t>(y)[x] = static_cast<uint16_t>(c);
    }
  return img;
}

TEST(PhotoReadingFrame, SamplesAndConversionMatchPhotoFromImage) {
  const FrameCase cases[] = {
      {CV_8UC1, PhotoEncoding::kAuto},  {CV_8UC3, PhotoEncoding::kAuto},    {CV_8UC4, PhotoEncoding::kAuto},
      {CV_16UC1, PhotoEncoding::kAuto}, {CV_16UC3, PhotoEncoding::kAuto},   {CV_16UC4, PhotoEncoding::kAuto},
      {CV_16UC3, PhotoEncoding::kSrgb}, {CV_8UC3, PhotoEncoding::kLinear},  {CV_16UC1, PhotoEncoding::kSrgb},
  };
  std::mt19937 rng(7);
  for (const FrameCase& fc : cases) {
    SCOPED_TRACE("type " + std::to_string(fc.type) + " encoding " + std::to_string(static_cast<int>(fc.encoding)));
    const cv::Mat img = NoisyImage(fc.type, 37, 23, &rng);
    PhotoOptions o;
    o.encoding = fc.encoding;
    o.saturation_fraction = 0.99;
    const Photo whole = PhotoFromImage(img, o, "img");
    const Photo reads = PhotoReadingFrame(img, o, "img");
    ASSERT_TRUE(reads.ReadsFrame());
    EXPECT_TRUE(reads.rgb.empty());
    EXPECT_EQ(reads.frame.data, img.data) << "the frame is shared, not copied";
    EXPECT_EQ(reads.width(), 37);
    EXPECT_EQ(reads.height(), 23);
    EXPECT_EQ(reads.bit_depth, whole.bit_depth);
    EXPECT_EQ(reads.encoding, whole.encoding);

    const Photo converted = ConvertedPhoto(reads);
    ASSERT_FALSE(converted.ReadsFrame());
    ASSERT_EQ(converted.rgb.type(), CV_32FC3);
    EXPECT_EQ(cv::norm(converted.rgb, whole.rgb, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(converted.unusable, whole.unusable, cv::NORM_INF), 0.0);
    EXPECT_GT(cv::countNonZero(whole.unusable), 0) << "the case must exercise saturation";

    std::uniform_real_distribution<double> ux(-1.5, 37.5), uy(-1.5, 23.5);
    std::vector<Eigen::Vector2d> at = {{0, 0}, {36, 22}, {36, 5}, {5, 22}, {35.5, 21.25}, {36.0001, 3}, {-0.2, 4}};
    for (int i = 0; i < 2000; ++i) at.emplace_back(ux(rng), uy(rng));
    for (int y = 0; y < 23; ++y)
      for (int x = 0; x < 37; ++x) at.emplace_back(x, y);
    int usable = 0, flagged = 0;
    for (const Eigen::Vector2d& px : at) {
      Eigen::Vector3f a(-1, -1, -1), b(-1, -1, -1);
      uint8_t fa = 0xff, fb = 0xff;
      const bool ok_a = SampleBilinear(whole, px, &a, &fa);
      const bool ok_b = SampleBilinear(reads, px, &b, &fb);
      ASSERT_EQ(ok_a, ok_b) << px.transpose();
      ASSERT_EQ(fa, fb) << px.transpose();
      if (ok_a) {
        ASSERT_EQ(a, b) << px.transpose();
        ++usable;
      } else if (fa) {
        ++flagged;
      }
    }
    EXPECT_GT(usable, 100);
    EXPECT_GT(flagged, 100);
  }
}

TEST(PhotoReadingFrame, SameInputErrorsAsPhotoFromImage) {
  const PhotoOptions o;
  EXPECT_THROW(PhotoReadingFrame(cv::Mat(), o, "img"), InputError);
  EXPECT_THROW(PhotoReadingFrame(cv::Mat(4, 4, CV_16SC1, cv::Scalar(0)), o, "img"), InputError);
  EXPECT_THROW(PhotoReadingFrame(cv::Mat(4, 4, CV_8UC2, cv::Scalar(0)), o, "img"), InputError);
  PhotoOptions small;
  small.max_pixels = 15;
  EXPECT_THROW(PhotoReadingFrame(cv::Mat(4, 4, CV_8UC1, cv::Scalar(0)), small, "img"), InputError);
  // Float images are scanned for NaN: converted whole.
  cv::Mat f(3, 3, CV_32FC3, cv::Scalar(0.5, 0.5, 0.5));
  f.at<cv::Vec3f>(1, 1)[0] = std::numeric_limits<float>::quiet_NaN();
  const Photo p = PhotoReadingFrame(f, o, "img");
  EXPECT_FALSE(p.ReadsFrame());
  EXPECT_EQ(p.unusable.at<uint8_t>(1, 1), kPixelNonFinite);
}

}  // namespace
}  // namespace glint
