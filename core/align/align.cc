#include "core/align/align.h"

#include <algorithm>
#include <sstream>

#include "core/render/renderer.h"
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
  if (valid == 0) throw AlignInputError(AlignProblem::kMeshNotInPhoto, "align: the mesh has no valid vertices");
  if (inside < min_fraction * valid) {
    std::ostringstream msg;
    msg << "the mesh does not project into the photo with the camera from the pairs: "
                        << inside << " of " << valid
        << " vertices land inside the image (check that the pairs name this mesh's points and this photo's pixels)";
    throw AlignInputError(AlignProblem::kMeshNotInPhoto, msg.str());
  }
}

AlignStart StartAlignment(const Mesh& mesh, int width, int height, const std::vector<ClickedPair>& pairs,
                          const std::optional<Camera>& initial, const AlignOptions& options) {
  options.Check();
  AlignStart st;
  st.points_world = ResolvePairPoints(mesh, pairs);
  for (const auto& p : pairs) st.pixels.push_back(p.pixel);
  st.init = InitialisePose(st.points_world, st.pixels, width, height, initial, options.init);
  CheckMeshProjects(mesh, st.init.camera, options.min_visible_fraction);
  return st;
}

AlignResult FinishAlignment(const Mesh& mesh, const Photo& photo, const AlignStart& st, AlignRenderer& renderer,
                            const AlignOptions& options, const RefineMonitor& monitor) {
  options.Check();
  GLINT_CHECK_INPUT(photo.width() == st.init.camera.width && photo.height() == st.init.camera.height,
                    "align: photo " << photo.width() << "x" << photo.height() << " differs from the pairs' "
                                    << st.init.camera.width << "x" << st.init.camera.height);
  AlignResult res;
  res.init = st.init;
  const int n = static_cast<int>(st.points_world.size());
  RefineInput in;
  in.photo_rgb = photo.rgb;
  in.unusable = photo.unusable;
  in.pair_points_world = st.points_world;
  in.pair_pixels = st.pixels;
  for (const auto& pr : res.init.pairs) in.pair_use.push_back(res.init.pairs_used < n ? !pr.outlier : 1);
  in.object_center_world = MeshCenter(mesh);
  SampleShapePoints(mesh, 2000, &in);
  const RefineResult rr = RefineCamera(renderer, res.init.camera, in, options.refine, monitor);
  res.camera = rr.camera;
  res.mi_init = rr.mi_initial;
  res.mi_final = rr.mi_final;
  res.evaluations = rr.evaluations;
  res.levels = rr.levels;
  res.renderer = renderer.Name();
  res.reprojection_rms_init_px = res.init.rms_px;
  res.residual_final_px = ReprojectionResiduals(res.camera, st.points_world, st.pixels);
  res.reprojection_rms_final_px = RmsResidual(res.residual_final_px, in.pair_use);
  return res;
}

AlignResult AlignMeshToPhoto(const Mesh& mesh, const Photo& photo, const std::vector<ClickedPair>& pairs,
                             const std::optional<Camera>& initial, AlignRenderer& renderer, const AlignOptions& options) {
  const AlignStart st = StartAlignment(mesh, photo.width(), photo.height(), pairs, initial, options);
  return FinishAlignment(mesh, photo, st, renderer, options);
}

std::optional<VertexPick> PickVertex(const Mesh& mesh, const Camera& camera, const Eigen::Vector2d& pixel) {
  if (!pixel.allFinite() || !camera.InImage(pixel)) return std::nullopt;
  const GBuffer g = RenderCameraGBuffer(mesh, camera);
  const int x = std::clamp(static_cast<int>(std::lround(pixel.x())), 0, g.width - 1);
  const int y = std::clamp(static_cast<int>(std::lround(pixel.y())), 0, g.height - 1);
  const int fi = g.FaceAt(x, y);
  if (fi < 0) return std::nullopt;
  const Eigen::Vector2f w12 = g.bary[static_cast<std::size_t>(y) * g.width + x];
  const float w[3] = {1.0f - w12.x() - w12.y(), w12.x(), w12.y()};
  const int k = static_cast<int>(std::max_element(w, w + 3) - w);
  VertexPick pick;
  pick.vertex = mesh.faces[fi][k];
  pick.point_world = mesh.positions[pick.vertex].cast<double>();
  const auto px = camera.ImgFromCam(camera.CamFromWorld(pick.point_world));
  if (!px) return std::nullopt;
  pick.pixel = *px;
  pick.distance_px = (*px - pixel).norm();
  return pick;
}

}  // namespace glint
