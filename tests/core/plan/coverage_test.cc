#include "core/plan/coverage.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>

#include "core/plan/next_light.h"
#include "tests/core/plan/plan_fixture.h"

namespace glint {
namespace {

using testing_plan::Session;
using testing_plan::SmallScene;

TEST(VertexAreas, SplitsEachFaceInThirds) {
  Mesh m;
  m.positions = {{0, 0, 0}, {2, 0, 0}, {0, 1, 0}, {2, 3, 0}};
  m.faces = {{0, 1, 2}, {1, 3, 2}};
  const auto a = VertexAreas(m);
  // Face areas: 1 and |(0,3)x(-2,1)|/2 = 3.
  EXPECT_NEAR(a[0], 1.0 / 3, 1e-12);
  EXPECT_NEAR(a[1], 4.0 / 3, 1e-12);
  EXPECT_NEAR(a[2], 4.0 / 3, 1e-12);
  EXPECT_NEAR(a[3], 1.0, 1e-12);
}

TEST(SummarizeCoverage, IsAreaWeightedNotVertexCounted) {
  Mesh m;
  m.positions = {{0, 0, 0}, {2, 0, 0}, {0, 1, 0}, {2, 3, 0}};
  m.faces = {{0, 1, 2}, {1, 3, 2}};
  m.valid.assign(4, 1);
  VertexGeometry g;
  g.visible = {1, 1, 1, 1};
  std::vector<VertexModel> model(4);
  model[0].coverage = Coverage::kWellDetermined;  // area 1/3
  model[1].coverage = Coverage::kNone;            // 4/3
  model[2].coverage = Coverage::kNone;            // 4/3
  model[3].coverage = Coverage::kWellDetermined;  // 1
  const CoverageSummary s = SummarizeCoverage(m, g, model, FitOptions{});
  EXPECT_NEAR(s.visible_area, 4.0, 1e-12);
  EXPECT_NEAR(s.area_fraction[3], (1.0 / 3 + 1.0) / 4.0, 1e-12);  // not 2 of 4 vertices
  EXPECT_NEAR(s.area_fraction[0], (8.0 / 3) / 4.0, 1e-12);
  EXPECT_EQ(s.vertices[3], 2);
  g.visible[3] = 0;  // invisible vertices are left out
  const CoverageSummary s2 = SummarizeCoverage(m, g, model, FitOptions{});
  EXPECT_NEAR(s2.visible_area, 3.0, 1e-12);
  // The caller's areas (as LiveFit keeps them) give the same summary.
  const std::vector<double> areas = VertexAreas(m);
  const CoverageSummary s3 = SummarizeCoverage(m, g, model, FitOptions{}, &areas);
  EXPECT_EQ(s3.visible_area, s2.visible_area);
  EXPECT_EQ(s3.area_fraction, s2.area_fraction);
  EXPECT_EQ(s3.vertices, s2.vertices);
  EXPECT_EQ(s3.mean_uncertainty, s2.mean_uncertainty);
}

TEST(SummarizeCoverage, ManyBlocksSumAsOneLoop) {
  // A 120 x 120 grid (several of the summary's blocks) with classes and sigmas varied:
  // the same as one plain loop over the vertices.
  Mesh m;
  const int n = 120;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) m.positions.push_back({x * 0.1f, y * 0.1f, 0.01f * ((x * 7 + y * 3) % 5)});
  for (int y = 0; y + 1 < n; ++y)
    for (int x = 0; x + 1 < n; ++x) {
      const int i = y * n + x;
      m.faces.push_back({i, i + 1, i + n});
      m.faces.push_back({i + 1, i + n + 1, i + n});
    }
  m.valid.assign(n * n, 1);
  m.valid[17] = 0;
  VertexGeometry g;
  g.visible.assign(n * n, 1);
  std::vector<VertexModel> model(n * n);
  for (int v = 0; v < n * n; ++v) {
    model[v].coverage = static_cast<Coverage>(v % 4);
    model[v].num_usable = model[v].num_specular = v % 6;
    model[v].albedo_sigma.setConstant(0.001 * (v % 50));
    model[v].ks_sigma = 0.002 * (v % 30);
    g.visible[v] = v % 9 != 0;
  }
  const CoverageSummary s = SummarizeCoverage(m, g, model, FitOptions{});
  const std::vector<double> area = VertexAreas(m);
  double visible = 0, unc = 0;
  std::array<double, 4> fraction{};
  std::array<int, 4> count{};
  for (int v = 0; v < n * n; ++v) {
    if (!g.visible[v] || !m.valid[v]) continue;
    visible += area[v];
    fraction[static_cast<int>(model[v].coverage)] += area[v];
    ++count[static_cast<int>(model[v].coverage)];
    unc += area[v] * UncertaintyScore(model[v], FitOptions{});
  }
  EXPECT_NEAR(s.visible_area, visible, 1e-9 * visible);
  EXPECT_NEAR(s.mean_uncertainty, unc / visible, 1e-12);
  for (int c = 0; c < 4; ++c) {
    EXPECT_NEAR(s.area_fraction[c], fraction[c] / visible, 1e-12);
    EXPECT_EQ(s.vertices[c], count[c]);
  }
}

TEST(UncertaintyScore, RangesFromDeterminedToUnknown) {
  FitOptions o;
  VertexModel unknown = UndeterminedVertex();
  EXPECT_NEAR(UncertaintyScore(unknown, o), 1.0, 1e-12);
  VertexModel good;
  good.params = PhongParams::FromAlbedo({0.5, 0.4, 0.3}, 0.3, 40);
  good.albedo_sigma.setConstant(1e-4);
  good.ks_sigma = 1e-4;
  good.log_shininess_sigma = 1e-3;
  good.num_usable = 30;
  good.num_specular = 4;
  EXPECT_LT(UncertaintyScore(good, o), 1e-3);
  VertexModel half = good;
  half.ks_sigma = 1e3;  // ks unknown
  EXPECT_NEAR(UncertaintyScore(half, o), 1.0 / 3, 0.01);
}

TEST(CoverageMap, ColoursFollowTheClassesAndOtherViewsWork) {
  const CaptureRenderer r(SmallScene(BuiltinMesh::kSphere, 3, 96));
  auto f = Session(r, {{0.3, 0.2, 0.93}, {-0.5, 0.3, 0.8}, {0.1, -0.6, 0.79}, {0.6, 0.5, 0.6}});
  const cv::Mat map = RenderCoverageMap(f->GetMesh(), f->Model(), f->GetCamera(), CoverageMapKind::kClass, FitOptions{});
  ASSERT_EQ(map.rows, 96);
  ASSERT_EQ(map.type(), CV_8UC3);
  EXPECT_EQ(map.at<cv::Vec3b>(0, 0), cv::Vec3b(30, 30, 30));  // background
  // At the projection of a visible vertex the hue is that vertex's class colour (shaded).
  int checked = 0;
  for (int v = 0; v < f->GetMesh().NumVertices() && checked < 40; ++v) {
    if (!f->Geometry().visible[v]) continue;
    const Eigen::Vector2d px = f->Geometry().pixel[v];
    const cv::Vec3b c = map.at<cv::Vec3b>(static_cast<int>(std::lround(px.y())), static_cast<int>(std::lround(px.x())));
    const Eigen::Vector3i want = CoverageColor(f->Model()[v].coverage);
    // Shading scales all channels equally: compare normalised colours.
    const Eigen::Vector3d got(c[2], c[1], c[0]), w = want.cast<double>();
    if ((got.normalized() - w.normalized()).norm() < 0.08) ++checked;
    else ADD_FAILURE() << "vertex " << v << " class " << int(f->Model()[v].coverage);
  }
  EXPECT_GE(checked, 20);
  // Another view: from the side, the mesh still shows up.
  const Camera side = LookAtCamera({5, 0, 0}, {0, 0, 0}, {0, 1, 0}, 64, 64, 30);
  const cv::Mat side_map = RenderCoverageMap(f->GetMesh(), f->Model(), side, CoverageMapKind::kUncertainty, FitOptions{});
  EXPECT_NE(side_map.at<cv::Vec3b>(32, 32), cv::Vec3b(30, 30, 30));
}

TEST(Coverage, AVertexWhoseMirrorDirectionIsNeverSampledIsNeverSpecular) {
  const CaptureRenderer r(SmallScene(BuiltinMesh::kSphere, 4, 160));
  const std::vector<Eigen::Vector3d> lights = {{0.0, 0.0, 1.0},  {0.4, 0.0, 0.92}, {-0.4, 0.1, 0.91},
                                               {0.1, 0.5, 0.86}, {0.2, -0.4, 0.9}, {0.7, 0.6, 0.4}};
  auto f = Session(r, lights);
  const FitOptions o;
  const double cone = o.specular_cone_deg;
  int never = 0;
  for (int v = 0; v < f->GetMesh().NumVertices(); ++v) {
    if (!f->Geometry().visible[v]) continue;
    // The mirror of the view about the normal, against every light used.
    const Eigen::Vector3d mirror = Reflect(f->Geometry().view_dir_world[v], f->Geometry().normal_world[v]);
    double closest = 180;
    for (const auto& l : lights) {
      const Eigen::Vector3d lw = f->GetCamera().LightDirWorldFromRti(l.normalized());
      closest = std::min(closest, std::acos(std::clamp(lw.dot(mirror), -1.0, 1.0)) * 180 / M_PI);
    }
    if (closest <= cone + 1.0) continue;
    ++never;
    const Coverage c = f->Model()[v].coverage;
    EXPECT_TRUE(c == Coverage::kNone || c == Coverage::kDiffuse) << "vertex " << v << " closest light " << closest;
  }
  EXPECT_GT(never, 50);
}

}  // namespace
}  // namespace glint
