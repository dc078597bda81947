#include "core/align/refine.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "core/align/align.h"
#include "core/eval/align_eval.h"
#include "core/render/renderer.h"
#include "core/sim/builtin_meshes.h"
#include "core/util/error.h"
#include "tests/core/test_helpers.h"

namespace glint {
namespace {

// A relief with a dent and a ridge photographed obliquely under a side light, and a
// camera off by 2 deg, a few percent of the distance and 4% focal.
struct Fixture {
  Mesh mesh = MakeConcaveRelief(61, 1.0);
  Camera truth = LookAtCamera({1.2, -1.6, 3.2}, {0, 0, 0}, {0, 1, 0}, 120, 96, 45);
  RefineInput input;
  Camera start;
  std::vector<float> ao;
  Fixture() {
    std::vector<PhongParams> params(mesh.NumVertices(), PhongParams::FromAlbedo({0.7, 0.7, 0.7}, 0.1, 20));
    LightSpec light;
    light.dir_rti = Eigen::Vector3d(0.5, 0.4, 0.77).normalized();
    input.photo_rgb = RenderPhong(mesh, params, truth, light, RenderOptions{});
    for (int i = 0; i < 6; ++i) {
      const Eigen::Vector3d p = mesh.positions[i * 97].cast<double>();
      input.pair_points_world.push_back(p);
      input.pair_pixels.push_back(*truth.ImgFromCam(truth.CamFromWorld(p)));
    }
    start = truth;
    const Eigen::Matrix3d dr = Eigen::AngleAxisd(2.0 * M_PI / 180, Eigen::Vector3d(0.3, 1, 0.2).normalized()).toRotationMatrix();
    const Eigen::Vector3d c = truth.CamFromWorld(Eigen::Vector3d::Zero());
    start.cam_from_world.topLeftCorner<3, 3>() = dr * truth.RotationCamFromWorld();
    start.cam_from_world.topRightCorner<3, 1>() = dr * (truth.cam_from_world.topRightCorner<3, 1>() - c) + c +
                                                  Eigen::Vector3d(0.03, -0.02, 0.05);
    start.fx *= 1.04;
    start.fy *= 1.04;
    ao.assign(mesh.NumVertices(), 1.0f);
  }
};

double RotationErrorDeg(const Camera& a, const Camera& b) {
  return Eigen::AngleAxisd(a.RotationCamFromWorld() * b.RotationCamFromWorld().transpose()).angle() * 180 / M_PI;
}

// RMS distance (pixels) between where the two cameras put the mesh's vertices.
double ReprojectionDifferencePx(const Camera& a, const Camera& b, const Mesh& mesh) {
  double ss = 0;
  for (const auto& p : mesh.positions) {
    const Eigen::Vector3d x = p.cast<double>();
    ss += (*a.ImgFromCam(a.CamFromWorld(x)) - *b.ImgFromCam(b.CamFromWorld(x))).squaredNorm();
  }
  return std::sqrt(ss / mesh.NumVertices());
}

TEST(RefineCamera, MutualInformationPullsThePoseTowardsTheTruth) {
  Fixture f;
  auto renderer = MakeCpuAlignRenderer(f.mesh, f.ao);
  RefineOptions o;
  o.method = AlignRefinement::kMutualInformation;
  o.evaluations_per_level = 150;
  const RefineResult r = RefineCamera(*renderer, f.start, f.input, o);
  EXPECT_GT(r.mi_final, r.mi_initial);
  EXPECT_GT(r.mi_final, MutualInformationAt(*renderer, f.start, f.input, o));
  EXPECT_LT(ReprojectionDifferencePx(r.camera, f.truth, f.mesh), 0.3 * ReprojectionDifferencePx(f.start, f.truth, f.mesh));
  EXPECT_LT(RotationErrorDeg(r.camera, f.truth), 0.5 * RotationErrorDeg(f.start, f.truth));
  std::cout << "reprojection difference " << ReprojectionDifferencePx(f.start, f.truth, f.mesh) << " -> "
            << ReprojectionDifferencePx(r.camera, f.truth, f.mesh) << " px, rotation " << RotationErrorDeg(f.start, f.truth)
            << " -> " << RotationErrorDeg(r.camera, f.truth) << " deg\n";
  EXPECT_GE(r.levels.size(), 2u);
  EXPECT_GT(r.evaluations, 50);
}

TEST(RefineCamera, NoneKeepsTheCameraAndReportsItsMi) {
  Fixture f;
  auto renderer = MakeCpuAlignRenderer(f.mesh, f.ao);
  RefineOptions o;
  o.method = AlignRefinement::kNone;
  const RefineResult r = RefineCamera(*renderer, f.start, f.input, o);
  EXPECT_EQ(r.camera.cam_from_world, f.start.cam_from_world);
  EXPECT_EQ(r.evaluations, 1);
  EXPECT_GT(r.mi_initial, 0.0);
  // MI is higher at the truth than at the perturbed start.
  EXPECT_GT(MutualInformationAt(*renderer, f.truth, f.input, o), r.mi_initial);
}

TEST(RefineCamera, FixedFocalStaysFixed) {
  Fixture f;
  auto renderer = MakeCpuAlignRenderer(f.mesh, f.ao);
  RefineOptions o;
  o.refine_focal = false;
  o.levels = 1;
  o.evaluations_per_level = 40;
  o.restarts = 0;
  const RefineResult r = RefineCamera(*renderer, f.start, f.input, o);
  EXPECT_DOUBLE_EQ(r.camera.fx, f.start.fx);
}

TEST(RefineCamera, DollyLineSearchRecordsItsSamples) {
  Fixture f;
  auto renderer = MakeCpuAlignRenderer(f.mesh, f.ao);
  RefineOptions o;
  o.levels = 1;
  o.evaluations_per_level = 30;
  o.restarts = 0;
  o.dolly_points = 5;
  o.polish_evaluations = 10;
  SampleShapePoints(f.mesh, 500, &f.input);
  EXPECT_LE(f.input.shape_points_world.size(), 500u);
  EXPECT_EQ(f.input.shape_points_world.size(), f.input.shape_normals_world.size());
  const RefineResult r = RefineCamera(*renderer, f.start, f.input, o);
  // The five samples (from -16% to +16% of log focal length) and the parabola's vertex.
  ASSERT_GE(r.dolly_line.size(), 5u);
  EXPECT_NEAR(r.dolly_line.front().log_focal_change, -o.dolly_range, 1e-12);
  EXPECT_NEAR(r.dolly_line[4].log_focal_change, o.dolly_range, 1e-12);
  EXPECT_LE(r.evaluations, MaxRefineEvaluations(o, 1));
  EXPECT_GT(r.mi_final, r.mi_initial);
  // Without the focal length, or without the shape points, there is no line.
  o.refine_focal = false;
  EXPECT_TRUE(RefineCamera(*renderer, f.start, f.input, o).dolly_line.empty());
  o.refine_focal = true;
  f.input.shape_points_world.clear();
  f.input.shape_normals_world.clear();
  EXPECT_TRUE(RefineCamera(*renderer, f.start, f.input, o).dolly_line.empty());
}

// Issue 9's focal length on the bunny (a deep object, so perspective pins it): from
// noisy clicks (3 px) and a camera 5-10 deg and 5-10% focal off, the refinement with
// the daemon's settings must take the focal error clearly below the clicks'. The
// earlier search (log focal length as one more simplex coordinate, FocalSearch::kJoint)
// fails this: on these seeds it ends where the clicks put it (5.5, 10.2, 6.2% against
// the clicks' 5.5, 11.1, 5.3%); the dolly line search gives 2.8, 3.5, 4.1%.
TEST(RefineCamera, DollyLineSearchRecoversTheBunnysFocalLength) {
  GLINT_SHARED_FILE_OR_SKIP(bunny, "meshes/stanford-bunny.obj");
  const Mesh mesh = AlignSceneMesh(AlignScene::kBunny, testing::SharedDataDir());
  const std::vector<float> ao(mesh.NumVertices(), 1.0f);
  auto renderer = MakeCpuAlignRenderer(mesh, ao);
  double clicks_sum = 0, refined_sum = 0;
  for (uint64_t seed : {1, 2, 3}) {
    AlignCaseOptions co = AlignSceneOptions(AlignScene::kBunny, 320, 240);
    co.seed = seed;
    const AlignCase c = MakeAlignCase(mesh, co);
    AlignOptions o;  // glintd's settings (AlignServiceOptions)
    o.refine.levels = 2;
    o.refine.evaluations_per_level = 80;
    o.refine.max_working_width = 320;
    o.refine.restarts = 1;
    const AlignRun run = RunAlignCase(mesh, c, *renderer, o);
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::cout << "seed " << seed << ": focal " << run.clicks.focal_pct << " -> " << run.refined.focal_pct
              << " %, rotation " << run.clicks.rotation_deg << " -> " << run.refined.rotation_deg << " deg, held-out "
              << run.clicks.held_out_px << " -> " << run.refined.held_out_px << " px\n";
    clicks_sum += run.clicks.focal_pct;
    refined_sum += run.refined.focal_pct;
    // Every seed's focal length better than the clicks', and the pose and the image
    // fit as good as the earlier search gave (0.25-0.79 deg, 0.21-0.40 px).
    EXPECT_LT(run.refined.focal_pct, run.clicks.focal_pct);
    EXPECT_LT(run.refined.rotation_deg, 1.0);
    EXPECT_LT(run.refined.rotation_deg, 0.5 * run.clicks.rotation_deg);
    EXPECT_LT(run.refined.held_out_px, 0.4);
    EXPECT_LT(run.refined.held_out_px, 0.3 * run.clicks.held_out_px);
  }
  // Mean over the seeds: clearly below the clicks' (3.5% against 7.3%; kJoint: 7.3%).
  EXPECT_LT(refined_sum, 0.7 * clicks_sum) << "mean focal error " << refined_sum / 3 << "% against the clicks' "
                                          << clicks_sum / 3 << "%";
}

TEST(RefineCamera, WrongSizedPhotoIsAnError) {
  Fixture f;
  auto renderer = MakeCpuAlignRenderer(f.mesh, f.ao);
  Camera c = f.start;
  c.width = 200;
  EXPECT_THROW(RefineCamera(*renderer, c, f.input, RefineOptions{}), InputError);
}

TEST(RefineOptions, CheckRejectsBadValues) {
  RefineOptions o;
  o.supersample = 0;
  EXPECT_ANY_THROW(o.Check());
  o = RefineOptions{};
  o.correspondence_weight = -1;
  EXPECT_ANY_THROW(o.Check());
  o = RefineOptions{};
  o.dolly_points = 2;
  EXPECT_ANY_THROW(o.Check());
  o = RefineOptions{};
  o.dolly_range = 0;
  EXPECT_ANY_THROW(o.Check());
  o = RefineOptions{};
  o.dolly_step = 0;
  EXPECT_ANY_THROW(o.Check());
}

}  // namespace
}  // namespace glint
