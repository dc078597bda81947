// Tests of proto/scene_json.h: minimal and full scene files, every effect's parameters,
// strictness (unknown keys and effects by path, wrong types, missing keys, versions,
// values Scene::Check rejects), path resolution, and the capture-truth JSON.
#include "proto/scene_json.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "tests/core/test_helpers.h"
#include "tests/proto/proto_test_util.h"

namespace glint::proto {
namespace {

Json Minimal() { return Json{{"version", 1}, {"mesh", {{"builtin", "sphere"}}}}; }

Scene Parse(const std::string& text, const std::string& base = "") {
  return SceneFromJson(ParseJson(text, "t"), base);
}

TEST(SceneJson, MinimalSceneTakesTheDefaults) {
  const Scene s = SceneFromJson(Minimal(), "");
  const Scene d;
  EXPECT_EQ(s.mesh.builtin, BuiltinMesh::kSphere);
  EXPECT_FALSE(s.mesh.file.has_value());
  EXPECT_EQ(s.mesh.subdivisions, d.mesh.subdivisions);
  EXPECT_EQ(s.material.kind, MaterialKind::kUniform);
  EXPECT_EQ(s.lights.pattern, d.lights.pattern);
  EXPECT_EQ(s.lights.count, d.lights.count);
  EXPECT_EQ(s.camera.width, d.camera.width);
  EXPECT_EQ(s.seed, d.seed);
  EXPECT_FALSE(s.effects.specular || s.effects.cast_shadows || s.effects.sensor_noise || s.effects.quantization ||
               s.effects.saturation || s.effects.ambient || s.effects.light_falloff || s.effects.vignetting ||
               s.effects.color_cast || s.effects.misalignment || s.effects.chrome_sphere || s.effects.color_checker);
}

TEST(SceneJson, FullSceneWithEveryEffect) {
  const Scene s = Parse(R"({
    "version": 1, "seed": 18446744073709551615,
    "mesh": {"builtin": "bumpy_sphere", "subdivisions": 4, "radius": 2.0, "bump_amplitude": 0.1, "bump_frequency": 3},
    "material": {"type": "patches", "axis": "z", "materials": [
        {"kd": 0.5, "color": [1, 0.5, 0.25], "ks": 0.2, "shininess": 30}, {"kd": 0.25}]},
    "camera": {"width": 320, "height": 200, "hfov_deg": 40, "margin": 1.3, "orthographic": true},
    "lights": {"pattern": "random", "count": 9, "min_elevation_deg": 20, "max_elevation_deg": 80,
               "intensity": 1.5, "color": [1, 0.9, 0.8]},
    "effects": {
      "cast_shadows": {}, "specular": {},
      "sensor_noise": {"read_sigma": 0.02, "shot_gain": 0.001},
      "quantization": {"bits": 8, "srgb": false},
      "saturation": {"exposure": 1.7},
      "ambient": {"rgb": [0.01, 0.02, 0.03]},
      "light_falloff": {"distance": 6},
      "vignetting": {"strength": 0.2},
      "color_cast": {"rgb": [1.1, 1.0, 0.9]},
      "misalignment": {"rotation_deg": 0.1, "translation": 0.002},
      "chrome_sphere": {"radius": 0.3, "center": [1, 2, 3], "light_angular_radius_deg": 2,
                        "environment": 0.05, "highlight": 3},
      "color_checker": {"width": 0.7, "center": [-1, -2, 3]}}})");
  EXPECT_EQ(s.seed, 18446744073709551615ULL);
  EXPECT_EQ(s.mesh.builtin, BuiltinMesh::kBumpySphere);
  EXPECT_EQ(s.mesh.subdivisions, 4);
  EXPECT_EQ(s.mesh.radius, 2.0);
  EXPECT_EQ(s.mesh.bump_amplitude, 0.1);
  EXPECT_EQ(s.mesh.bump_frequency, 3);
  EXPECT_EQ(s.material.kind, MaterialKind::kPatches);
  EXPECT_EQ(s.material.axis, 2);
  EXPECT_EQ(s.material.bands, 2);  // default: one per material
  ASSERT_EQ(s.material.patches.size(), 2u);
  EXPECT_TRUE(s.material.patches[0].Albedo().isApprox(Eigen::Vector3d(0.5, 0.25, 0.125)));
  EXPECT_EQ(s.material.patches[0].ks, 0.2);
  EXPECT_EQ(s.material.patches[0].shininess, 30);
  EXPECT_EQ(s.material.patches[1].kd, 0.25);
  EXPECT_EQ(s.material.patches[1].ks, 0.0);
  EXPECT_EQ(s.camera.width, 320);
  EXPECT_EQ(s.camera.height, 200);
  EXPECT_EQ(s.camera.hfov_deg, 40);
  EXPECT_EQ(s.camera.margin, 1.3);
  EXPECT_TRUE(s.camera.orthographic);
  EXPECT_EQ(s.lights.pattern, LightPattern::kRandom);
  EXPECT_EQ(s.lights.count, 9);
  EXPECT_EQ(s.lights.min_elevation_deg, 20);
  EXPECT_EQ(s.lights.max_elevation_deg, 80);
  EXPECT_EQ(s.lights.intensity, 1.5);
  EXPECT_EQ(s.lights.color, Eigen::Vector3d(1, 0.9, 0.8));
  const Effects& e = s.effects;
  ASSERT_TRUE(e.cast_shadows && e.specular && e.sensor_noise && e.quantization && e.saturation && e.ambient &&
              e.light_falloff && e.vignetting && e.color_cast && e.misalignment && e.chrome_sphere && e.color_checker);
  EXPECT_EQ(e.sensor_noise->read_sigma, 0.02);
  EXPECT_EQ(e.sensor_noise->shot_gain, 0.001);
  EXPECT_EQ(e.quantization->bits, 8);
  EXPECT_FALSE(e.quantization->srgb);
  EXPECT_EQ(e.saturation->exposure, 1.7);
  EXPECT_EQ(e.ambient->rgb, Eigen::Vector3d(0.01, 0.02, 0.03));
  EXPECT_EQ(e.light_falloff->distance, 6);
  EXPECT_EQ(e.vignetting->strength, 0.2);
  EXPECT_EQ(e.color_cast->rgb, Eigen::Vector3d(1.1, 1.0, 0.9));
  EXPECT_EQ(e.misalignment->rotation_deg, 0.1);
  EXPECT_EQ(e.misalignment->translation, 0.002);
  EXPECT_EQ(e.chrome_sphere->radius, 0.3);
  EXPECT_EQ(*e.chrome_sphere->center, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(e.chrome_sphere->light_angular_radius_deg, 2);
  EXPECT_EQ(e.chrome_sphere->environment, 0.05);
  EXPECT_EQ(e.chrome_sphere->highlight, 3);
  EXPECT_EQ(e.color_checker->width, 0.7);
  EXPECT_EQ(*e.color_checker->center, Eigen::Vector3d(-1, -2, 3));
}

TEST(SceneJson, EmptyEffectObjectsTakeTheEffectDefaults) {
  Json j = Minimal();
  j["effects"] = {{"sensor_noise", Json::object()}, {"quantization", Json::object()}, {"chrome_sphere", Json::object()}};
  const Scene s = SceneFromJson(j, "");
  ASSERT_TRUE(s.effects.sensor_noise && s.effects.quantization && s.effects.chrome_sphere);
  EXPECT_EQ(s.effects.sensor_noise->read_sigma, SensorNoiseEffect{}.read_sigma);
  EXPECT_EQ(s.effects.quantization->bits, 8);
  EXPECT_TRUE(s.effects.quantization->srgb);
  EXPECT_FALSE(s.effects.chrome_sphere->center.has_value());
  EXPECT_FALSE(s.effects.specular.has_value());
}

TEST(SceneJson, ListLightsMerlMaterialAndExplicitCamera) {
  const Scene s = Parse(R"({"version": 1, "mesh": {"builtin": "concave", "data_dir": "data"},
      "material": {"type": "merl", "rows": [3, 1], "csv": "brdf/t.csv", "bands": 5},
      "camera": {"explicit": {"model": "orthographic", "width": 64, "height": 48, "pixels_per_unit": 20,
                              "cam_from_world": [1,0,0,0, 0,-1,0,0, 0,0,-1,10, 0,0,0,1]}},
      "lights": {"pattern": "list", "directions": [[0, 0, 2], [0.6, 0, 0.8]]}})",
                        "/base");
  EXPECT_EQ(s.mesh.builtin, BuiltinMesh::kConcave);
  EXPECT_EQ(s.mesh.data_dir, "/base/data");
  EXPECT_EQ(s.material.kind, MaterialKind::kMerl);
  EXPECT_EQ(s.material.merl_rows, (std::vector<int>{3, 1}));
  EXPECT_EQ(s.material.merl_csv, "/base/brdf/t.csv");
  EXPECT_EQ(s.material.bands, 5);
  ASSERT_TRUE(s.camera.camera.has_value());
  EXPECT_EQ(s.camera.camera->model, CameraModel::kOrthographic);
  EXPECT_EQ(s.camera.camera->width, 64);
  EXPECT_EQ(s.lights.pattern, LightPattern::kList);
  ASSERT_EQ(s.lights.directions.size(), 2u);
  EXPECT_TRUE(s.lights.directions[0].isApprox(Eigen::Vector3d(0, 0, 1)));
}

