// Tests of core/sim/scene.h: Scene::Check accepts the defaults and every effect at its
// default, and rejects each bad value with an InputError naming the field; EffectNames.
#include "core/sim/scene.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <functional>
#include <limits>
#include <set>
#include <string>

#include "core/util/error.h"

namespace glint {
namespace {

Scene AllEffects() {
  Scene s;
  Effects& e = s.effects;
  e.cast_shadows = CastShadowsEffect{};
  e.specular = SpecularEffect{};
  e.sensor_noise = SensorNoiseEffect{};
  e.quantization = QuantizationEffect{};
  e.saturation = SaturationEffect{};
  e.ambient = AmbientEffect{};
  e.light_falloff = LightFalloffEffect{};
  e.vignetting = VignettingEffect{};
  e.color_cast = ColorCastEffect{};
  e.misalignment = MisalignmentEffect{};
  e.chrome_sphere = ChromeSphereEffect{};
  e.color_checker = ColorCheckerEffect{};
  return s;
}

TEST(SceneCheck, DefaultsAndAllDefaultEffectsPass) {
  EXPECT_NO_THROW(Scene{}.Check());
  EXPECT_NO_THROW(AllEffects().Check());
}

struct BadCase {
  const char* name;            // what is wrong
  const char* message_part;    // a piece the error message must contain
  std::function<void(Scene*)> spoil;
};

class SceneCheckRejects : public ::testing::TestWithParam<BadCase> {};

TEST_P(SceneCheckRejects, WithMessage) {
  Scene s = AllEffects();
  GetParam().spoil(&s);
  try {
    s.Check();
    FAIL() << GetParam().name << ": Check() accepted it";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(GetParam().message_part), std::string::npos)
        << "message: " << e.what();
  }
}

const double kNaN = std::numeric_limits<double>::quiet_NaN();
const double kInf = std::numeric_limits<double>::infinity();

INSTANTIATE_TEST_SUITE_P(
    BadValues, SceneCheckRejects,
    ::testing::Values(
        BadCase{"negative subdivisions", "subdivisions", [](Scene* s) { s->mesh.subdivisions = -1; }},
        BadCase{"too many subdivisions", "subdivisions", [](Scene* s) { s->mesh.subdivisions = 9; }},
        BadCase{"zero radius", "radius", [](Scene* s) { s->mesh.radius = 0; }},
        BadCase{"infinite radius", "radius", [](Scene* s) { s->mesh.radius = kInf; }},
        BadCase{"NaN radius", "radius", [](Scene* s) { s->mesh.radius = kNaN; }},
        BadCase{"bump amplitude 0.5", "bump_amplitude", [](Scene* s) { s->mesh.bump_amplitude = 0.5; }},
        BadCase{"negative bump amplitude", "bump_amplitude", [](Scene* s) { s->mesh.bump_amplitude = -0.1; }},
        BadCase{"negative kd", "scene.material", [](Scene* s) { s->material.uniform.kd = -0.1; }},
        BadCase{"NaN ks", "scene.material", [](Scene* s) { s->material.uniform.ks = kNaN; }},
        BadCase{"negative colour", "scene.material", [](Scene* s) { s->material.uniform.color.y() = -1; }},
        BadCase{"shininess below 1", "shininess", [](Scene* s) { s->material.uniform.shininess = 0.5; }},
        BadCase{"shininess above 10000", "shininess", [](Scene* s) { s->material.uniform.shininess = 2e4; }},
        BadCase{"bad patch", "scene.material.patches",
                [](Scene* s) {
                  s->material.kind = MaterialKind::kPatches;
                  PhongParams p;
                  p.kd = -1;
                  s->material.patches = {p};
                }},
        BadCase{"patches without materials", "patches",
                [](Scene* s) { s->material.kind = MaterialKind::kPatches; }},
        BadCase{"merl without rows", "merl", [](Scene* s) { s->material.kind = MaterialKind::kMerl; }},
        BadCase{"axis 3", "axis", [](Scene* s) { s->material.axis = 3; }},
        BadCase{"axis -1", "axis", [](Scene* s) { s->material.axis = -1; }},
        BadCase{"zero bands", "bands", [](Scene* s) { s->material.bands = 0; }},
        BadCase{"zero light count", "count", [](Scene* s) { s->lights.count = 0; }},
        BadCase{"huge light count", "count", [](Scene* s) { s->lights.count = 10001; }},
        BadCase{"empty light list", "direction",
                [](Scene* s) { s->lights.pattern = LightPattern::kList; }},
        BadCase{"min elevation below 0", "elevation", [](Scene* s) { s->lights.min_elevation_deg = -5; }},
        BadCase{"max elevation above 90", "elevation", [](Scene* s) { s->lights.max_elevation_deg = 95; }},
        BadCase{"min above max", "elevation",
                [](Scene* s) {
                  s->lights.min_elevation_deg = 60;
                  s->lights.max_elevation_deg = 30;
                }},
        BadCase{"zero intensity", "intensity", [](Scene* s) { s->lights.intensity = 0; }},
        BadCase{"negative light colour", "colour", [](Scene* s) { s->lights.color = {1, -1, 1}; }},
        BadCase{"NaN light colour", "colour", [](Scene* s) { s->lights.color = {1, kNaN, 1}; }},
        BadCase{"image too small", "width", [](Scene* s) { s->camera.width = 4; }},
        BadCase{"image too tall", "height", [](Scene* s) { s->camera.height = 9000; }},
        BadCase{"hfov 1", "hfov", [](Scene* s) { s->camera.hfov_deg = 1; }},
        BadCase{"hfov 170", "hfov", [](Scene* s) { s->camera.hfov_deg = 170; }},
        BadCase{"explicit camera without focal length", "camera",
                [](Scene* s) {
                  Camera c;
                  c.width = c.height = 64;
                  s->camera.camera = c;
                }},
        BadCase{"negative read noise", "sensor_noise", [](Scene* s) { s->effects.sensor_noise->read_sigma = -0.01; }},
        BadCase{"negative shot gain", "sensor_noise", [](Scene* s) { s->effects.sensor_noise->shot_gain = -1; }},
        BadCase{"10-bit quantization", "quantization", [](Scene* s) { s->effects.quantization->bits = 10; }},
        BadCase{"zero exposure", "saturation", [](Scene* s) { s->effects.saturation->exposure = 0; }},
        BadCase{"light inside the object", "light_falloff", [](Scene* s) { s->effects.light_falloff->distance = 1.0; }},
        BadCase{"vignetting 1", "vignetting", [](Scene* s) { s->effects.vignetting->strength = 1.0; }},
        BadCase{"negative vignetting", "vignetting", [](Scene* s) { s->effects.vignetting->strength = -0.1; }},
        BadCase{"zero colour cast", "color_cast", [](Scene* s) { s->effects.color_cast->rgb = {1, 0, 1}; }},
        BadCase{"NaN colour cast", "color_cast", [](Scene* s) { s->effects.color_cast->rgb = {1, kNaN, 1}; }},
        BadCase{"negative ambient", "ambient", [](Scene* s) { s->effects.ambient->rgb = {0.1, -0.1, 0.1}; }},
        BadCase{"negative misalignment", "misalignment", [](Scene* s) { s->effects.misalignment->rotation_deg = -1; }},
        BadCase{"negative chrome radius", "chrome_sphere", [](Scene* s) { s->effects.chrome_sphere->radius = -1; }},
        BadCase{"zero lamp size", "chrome_sphere",
                [](Scene* s) { s->effects.chrome_sphere->light_angular_radius_deg = 0; }},
        BadCase{"negative chart width", "color_checker", [](Scene* s) { s->effects.color_checker->width = -1; }}),
    [](const ::testing::TestParamInfo<BadCase>& info) {
      std::string n = info.param.name;
      for (char& c : n)
        if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
      return n;
    });

TEST(SceneCheck, ListPatternIgnoresCount) {
  Scene s;
  s.lights.pattern = LightPattern::kList;
  s.lights.directions = {Eigen::Vector3d::UnitZ()};
  s.lights.count = 0;
  EXPECT_NO_THROW(s.Check());
}

TEST(EffectNames, TwelveDistinctNamesCoveringEveryEffect) {
  const auto& names = EffectNames();
  EXPECT_EQ(names.size(), 12u);
  EXPECT_EQ(std::set<std::string>(names.begin(), names.end()).size(), names.size());
  for (const char* n : {"cast_shadows", "specular", "sensor_noise", "quantization", "saturation", "ambient",
                        "light_falloff", "vignetting", "color_cast", "misalignment", "chrome_sphere",
                        "color_checker"})
    EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
  // Sensor-side effects come after the scene-side ones (application order).
  auto pos = [&](const char* n) { return std::find(names.begin(), names.end(), n) - names.begin(); };
  EXPECT_LT(pos("specular"), pos("sensor_noise"));
  EXPECT_LT(pos("sensor_noise"), pos("quantization"));
}

}  // namespace
}  // namespace glint
