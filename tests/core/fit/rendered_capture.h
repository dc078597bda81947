#pragma once
// Photos of a uniform Phong sphere rendered with core/render, for the tests of the
// Fitter and of the live fit.
#include <cmath>
#include <string>
#include <vector>

#include "core/camera/camera.h"
#include "core/lights/lights.h"
#include "core/mesh/mesh.h"
#include "core/photo/photo.h"
#include "core/render/renderer.h"
#include "tests/core/fit/synthetic_samples.h"
#include "tests/core/test_helpers.h"

namespace glint::testing {

struct RenderedCapture {
  Mesh mesh;
  Camera camera;
  std::vector<Photo> photos;
  std::vector<LightSpec> lights;
};

// A linear float photo with every pixel usable.
inline Photo PhotoOf(const cv::Mat& rgb) {
  Photo p;
  p.rgb = rgb;
  p.unusable = cv::Mat::zeros(rgb.rows, rgb.cols, CV_8U);
  p.bit_depth = 32;
  p.encoding = PhotoEncoding::kLinear;
  return p;
}

// An icosphere (3 subdivisions: 642 vertices) of one material seen by a 64x64 camera,
// under `num_lights` lights spread over a `cone_deg` cone around the view axis (a
// sunflower pattern, dense enough that front vertices see the highlight in several
// photos). No cast shadows (a convex sphere casts none).
inline RenderedCapture RenderSphereCapture(const PhongParams& truth, int num_lights, double cone_deg) {
  RenderedCapture c;
  c.mesh = MakeIcosphere(3);
  c.camera = LookAtCamera({0, 0, 4}, {0, 0, 0}, {0, 1, 0}, 64, 64, 40);
  const std::vector<PhongParams> params(c.mesh.NumVertices(), truth);
  RenderOptions ro;
  ro.cast_shadows = false;
  for (int i = 0; i < num_lights; ++i) {
    LightSpec l;
    l.photo_path = "sphere_" + std::to_string(i) + ".png";
    l.dir_rti = AroundAxis(Eigen::Vector3d::UnitZ(), cone_deg * std::sqrt((i + 0.5) / num_lights), 137.508 * i);
    c.lights.push_back(l);
    c.photos.push_back(PhotoOf(RenderPhong(c.mesh, params, c.camera, l, ro)));
  }
  return c;
}

}  // namespace glint::testing