TEST(SceneJson, MeshFileResolvesAgainstTheBaseDir) {
  Json j = Minimal();
  j["mesh"] = {{"file", "meshes/m.ply"}};
  EXPECT_EQ(*SceneFromJson(j, "/data/scenes").mesh.file, "/data/scenes/meshes/m.ply");
  j["mesh"] = {{"file", "../m.ply"}};
  EXPECT_EQ(*SceneFromJson(j, "/data/scenes").mesh.file, "/data/m.ply");
  j["mesh"] = {{"file", "/abs/m.ply"}};
  EXPECT_EQ(*SceneFromJson(j, "/data/scenes").mesh.file, "/abs/m.ply");
  // A file mesh takes no builtin parameters.
  j["mesh"] = {{"file", "m.ply"}, {"subdivisions", 3}};
  EXPECT_TRUE(ThrowsInputError([&] { SceneFromJson(j, ""); }, {"scene.mesh.subdivisions", "unknown"}));
}

struct BadScene {
  const char* name;
  const char* json;  // text of the scene file
  std::vector<std::string> pieces;  // the message must contain each
};

class SceneJsonRejects : public ::testing::TestWithParam<BadScene> {};

TEST_P(SceneJsonRejects, WithAMessageNamingTheFault) {
  try {
    Parse(GetParam().json);
    FAIL() << "accepted";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    for (const auto& p : GetParam().pieces) EXPECT_NE(msg.find(p), std::string::npos) << "'" << p << "' not in: " << msg;
  }
}

