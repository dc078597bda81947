#include "core/align/align_render.h"

#include <algorithm>
#include <cmath>

#include "core/render/raster.h"
#include "core/render/renderer.h"
#include "core/render/shadow_map.h"
#include "core/util/error.h"
#include "core/util/parallel.h"

namespace glint {

int AlignRender::CoveredCount() const { return static_cast<int>(std::count(covered.begin(), covered.end(), 1)); }

Camera ResizedCamera(const Camera& camera, int width, int height) {
  Camera c = camera;
  c.width = width;
  c.height = height;
  const double sx = static_cast<double>(width) / camera.width, sy = static_cast<double>(height) / camera.height;
  c.fx = camera.fx * sx;
  c.fy = camera.fy * sy;
  // Pixel centres: original pixel edge at -0.5 maps to -0.5.
  c.cx = (camera.cx + 0.5) * sx - 0.5;
  c.cy = (camera.cy + 0.5) * sy - 0.5;
  return c;
}

Camera SupersampledCamera(const Camera& camera, int supersample) {
  return ResizedCamera(camera, camera.width * supersample, camera.height * supersample);
}

void AmbientOcclusionOptions::Check() const {
  GLINT_CHECK_INPUT(directions >= 1, "ambient occlusion: directions must be >= 1");
  GLINT_CHECK_INPUT(resolution >= 16, "ambient occlusion: resolution must be >= 16");
}

std::vector<float> VertexAmbientOcclusion(const Mesh& mesh, const AmbientOcclusionOptions& options) {
  options.Check();
  const int n = mesh.NumVertices();
  std::vector<double> lit(n, 0.0), open(n, 0.0);
  ShadowMapOptions so;
  so.resolution = options.resolution;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int k = 0; k < options.directions; ++k) {
    const double z = 1.0 - (2.0 * k + 1.0) / options.directions;
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const Eigen::Vector3d dir(r * std::cos(golden * k), r * std::sin(golden * k), z);
    const ShadowMap sm(mesh, dir, so);
    ParallelFor(n, [&](std::size_t a, std::size_t b) {
      for (std::size_t i = a; i < b; ++i) {
        if (!mesh.valid.empty() && !mesh.valid[i]) continue;
        const double c = mesh.normals[i].cast<double>().dot(dir);
        if (!(c > 0)) continue;
        open[i] += c;
        if (!sm.Occluded(mesh.positions[i].cast<double>(), c)) lit[i] += c;
      }
    });
  }
  std::vector<float> ao(n, 0.0f);
  for (int i = 0; i < n; ++i) ao[i] = open[i] > 0 ? static_cast<float>(lit[i] / open[i]) : 0.0f;
  return ao;
}

namespace {

class CpuAlignRenderer : public AlignRenderer {
 public:
  CpuAlignRenderer(const Mesh& mesh, const std::vector<float>& occlusion) : mesh_(mesh), occlusion_(occlusion) {
    GLINT_CHECK(static_cast<int>(occlusion.size()) == mesh.NumVertices());
  }
  std::string Name() const override { return "cpu"; }

  AlignRender Render(const Camera& camera, int supersample) override {
    const Camera rc = SupersampledCamera(camera, supersample);
    const GBuffer g = RenderCameraGBuffer(mesh_, rc);
    AlignRender out;
    out.width = rc.width;
    out.height = rc.height;
    out.supersample = supersample;
    const std::size_t np = static_cast<std::size_t>(rc.width) * rc.height;
    out.normal_cam.assign(np, Eigen::Vector3f::Zero());
    out.occlusion.assign(np, 0.0f);
    out.covered.assign(np, 0);
    const Eigen::Matrix3f r = rc.RotationCamFromWorld().cast<float>();
    ParallelFor(np, [&](std::size_t a, std::size_t b) {
      for (std::size_t i = a; i < b; ++i) {
        const int fi = g.face[i];
        if (fi < 0) continue;
        const Eigen::Vector3i& f = mesh_.faces[fi];
        const Eigen::Vector2f w12 = g.bary[i];
        const float w[3] = {1.0f - w12.x() - w12.y(), w12.x(), w12.y()};
        Eigen::Vector3f n = Eigen::Vector3f::Zero();
        float ao = 0;
        for (int k = 0; k < 3; ++k) {
          n += w[k] * mesh_.normals[f[k]];
          ao += w[k] * occlusion_[f[k]];
        }
        const float len = n.norm();
        if (!(len > 1e-12f)) continue;
        out.normal_cam[i] = r * (n / len);
        out.occlusion[i] = std::clamp(ao, 0.0f, 1.0f);
        out.covered[i] = 1;
      }
    }, 4096);
    return out;
  }

 private:
  const Mesh& mesh_;
  const std::vector<float>& occlusion_;
};

}  // namespace

std::unique_ptr<AlignRenderer> MakeCpuAlignRenderer(const Mesh& mesh, const std::vector<float>& vertex_occlusion) {
  return std::make_unique<CpuAlignRenderer>(mesh, vertex_occlusion);
}

}  // namespace glint
