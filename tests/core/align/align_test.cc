#include "core/align/align.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "core/render/renderer.h"
#include "core/sim/builtin_meshes.h"
#include "core/util/error.h"

namespace glint {
namespace {

struct Scene {
  Mesh mesh = MakeBumpySphere(4, 1.0, 0.08, 4);
  Camera truth = LookAtCamera({0.8, 0.6, 4.5}, {0, 0, 0}, {0, 1, 0}, 120, 96, 38);
  Photo photo;
  std::vector<ClickedPair> pairs;
  std::vector<float> ao;
  Scene() {
    std::vector<PhongParams> params(mesh.NumVertices(), PhongParams::FromAlbedo({0.7, 0.7, 0.7}, 0.1, 20));
    LightSpec light;
    light.dir_rti = Eigen::Vector3d(0.5, 0.4, 0.77).normalized();
    photo.rgb = RenderPhong(mesh, params, truth, light, RenderOptions{});
    photo.unusable = cv::Mat::zeros(photo.rgb.size(), CV_8U);
    const Eigen::Vector3d eye = truth.CenterWorld().normalized();
    for (int i = 0; i < mesh.NumVertices() && pairs.size() < 8; i += 37) {
      const Eigen::Vector3d p = mesh.positions[i].cast<double>();
      if (p.normalized().dot(eye) < 0.5) continue;  // clearly on the visible side
      ClickedPair c;
      c.vertex = i;
      c.pixel = *truth.ImgFromCam(truth.CamFromWorld(p));
      pairs.push_back(c);
    }
    ao.assign(mesh.NumVertices(), 1.0f);
  }
};

AlignOptions Fast() {
  AlignOptions o;
  o.refine.evaluations_per_level = 60;
  o.refine.restarts = 0;
  o.refine.levels = 2;
  return o;
}

TEST(AlignMeshToPhoto, ExactClicksGiveTheCameraAndRefinementKeepsIt) {
  Scene s;
  auto r = MakeCpuAlignRenderer(s.mesh, s.ao);
  const AlignResult res = AlignMeshToPhoto(s.mesh, s.photo, s.pairs, std::nullopt, *r, Fast());
  EXPECT_LT(res.init.rms_px, 0.05);
  EXPECT_LT(res.reprojection_rms_final_px, 1.0);
  EXPECT_GE(res.mi_final, res.mi_init - 1e-9);
  EXPECT_NEAR(res.camera.fx / s.truth.fx, 1.0, 0.02);
  EXPECT_EQ(res.renderer, "cpu");
  EXPECT_EQ(res.residual_final_px.size(), s.pairs.size());
}

TEST(AlignMeshToPhoto, MeshThatDoesNotProjectIntoThePhotoIsAClearError) {
  Scene s;
  // The clicks name points 50 units away from the mesh: the camera they give sees
  // those points, and the mesh lands far outside the image.
  std::vector<ClickedPair> far = s.pairs;
  for (auto& c : far) {
    c.point_world = s.mesh.positions[c.vertex].cast<double>() + Eigen::Vector3d(50, 0, 0);
    c.vertex = -1;
  }
  auto r = MakeCpuAlignRenderer(s.mesh, s.ao);
  try {
    AlignMeshToPhoto(s.mesh, s.photo, far, std::nullopt, *r, Fast());
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("the mesh does not project into the photo"), std::string::npos) << e.what();
  }
}

TEST(AlignMeshToPhoto, BadPairsAreClearErrorsNotCrashes) {
  Scene s;
  auto r = MakeCpuAlignRenderer(s.mesh, s.ao);
  std::vector<ClickedPair> few(s.pairs.begin(), s.pairs.begin() + 3);
  EXPECT_THROW(AlignMeshToPhoto(s.mesh, s.photo, few, std::nullopt, *r, Fast()), InputError);
  std::vector<ClickedPair> out = s.pairs;
  out[2].pixel = Eigen::Vector2d(-20, 10);
  EXPECT_THROW(AlignMeshToPhoto(s.mesh, s.photo, out, std::nullopt, *r, Fast()), InputError);
  std::vector<ClickedPair> range = s.pairs;
  range[0].vertex = s.mesh.NumVertices();
  EXPECT_THROW(AlignMeshToPhoto(s.mesh, s.photo, range, std::nullopt, *r, Fast()), InputError);
}

TEST(CheckMeshProjects, CountsVerticesInsideTheImage) {
  Scene s;
  EXPECT_NO_THROW(CheckMeshProjects(s.mesh, s.truth, 0.3));
  Camera behind = s.truth;
  behind.cam_from_world.topRightCorner<3, 1>() += Eigen::Vector3d(0, 0, -20);  // the mesh is behind the camera
  EXPECT_THROW(CheckMeshProjects(s.mesh, behind, 0.02), InputError);
}

// Each kind of bad pairs is an AlignInputError naming its problem (the daemon's codes).
TEST(StartAlignment, BadPairsSayWhichProblem) {
  Scene s;
  auto problem = [&](std::vector<ClickedPair> pairs, const std::optional<Camera>& initial = std::nullopt) {
    try {
      StartAlignment(s.mesh, s.photo.width(), s.photo.height(), pairs, initial, Fast());
    } catch (const AlignInputError& e) {
      return std::optional<AlignProblem>(e.Problem());
    }
    return std::optional<AlignProblem>();
  };
  EXPECT_EQ(problem(s.pairs), std::nullopt);
  EXPECT_EQ(problem({s.pairs.begin(), s.pairs.begin() + 3}), AlignProblem::kTooFewPairs);
  auto range = s.pairs;
  range[1].vertex = s.mesh.NumVertices() + 5;
  EXPECT_EQ(problem(range), AlignProblem::kVertexOutOfRange);
  auto outside = s.pairs;
  outside[3].pixel = Eigen::Vector2d(s.photo.width() + 3, 4);
  EXPECT_EQ(problem(outside), AlignProblem::kPixelOutsideImage);
  auto repeated = s.pairs;
  repeated[5].vertex = repeated[2].vertex;
  EXPECT_EQ(problem(repeated), AlignProblem::kRepeatedPoint);
  std::vector<ClickedPair> line;
  for (int i = 0; i < 7; ++i) {
    ClickedPair c;
    c.point_world = Eigen::Vector3d(-0.6 + 0.2 * i, 0.1, 0.9);
    c.pixel = Eigen::Vector2d(20 + 12 * i, 30 + 7 * (i % 3));
    line.push_back(c);
  }
  EXPECT_EQ(problem(line), AlignProblem::kCollinearPoints);
  auto far = s.pairs;
  for (auto& c : far) {
    c.point_world = s.mesh.positions[c.vertex].cast<double>() + Eigen::Vector3d(50, 0, 0);
    c.vertex = -1;
  }
  EXPECT_EQ(problem(far), AlignProblem::kMeshNotInPhoto);
  Camera other = s.truth;
  other.width = 100;
  EXPECT_EQ(problem(s.pairs, other), AlignProblem::kCameraMismatch);
}

// StartAlignment then FinishAlignment is AlignMeshToPhoto; the monitor sees every
// render, in order, and stops the refinement when it says so.
TEST(FinishAlignment, SplitEqualsTheWholeAndTheMonitorCanCancel) {
  Scene s;
  auto r = MakeCpuAlignRenderer(s.mesh, s.ao);
  const AlignResult whole = AlignMeshToPhoto(s.mesh, s.photo, s.pairs, std::nullopt, *r, Fast());
  const AlignStart st = StartAlignment(s.mesh, s.photo.width(), s.photo.height(), s.pairs, std::nullopt, Fast());
  int calls = 0, last = 0, max_evaluations = 0;
  const AlignResult split = FinishAlignment(s.mesh, s.photo, st, *r, Fast(), [&](const RefineProgress& p) {
    ++calls;
    EXPECT_EQ(p.evaluations, last + 1);
    last = p.evaluations;
    max_evaluations = p.max_evaluations;
    EXPECT_LT(p.level, p.levels);
    return true;
  });
  EXPECT_EQ(split.camera.cam_from_world, whole.camera.cam_from_world);
  EXPECT_EQ(split.mi_final, whole.mi_final);
  EXPECT_EQ(calls, split.evaluations);
  EXPECT_LE(split.evaluations, max_evaluations);
  EXPECT_THROW(FinishAlignment(s.mesh, s.photo, st, *r, Fast(), [](const RefineProgress& p) { return p.evaluations < 5; }),
               AlignCancelled);
}

TEST(PickVertex, NamesTheVisibleVertexUnderThePixel) {
  Scene s;
  int picked = 0;
  for (const ClickedPair& c : s.pairs) {
    const auto pick = PickVertex(s.mesh, s.truth, c.pixel + Eigen::Vector2d(0.3, -0.2));
    ASSERT_TRUE(pick);
    EXPECT_LT(pick->distance_px, 4.0);
    EXPECT_NEAR((pick->pixel - *s.truth.ImgFromCam(s.truth.CamFromWorld(pick->point_world))).norm(), 0.0, 1e-9);
    picked += pick->vertex == c.vertex;
  }
  EXPECT_GE(picked, static_cast<int>(s.pairs.size()) - 1);  // a click on a vertex names it
  EXPECT_FALSE(PickVertex(s.mesh, s.truth, Eigen::Vector2d(0, 0)));    // background
  EXPECT_FALSE(PickVertex(s.mesh, s.truth, Eigen::Vector2d(-5, 10)));  // outside
}

}  // namespace
}  // namespace glint
