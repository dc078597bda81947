#pragma once
// Small simulated sessions for the planner tests.
#include <memory>
#include <vector>

#include "core/fit/fitter.h"
#include "core/photo/photo.h"
#include "core/sim/simulator.h"

namespace glint::testing_plan {

inline Scene SmallScene(BuiltinMesh mesh, int subdivisions, int size) {
  Scene s;
  s.seed = 5;
  s.mesh.builtin = mesh;
  s.mesh.subdivisions = subdivisions;
  s.material.kind = MaterialKind::kUniform;
  s.material.uniform = PhongParams::FromAlbedo({0.6, 0.5, 0.4}, 0.3, 30);
  s.camera.width = s.camera.height = size;
  s.effects.cast_shadows = CastShadowsEffect{};
  s.effects.specular = SpecularEffect{};
  s.effects.sensor_noise = SensorNoiseEffect{0.005, 0.0};
  return s;
}

// A fitter fed with photos of the scene under `lights_rti`.
inline std::unique_ptr<Fitter> Session(const CaptureRenderer& r, const std::vector<Eigen::Vector3d>& lights_rti) {
  auto f = std::make_unique<Fitter>(r.Capture().mesh, r.Capture().camera, FitterOptions{});
  for (std::size_t i = 0; i < lights_rti.size(); ++i) {
    const SimulatedPhoto p = r.Render(lights_rti[i], static_cast<int>(i));
    f->AddSamples(f->SamplePhotoOnly(PhotoFromImage(p.image, PhotoOptions{}, p.light.photo_path), p.light));
  }
  f->FitAll();
  return f;
}

}  // namespace glint::testing_plan
