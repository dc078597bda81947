// Tests of proto/model_json.h: the per-field arrays, null for every parameter the data
// do not determine, coverage names and counts.
#include "proto/model_json.h"

#include <gtest/gtest.h>

namespace glint::proto {
namespace {

VertexModel Vertex(uint8_t determined, Coverage coverage) {
  VertexModel m;
  m.params.kd = 0.6;
  m.params.color = Eigen::Vector3d(1, 0.5, 0.25);
  m.params.ks = 0.3;
  m.params.shininess = 42;
  m.kd_sigma = 0.01;
  m.ks_sigma = 0.02;
  m.log_shininess_sigma = 0.1;
  m.rms = 0.005;
  m.num_usable = 17;
  m.num_specular = 3;
  m.determined = determined;
  m.coverage = coverage;
  m.fitted = true;
  return m;
}

TEST(ModelToJson, HeaderAndArrayLengths) {
  const std::vector<VertexModel> model = {Vertex(7, Coverage::kWellDetermined), Vertex(0, Coverage::kNone),
                                          Vertex(1, Coverage::kDiffuse)};
  const Json j = ModelToJson(model);
  EXPECT_EQ(j["format"], "glint-model");
  EXPECT_EQ(j["version"], 1);
  EXPECT_EQ(j["num_vertices"], 3);
  for (const char* k : {"kd", "diffuse_color", "ks", "shininess", "kd_sigma", "ks_sigma", "log_shininess_sigma",
                        "fit_rms", "coverage", "determined", "num_samples"}) {
    ASSERT_TRUE(j.contains(k)) << k;
    EXPECT_EQ(j[k].size(), 3u) << k;
  }
  // Text round trip: valid JSON (no NaN) whatever the values.
  EXPECT_EQ(Json::parse(j.dump()), j);
}

TEST(ModelToJson, DeterminedValuesAreNumbers) {
  const Json j = ModelToJson({Vertex(kAlbedoDetermined | kKsDetermined | kShininessDetermined, Coverage::kWellDetermined)});
  EXPECT_EQ(j["kd"][0], 0.6);
  EXPECT_EQ(j["diffuse_color"][0], Json({1.0, 0.5, 0.25}));
  EXPECT_EQ(j["ks"][0], 0.3);
  EXPECT_EQ(j["shininess"][0], 42.0);
  EXPECT_EQ(j["kd_sigma"][0], 0.01);
  EXPECT_EQ(j["ks_sigma"][0], 0.02);
  EXPECT_EQ(j["log_shininess_sigma"][0], 0.1);
  EXPECT_EQ(j["fit_rms"][0], 0.005);
  EXPECT_EQ(j["coverage"][0], "well_determined");
  EXPECT_EQ(j["determined"][0], 7);
  EXPECT_EQ(j["num_samples"][0], 17);
}

TEST(ModelToJson, UndeterminedParametersAreNull) {
  // Albedo only: ks and shininess (and their sigmas) are null.
  Json j = ModelToJson({Vertex(kAlbedoDetermined, Coverage::kDiffuse)});
  EXPECT_EQ(j["kd"][0], 0.6);
  EXPECT_TRUE(j["diffuse_color"][0].is_array());
  EXPECT_TRUE(j["ks"][0].is_null());
  EXPECT_TRUE(j["ks_sigma"][0].is_null());
  EXPECT_TRUE(j["shininess"][0].is_null());
  EXPECT_TRUE(j["log_shininess_sigma"][0].is_null());
  EXPECT_EQ(j["coverage"][0], "diffuse");
  // ks but not shininess.
  j = ModelToJson({Vertex(kAlbedoDetermined | kKsDetermined, Coverage::kSpecular)});
  EXPECT_EQ(j["ks"][0], 0.3);
  EXPECT_TRUE(j["shininess"][0].is_null());
  EXPECT_EQ(j["coverage"][0], "specular");
  // Nothing determined: every parameter null, the diagnostics still numbers.
  j = ModelToJson({Vertex(0, Coverage::kNone)});
  for (const char* k : {"kd", "diffuse_color", "ks", "shininess", "kd_sigma", "ks_sigma", "log_shininess_sigma"})
    EXPECT_TRUE(j[k][0].is_null()) << k;
  EXPECT_EQ(j["fit_rms"][0], 0.005);
  EXPECT_EQ(j["coverage"][0], "none");
  EXPECT_EQ(j["determined"][0], 0);
  EXPECT_EQ(j["num_samples"][0], 17);
  // UndeterminedVertex() is all null too.
  j = ModelToJson({UndeterminedVertex()});
  EXPECT_TRUE(j["kd"][0].is_null());
  EXPECT_TRUE(j["ks"][0].is_null());
}

TEST(ModelToJson, EmptyModel) {
  const Json j = ModelToJson({});
  EXPECT_EQ(j["num_vertices"], 0);
  EXPECT_TRUE(j["kd"].is_array());
  EXPECT_TRUE(j["kd"].empty());
}

}  // namespace
}  // namespace glint::proto
