#include "core/sim/scene.h"

#include <cmath>

#include "core/util/error.h"

namespace glint {

const std::vector<std::string>& EffectNames() {
  static const std::vector<std::string> names = {
      "cast_shadows", "specular",   "ambient",      "light_falloff", "misalignment", "chrome_sphere",
      "color_checker", "vignetting", "color_cast",  "sensor_noise",  "saturation",   "quantization"};
  return names;
}

void Scene::Check() const {
  GLINT_CHECK_INPUT(mesh.subdivisions >= 0 && mesh.subdivisions <= 8, "scene.mesh.subdivisions must be in 0..8");
  GLINT_CHECK_INPUT(mesh.radius > 0 && std::isfinite(mesh.radius), "scene.mesh.radius must be positive");
  GLINT_CHECK_INPUT(mesh.bump_amplitude >= 0 && mesh.bump_amplitude < 0.5, "scene.mesh.bump_amplitude must be in [0, 0.5)");
  auto check_params = [](const PhongParams& p, const char* what) {
    GLINT_CHECK_INPUT(p.kd >= 0 && p.ks >= 0 && std::isfinite(p.kd) && std::isfinite(p.ks) && p.color.allFinite() &&
                          (p.color.array() >= 0).all() && p.shininess >= kMinShininess && p.shininess <= kMaxShininess,
                      what << ": kd, ks, colour must be >= 0 and shininess in [1, 10000]");
  };
  check_params(material.uniform, "scene.material");
  for (const auto& p : material.patches) check_params(p, "scene.material.patches");
  GLINT_CHECK_INPUT(material.kind != MaterialKind::kPatches || !material.patches.empty(),
                    "scene.material: patches needs at least one material");
  GLINT_CHECK_INPUT(material.kind != MaterialKind::kMerl || !material.merl_rows.empty(),
                    "scene.material: merl needs at least one row");
  GLINT_CHECK_INPUT(material.axis >= 0 && material.axis <= 2, "scene.material.axis must be x, y or z");
  GLINT_CHECK_INPUT(material.bands >= 1 && material.bands <= 1000, "scene.material.bands must be in 1..1000");
  GLINT_CHECK_INPUT((lights.count >= 1 && lights.count <= 10000) || lights.pattern == LightPattern::kList,
                    "scene.lights.count must be in 1..10000");
  GLINT_CHECK_INPUT(lights.pattern != LightPattern::kList || !lights.directions.empty(),
                    "scene.lights: a list needs at least one direction");
  GLINT_CHECK_INPUT(lights.min_elevation_deg >= 0 && lights.max_elevation_deg <= 90 &&
                        lights.min_elevation_deg < lights.max_elevation_deg,
                    "scene.lights: elevations must satisfy 0 <= min < max <= 90");
  GLINT_CHECK_INPUT(lights.intensity > 0 && lights.color.allFinite() && (lights.color.array() >= 0).all(),
                    "scene.lights: intensity must be positive and colour non-negative");
  GLINT_CHECK_INPUT(camera.width >= 8 && camera.height >= 8 && camera.width <= 8192 && camera.height <= 8192,
                    "scene.camera: width and height must be in 8..8192");
  GLINT_CHECK_INPUT(camera.hfov_deg > 1 && camera.hfov_deg < 170, "scene.camera.hfov_deg must be in (1, 170)");
  if (camera.camera) camera.camera->Check();
  const Effects& e = effects;
  if (e.sensor_noise)
    GLINT_CHECK_INPUT(e.sensor_noise->read_sigma >= 0 && e.sensor_noise->shot_gain >= 0,
                      "effects.sensor_noise: read_sigma and shot_gain must be >= 0");
  if (e.quantization)
    GLINT_CHECK_INPUT(e.quantization->bits == 8 || e.quantization->bits == 12 || e.quantization->bits == 16,
                      "effects.quantization.bits must be 8, 12 or 16");
  if (e.saturation) GLINT_CHECK_INPUT(e.saturation->exposure > 0, "effects.saturation.exposure must be positive");
  if (e.light_falloff) GLINT_CHECK_INPUT(e.light_falloff->distance > 1.0, "effects.light_falloff.distance must be > 1");
  if (e.vignetting)
    GLINT_CHECK_INPUT(e.vignetting->strength >= 0 && e.vignetting->strength < 1, "effects.vignetting.strength must be in [0, 1)");
  if (e.color_cast)
    GLINT_CHECK_INPUT(e.color_cast->rgb.allFinite() && (e.color_cast->rgb.array() > 0).all(),
                      "effects.color_cast.rgb must be positive");
  if (e.ambient) GLINT_CHECK_INPUT((e.ambient->rgb.array() >= 0).all(), "effects.ambient.rgb must be >= 0");
  if (e.misalignment)
    GLINT_CHECK_INPUT(e.misalignment->rotation_deg >= 0 && e.misalignment->translation >= 0,
                      "effects.misalignment: amounts must be >= 0");
  if (e.chrome_sphere)
    GLINT_CHECK_INPUT(e.chrome_sphere->radius >= 0 && e.chrome_sphere->light_angular_radius_deg > 0,
                      "effects.chrome_sphere: radius >= 0 and light_angular_radius_deg > 0");
  if (e.color_checker) GLINT_CHECK_INPUT(e.color_checker->width >= 0, "effects.color_checker.width must be >= 0");
}

}  // namespace glint
