// Tests of core/sim/materials.h: reading the MERL Lafortune table (the shared file and
// malformed copies), and AssignMaterials' uniform, banded and MERL assignments.
#include "core/sim/materials.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>

#include "core/sim/builtin_meshes.h"
#include "core/util/data_dir.h"
#include "core/util/error.h"
#include "tests/core/test_helpers.h"

namespace glint {
namespace {

const char* kHeader = "index,material,kd_r,kd_g,kd_b,ks_r,ks_g,ks_b,Cxy,Cz,n\n";

std::string MerlPathOrEmpty() {
  const std::string p = SharedDataDir() + "/brdf/merl100_ngan_lafortune1.csv";
  return std::filesystem::exists(p) ? p : std::string();
}

#define MERL_OR_SKIP(var)                                                                   \
  const std::string var = MerlPathOrEmpty();                                                \
  if (var.empty())                                                                          \
    GTEST_SKIP() << "brdf/merl100_ngan_lafortune1.csv not found under " << SharedDataDir() \
                 << " (set GLINT_SHARED_DATA_DIR)"

void ExpectSameParams(const PhongParams& a, const PhongParams& b, const std::string& what) {
  EXPECT_DOUBLE_EQ(a.kd, b.kd) << what;
  EXPECT_TRUE(a.color.isApprox(b.color)) << what;
  EXPECT_DOUBLE_EQ(a.ks, b.ks) << what;
  EXPECT_DOUBLE_EQ(a.shininess, b.shininess) << what;
}

TEST(ReadMerlTable, SharedTableHasOneHundredMappedRows) {
  MERL_OR_SKIP(path);
  const auto table = ReadMerlTable(path);
  ASSERT_EQ(table.size(), 100u);
  std::set<int> indices;
  for (const auto& m : table) {
    indices.insert(m.index);
    EXPECT_FALSE(m.name.empty());
    EXPECT_GE(m.params.kd, 0.0);
    EXPECT_NEAR(m.params.color.maxCoeff(), 1.0, 1e-12) << m.name;
    EXPECT_GE(m.params.ks, 0.0);
    EXPECT_GE(m.params.shininess, kMinShininess) << m.name;
    EXPECT_LE(m.params.shininess, kMaxShininess) << m.name;
  }
  EXPECT_EQ(indices.size(), 100u);
  // Row 1: alum-bronze, kd (0.0923, 0.0625, 0.0311), ks (0.322, 0.193, 0.105), n 630.
  const auto& first = table.front();
  EXPECT_EQ(first.index, 1);
  EXPECT_EQ(first.name, "alum-bronze");
  EXPECT_NEAR(first.params.kd, 0.0923, 1e-12);
  EXPECT_TRUE(first.params.Albedo().isApprox(Eigen::Vector3d(0.0923, 0.0625, 0.0311), 1e-9));
  EXPECT_NEAR(first.params.ks, (0.322 + 0.193 + 0.105) / 3.0, 1e-12);
  EXPECT_DOUBLE_EQ(first.params.shininess, 630.0);
  // Row 16 (brass) has n = 10700: clamped to the model's bound.
  auto brass = std::find_if(table.begin(), table.end(), [](const MerlMaterial& m) { return m.index == 16; });
  ASSERT_NE(brass, table.end());
  EXPECT_EQ(brass->name, "brass");
  EXPECT_DOUBLE_EQ(brass->params.shininess, kMaxShininess);
}

TEST(ReadMerlTable, SmallHandWrittenTable) {
  glint::testing::TempDir dir;
  const std::string path = dir.File("t.csv");
  glint::testing::WriteTextFile(path, std::string(kHeader) +
                                          "7,red-thing,0.5,0.25,0.1,0.3,0.3,0.6,-0.5,0.5,0.2\n"
                                          "\n"
                                          "9,grey,0.2,0.2,0.2,0,0,0,-0.5,0.5,50\n");
  const auto t = ReadMerlTable(path);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[0].index, 7);
  EXPECT_EQ(t[0].name, "red-thing");
  EXPECT_TRUE(t[0].params.color.isApprox(Eigen::Vector3d(1, 0.5, 0.2)));
  EXPECT_DOUBLE_EQ(t[0].params.ks, 0.4);
  EXPECT_DOUBLE_EQ(t[0].params.shininess, 1.0);  // 0.2 clamped up to 1
  EXPECT_EQ(t[1].index, 9);
  EXPECT_DOUBLE_EQ(t[1].params.ks, 0.0);
}

struct BadCsv {
  const char* name;
  std::string text;
  const char* message_part;
};

class ReadMerlTableRejects : public ::testing::TestWithParam<BadCsv> {};

TEST_P(ReadMerlTableRejects, WithInputErrorNamingTheLine) {
  glint::testing::TempDir dir;
  const std::string path = dir.File("bad.csv");
  glint::testing::WriteTextFile(path, GetParam().text);
  try {
    ReadMerlTable(path);
    FAIL() << GetParam().name << ": accepted";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find(GetParam().message_part), std::string::npos) << msg;
  }
}

