#pragma once
// The simulated near-lamp capture the near-lamp tests share (tests/core/fit/
// near_lamp_test.cc, tests/core/gpu/gl_fitter_test.cc and gl_sampler_test.cc): a unit
// sphere under point lamps on a dome of radius 2.5 around it, so the falloff across
// the sphere runs from (2.5 / 1.5)^2 = 2.8 to (2.5 / 3.5)^2 = 0.5 and each lamp's
// direction spreads by up to 2 asin(1 / 2.5) = 47 degrees over the sphere.
#include "core/model/phong.h"
#include "core/sim/scene.h"

namespace glint::testing {

inline const PhongParams kNearLampTruth = PhongParams::FromAlbedo({0.6, 0.45, 0.3}, 0.3, 40.0);

inline Scene NearLampScene(int lamps = 40) {
  Scene s;
  s.seed = 5;
  s.mesh.builtin = BuiltinMesh::kSphere;
  s.mesh.subdivisions = 3;
  s.material.uniform = kNearLampTruth;
  s.camera.width = s.camera.height = 128;
  s.lights.count = lamps;
  s.lights.min_elevation_deg = 20;
  s.effects.specular = SpecularEffect{};
  s.effects.sensor_noise = SensorNoiseEffect{0.003, 0.0};
  s.effects.light_falloff = LightFalloffEffect{2.5};
  return s;
}

// The parity tests' version: 120 lamps at a third of the intensity (so that the
// highlights nearest the lamps, up to 2.8 times brighter than at the centre, do not
// clip), a finer sphere (2562 vertices) and a 200 x 200 camera: the lobe is fitted at
// many vertices.
inline Scene NearLampParityScene() {
  Scene s = NearLampScene(120);
  s.lights.intensity = 1.0 / 3.0;
  s.mesh.subdivisions = 4;
  s.camera.width = s.camera.height = 200;
  return s;
}

}  // namespace glint::testing