#define M R"("mesh": {"builtin": "sphere"})"

INSTANTIATE_TEST_SUITE_P(
    Bad, SceneJsonRejects,
    ::testing::Values(
        BadScene{"unknown_effect", R"({"version": 1, )" M R"(, "effects": {"noise": {}}})",
                 {"scene.effects.noise", "unknown effect"}},
        BadScene{"unknown_effect_parameter", R"({"version": 1, )" M R"(, "effects": {"sensor_noise": {"sigma": 0.1}}})",
                 {"scene.effects.sensor_noise.sigma", "unknown"}},
        BadScene{"effect_not_an_object", R"({"version": 1, )" M R"(, "effects": {"specular": true}})",
                 {"scene.effects.specular", "object"}},
        BadScene{"effects_not_an_object", R"({"version": 1, )" M R"(, "effects": ["specular"]})", {"scene.effects"}},
        BadScene{"unknown_top_level_key", R"({"version": 1, )" M R"(, "lightz": {}})", {"scene.lightz", "unknown"}},
        BadScene{"unknown_mesh_key", R"({"version": 1, "mesh": {"builtin": "sphere", "subdivision": 3}})",
                 {"scene.mesh.subdivision"}},
        BadScene{"unknown_camera_key", R"({"version": 1, )" M R"(, "camera": {"widht": 100}})", {"scene.camera.widht"}},
        BadScene{"explicit_camera_with_auto_keys",
                 R"({"version": 1, )" M R"(, "camera": {"width": 100, "explicit": {"model": "orthographic",
                   "width": 8, "height": 8, "pixels_per_unit": 1, "cam_from_world": [1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1]}}})",
                 {"scene.camera.width"}},
        BadScene{"explicit_camera_unknown_key",
                 R"({"version": 1, )" M R"(, "camera": {"explicit": {"model": "pinhole", "width": 8, "height": 8,
                   "fxx": 1, "fx": 1, "fy": 1, "cx": 1, "cy": 1, "cam_from_world": [1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1]}}})",
                 {"scene.camera.explicit.fxx"}},
        BadScene{"unknown_material_param_key",
                 R"({"version": 1, )" M R"(, "material": {"type": "uniform", "params": {"kd": 0.5, "roughness": 1}}})",
                 {"scene.material.params.roughness"}},
        BadScene{"unknown_light_key", R"({"version": 1, )" M R"(, "lights": {"pattern": "spiral", "count": 4, "n": 4}})",
                 {"scene.lights.n"}},
        BadScene{"missing_version", "{" M "}", {"scene.version", "missing"}},
        BadScene{"version_2", R"({"version": 2, )" M "}", {"scene.version", "unsupported version 2"}},
        BadScene{"version_string", R"({"version": "1", )" M "}", {"scene.version", "integer"}},
        BadScene{"missing_mesh", R"({"version": 1})", {"scene.mesh", "missing"}},
        BadScene{"missing_builtin", R"({"version": 1, "mesh": {}})", {"scene.mesh.builtin", "missing"}},
        BadScene{"unknown_builtin", R"({"version": 1, "mesh": {"builtin": "teapot"}})", {"scene.mesh.builtin", "teapot"}},
        BadScene{"subdivisions_string", R"({"version": 1, "mesh": {"builtin": "sphere", "subdivisions": "4"}})",
                 {"scene.mesh.subdivisions", "integer"}},
        BadScene{"subdivisions_fraction", R"({"version": 1, "mesh": {"builtin": "sphere", "subdivisions": 4.5}})",
                 {"scene.mesh.subdivisions", "integer"}},
        BadScene{"subdivisions_wrapping", R"({"version": 1, "mesh": {"builtin": "sphere", "subdivisions": 4294967300}})",
                 {"scene.mesh.subdivisions"}},
        BadScene{"subdivisions_too_many", R"({"version": 1, "mesh": {"builtin": "sphere", "subdivisions": 12}})",
                 {"subdivisions must be in 0..8"}},
        BadScene{"radius_bool", R"({"version": 1, "mesh": {"builtin": "sphere", "radius": true}})",
                 {"scene.mesh.radius", "number"}},
        BadScene{"radius_null", R"({"version": 1, "mesh": {"builtin": "sphere", "radius": null}})",
                 {"scene.mesh.radius", "number"}},
        BadScene{"radius_overflow", R"({"version": 1, "mesh": {"builtin": "sphere", "radius": 1e999}})", {"malformed"}},
        BadScene{"radius_nan", R"({"version": 1, "mesh": {"builtin": "sphere", "radius": NaN}})", {"malformed"}},
        BadScene{"negative_seed", R"({"version": 1, "seed": -1, )" M "}", {"scene.seed", "non-negative"}},
        BadScene{"fractional_seed", R"({"version": 1, "seed": 1.5, )" M "}", {"scene.seed"}},
        BadScene{"orthographic_string", R"({"version": 1, )" M R"(, "camera": {"orthographic": "yes"}})",
                 {"scene.camera.orthographic", "true or false"}},
        BadScene{"unknown_material_type", R"({"version": 1, )" M R"(, "material": {"type": "glass"}})",
                 {"scene.material.type", "glass"}},
        BadScene{"material_missing_params", R"({"version": 1, )" M R"(, "material": {"type": "uniform"}})",
                 {"scene.material.params", "missing"}},
        BadScene{"material_negative_kd",
                 R"({"version": 1, )" M R"(, "material": {"type": "uniform", "params": {"kd": -0.5}}})",
                 {"scene.material.params", ">= 0"}},
        BadScene{"material_bad_shininess",
                 R"({"version": 1, )" M R"(, "material": {"type": "uniform", "params": {"kd": 0.5, "shininess": 0}}})",
                 {"scene.material.params.shininess"}},
        BadScene{"patches_empty", R"({"version": 1, )" M R"(, "material": {"type": "patches", "materials": []}})",
                 {"scene.material.materials", "non-empty"}},
        BadScene{"patch_bad_entry",
                 R"({"version": 1, )" M R"(, "material": {"type": "patches", "materials": [{"kd": 0.5}, {"ks": 1}]}})",
                 {"scene.material.materials[1].kd", "missing"}},
        BadScene{"bad_axis",
                 R"({"version": 1, )" M R"(, "material": {"type": "patches", "axis": "w", "materials": [{"kd": 0.5}]}})",
                 {"scene.material.axis", "x, y or z"}},
        BadScene{"merl_rows_not_numbers", R"({"version": 1, )" M R"(, "material": {"type": "merl", "rows": ["a"]}})",
                 {"scene.material.rows[0]"}},
        BadScene{"merl_no_rows", R"({"version": 1, )" M R"(, "material": {"type": "merl", "rows": []}})",
                 {"merl needs at least one row"}},
        BadScene{"unknown_pattern", R"({"version": 1, )" M R"(, "lights": {"pattern": "ring", "count": 3}})",
                 {"scene.lights.pattern", "ring"}},
        BadScene{"spiral_without_count", R"({"version": 1, )" M R"(, "lights": {"pattern": "spiral"}})",
                 {"scene.lights.count", "missing"}},
        BadScene{"zero_count", R"({"version": 1, )" M R"(, "lights": {"pattern": "spiral", "count": 0}})",
                 {"scene.lights.count"}},
        BadScene{"list_without_directions", R"({"version": 1, )" M R"(, "lights": {"pattern": "list"}})",
                 {"scene.lights.directions", "missing"}},
        BadScene{"list_empty", R"({"version": 1, )" M R"(, "lights": {"pattern": "list", "directions": []}})",
                 {"scene.lights.directions", "non-empty"}},
        BadScene{"list_below_horizon",
                 R"({"version": 1, )" M R"(, "lights": {"pattern": "list", "directions": [[0,0,1], [0.5,0,-0.5]]}})",
                 {"scene.lights.directions[1]", "below the horizon"}},
        BadScene{"list_zero_direction",
                 R"({"version": 1, )" M R"(, "lights": {"pattern": "list", "directions": [[0,0,0]]}})",
                 {"scene.lights.directions[0]", "zero"}},
        BadScene{"list_two_numbers", R"({"version": 1, )" M R"(, "lights": {"pattern": "list", "directions": [[0,1]]}})",
                 {"scene.lights.directions[0]"}},
        BadScene{"elevations_swapped",
                 R"({"version": 1, )" M R"(, "lights": {"pattern": "spiral", "count": 3, "min_elevation_deg": 70,
                    "max_elevation_deg": 20}})",
                 {"elevations"}},
        BadScene{"quantization_10_bits", R"({"version": 1, )" M R"(, "effects": {"quantization": {"bits": 10}}})",
                 {"quantization.bits"}},
        BadScene{"negative_noise", R"({"version": 1, )" M R"(, "effects": {"sensor_noise": {"read_sigma": -1}}})",
                 {"sensor_noise"}},
        BadScene{"chrome_center_two_numbers",
                 R"({"version": 1, )" M R"(, "effects": {"chrome_sphere": {"center": [1, 2]}}})",
                 {"scene.effects.chrome_sphere.center"}},
        BadScene{"not_an_object", R"([1, 2, 3])", {"scene", "object"}}),
    [](const ::testing::TestParamInfo<BadScene>& info) { return std::string(info.param.name); });

