#include "proto/rti_manifest.h"

#include <gtest/gtest.h>

#include <cmath>

namespace glint::proto {
namespace {

TEST(RtiManifest, NamesEveryMapAndItsDecoding) {
  RtiMapsInfo info;
  info.cols = 64;
  info.rows = 43;
  info.block = 1;
  info.encoding = PhotoEncoding::kSrgb;
  info.ks_scale = kMaxKs;
  info.log_shininess_scale = std::log(kMaxShininess);
  const Json j = RtiManifestToJson(info);
  EXPECT_EQ(j.at("version"), 1);
  EXPECT_EQ(j.at("width"), 64);
  EXPECT_EQ(j.at("output_encoding"), "srgb");
  for (const char* map : {"normal", "albedo", "ks", "shininess", "determined"})
    EXPECT_TRUE(j.at("maps").contains(map)) << map;
  EXPECT_DOUBLE_EQ(j.at("maps").at("ks").at("ks_scale").get<double>(), kMaxKs);
  EXPECT_NE(j.at("relight").get<std::string>().find("re^alpha"), std::string::npos);
  // What the manifest says round-trips through the strict parser.
  EXPECT_NO_THROW(ParseJson(j.dump(), "manifest"));
}

}  // namespace
}  // namespace glint::proto
