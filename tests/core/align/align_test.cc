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

}  // namespace
}  // namespace glint
