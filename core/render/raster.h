#pragma once
// A CPU z-buffer rasteriser: the reference for visibility, shadow maps and the
// simulator's images (core/gpu adds the fast path).
#include <Eigen/Core>
#include <limits>
#include <vector>

namespace glint {

// Per-pixel result of rasterising triangles: nearest depth, its face and
// (perspective-correct) barycentric weights of the face's 2nd and 3rd vertex.
struct GBuffer {
  int width = 0, height = 0;
  std::vector<float> depth;          // +inf where empty
  std::vector<int> face;             // -1 where empty
  std::vector<Eigen::Vector2f> bary; // weights of vertex 1 and 2 (vertex 0 gets 1 - sum)

  float DepthAt(int x, int y) const { return depth[static_cast<std::size_t>(y) * width + x]; }
  int FaceAt(int x, int y) const { return face[static_cast<std::size_t>(y) * width + x]; }
  bool Covered(int x, int y) const { return FaceAt(x, y) >= 0; }
};

// Screen-space vertices: x, y in pixels (integer = pixel centre), z = depth along the
// view axis (must be > 0 when `perspective`). Triangles with a vertex whose `ok` is
// false (behind the camera, NaN) are skipped. Both windings are drawn.
struct ScreenVertex {
  double x = 0, y = 0, z = 0;
  bool ok = false;
};

// What Rasterize writes: the whole GBuffer, or the depth alone (a shadow map: face
// and bary are left empty, the depths are the same bit for bit).
enum class RasterOutput { kGBuffer, kDepth };

GBuffer Rasterize(const std::vector<ScreenVertex>& verts, const std::vector<Eigen::Vector3i>& faces, int width,
                  int height, bool perspective, RasterOutput output = RasterOutput::kGBuffer);

}  // namespace glint
