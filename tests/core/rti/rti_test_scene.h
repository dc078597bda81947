#pragma once
// A simulated flat RTI capture with a known answer, for the core/rti tests: core/sim's
// concave relief (a plane with a deep pit and a tall wall that cast shadows) under a
// spiral of distant lights, rendered by core/render through an orthographic camera
// from straight above, so photo pixel (x, y) is grid cell (x, y). The truth normal of
// each pixel is the mesh normal interpolated at the pixel centre.
#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <random>
#include <vector>

#include "core/camera/camera.h"
#include "core/photo/photo.h"
#include "core/render/renderer.h"
#include "core/rti/rti_stack.h"
#include "core/sim/builtin_meshes.h"
#include "core/sim/simulator.h"

namespace glint::testing {

struct RtiSceneSpec {
  int size = 48;                  // image width = height, pixels
  int num_lights = 24;            // spiral, elevation >= min_elevation_deg
  double min_elevation_deg = 25;
  PhongParams material = PhongParams::FromAlbedo(Eigen::Vector3d(0.6, 0.45, 0.3), 0.0, 1.0);
  bool cast_shadows = true;
  double noise_sigma = 0.0;       // Gaussian, linear units
  double relief_scale = 1.0;      // heights of the relief times this (0.3: gentler slopes)
  uint64_t seed = 5;
};

struct RtiScene {
  std::vector<Photo> photos;
  std::vector<LightSpec> lights;
  cv::Mat mask;                    // CV_8U, 255 where the relief is seen (eroded by one pixel)
  cv::Mat truth_normals;           // CV_32FC3, RTI frame (x right, y up, z to the camera)
};

inline RtiScene MakeRtiScene(const RtiSceneSpec& spec) {
  Mesh mesh = MakeConcaveRelief(96, 1.0);
  for (auto& p : mesh.positions) p.z() *= static_cast<float>(spec.relief_scale);
  ComputeVertexNormals(&mesh);
  Camera cam;
  cam.model = CameraModel::kOrthographic;
  cam.width = cam.height = spec.size;
  cam.pixels_per_unit = (spec.size - 4) / 2.0;  // the relief spans [-1, 1]^2: a 2-pixel border
  cam.cx = cam.cy = (spec.size - 1) / 2.0;
  cam.cam_from_world = Eigen::Matrix4d::Identity();
  cam.cam_from_world(1, 1) = -1;
  cam.cam_from_world(2, 2) = -1;
  cam.cam_from_world(2, 3) = 10;
  const std::vector<PhongParams> params(mesh.NumVertices(), spec.material);
  LightsSpec ls;
  ls.pattern = LightPattern::kSpiral;
  ls.count = spec.num_lights;
  ls.min_elevation_deg = spec.min_elevation_deg;
  RenderOptions ro;
  ro.cast_shadows = spec.cast_shadows;
  ro.specular = spec.material.ks > 0;
  std::mt19937_64 rng(spec.seed);
  std::normal_distribution<float> noise(0.f, static_cast<float>(spec.noise_sigma));
  RtiScene scene;
  GBuffer gb;
  for (const Eigen::Vector3d& d : SceneLightDirections(ls, spec.seed)) {
    LightSpec light;
    light.dir_rti = d.normalized();
    light.photo_path = "sim/" + std::to_string(scene.lights.size()) + ".png";
    Photo photo;
    photo.rgb = RenderPhong(mesh, params, cam, light, ro, &gb);
    photo.unusable = cv::Mat::zeros(spec.size, spec.size, CV_8U);
    photo.bit_depth = 32;
    photo.encoding = PhotoEncoding::kLinear;
    for (int y = 0; y < spec.size; ++y)
      for (int x = 0; x < spec.size; ++x) {
        cv::Vec3f& v = photo.rgb.at<cv::Vec3f>(y, x);
        for (int c = 0; c < 3; ++c) {
          if (spec.noise_sigma > 0) v[c] += noise(rng);
          if (v[c] >= 0.995f) photo.unusable.at<uint8_t>(y, x) |= kPixelSaturated;
          v[c] = std::clamp(v[c], 0.f, 1.f);
        }
      }
    scene.photos.push_back(photo);
    scene.lights.push_back(light);
  }
  scene.mask = cv::Mat::zeros(spec.size, spec.size, CV_8U);
  scene.truth_normals = cv::Mat(spec.size, spec.size, CV_32FC3, cv::Scalar::all(0));
  for (int y = 1; y + 1 < spec.size; ++y)
    for (int x = 1; x + 1 < spec.size; ++x) {
      bool inside = true;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) inside = inside && gb.Covered(x + dx, y + dy);
      if (!inside) continue;
      const Eigen::Vector3i f = mesh.faces[gb.FaceAt(x, y)];
      const Eigen::Vector2f b = gb.bary[static_cast<std::size_t>(y) * spec.size + x];
      const Eigen::Vector3f n =
          ((1 - b.x() - b.y()) * mesh.normals[f[0]] + b.x() * mesh.normals[f[1]] + b.y() * mesh.normals[f[2]])
              .normalized();
      scene.mask.at<uint8_t>(y, x) = 255;
      scene.truth_normals.at<cv::Vec3f>(y, x) = cv::Vec3f(n.x(), n.y(), n.z());
    }
  return scene;
}

}  // namespace glint::testing
