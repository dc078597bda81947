#include "core/sim/synthetic_samples.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "core/util/parallel.h"

namespace glint {
namespace {

// Calls fn(rng, begin, end) over [0, n) in fixed blocks of vertices, each with its own
// random stream (stream_seed + the block's first vertex), over the threads: the same
// values whatever the thread count or how ParallelFor splits the work.
template <typename Fn>
void ForEachSeededBlock(std::size_t n, uint64_t stream_seed, const Fn& fn) {
  constexpr std::size_t kBlock = 4096;
  ParallelFor((n + kBlock - 1) / kBlock, [&](std::size_t kb, std::size_t ke) {
    for (std::size_t k = kb; k < ke; ++k) {
      std::mt19937_64 rng(stream_seed + k * kBlock);
      fn(rng, k * kBlock, std::min(n, (k + 1) * kBlock));
    }
  }, 1);
}

}  // namespace

SyntheticSamples MakeSyntheticSamples(int num_vertices, int num_photos, uint64_t seed) {
  SyntheticSamples s = MakeSyntheticScene(num_vertices, seed);
  s.photos.resize(num_photos);
  for (int p = 0; p < num_photos; ++p) s.photos[p] = MakeSyntheticPhoto(s, p, num_photos, seed);
  return s;
}

SyntheticSamples MakeSyntheticScene(int num_vertices, uint64_t seed) {
  SyntheticSamples s;
  const std::size_t n = static_cast<std::size_t>(num_vertices);
  VertexGeometry& g = s.geometry;
  g.normal_world.resize(n);
  g.view_dir_world.assign(n, Eigen::Vector3d::UnitZ());
  g.pixel.assign(n, Eigen::Vector2d::Zero());
  g.visible.assign(n, 1);
  s.truth.resize(n);
  ForEachSeededBlock(n, seed * 1315423911ULL, [&](std::mt19937_64& rng, std::size_t b, std::size_t e) {
    std::uniform_real_distribution<double> u(0, 1);
    for (std::size_t v = b; v < e; ++v) {
      const double z = 0.3 + 0.7 * u(rng), phi = 2 * M_PI * u(rng), r = std::sqrt(1 - z * z);
      g.normal_world[v] = Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), z);
      s.truth[v] = PhongParams::FromAlbedo(Eigen::Vector3d(0.2 + 0.5 * u(rng), 0.2 + 0.5 * u(rng), 0.2 + 0.5 * u(rng)),
                                           0.05 + 0.4 * u(rng), std::exp(std::log(5.0) + u(rng) * std::log(40.0)));
    }
  });
  return s;
}

PhotoSamples MakeSyntheticPhoto(const SyntheticSamples& s, int p, int num_photos, uint64_t seed) {
  const std::size_t n = s.truth.size();
  const VertexGeometry& g = s.geometry;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  PhotoSamples ps;
  {
    const double z = 1.0 - 0.85 * (p + 0.5) / num_photos, r = std::sqrt(1 - z * z);
    ps.light_dir_world = Eigen::Vector3d(r * std::cos(golden * p), r * std::sin(golden * p), z);
    ps.light_rgb = Eigen::Vector3d::Ones();
    ps.rgb.resize(n);
    ps.flags.resize(n);
    ForEachSeededBlock(n, seed * 2654435761ULL + p * 7919ULL, [&](std::mt19937_64& rng, std::size_t b, std::size_t e) {
      std::normal_distribution<float> noise(0.f, 0.01f);
      for (std::size_t v = b; v < e; ++v) {
        const Eigen::Vector3d rgb = PhongRadiance(s.truth[v], g.normal_world[v], ps.light_dir_world,
                                                  g.view_dir_world[v], ps.light_rgb);
        const bool lit = g.normal_world[v].dot(ps.light_dir_world) > 0.1;
        ps.flags[v] = lit ? 0 : kSampleShadowed;
        ps.rgb[v] = lit ? Eigen::Vector3f(rgb.cast<float>() + Eigen::Vector3f(noise(rng), noise(rng), noise(rng)))
                        : Eigen::Vector3f::Zero();
      }
    });
  }
  return ps;
}

std::vector<VertexModel> NearbyWarmStart(const SyntheticSamples& scene) {
  std::vector<VertexModel> warm(scene.truth.size());
  for (std::size_t v = 0; v < warm.size(); ++v) {
    warm[v].params = scene.truth[v];
    warm[v].params.ks *= 0.8;
    warm[v].params.shininess *= 1.2;
  }
  return warm;
}

}  // namespace glint
