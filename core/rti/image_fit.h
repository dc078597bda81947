#pragma once
// The image-space fit: the per-vertex Phong fit (core/fit) on an image grid, with
// normals from photometric stereo, a normal map or a depth map.
//
// Samples are built directly (vertex = cell; nothing to project or interpolate):
// an orthographic top view of a height field hides nothing, so there is no camera
// occlusion. Shadows: attached ones (N.L <= 0) are flagged as everywhere; cast
// shadows, which a flat grid cannot predict, are the samples photometric stereo
// rejected as darker than its Lambertian model, flagged kSampleShadowed (with given
// normals no photometric stereo runs and only the robust loss keeps them out).
// Samples photometric stereo rejected as brighter (highlights) are kept: they are
// what the specular lobe is fitted to.
#include <Eigen/Core>
#include <optional>
#include <vector>

#include "core/fit/fit_backend.h"
#include "core/fit/fitter.h"
#include "core/rti/image_grid.h"
#include "core/rti/photometric_stereo.h"
#include "core/rti/rti_stack.h"

namespace glint {

struct ImageFitOptions {
  FitterOptions fitter;              // the Phong fit; of the sampler only the grazing and highlight limits apply
  PhotometricStereoOptions stereo;   // when the normals come from the photos
  bool stereo_shadows = true;        // flag photometric stereo's dark outliers as shadowed for the Phong fit
  void Check() const;
};

// Given geometry; both empty: normals by photometric stereo and a flat grid.
struct ImageFitInput {
  std::vector<Eigen::Vector3d> normals;  // per grid vertex, RTI frame; zero: not fitted
  std::vector<float> heights;            // per grid vertex, cell units; empty: flat
};

struct ImageFit {
  Mesh mesh;                                      // the grid mesh (positions, normals used)
  Camera camera;                                  // orthographic, world = RTI frame
  std::vector<Eigen::Vector3d> normals;           // per vertex, zero where none
  std::optional<PhotometricStereoResult> stereo;  // when the normals came from the photos
  std::vector<VertexModel> model;                 // per vertex Phong parameters and what is determined
  std::vector<PhotoSamples> samples;              // what the fit saw (flags included)
};

// Vertex geometry of the grid mesh: pixel (col, row), view +z, visible when the
// vertex has a normal within the grazing-view limit.
VertexGeometry ImageGridGeometry(const Mesh& mesh, const ImageGrid& grid, const SamplerOptions& options);

// One PhotoSamples per photo of the stack, flagged as described above.
std::vector<PhotoSamples> ImageGridSamples(const RtiStack& stack, const ImageGrid& grid, const Camera& camera,
                                           const VertexGeometry& geom, const PhotometricStereoResult* stereo,
                                           const ImageFitOptions& options);

// Runs the fit (on `backend` when given, the CPU reference otherwise).
ImageFit FitImageSpace(const RtiStack& stack, const ImageGrid& grid, const ImageFitInput& input,
                       const ImageFitOptions& options, FitBackend* backend = nullptr);

// The model's linear RGB for vertex v under a light (RTI frame), view +z.
Eigen::Vector3d RelightVertex(const ImageFit& fit, int v, const LightSpec& light);

}  // namespace glint
