#pragma once
// Renders of the mesh for alignment by mutual information (as MeshLab's MI filter):
// per pixel, the surface normal in the camera frame and an ambient-occlusion-like
// visibility, at `supersample` x `supersample` samples per photo pixel so the mutual
// information varies smoothly with the pose. The CPU renderer is the reference; the
// GL one (core/gpu/gl_align_renderer.h) is held equal to it by a parity test.
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "core/camera/camera.h"
#include "core/mesh/mesh.h"

namespace glint {

struct AlignRender {
  int width = 0, height = 0;                // render pixels (photo pixels times supersample)
  int supersample = 1;                      // render pixels per photo pixel, per side
  std::vector<Eigen::Vector3f> normal_cam;  // unit normal in the camera frame; zero where uncovered
  std::vector<float> occlusion;             // ambient visibility in [0, 1] (1 open, 0 enclosed); 0 where uncovered
  std::vector<uint8_t> covered;             // 1 where the mesh is seen
  int CoveredCount() const;
};

// The camera for a render of `camera`'s view at `supersample` samples per pixel side
// (focal lengths and principal point scaled; pixel centres kept consistent).
Camera SupersampledCamera(const Camera& camera, int supersample);
// The same view for the photo resized to width x height (pixel edges map to pixel edges).
Camera ResizedCamera(const Camera& camera, int width, int height);

class AlignRenderer {
 public:
  virtual ~AlignRenderer() = default;
  // "cpu" or the GL context's description.
  virtual std::string Name() const = 0;
  // Renders at camera.width * supersample x camera.height * supersample.
  virtual AlignRender Render(const Camera& camera, int supersample) = 0;
};

struct AmbientOcclusionOptions {
  int directions = 32;          // shadow-map directions over the sphere (default 32)
  int resolution = 256;         // shadow-map resolution (default 256)
  void Check() const;
};

// Per-vertex ambient visibility: the cosine-weighted fraction of `directions` (a
// Fibonacci sphere) from which the vertex is lit and not occluded by the mesh, in [0, 1],
// normalised so an unoccluded flat vertex gets 1. Computed once per mesh.
std::vector<float> VertexAmbientOcclusion(const Mesh& mesh, const AmbientOcclusionOptions& options = {});

// The CPU reference renderer (core/render's z-buffer rasteriser). Keeps references to
// the mesh and the per-vertex occlusion.
std::unique_ptr<AlignRenderer> MakeCpuAlignRenderer(const Mesh& mesh, const std::vector<float>& vertex_occlusion);

}  // namespace glint
