#include "core/align/align.h"

#include "core/util/error.h"

namespace glint {

void AlignOptions::Check() const {
  init.Check();
  refine.Check();
  GLINT_CHECK_INPUT(min_visible_fraction > 0 && min_visible_fraction <= 1, "align: min_visible_fraction must be in (0, 1]");
}

Eigen::Vector3d MeshCenter(const Mesh& mesh) {
  Eigen::Vector3f lo, hi;
  mesh.Bounds(&lo, &hi);
  return (0.5f * (lo + hi)).cast<double>();
}

void CheckMeshProjects(const Mesh& mesh, const Camera& camera, double min_fraction) {
  int valid = 0, inside = 0;
  for (int i = 0; i < mesh.NumVertices(); ++i) {
    if (!mesh.valid.empty() && !mesh.valid[i]) continue;
    const Eigen::Vector3d p = mesh.positions[i].cast<double>();
    if (!p.allFinite()) continue;
    ++valid;
    const auto px = camera.ImgFromCam(camera.CamFromWorld(p));
    if (px && camera.InImage(*px)) ++inside;
  }
  GLINT_CHECK_INPUT(valid > 0, "align: the mesh has no valid vertices");
  GLINT_CHECK_INPUT(inside >= min_fraction * valid,
                    "the mesh does not project into the photo with the camera from the pairs: "
                        << inside << " of " << valid
                        << " vertices land inside the image (check that the pairs name this mesh's points and this photo's pixels)");
}

AlignResult AlignMeshToPhoto(const Mesh& mesh, const Photo& photo, const std::vector<ClickedPair>& pairs,
                             const std::optional<Camera>& initial, AlignRenderer& renderer, const AlignOptions& options) {
  options.Check();
  const std::vector<Eigen::Vector3d> points = ResolvePairPoints(mesh, pairs);
  std::vector<Eigen::Vector2d> pixels;
  for (const auto& p : pairs) pixels.push_back(p.pixel);
  AlignResult res;
  res.init = InitialisePose(points, pixels, photo.width(), photo.height(), initial, options.init);
  CheckMeshProjects(mesh, res.init.camera, options.min_visible_fraction);
  RefineInput in;
  in.photo_rgb = photo.rgb;
  in.unusable = photo.unusable;
  in.pair_points_world = points;
  in.pair_pixels = pixels;
  for (const auto& pr : res.init.pairs) in.pair_use.push_back(res.init.pairs_used < static_cast<int>(pairs.size()) ? !pr.outlier : 1);
  in.object_center_world = MeshCenter(mesh);
  const RefineResult rr = RefineCamera(renderer, res.init.camera, in, options.refine);
  res.camera = rr.camera;
  res.mi_init = rr.mi_initial;
  res.mi_final = rr.mi_final;
  res.evaluations = rr.evaluations;
  res.levels = rr.levels;
  res.renderer = renderer.Name();
  res.reprojection_rms_init_px = res.init.rms_px;
  res.residual_final_px = ReprojectionResiduals(res.camera, points, pixels);
  res.reprojection_rms_final_px = RmsResidual(res.residual_final_px, in.pair_use);
  return res;
}

}  // namespace glint
