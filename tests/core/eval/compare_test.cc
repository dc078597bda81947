// Tests of core/eval/compare.h on hand-made models whose errors are known exactly:
// RMSE, biases, relative errors, grouping by coverage, uncounted vertices without
// coverage, a size mismatch, and the text table.
#include "core/eval/compare.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/util/error.h"

namespace glint {
namespace {

VertexModel Model(double kd, const Eigen::Vector3d& color, double ks, double shininess,
                  Coverage coverage = Coverage::kWellDetermined, int num_specular = 0) {
  VertexModel m;
  m.params.kd = kd;
  m.params.color = color;
  m.params.ks = ks;
  m.params.shininess = shininess;
  m.coverage = coverage;
  m.num_specular = num_specular;
  m.fitted = true;
  return m;
}

const CompareRow& Row(const CompareReport& r, const std::string& group) {
  for (const auto& row : r.rows)
    if (row.group == group) return row;
  ADD_FAILURE() << "no group " << group;
  static const CompareRow none;
  return none;
}

const Eigen::Vector3d kWhite = Eigen::Vector3d::Ones();

// Five vertices:
//  v0 well determined: kd +0.1 (albedo +0.1, +0.05, +0.05), ks +0.1 (rel +0.5), shininess +20%
//  v1 diffuse:         kd -0.1 (albedo -0.1 each), no specular sample (ks not compared)
//  v2 specular:        ks -0.1 (rel -0.2), shininess -50%
//  v3 no coverage:     wildly wrong, but left out of every group
//  v4 well determined: exact except shininess +50%
void MakeCase(std::vector<VertexModel>* truth, std::vector<VertexModel>* fit) {
  *truth = {Model(0.5, {1, 0.5, 0.5}, 0.2, 10), Model(0.4, kWhite, 0.0, 1), Model(0.8, kWhite, 0.5, 100),
            Model(0.5, kWhite, 0.5, 10), Model(0.3, kWhite, 0.1, 20)};
  *fit = {Model(0.6, {1, 0.5, 0.5}, 0.3, 12, Coverage::kWellDetermined, 3),
          Model(0.3, kWhite, 0.1, 5, Coverage::kDiffuse, 0),
          Model(0.8, kWhite, 0.4, 50, Coverage::kSpecular, 2),
          Model(5.0, kWhite, 3.0, 9000, Coverage::kNone, 7),
          Model(0.3, kWhite, 0.1, 30, Coverage::kWellDetermined, 5)};
}

TEST(CompareModels, GroupsAndCounts) {
  std::vector<VertexModel> truth, fit;
  MakeCase(&truth, &fit);
  const CompareReport r = CompareModels(truth, fit);
  EXPECT_EQ(r.total_vertices, 5);
  EXPECT_EQ(r.fitted_vertices, 4);
  ASSERT_EQ(r.rows.size(), 5u);
  EXPECT_EQ(r.rows[0].group, "all");
  EXPECT_EQ(Row(r, "all").vertices, 4);
  EXPECT_EQ(Row(r, "diffuse").vertices, 1);
  EXPECT_EQ(Row(r, "specular").vertices, 1);
  EXPECT_EQ(Row(r, "well_determined").vertices, 2);
  EXPECT_EQ(Row(r, "specular-covered").vertices, 3);
}

TEST(CompareModels, AllGroupExactErrors) {
  std::vector<VertexModel> truth, fit;
  MakeCase(&truth, &fit);
  const CompareReport r = CompareModels(truth, fit);
  const CompareRow& a = Row(r, "all");
  // albedo: squared errors per vertex over channels / 3: 0.005, 0.01, 0, 0.
  EXPECT_NEAR(a.albedo_rmse, std::sqrt(0.015 / 4), 1e-12);
  EXPECT_NEAR(a.kd_rmse, std::sqrt(0.02 / 4), 1e-12);
  EXPECT_NEAR(a.kd_bias, 0.0, 1e-12);
  // ks only where a specular sample exists (v0, v2, v4): +0.1, -0.1, 0.
  EXPECT_NEAR(a.ks_rmse, std::sqrt(0.02 / 3), 1e-12);
  EXPECT_NEAR(a.ks_bias, 0.0, 1e-12);
  EXPECT_EQ(a.specular_vertices, 3);
  EXPECT_NEAR(a.ks_rel_error, (0.5 + 0.2 + 0.0) / 3, 1e-12);
  EXPECT_NEAR(a.ks_rel_bias, (0.5 - 0.2 + 0.0) / 3, 1e-12);
  // Shininess: medians of {0.2, 0.5, 0.5} and {0.2, -0.5, 0.5}.
  EXPECT_NEAR(a.shininess_rel_error, 0.5, 1e-12);
  EXPECT_NEAR(a.shininess_rel_bias, 0.2, 1e-12);
}

TEST(CompareModels, PerCoverageGroupErrors) {
  std::vector<VertexModel> truth, fit;
  MakeCase(&truth, &fit);
  const CompareReport r = CompareModels(truth, fit);
  const CompareRow& d = Row(r, "diffuse");
  EXPECT_NEAR(d.albedo_rmse, 0.1, 1e-12);
  EXPECT_NEAR(d.kd_rmse, 0.1, 1e-12);
  EXPECT_NEAR(d.kd_bias, -0.1, 1e-12);
  EXPECT_EQ(d.ks_rmse, 0.0);  // no specular sample: ks is not compared at all
  EXPECT_EQ(d.ks_bias, 0.0);
  EXPECT_EQ(d.specular_vertices, 0);
  EXPECT_EQ(d.ks_rel_error, 0.0);

  const CompareRow& s = Row(r, "specular");
  EXPECT_NEAR(s.albedo_rmse, 0.0, 1e-12);
  EXPECT_NEAR(s.ks_rmse, 0.1, 1e-12);
  EXPECT_NEAR(s.ks_bias, -0.1, 1e-12);
  EXPECT_EQ(s.specular_vertices, 1);
  EXPECT_NEAR(s.ks_rel_error, 0.2, 1e-12);
  EXPECT_NEAR(s.ks_rel_bias, -0.2, 1e-12);
  EXPECT_NEAR(s.shininess_rel_error, 0.5, 1e-12);
  EXPECT_NEAR(s.shininess_rel_bias, -0.5, 1e-12);

  const CompareRow& w = Row(r, "well_determined");
  EXPECT_NEAR(w.albedo_rmse, std::sqrt(0.005 / 2), 1e-12);
  EXPECT_NEAR(w.kd_rmse, std::sqrt(0.01 / 2), 1e-12);
  EXPECT_NEAR(w.kd_bias, 0.05, 1e-12);
  EXPECT_NEAR(w.ks_rmse, std::sqrt(0.01 / 2), 1e-12);
  EXPECT_NEAR(w.ks_bias, 0.05, 1e-12);
  EXPECT_EQ(w.specular_vertices, 2);
  EXPECT_NEAR(w.ks_rel_error, 0.25, 1e-12);
  EXPECT_NEAR(w.ks_rel_bias, 0.25, 1e-12);
  EXPECT_GE(w.shininess_rel_error, 0.2 - 1e-12);  // a median of {0.2, 0.5}
  EXPECT_LE(w.shininess_rel_error, 0.5 + 1e-12);

  const CompareRow& c = Row(r, "specular-covered");
  EXPECT_NEAR(c.albedo_rmse, std::sqrt(0.005 / 3), 1e-12);
  EXPECT_NEAR(c.kd_rmse, std::sqrt(0.01 / 3), 1e-12);
  EXPECT_NEAR(c.kd_bias, 0.1 / 3, 1e-12);
  EXPECT_NEAR(c.ks_rmse, std::sqrt(0.02 / 3), 1e-12);
  EXPECT_EQ(c.specular_vertices, 3);
}

TEST(CompareModels, PerfectFitHasZeroErrors) {
  std::vector<VertexModel> truth, fit;
  MakeCase(&truth, &fit);
  fit = truth;
  for (auto& f : fit) f.num_specular = 4;
  const CompareReport r = CompareModels(truth, fit);
  EXPECT_EQ(r.fitted_vertices, 5);
  for (const auto& row : r.rows) {
    EXPECT_EQ(row.albedo_rmse, 0.0) << row.group;
    EXPECT_EQ(row.kd_rmse, 0.0) << row.group;
    EXPECT_EQ(row.ks_rmse, 0.0) << row.group;
    EXPECT_EQ(row.ks_rel_error, 0.0) << row.group;
    EXPECT_EQ(row.shininess_rel_error, 0.0) << row.group;
  }
  EXPECT_EQ(Row(r, "all").specular_vertices, 4);  // v1 has true ks = 0: no relative error
}

TEST(CompareModels, NothingFittedGivesFiniteZeros) {
  std::vector<VertexModel> truth(3, Model(0.5, kWhite, 0.1, 10)), fit(3, Model(0.2, kWhite, 0, 1, Coverage::kNone));
  const CompareReport r = CompareModels(truth, fit);
  EXPECT_EQ(r.fitted_vertices, 0);
  EXPECT_EQ(r.total_vertices, 3);
  for (const auto& row : r.rows) {
    EXPECT_EQ(row.vertices, 0);
    EXPECT_EQ(row.albedo_rmse, 0.0);
    EXPECT_EQ(row.kd_bias, 0.0);
  }
  const CompareReport empty = CompareModels({}, {});
  EXPECT_EQ(empty.total_vertices, 0);
  EXPECT_EQ(empty.rows.size(), 5u);
}

TEST(CompareModels, SizeMismatchIsInputErrorWithBothCounts) {
  std::vector<VertexModel> truth(4), fit(3);
  try {
    CompareModels(truth, fit);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("4"), std::string::npos) << msg;
    EXPECT_NE(msg.find("3"), std::string::npos) << msg;
  }
}

TEST(FormatCompareTable, NamesEveryGroupAndTheCounts) {
  std::vector<VertexModel> truth, fit;
  MakeCase(&truth, &fit);
  const CompareReport r = CompareModels(truth, fit);
  const std::string table = FormatCompareTable(r);
  EXPECT_NE(table.find("fitted vertices: 4 of 5"), std::string::npos) << table;
  for (const char* g : {"all", "diffuse", "specular", "well_determined", "specular-covered"})
    EXPECT_NE(table.find("| " + std::string(g) + " "), std::string::npos) << g << "\n" << table;
  // One line per group after the count, the header and the rule; every line the same width.
  std::vector<std::string> lines;
  std::size_t start = 0;
  for (std::size_t nl; (nl = table.find('\n', start)) != std::string::npos; start = nl + 1)
    lines.push_back(table.substr(start, nl - start));
  ASSERT_EQ(lines.size(), 3u + r.rows.size());
  for (std::size_t i = 2; i < lines.size(); ++i) EXPECT_EQ(lines[i].size(), lines[1].size()) << lines[i];
  // The diffuse row's kd bias (-0.1) is printed with its sign.
  EXPECT_NE(lines[4].find("-0.1000"), std::string::npos) << lines[4];
}

}  // namespace
}  // namespace glint
