// Tests of core/lights/lp_file.h: reading and writing RTI .lp light files.
#include "core/lights/lp_file.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "core/util/error.h"
#include "tests/core/test_helpers.h"

namespace glint {
namespace {

namespace fs = std::filesystem;
using glint::testing::TempDir;
using glint::testing::WriteTextFile;

// Writes `text` as an .lp file and expects ReadLpFile to fail with a message holding
// every string of `needles`.
void ExpectLpError(const std::string& text, const std::vector<std::string>& needles) {
  TempDir dir;
  const std::string path = dir.File("lights.lp");
  WriteTextFile(path, text);
  try {
    ReadLpFile(path);
    ADD_FAILURE() << "no InputError for:\n" << text;
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    for (const auto& n : needles) EXPECT_NE(msg.find(n), std::string::npos) << "'" << n << "' not in: " << msg;
  }
}

TEST(ReadLpFileReal, Loewenkopf) {
  GLINT_SHARED_FILE_OR_SKIP(path, "rti/loewenkopf/dirs.lp");
  const std::vector<LightSpec> lights = ReadLpFile(path);
  ASSERT_EQ(lights.size(), 240u);
  const fs::path dir = fs::path(path).parent_path();
  for (const auto& l : lights) {
    EXPECT_TRUE(fs::exists(l.photo_path)) << l.photo_path;
    EXPECT_NEAR(l.dir_rti.norm(), 1.0, 1e-12);
    EXPECT_GE(l.dir_rti.z(), 0.0);
    EXPECT_EQ(fs::path(l.photo_path).parent_path().parent_path(), dir.lexically_normal())
        << "resolved relative to the .lp file's folder: " << l.photo_path;
    EXPECT_EQ(l.intensity, 1.0);
    EXPECT_EQ(l.color, Eigen::Vector3d::Ones());
  }
  EXPECT_EQ(fs::path(lights[0].photo_path).filename(), "Loewenkopf_klein_0001.jpg");
  EXPECT_EQ(fs::path(lights[239].photo_path).filename(), "Loewenkopf_klein_0240.jpg");
  const Eigen::Vector3d first(-0.0019356994, -0.14720464, 0.98910415);
  EXPECT_LT((lights[0].dir_rti - first.normalized()).norm(), 1e-9);
}

TEST(ReadLpFile, ParsesAndNormalises) {
  TempDir dir;
  const std::string path = dir.File("lights.lp");
  WriteTextFile(path,
                "\n3\r\n"
                "a.png 0 0 2\r\n"
                "\n"
                "  sub/b.png\t3 0 4\n"
                "/abs/c.png 0 -1e-3 1e-3\n");
  const std::vector<LightSpec> lights = ReadLpFile(path);
  ASSERT_EQ(lights.size(), 3u);
  EXPECT_EQ(lights[0].photo_path, (dir.path() / "a.png").string());
  EXPECT_EQ(lights[1].photo_path, (dir.path() / "sub/b.png").string());
  EXPECT_EQ(lights[2].photo_path, "/abs/c.png");
  EXPECT_LT((lights[0].dir_rti - Eigen::Vector3d::UnitZ()).norm(), 1e-15);
  EXPECT_LT((lights[1].dir_rti - Eigen::Vector3d(0.6, 0, 0.8)).norm(), 1e-15);
  EXPECT_LT((lights[2].dir_rti - Eigen::Vector3d(0, -1, 1).normalized()).norm(), 1e-15);
}

TEST(ReadLpFile, ZeroDirectionNamesPhotoAndLine) {
  ExpectLpError("2\na.png 0 0 1\nb.png 0 0 0\n", {":3:", "b.png", "zero"});
}

TEST(ReadLpFile, NanDirectionNamesPhotoAndLine) {
  ExpectLpError("2\na.png nan 0 1\nb.png 0 0 1\n", {":2:", "a.png", "not finite"});
  ExpectLpError("1\na.png 0 inf 1\n", {":2:", "a.png"});
}

TEST(ReadLpFile, BelowHorizonNamesPhotoAndLine) {
  ExpectLpError("3\na.png 0 0 1\nb.png 0 0 1\nc.png 0.5 0.5 -0.2\n", {":4:", "c.png", "below the horizon"});
}

TEST(ReadLpFile, NonNumericDirectionNamesPhotoAndLine) {
  ExpectLpError("2\na.png 0 0 1\nb.png 0 0x y\n", {":3:", "b.png", "not three numbers"});
  ExpectLpError("1\na.png 0.1 0.2 0.9abc\n", {":2:", "a.png"});
  ExpectLpError("1\na.png 0.1 0.2\n", {":2:", "expected"});
}

TEST(ReadLpFile, WrongCount) {
  ExpectLpError("3\na.png 0 0 1\nb.png 0 0 1\n", {"3 photos", "2 were listed"});
  ExpectLpError("1\na.png 0 0 1\nb.png 0 0 1\n", {":3:", "b.png"});
  ExpectLpError("two\na.png 0 0 1\n", {":1:", "count"});
  ExpectLpError("-1\n", {":1:"});
  ExpectLpError("", {"empty"});
}

TEST(ReadLpFile, ZeroPhotosIsValid) {
  TempDir dir;
  const std::string path = dir.File("none.lp");
  WriteTextFile(path, "0\n");
  EXPECT_TRUE(ReadLpFile(path).empty());
}

TEST(ReadLpFile, MissingFile) {
  TempDir dir;
  const std::string path = dir.File("missing.lp");
  try {
    ReadLpFile(path);
    ADD_FAILURE() << "no exception";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

TEST(WriteLpFile, RoundTrip) {
  TempDir dir;
  std::vector<LightSpec> lights(3);
  lights[0].photo_path = (dir.path() / "photos/p0.png").string();
  lights[0].dir_rti = Eigen::Vector3d(0.1, 0.2, 0.3).normalized();
  lights[1].photo_path = (dir.path() / "p1.tif").string();
  lights[1].dir_rti = Eigen::Vector3d(-0.7, 0.0, 0.7).normalized();
  lights[2].photo_path = "/elsewhere/p2.jpg";
  lights[2].dir_rti = Eigen::Vector3d::UnitZ();
  const std::string path = dir.File("out.lp");
  WriteLpFile(path, lights);
  // Paths under the .lp's folder are written relative to it.
  std::ifstream in(path);
  std::string header, first;
  std::getline(in, header);
  std::getline(in, first);
  EXPECT_EQ(header, "3");
  EXPECT_EQ(first.rfind("photos/p0.png ", 0), 0u) << first;
  const std::vector<LightSpec> back = ReadLpFile(path);
  ASSERT_EQ(back.size(), lights.size());
  for (std::size_t i = 0; i < lights.size(); ++i) {
    EXPECT_EQ(back[i].photo_path, lights[i].photo_path);
    EXPECT_LT((back[i].dir_rti - lights[i].dir_rti).norm(), 1e-8);
  }
}

TEST(WriteLpFile, UnwritablePathIsInputError) {
  TempDir dir;
  EXPECT_THROW(WriteLpFile(dir.File("no/such/dir/out.lp"), {}), InputError);
}

}  // namespace
}  // namespace glint
