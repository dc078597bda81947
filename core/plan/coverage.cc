#include "core/plan/coverage.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "core/render/renderer.h"
#include "core/util/error.h"
#include "core/util/parallel.h"

namespace glint {

std::vector<double> VertexAreas(const Mesh& mesh) {
  std::vector<double> a(mesh.NumVertices(), 0.0);
  for (const auto& f : mesh.faces) {
    const Eigen::Vector3d p0 = mesh.positions[f[0]].cast<double>();
    const double area =
        0.5 * (mesh.positions[f[1]].cast<double>() - p0).cross(mesh.positions[f[2]].cast<double>() - p0).norm();
    if (!std::isfinite(area)) continue;
    for (int k = 0; k < 3; ++k) a[f[k]] += area / 3.0;
  }
  return a;
}

double UncertaintyScore(const VertexModel& m, const FitOptions& o) {
  auto term = [](double sigma, double threshold) {
    const double r = sigma / threshold;
    return std::isfinite(r) ? std::min(1.0, r * r) : 1.0;
  };
  const Eigen::Vector3d a = m.params.Albedo();
  double albedo = 0;
  for (int c = 0; c < 3; ++c)
    albedo = std::max(albedo, term(m.albedo_sigma[c], o.determined_rel_sigma * std::max(a[c], o.determined_floor)));
  if (m.num_usable < o.min_diffuse_samples) albedo = 1.0;
  double ks = term(m.ks_sigma, o.determined_rel_sigma * std::max(m.params.ks, o.determined_floor));
  if (m.num_specular == 0) ks = 1.0;
  const bool lobe = m.params.ks > 0;
  double shin = lobe ? term(m.log_shininess_sigma, o.determined_log_sigma) : 0.0;
  if (!lobe && m.num_specular < o.min_specular_samples) shin = 1.0;  // pure diffuse not yet established
  return (albedo + ks + shin) / 3.0;
}

CoverageSummary SummarizeCoverage(const Mesh& mesh, const VertexGeometry& geom, const std::vector<VertexModel>& model,
                                  const FitOptions& options, const std::vector<double>* vertex_areas) {
  std::vector<double> own;
  if (!vertex_areas) own = VertexAreas(mesh);
  const std::vector<double>& area = vertex_areas ? *vertex_areas : own;
  GLINT_CHECK(static_cast<int>(area.size()) == mesh.NumVertices());
  // In fixed blocks summed in order, so the result does not depend on the thread count.
  constexpr std::size_t kBlock = 8192;
  const std::size_t n = static_cast<std::size_t>(mesh.NumVertices()), blocks = (n + kBlock - 1) / kBlock;
  std::vector<CoverageSummary> part(blocks);
  std::vector<double> part_unc(blocks, 0.0);
  ParallelFor(blocks, [&](std::size_t b0, std::size_t b1) {
    for (std::size_t b = b0; b < b1; ++b) {
      // Summed here, stored once: neighbouring blocks may be another thread's.
      CoverageSummary s;
      double unc = 0;
      for (std::size_t v = b * kBlock; v < std::min(n, (b + 1) * kBlock); ++v) {
        if (!geom.visible[v] || (!mesh.valid.empty() && !mesh.valid[v])) continue;
        const int c = static_cast<int>(model[v].coverage);
        s.visible_area += area[v];
        s.area_fraction[c] += area[v];
        ++s.vertices[c];
        unc += area[v] * UncertaintyScore(model[v], options);
      }
      part[b] = s;
      part_unc[b] = unc;
    }
  }, 1);
  CoverageSummary s;
  double unc = 0;
  for (std::size_t b = 0; b < blocks; ++b) {
    s.visible_area += part[b].visible_area;
    for (int c = 0; c < 4; ++c) {
      s.area_fraction[c] += part[b].area_fraction[c];
      s.vertices[c] += part[b].vertices[c];
    }
    unc += part_unc[b];
  }
  if (s.visible_area > 0) {
    for (double& f : s.area_fraction) f /= s.visible_area;
    s.mean_uncertainty = unc / s.visible_area;
  }
  return s;
}

Eigen::Vector3i CoverageColor(Coverage c) {
  switch (c) {
    case Coverage::kNone: return {150, 40, 40};
    case Coverage::kDiffuse: return {60, 110, 225};
    case Coverage::kSpecular: return {240, 180, 40};
    case Coverage::kWellDetermined: return {60, 185, 80};
  }
  return {255, 0, 255};
}

cv::Mat RenderCoverageMap(const Mesh& mesh, const std::vector<VertexModel>& model, const Camera& view,
                          CoverageMapKind kind, const FitOptions& options) {
  const GBuffer g = RenderCameraGBuffer(mesh, view);
  std::vector<Eigen::Vector3d> color(mesh.NumVertices());
  for (int v = 0; v < mesh.NumVertices(); ++v) {
    if (kind == CoverageMapKind::kClass) {
      color[v] = CoverageColor(model[v].coverage).cast<double>();
    } else {
      const double u = UncertaintyScore(model[v], options);
      // green -> yellow -> red
      color[v] = u < 0.5 ? Eigen::Vector3d(60 + 2 * u * 180, 185, 80) : Eigen::Vector3d(240, 185 - 2 * (u - 0.5) * 150, 60);
    }
  }
  cv::Mat out(view.height, view.width, CV_8UC3, cv::Scalar(30, 30, 30));
  for (int y = 0; y < view.height; ++y) {
    for (int x = 0; x < view.width; ++x) {
      const int fi = g.FaceAt(x, y);
      if (fi < 0) continue;
      const auto& f = mesh.faces[fi];
      const Eigen::Vector2f b = g.bary[static_cast<std::size_t>(y) * view.width + x];
      const double w[3] = {1.0 - b.x() - b.y(), b.x(), b.y()};
      // The nearest vertex's colour (classes stay crisp), shaded by the normal.
      const int k = w[0] >= w[1] && w[0] >= w[2] ? 0 : (w[1] >= w[2] ? 1 : 2);
      Eigen::Vector3d n = Eigen::Vector3d::Zero();
      for (int j = 0; j < 3; ++j) n += w[j] * mesh.normals[f[j]].cast<double>();
      const Eigen::Vector3d p = mesh.positions[f[k]].cast<double>();
      const double shade = 0.45 + 0.55 * std::abs(n.normalized().dot(view.ViewDirWorld(p)));
      const Eigen::Vector3d c = color[f[k]] * shade;
      out.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uint8_t>(std::clamp(c.z(), 0.0, 255.0)),
                                          static_cast<uint8_t>(std::clamp(c.y(), 0.0, 255.0)),
                                          static_cast<uint8_t>(std::clamp(c.x(), 0.0, 255.0)));
    }
  }
  return out;
}

}  // namespace glint
