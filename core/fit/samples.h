#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace glint {

// Why a vertex-photo sample is not (fully) used. Several can be set.
enum SampleFlag : uint8_t {
  kSampleHidden = 1 << 0,     // not visible from the camera (occluded, off-image, back-facing)
  kSampleShadowed = 1 << 1,   // in cast shadow (light's depth map) or attached shadow (N.L <= 0)
  kSampleGrazing = 1 << 2,    // N.E or N.L below the grazing limit
  kSampleHighlight = 1 << 3,  // near the mirror direction: kept out of the seed's diffuse estimate only
  kSampleSaturated = 1 << 4,  // the 2x2 bilinear footprint touches a saturated pixel
  kSampleBadPixel = 1 << 5,   // NaN/Inf in the photo
};
// Flags that keep a sample out of every fit.
constexpr uint8_t kSampleUnusable =
    kSampleHidden | kSampleShadowed | kSampleGrazing | kSampleSaturated | kSampleBadPixel;

// What the camera sees of each vertex; fixed for a session (one camera, one pose).
struct VertexGeometry {
  std::vector<Eigen::Vector3d> normal_world;    // unit
  std::vector<Eigen::Vector3d> view_dir_world;  // unit, towards the camera (E)
  std::vector<Eigen::Vector2d> pixel;           // projection
  std::vector<uint8_t> visible;                 // 1 when seen unoccluded and not grazing
  int NumVertices() const { return static_cast<int>(normal_world.size()); }
};

// All vertices' samples of one photo.
struct PhotoSamples {
  std::string name;                    // photo path or id, for messages
  Eigen::Vector3d light_dir_world;     // unit, towards the light (L)
  Eigen::Vector3d light_rgb;           // S = intensity * colour
  std::vector<Eigen::Vector3f> rgb;    // linear, per vertex (0 where unusable)
  std::vector<uint8_t> flags;          // SampleFlag bits, per vertex
};

// One vertex's view of one photo, with the angle terms recomputed from N, L, E.
struct VertexSample {
  Eigen::Vector3d rgb;    // measured linear radiance
  Eigen::Vector3d light;  // S
  double n_dot_l = 0;
  double r_dot_e = 0;     // R = reflect(L, N)
  uint8_t flags = 0;
  int photo = 0;
};

// Collects vertex v's samples over `photos` (all flags kept; callers filter).
void GatherVertexSamples(const VertexGeometry& geom, const std::vector<PhotoSamples>& photos, int v,
                         std::vector<VertexSample>* out);

}  // namespace glint