#undef M

TEST(ReadSceneFile, ResolvesAgainstTheFilesFolderAndNamesTheFile) {
  glint::testing::TempDir tmp;
  const std::string path = tmp.File("scene.json");
  WriteJsonFile(path, Json{{"version", 1}, {"mesh", {{"file", "m.ply"}}}});
  EXPECT_EQ(std::filesystem::path(*ReadSceneFile(path).mesh.file), tmp.path() / "m.ply");
  WriteJsonFile(path, Json{{"version", 1}, {"mesh", {{"builtin", "sphere"}}}, {"effectz", Json::object()}});
  EXPECT_TRUE(ThrowsInputError([&] { ReadSceneFile(path); }, {path + ".effectz", "unknown"}));
  glint::testing::WriteTextFile(path, "{\"version\": 1,");
  EXPECT_TRUE(ThrowsInputError([&] { ReadSceneFile(path); }, {path, "malformed"}));
  EXPECT_TRUE(ThrowsInputError([&] { ReadSceneFile(tmp.File("none.json")); }, {"none.json"}));
}

TEST(CaptureTruthToJson, OnlyTheObjectsPresent) {
  SimulatedCapture cap;
  Json j = CaptureTruthToJson(cap);
  EXPECT_EQ(j["version"], 1);
  EXPECT_FALSE(j.contains("chrome_sphere"));
  EXPECT_FALSE(j.contains("color_checker"));
  ChromeSphereTruth s;
  s.center_world = Eigen::Vector3d(1, 2, 3);
  s.radius = 0.25;
  s.center_px = Eigen::Vector2d(40.5, 60.25);
  s.radius_px = 17;
  cap.chrome_sphere = s;
  ColorCheckerTruth c;
  for (int k = 0; k < 4; ++k) c.corners_px[k] = Eigen::Vector2d(k, 10 + k);
  c.patch_linear_rgb = ColorCheckerLinearSrgb();
  cap.color_checker = c;
  j = CaptureTruthToJson(cap);
  EXPECT_EQ(j["chrome_sphere"]["center_world"], Json({1.0, 2.0, 3.0}));
  EXPECT_EQ(j["chrome_sphere"]["radius_world"], 0.25);
  EXPECT_EQ(j["chrome_sphere"]["center_px"], Json({40.5, 60.25}));
  EXPECT_EQ(j["chrome_sphere"]["radius_px"], 17.0);
  ASSERT_EQ(j["color_checker"]["corners_px"].size(), 4u);
  EXPECT_EQ(j["color_checker"]["corners_px"][2], Json({2.0, 12.0}));
  ASSERT_EQ(j["color_checker"]["patch_linear_rgb"].size(), 24u);
  EXPECT_EQ(j["color_checker"]["patch_linear_rgb"][5][1].get<double>(), ColorCheckerLinearSrgb()[5].y());
}

}  // namespace
}  // namespace glint::proto