INSTANTIATE_TEST_SUITE_P(
    Malformed, ReadMerlTableRejects,
    ::testing::Values(
        BadCsv{"no_header", "1,a,0.1,0.1,0.1,0.1,0.1,0.1,-0.5,0.5,10\n", ":1:"},
        BadCsv{"empty_file", "", ":1:"},
        BadCsv{"too_few_columns", std::string(kHeader) + "1,a,0.1,0.1,0.1,0.1,0.1,0.1,-0.5,0.5\n", ":2:"},
        BadCsv{"too_many_columns", std::string(kHeader) + "1,a,0.1,0.1,0.1,0.1,0.1,0.1,-0.5,0.5,10,3\n", ":2:"},
        BadCsv{"word_for_number",
               std::string(kHeader) + "1,a,0.1,0.1,0.1,0.1,0.1,0.1,-0.5,0.5,10\n2,b,x,0.1,0.1,0.1,0.1,0.1,-0.5,0.5,10\n",
               ":3:"},
        BadCsv{"trailing_garbage", std::string(kHeader) + "1,a,0.1,0.1,0.1,0.1,0.1,0.1,-0.5,0.5,10abc\n", ":2:"},
        BadCsv{"nan_albedo", std::string(kHeader) + "1,a,nan,0.1,0.1,0.1,0.1,0.1,-0.5,0.5,10\n", ":2:"},
        BadCsv{"negative_albedo", std::string(kHeader) + "1,a,-0.3,0.1,0.1,0.1,0.1,0.1,-0.5,0.5,10\n", ":2:"},
        BadCsv{"infinite_exponent", std::string(kHeader) + "1,a,0.1,0.1,0.1,0.1,0.1,0.1,-0.5,0.5,inf\n", ":2:"},
        BadCsv{"fractional_index", std::string(kHeader) + "1.5,a,0.1,0.1,0.1,0.1,0.1,0.1,-0.5,0.5,10\n", ":2:"}),
    [](const ::testing::TestParamInfo<BadCsv>& info) { return std::string(info.param.name); });

TEST(ReadMerlTable, MissingFileIsInputError) {
  EXPECT_THROW(ReadMerlTable((std::filesystem::path(::testing::TempDir()) / "no_such_glint.csv").string()),
               InputError);
}

TEST(AssignMaterials, UniformEverywhere) {
  const Mesh m = MakeIcosphere(2, 1.0);
  MaterialSpec spec;
  spec.uniform = PhongParams::FromAlbedo({0.2, 0.4, 0.1}, 0.7, 33);
  const auto p = AssignMaterials(m, spec, "");
  ASSERT_EQ(p.size(), 162u);
  for (const auto& q : p) ExpectSameParams(q, spec.uniform, "uniform");
}

// The band of coordinate x in [lo, hi] split into `bands` equal slabs.
int ExpectedBand(double x, double lo, double hi, int bands) {
  return std::clamp(static_cast<int>((x - lo) / (hi - lo) * bands), 0, bands - 1);
}

