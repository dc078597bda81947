#pragma once
// Scenes of the shared-lobe tests (tests/core/fit/shared_lobes_test.cc and the GL parity
// test tests/core/gpu/gl_shared_lobes_test.cc): spheres rendered by core/render with a known
// per-vertex truth, and the fits they are compared through.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/fit/fitter.h"
#include "core/render/renderer.h"
#include "tests/core/fit/rendered_capture.h"
#include "tests/core/test_helpers.h"

namespace glint::testing {

// A sphere (4 subdivisions: 2562 vertices) seen by a 128x128 camera, rendered by
// core/render with per-vertex truth under `num_lights` lights over a 60 degree cone,
// with Gaussian noise of `noise` (linear radiance) added to every pixel.
struct SharedCapture : RenderedCapture {
  std::vector<PhongParams> truth;  // per vertex
};

// Fine enough that a shininess-500 lobe spans several pixels (the sampler reads 2x2).
inline constexpr int kImageSize = 512;

inline SharedCapture RenderCapture(const std::function<PhongParams(const Eigen::Vector3f& position)>& material, int num_lights,
                      double noise, uint64_t seed, int image_size = kImageSize) {
  SharedCapture c;
  c.mesh = testing::MakeIcosphere(4);
  c.camera = LookAtCamera({0, 0, 4}, {0, 0, 0}, {0, 1, 0}, image_size, image_size, 40);
  for (const auto& p : c.mesh.positions) c.truth.push_back(material(p));
  RenderOptions ro;
  ro.cast_shadows = false;
  cv::RNG rng(seed);
  for (int i = 0; i < num_lights; ++i) {
    LightSpec l;
    l.photo_path = "p" + std::to_string(i) + ".png";
    l.dir_rti = AroundAxis(Eigen::Vector3d::UnitZ(), 60.0 * std::sqrt((i + 0.5) / num_lights), 137.508 * i);
    c.lights.push_back(l);
    cv::Mat img = RenderPhong(c.mesh, c.truth, c.camera, l, ro);
    cv::Mat n(img.size(), img.type());
    rng.fill(n, cv::RNG::NORMAL, 0.0, noise);
    img += n;
    c.photos.push_back(PhotoOf(img));
  }
  return c;
}

inline FitterOptions Options(ReflectanceModel model) {
  FitterOptions o;
  o.sampler.cast_shadows = false;
  o.model = model;
  return o;
}

inline Fitter FitAll(const SharedCapture& c, ReflectanceModel model) {
  Fitter f(c.mesh, c.camera, Options(model));
  for (std::size_t i = 0; i < c.photos.size(); ++i) f.AddSamples(f.SamplePhotoOnly(c.photos[i], c.lights[i]));
  f.FitAll();
  return f;
}

// Visible vertices with some usable samples: what the photos cover.
inline std::vector<int> Covered(const Fitter& f) {
  std::vector<int> out;
  for (int v = 0; v < f.GetMesh().NumVertices(); ++v)
    if (f.Geometry().visible[v] && f.PerVertexModel()[v].num_usable >= 3) out.push_back(v);
  return out;
}

// How far a fit over another backend agrees with the reference on what the photos cover: the
// materials (each shininess within 2% and ks within 0.01, expected of the caller) and the covered
// vertices with the same class, ks within 0.01 + 2% and albedo within 0.01.
struct BackendAgreement {
  int compared = 0;  // covered vertices of the reference
  int agree = 0;     // of them, those that agree
};

inline BackendAgreement AgreeOnCovered(const Fitter& other, const Fitter& ref) {
  BackendAgreement a;
  for (int v : Covered(ref)) {
    const VertexModel &x = other.Model()[v], &y = ref.Model()[v];
    ++a.compared;
    a.agree += x.coverage == y.coverage && std::abs(x.params.ks - y.params.ks) <= 0.01 + 0.02 * y.params.ks &&
               (x.params.Albedo() - y.params.Albedo()).norm() < 0.01;
  }
  return a;
}

// The same materials, each shininess within 2% and ks within 0.01.
inline void ExpectMaterialsAgree(const Fitter& other, const Fitter& ref) {
  ASSERT_EQ(other.SharedFit().materials.size(), ref.SharedFit().materials.size());
  for (std::size_t k = 0; k < ref.SharedFit().materials.size(); ++k) {
    const SharedMaterial &x = other.SharedFit().materials[k], &y = ref.SharedFit().materials[k];
    EXPECT_NEAR(std::log(x.shininess), std::log(y.shininess), 0.02) << "material " << k;
    EXPECT_NEAR(x.ks, y.ks, 0.01) << "material " << k;
  }
}

// The shared fit of every photo of `c` over `backend`.
inline Fitter FitAllOver(const SharedCapture& c, FitBackend* backend) {
  Fitter f(c.mesh, c.camera, Options(ReflectanceModel::kShared));
  f.SetBackend(backend);
  for (std::size_t i = 0; i < c.photos.size(); ++i) f.AddSamples(f.SamplePhotoOnly(c.photos[i], c.lights[i]));
  f.FitAll();
  return f;
}

}  // namespace glint::testing
