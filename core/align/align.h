#pragma once
// Aligning the mesh to a photo: the camera from clicked pairs, then refinement by
// Mutual Correspondences. The CLI and the daemon call AlignMeshToPhoto.
#include <optional>
#include <string>
#include <vector>

#include "core/align/correspondences.h"
#include "core/align/refine.h"
#include "core/camera/camera.h"
#include "core/mesh/mesh.h"
#include "core/photo/photo.h"

namespace glint {

struct AlignOptions {
  PoseInitOptions init;                   // the clicks' camera (defaults in PoseInitOptions)
  RefineOptions refine;                   // the refinement (defaults in RefineOptions)
  double min_visible_fraction = 0.02;     // of the valid vertices that must project into the photo after init (default 2%)
  void Check() const;
};

struct AlignResult {
  PoseInit init;                          // the camera from the clicks alone, with per-pair residuals
  Camera camera;                          // the final camera
  double mi_init = 0;                     // mutual information (nats) at the clicks' camera
  double mi_final = 0;                    // ... at the final camera
  double reprojection_rms_init_px = 0;    // RMS click residual, pairs used, clicks' camera
  double reprojection_rms_final_px = 0;   // ... final camera
  std::vector<double> residual_final_px;  // per pair, final camera
  int evaluations = 0;                    // renders made by the refinement
  std::vector<RefineLevel> levels;        // per pyramid level
  std::string renderer;                   // which renderer ran ("cpu" or the GL context)
};

// Throws InputError when fewer than `min_fraction` of the mesh's valid vertices
// project into the photo in front of the camera ("the mesh does not project into
// the photo").
void CheckMeshProjects(const Mesh& mesh, const Camera& camera, double min_fraction);

// The centre of the valid vertices' bounding box (the refinement's pivot).
Eigen::Vector3d MeshCenter(const Mesh& mesh);

// The first half of AlignMeshToPhoto, without renders (fast): the pairs resolved and
// checked, the clicks' camera with per-pair residuals, and the check that the mesh
// projects into the photo. AlignInputError (with its AlignProblem) for bad pairs.
struct AlignStart {
  std::vector<Eigen::Vector3d> points_world;  // per pair
  std::vector<Eigen::Vector2d> pixels;        // per pair
  PoseInit init;                              // the clicks' camera and residuals
};
AlignStart StartAlignment(const Mesh& mesh, int width, int height, const std::vector<ClickedPair>& pairs,
                          const std::optional<Camera>& initial, const AlignOptions& options);
// The second half: the refinement from `start` (`monitor` sees every render and may
// cancel: AlignCancelled).
AlignResult FinishAlignment(const Mesh& mesh, const Photo& photo, const AlignStart& start, AlignRenderer& renderer,
                            const AlignOptions& options, const RefineMonitor& monitor = {});

// The vertex a person means by clicking `pixel` of the mesh seen by `camera`: the
// visible face there, its corner nearest to the point hit. nullopt on background.
struct VertexPick {
  int vertex = -1;                                      // mesh vertex index
  Eigen::Vector3d point_world = Eigen::Vector3d::Zero();  // its position
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();        // where it projects
  double distance_px = 0;                                // from the clicked pixel to that projection
};
std::optional<VertexPick> PickVertex(const Mesh& mesh, const Camera& camera, const Eigen::Vector2d& pixel);

// Aligns `mesh` to `photo` from clicked pairs (`initial`, when given, supplies the
// principal point, and the focal length when it is not estimated). `renderer` renders
// the mesh for the refinement (MakeCpuAlignRenderer, or the GL one).
AlignResult AlignMeshToPhoto(const Mesh& mesh, const Photo& photo, const std::vector<ClickedPair>& pairs,
                             const std::optional<Camera>& initial, AlignRenderer& renderer, const AlignOptions& options);

}  // namespace glint