TEST(AssignMaterials, PatchesCycleThroughBandsAlongTheAxis) {
  const Mesh m = MakeIcosphere(3, 2.0);
  const std::vector<PhongParams> palette = {PhongParams::FromAlbedo({0.9, 0.1, 0.1}, 0.1, 10),
                                            PhongParams::FromAlbedo({0.1, 0.9, 0.1}, 0.2, 20)};
  for (int axis = 0; axis < 3; ++axis) {
    MaterialSpec spec;
    spec.kind = MaterialKind::kPatches;
    spec.patches = palette;
    spec.axis = axis;
    spec.bands = 5;  // more bands than materials: 0 1 0 1 0
    const auto p = AssignMaterials(m, spec, "");
    ASSERT_EQ(static_cast<int>(p.size()), m.NumVertices());
    std::set<int> bands_seen;
    for (int i = 0; i < m.NumVertices(); ++i) {
      const int band = ExpectedBand(m.positions[i][axis], -2.0, 2.0, 5);
      bands_seen.insert(band);
      ExpectSameParams(p[i], palette[band % 2], "axis " + std::to_string(axis) + " vertex " + std::to_string(i));
    }
    EXPECT_EQ(bands_seen.size(), 5u);
  }
  // The extremes: the lowest vertex is in band 0, the highest in the last band.
  MaterialSpec spec;
  spec.kind = MaterialKind::kPatches;
  spec.patches = {palette[0], palette[1], PhongParams::FromAlbedo({0.1, 0.1, 0.9}, 0.3, 30)};
  spec.axis = 1;
  spec.bands = 3;
  const auto p = AssignMaterials(m, spec, "");
  int top = 0, bottom = 0;
  for (int i = 0; i < m.NumVertices(); ++i) {
    if (m.positions[i].y() > m.positions[top].y()) top = i;
    if (m.positions[i].y() < m.positions[bottom].y()) bottom = i;
  }
  ExpectSameParams(p[bottom], spec.patches[0], "bottom");
  ExpectSameParams(p[top], spec.patches[2], "top");
}

TEST(AssignMaterials, MerlRowsFromAnExplicitCsv) {
  glint::testing::TempDir dir;
  const std::string path = dir.File("m.csv");
  glint::testing::WriteTextFile(path, std::string(kHeader) +
                                          "3,a,0.5,0.25,0.1,0.3,0.3,0.3,-0.5,0.5,20\n"
                                          "8,b,0.1,0.2,0.4,0.6,0.6,0.6,-0.5,0.5,200\n");
  const Mesh m = MakeIcosphere(2, 1.0);
  MaterialSpec spec;
  spec.kind = MaterialKind::kMerl;
  spec.merl_rows = {8, 3};
  spec.merl_csv = path;
  spec.axis = 2;
  spec.bands = 2;
  const auto table = ReadMerlTable(path);
  const auto p = AssignMaterials(m, spec, "/nonexistent-dir-ignored");
  for (int i = 0; i < m.NumVertices(); ++i) {
    const int band = ExpectedBand(m.positions[i].z(), -1.0, 1.0, 2);
    ExpectSameParams(p[i], table[band == 0 ? 1 : 0].params, "vertex " + std::to_string(i));
  }
  spec.merl_rows = {4};
  try {
    AssignMaterials(m, spec, "");
    FAIL() << "row 4 does not exist";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("4"), std::string::npos) << e.what();
  }
}

TEST(AssignMaterials, MerlFromTheDataDir) {
  MERL_OR_SKIP(path);
  const Mesh m = MakeIcosphere(1, 1.0);
  MaterialSpec spec;
  spec.kind = MaterialKind::kMerl;
  spec.merl_rows = {1};
  spec.bands = 1;
  const std::string data_dir = std::filesystem::path(path).parent_path().parent_path().string();
  const auto p = AssignMaterials(m, spec, data_dir);
  const auto table = ReadMerlTable(path);
  for (const auto& q : p) ExpectSameParams(q, table.front().params, "row 1");
  // A data dir without the table is an error naming the file.
  try {
    AssignMaterials(m, spec, (std::filesystem::path(::testing::TempDir()) / "glint_empty_data").string());
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("merl100_ngan_lafortune1.csv"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace glint
