// Recovery on simulated captures whose truth is known: the robust method meets the
// stated tolerances; the seed method is measured against them (and its numbers
// recorded, so the kd-low / ks-high bias question is answered by data).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "core/eval/compare.h"
#include "core/fit/fitter.h"
#include "core/photo/photo.h"
#include "core/sim/simulator.h"
#include "core/util/data_dir.h"

namespace glint {
namespace {

Scene SphereScene(int count, double noise) {
  Scene s;
  s.seed = 11;
  s.mesh.builtin = BuiltinMesh::kSphere;
  s.mesh.subdivisions = 5;
  s.material.kind = MaterialKind::kPatches;
  s.material.axis = 0;
  s.material.bands = 3;
  s.material.patches = {PhongParams::FromAlbedo({0.7, 0.385, 0.245}, 0.35, 60),
                        PhongParams::FromAlbedo({0.2, 0.35, 0.5}, 0.2, 15),
                        PhongParams::FromAlbedo({0.54, 0.54, 0.51}, 0.4, 150)};
  s.camera.width = s.camera.height = 400;
  s.lights.pattern = LightPattern::kSpiral;
  s.lights.count = count;
  s.effects.cast_shadows = CastShadowsEffect{};
  s.effects.specular = SpecularEffect{};
  if (noise > 0) s.effects.sensor_noise = SensorNoiseEffect{noise, 0.0};
  return s;
}

std::vector<VertexModel> Truth(const SimulatedCapture& cap) {
  std::vector<VertexModel> t(cap.truth.size());
  for (std::size_t i = 0; i < t.size(); ++i) {
    t[i].params = cap.truth[i];
    t[i].coverage = Coverage::kWellDetermined;
  }
  return t;
}

// Decodes the simulated photos exactly as files would be read.
Fitter FitCapture(const SimulatedCapture& cap, FitMethod method, bool incremental = false) {
  FitterOptions o;
  o.fit.method = method;
  Fitter f(cap.mesh, cap.camera, o);
  for (const auto& p : cap.photos) {
    const Photo photo = PhotoFromImage(p.image, PhotoOptions{}, p.light.photo_path);
    if (incremental) f.AddPhoto(photo, p.light);
    else f.AddSamples(f.SamplePhotoOnly(photo, p.light));
  }
  if (incremental) f.Converge();
  else f.FitAll();
  return f;
}

// The report's row for group g. A missing group throws, which fails the test: a
// default row is all zeros and would pass every bound below.
const CompareRow& RowOf(const CompareReport& r, const std::string& g) {
  for (const auto& row : r.rows)
    if (row.group == g) return row;
  throw std::runtime_error("the comparison report has no row for group '" + g + "'");
}

TEST(Recovery, AGroupMissingFromTheReportFailsTheTest) {
  CompareReport rep;
  rep.rows.push_back(CompareRow{});
  rep.rows.back().group = "all";
  EXPECT_EQ(&RowOf(rep, "all"), &rep.rows.back());
  EXPECT_THROW(RowOf(rep, "well_determined"), std::runtime_error);
}

void Record(const std::string& prefix, const CompareReport& rep) {
  const auto& all = RowOf(rep, "all");
  const auto& wd = RowOf(rep, "well_determined");
  ::testing::Test::RecordProperty(prefix + "_albedo_rmse", std::to_string(all.albedo_rmse));
  ::testing::Test::RecordProperty(prefix + "_kd_bias", std::to_string(all.kd_bias));
  ::testing::Test::RecordProperty(prefix + "_ks_rel_bias_wd", std::to_string(wd.ks_rel_bias));
  std::cout << prefix << "\n" << FormatCompareTable(rep);
}

TEST(Recovery, SphereRobustMeetsTolerances) {
  const SimulatedCapture cap = Simulate(SphereScene(32, 0.01));
  const Fitter f = FitCapture(cap, FitMethod::kRobust);
  const CompareReport rep = CompareModels(Truth(cap), f.Model());
  Record("sphere_robust", rep);
  const auto& all = RowOf(rep, "all");
  const auto& wd = RowOf(rep, "well_determined");
  ASSERT_GT(rep.fitted_vertices, 2500);  // about a third of the sphere faces the camera
  // Stated tolerances (docs/model-and-fit.md, "Recovery"): albedo RMSE <= 0.01 over every fitted vertex;
  // on well-determined vertices ks within 12% and shininess within 10% (median).
  EXPECT_LT(all.albedo_rmse, 0.01);
  EXPECT_LT(std::abs(all.kd_bias), 0.005);
  ASSERT_GT(wd.specular_vertices, 50);
  EXPECT_LT(wd.ks_rel_error, 0.12);
  EXPECT_LT(wd.shininess_rel_error, 0.10);
  for (const auto& m : f.Model()) {
    ASSERT_TRUE(std::isfinite(m.params.kd) && std::isfinite(m.params.ks) && std::isfinite(m.params.shininess));
    ASSERT_GE(m.params.shininess, kMinShininess);
    ASSERT_LE(m.params.shininess, kMaxShininess);
  }
}

TEST(Recovery, SphereSeedIsMeasuredAgainstTheSameTolerances) {
  const SimulatedCapture cap = Simulate(SphereScene(32, 0.01));
  const Fitter seed = FitCapture(cap, FitMethod::kSeed);
  const Fitter robust = FitCapture(cap, FitMethod::kRobust);
  const CompareReport rs = CompareModels(Truth(cap), seed.Model());
  const CompareReport rr = CompareModels(Truth(cap), robust.Model());
  Record("sphere_seed", rs);
  // The seed still recovers the albedo (it is a sound method on clean data) ...
  EXPECT_LT(RowOf(rs, "all").albedo_rmse, 0.02);
  // ... but the robust method is at least as accurate on albedo.
  EXPECT_LE(RowOf(rr, "all").albedo_rmse, RowOf(rs, "all").albedo_rmse * 1.05);
}

TEST(Recovery, IncrementalThenConvergeEqualsFullRefit) {
  Scene s = SphereScene(16, 0.01);
  s.mesh.subdivisions = 4;
  s.camera.width = s.camera.height = 240;
  const SimulatedCapture cap = Simulate(s);
  const Fitter inc = FitCapture(cap, FitMethod::kRobust, /*incremental=*/true);
  const Fitter full = FitCapture(cap, FitMethod::kRobust, /*incremental=*/false);
  int compared = 0, mismatched = 0;
  for (std::size_t i = 0; i < inc.Model().size(); ++i) {
    const auto& a = inc.Model()[i];
    const auto& b = full.Model()[i];
    ASSERT_EQ(a.coverage == Coverage::kNone, b.coverage == Coverage::kNone) << "vertex " << i;
    if (b.coverage == Coverage::kNone) continue;
    ++compared;
    // A lobe the samples show but whose ks and shininess they do not separate (kept by
    // the likelihood-ratio test) lies in a valley of equal cost: the same minimum is the
    // same cost there, not the same point.
    const bool separated = (b.determined & kKsDetermined) != 0;
    const bool same = separated ? (a.params.Albedo() - b.params.Albedo()).norm() < 1e-3 &&
                                      std::abs(a.params.ks - b.params.ks) < 2e-3 &&
                                      (b.params.ks < 0.01 ||
                                       std::abs(std::log(a.params.shininess / b.params.shininess)) < 0.02)
                                : std::abs(a.cost - b.cost) <= 1e-2 * std::max(1e-3, b.cost);
    mismatched += !same;
  }
  ASSERT_GT(compared, 200);
  // Both end at the same minimum for all but a handful of ill-conditioned vertices.
  EXPECT_LE(mismatched, compared / 100) << mismatched << " of " << compared << " differ";
}

TEST(Recovery, BunnyRobust) {
  const std::string data = SharedDataDir();
  if (!std::filesystem::exists(data + "/meshes/stanford-bunny.obj"))
    GTEST_SKIP() << "shared data not found at " << data << " (set GLINT_SHARED_DATA_DIR)";
  Scene s = SphereScene(32, 0.01);
  s.mesh.builtin = BuiltinMesh::kBunny;
  s.mesh.data_dir = data;
  s.material.kind = MaterialKind::kMerl;
  s.material.merl_rows = {25, 27, 44, 47};
  s.material.axis = 1;
  s.material.bands = 4;
  s.camera.width = s.camera.height = 640;
  const SimulatedCapture cap = Simulate(s);
  const Fitter f = FitCapture(cap, FitMethod::kRobust);
  const CompareReport rep = CompareModels(Truth(cap), f.Model());
  Record("bunny_robust", rep);
  ASSERT_GT(rep.fitted_vertices, 8000);
  EXPECT_LT(RowOf(rep, "all").albedo_rmse, 0.015);
  const auto& wd = RowOf(rep, "well_determined");
  if (wd.specular_vertices > 30) {
    EXPECT_LT(wd.ks_rel_error, 0.2);
    EXPECT_LT(wd.shininess_rel_error, 0.2);
  }
}

}  // namespace
}  // namespace glint
