#pragma once
// The simulated scenes every fit backend is held to the double reference on (the GL
// and vectorised CPU parity tests): a patched sphere and its hard cases.
#include <string>
#include <vector>

#include "core/sim/scene.h"

namespace glint::testing {

struct ParityCase {
  const char* name;
  Scene scene;
};

// A sphere with three material bands (shiny, dull, pure diffuse), 24 lights, cast
// shadows and 1% noise.
inline Scene ParityBaseScene() {
  Scene s;
  s.seed = 3;
  s.mesh.builtin = BuiltinMesh::kSphere;
  s.mesh.subdivisions = 4;
  s.material.kind = MaterialKind::kPatches;
  s.material.axis = 0;
  s.material.bands = 3;
  s.material.patches = {PhongParams::FromAlbedo({0.6, 0.35, 0.2}, 0.35, 50),
                        PhongParams::FromAlbedo({0.2, 0.35, 0.5}, 0.2, 12),
                        PhongParams::FromAlbedo({0.5, 0.5, 0.5}, 0.0, 1)};
  s.camera.width = s.camera.height = 200;
  s.lights.count = 24;
  s.effects.cast_shadows = CastShadowsEffect{};
  s.effects.specular = SpecularEffect{};
  s.effects.sensor_noise = SensorNoiseEffect{0.01, 0.0};
  return s;
}

// The cases named in `names` (all when empty), in this order: sphere, bumpy_shadowed,
// concave_shadowed, saturated, grazing, pure_diffuse, heavy_noise, two_photos,
// black_mirrorish.
inline std::vector<ParityCase> ParityCases(const std::vector<std::string>& names = {}) {
  std::vector<ParityCase> all;
  all.push_back({"sphere", ParityBaseScene()});
  Scene bumpy = ParityBaseScene();
  bumpy.mesh.builtin = BuiltinMesh::kBumpySphere;  // cast shadows, varied normals
  all.push_back({"bumpy_shadowed", bumpy});
  Scene concave = ParityBaseScene();
  concave.mesh.builtin = BuiltinMesh::kConcave;  // deep cast shadows
  concave.mesh.subdivisions = 3;
  all.push_back({"concave_shadowed", concave});
  Scene sat = ParityBaseScene();
  sat.effects.saturation = SaturationEffect{2.5};  // saturated highlights
  all.push_back({"saturated", sat});
  Scene grazing = ParityBaseScene();
  grazing.lights.min_elevation_deg = 2;  // many lights near the horizon: grazing samples
  grazing.lights.max_elevation_deg = 20;
  all.push_back({"grazing", grazing});
  Scene diffuse = ParityBaseScene();
  diffuse.effects.specular.reset();  // pure diffuse: ks = 0 everywhere
  all.push_back({"pure_diffuse", diffuse});
  Scene noisy = ParityBaseScene();
  noisy.effects.sensor_noise = SensorNoiseEffect{0.08, 0.0};  // heavy noise
  all.push_back({"heavy_noise", noisy});
  Scene few = ParityBaseScene();
  few.lights.count = 2;  // two photos
  all.push_back({"two_photos", few});
  Scene black = ParityBaseScene();
  black.material.kind = MaterialKind::kUniform;
  black.material.uniform = PhongParams::FromAlbedo({0, 0, 0}, 0.5, 200);  // black albedo, pure lobe
  all.push_back({"black_mirrorish", black});
  if (names.empty()) return all;
  std::vector<ParityCase> picked;
  for (const std::string& n : names)
    for (const ParityCase& c : all)
      if (n == c.name) picked.push_back(c);
  return picked;
}

}  // namespace glint::testing
