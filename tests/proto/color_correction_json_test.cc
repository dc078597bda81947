// The colour correction file: round trip, strictness (unknown keys, bad shapes,
// unknown names, singular matrices are errors naming the field).
#include "proto/color_correction_json.h"

#include <gtest/gtest.h>

#include "tests/core/test_helpers.h"
#include "tests/proto/proto_test_util.h"

namespace glint::proto {
namespace {

ColorCorrectionFile Sample() {
  ColorCorrectionFile f;
  f.correction.method = ColorCorrectionMethod::kOpenCvCcm;
  f.correction.linearization = ColorLinearization::kGamma;
  f.correction.gamma = 2.2;
  f.correction.srgb_from_camera << 1.5, -0.2, 0.01, 0.0, -0.02, 1.3, 0.3, 0.0, -0.03, -0.18, 1.47, 0.0;
  f.chart = "chart.png";
  f.correction.photo_encoding = PhotoEncoding::kLinear;
  ColorResidual r;
  r.mean = 1.5;
  r.max = 4.0;
  r.patches = 23;
  for (int i = 0; i < 24; ++i) r.delta_e2000[i] = i == 18 ? NAN : 0.1 * i;
  f.residual = r;
  return f;
}

TEST(ColorCorrectionJson, RoundTrips) {
  glint::testing::TempDir tmp;
  WriteColorCorrectionFile(tmp.File("c.json"), Sample());
  const ColorCorrectionFile g = ReadColorCorrectionFile(tmp.File("c.json"));
  EXPECT_EQ(g.correction.method, ColorCorrectionMethod::kOpenCvCcm);
  EXPECT_EQ(g.correction.linearization, ColorLinearization::kGamma);
  EXPECT_LT((g.correction.srgb_from_camera - Sample().correction.srgb_from_camera).norm(), 1e-15);
  EXPECT_EQ(g.chart, "chart.png");
  ASSERT_TRUE(g.correction.photo_encoding);
  EXPECT_EQ(*g.correction.photo_encoding, PhotoEncoding::kLinear);
  ASSERT_TRUE(g.residual);
  EXPECT_EQ(g.residual->patches, 23);
  EXPECT_TRUE(std::isnan(g.residual->delta_e2000[18]));
  EXPECT_DOUBLE_EQ(g.residual->delta_e2000[5], 0.5);
}

TEST(ColorCorrectionJson, IsStrict) {
  Json j = ColorCorrectionToJson(Sample());
  Json extra = j;
  extra["gain"] = 2;
  EXPECT_TRUE(ThrowsInputError([&] { ColorCorrectionFromJson(extra, "c.json"); }, {"c.json", "gain"}));
  Json nested = j;
  nested["residual"]["median"] = 1;
  EXPECT_TRUE(ThrowsInputError([&] { ColorCorrectionFromJson(nested, "c.json"); }, {"median"}));
  Json method = j;
  method["method"] = "magic";
  EXPECT_TRUE(ThrowsInputError([&] { ColorCorrectionFromJson(method, "c.json"); }, {"c.json.method", "magic"}));
  Json lin = j;
  lin["linearization"] = "log";
  EXPECT_TRUE(ThrowsInputError([&] { ColorCorrectionFromJson(lin, "c.json"); }, {"linearization", "log"}));
  Json rows = j;
  rows["srgb_from_camera"].erase(2);
  EXPECT_TRUE(ThrowsInputError([&] { ColorCorrectionFromJson(rows, "c.json"); }, {"srgb_from_camera", "3 rows"}));
  Json cols = j;
  cols["srgb_from_camera"][1] = Json::array({1, 2, 3});
  EXPECT_TRUE(ThrowsInputError([&] { ColorCorrectionFromJson(cols, "c.json"); }, {"srgb_from_camera[1]", "4 numbers"}));
  Json text = j;
  text["srgb_from_camera"][0][2] = "x";
  EXPECT_TRUE(ThrowsInputError([&] { ColorCorrectionFromJson(text, "c.json"); }, {"srgb_from_camera[0][2]"}));
  Json singular = j;
  for (int r = 0; r < 3; ++r) singular["srgb_from_camera"][r] = Json::array({0, 0, 0, 0});
  EXPECT_TRUE(ThrowsInputError([&] { ColorCorrectionFromJson(singular, "c.json"); }, {"c.json", "singular"}));
  Json enc = j;
  enc["photo_encoding"] = "gamma";
  EXPECT_TRUE(ThrowsInputError([&] { ColorCorrectionFromJson(enc, "c.json"); }, {"photo_encoding", "gamma"}));
  Json version = j;
  version["version"] = 2;
  EXPECT_TRUE(ThrowsInputError([&] { ColorCorrectionFromJson(version, "c.json"); }, {"version"}));
  Json no_matrix = j;
  no_matrix.erase("srgb_from_camera");
  EXPECT_TRUE(ThrowsInputError([&] { ColorCorrectionFromJson(no_matrix, "c.json"); }, {"srgb_from_camera"}));
}

}  // namespace
}  // namespace glint::proto
