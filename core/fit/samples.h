#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <optional>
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
  // unit: the vertex's, or where its read moved off the projection (within a pixel of a
  // silhouette, SamplerOptions::sample_rim) the normal the surface shows there
  std::vector<Eigen::Vector3d> normal_world;
  std::vector<Eigen::Vector3d> view_dir_world;  // unit, towards the camera (E)
  std::vector<Eigen::Vector2d> pixel;           // where the vertex is read: its projection, or the rim's moved read
  std::vector<uint8_t> visible;                 // 1 when seen unoccluded and not grazing
  // The vertex's position, world: where a near lamp's direction and falloff are taken
  // (the float backends need it for near lamps; empty in geometries built without a mesh).
  std::vector<Eigen::Vector3d> position_world;
  int NumVertices() const { return static_cast<int>(normal_world.size()); }
};

// A near lamp as the fit keeps it (LightSpec::position_world, reference_distance).
struct NearLamp {
  Eigen::Vector3d position_world = Eigen::Vector3d::Zero();  // world units
  double reference_distance = 1.0;                            // where the radiance is light_rgb
};

// A near lamp's light at `point_world` as the fit stores it (float, as
// PhotoSamples::near_dir_world and near_falloff hold it): the sampler's and the sample
// store's values, bit for bit the same.
void NearLightAt(const NearLamp& lamp, const Eigen::Vector3d& light_dir_world, const Eigen::Vector3d& point_world,
                 Eigen::Vector3f* dir_world, float* falloff);

// All vertices' samples of one photo.
struct PhotoSamples {
  std::string name;                    // photo path or id, for messages
  Eigen::Vector3d light_dir_world;     // unit, towards the light (L)
  Eigen::Vector3d light_rgb;           // S = intensity * colour
  std::vector<Eigen::Vector3f> rgb;    // linear, per vertex (0 where unusable)
  std::vector<uint8_t> flags;          // SampleFlag bits, per vertex
  // A near lamp's per-vertex light (empty for a distant light): the unit direction
  // towards the lamp (light_dir_world is then the one from the object's centre) and
  // the falloff (reference distance / d)^2 that scales light_rgb.
  std::vector<Eigen::Vector3f> near_dir_world;
  std::vector<float> near_falloff;
  // The lamp those come from (set with them by the sampler): what the compact store
  // keeps of a near lamp instead of the per-vertex arrays.
  std::optional<NearLamp> near_lamp;

  bool IsNear() const { return !near_dir_world.empty(); }
  // Vertex v's light direction (unit, towards the light) and radiance scale S.
  Eigen::Vector3d LightDirAt(int v) const {
    return IsNear() ? Eigen::Vector3d(near_dir_world[v].cast<double>()) : light_dir_world;
  }
  Eigen::Vector3d LightRgbAt(int v) const { return IsNear() ? Eigen::Vector3d(near_falloff[v] * light_rgb) : light_rgb; }
};

// One vertex's view of one photo, with the angle terms recomputed from N, L, E.
struct VertexSample {
  Eigen::Vector3d rgb;    // measured linear radiance
  Eigen::Vector3d light;  // S (a near lamp's falloff included)
  Eigen::Vector3d light_dir = Eigen::Vector3d::UnitZ();  // L: unit, world frame, towards the light
  double n_dot_l = 0;
  double r_dot_e = 0;     // R = reflect(L, N)
  uint8_t flags = 0;
  int photo = 0;
};

// Collects vertex v's samples over `photos` (all flags kept; callers filter).
void GatherVertexSamples(const VertexGeometry& geom, const std::vector<PhotoSamples>& photos, int v,
                         std::vector<VertexSample>* out);

class SampleStore;  // core/fit/sample_store.h

// A read-only view of a fit's photos: float samples in RAM (the CPU reference) or
// the compact store of the float backends (in RAM or spilled to disk). Implicit from
// either; the source must outlive the view.
class SampleSet {
 public:
  SampleSet(const std::vector<PhotoSamples>& photos) : photos_(&photos) {}  // NOLINT: implicit on purpose
  SampleSet(const SampleStore& store) : store_(&store) {}                   // NOLINT: implicit on purpose
  std::size_t size() const;
  bool empty() const { return size() == 0; }
  const Eigen::Vector3d& LightDirWorld(std::size_t p) const;
  const Eigen::Vector3d& LightRgb(std::size_t p) const;
  // Photo p's light at vertex v: a near lamp's own direction and falloff-scaled S
  // (the store's from its vertex positions), else LightDirWorld / LightRgb.
  Eigen::Vector3d LightDirAt(std::size_t p, int v) const;
  Eigen::Vector3d LightRgbAt(std::size_t p, int v) const;
  // Photo p's identity while it is in the set (its flags' address for float photos,
  // the store's serial number): a cache of per-photo data keys on it.
  uint64_t PhotoId(std::size_t p) const;
  // Photo p's SampleFlag bits at `vertices`.
  void Flags(std::size_t p, const std::vector<int>& vertices, std::vector<uint8_t>* out) const;
  // Calls fn(i, samples) with the samples of vertices[i] (as GatherVertexSamples gives
  // them) for every i, or of vertex i for every vertex when `vertices` is nullptr. fn
  // runs on several threads at once; a spilled store is read in vertex chunks.
  void ForEachVertex(const VertexGeometry& geom, const std::vector<int>* vertices,
                     const std::function<void(std::size_t i, const std::vector<VertexSample>& samples)>& fn) const;
  // The float photos, or nullptr for a store.
  const std::vector<PhotoSamples>* Floats() const { return photos_; }
  const SampleStore* Store() const { return store_; }

 private:
  const std::vector<PhotoSamples>* photos_ = nullptr;
  const SampleStore* store_ = nullptr;
};

}  // namespace glint
