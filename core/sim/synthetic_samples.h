#pragma once
// Vertex-photo samples drawn straight from the Phong model (no mesh, no rendering):
// large, cheap inputs for benchmarks and backend parity at scale.
#include <cstdint>
#include <vector>

#include "core/fit/samples.h"
#include "core/fit/vertex_model.h"
#include "core/model/phong.h"

namespace glint {

struct SyntheticSamples {
  VertexGeometry geometry;            // normals on the camera-facing hemisphere, E = +z
  std::vector<PhotoSamples> photos;   // spiral lights, 1% noise, unusable where N.L <= 0
  std::vector<PhongParams> truth;
};

SyntheticSamples MakeSyntheticSamples(int num_vertices, int num_photos, uint64_t seed);
// Its geometry and truth alone (no photos), and its photo p of num_photos: one at a
// time, for benchmarks that must not hold every photo's float samples at once.
SyntheticSamples MakeSyntheticScene(int num_vertices, uint64_t seed);
// A warm start near the truth, as after an earlier photo: ks 0.8x and shininess 1.2x
// the truth's, the albedo the truth's.
std::vector<VertexModel> NearbyWarmStart(const SyntheticSamples& scene);
PhotoSamples MakeSyntheticPhoto(const SyntheticSamples& scene, int p, int num_photos, uint64_t seed);

}  // namespace glint
