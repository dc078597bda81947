#include "core/align/refine.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "core/render/renderer.h"
#include "core/sim/builtin_meshes.h"
#include "core/util/error.h"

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
}

}  // namespace
}  // namespace glint
