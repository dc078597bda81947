#include "core/fit/sampler.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "core/model/phong.h"
#include "core/render/renderer.h"
#include "core/util/error.h"
#include "core/util/parallel.h"

namespace glint {
namespace {
double CosDeg(double deg) { return std::cos(deg * M_PI / 180.0); }
}  // namespace

void SamplerOptions::Check() const {
  GLINT_CHECK_INPUT(grazing_view_deg > 0 && grazing_view_deg <= 90, "sampler: grazing_view_deg must be in (0, 90]");
  GLINT_CHECK_INPUT(max_view_deg > 0 && max_view_deg <= 90, "sampler: max_view_deg must be in (0, 90]");
  GLINT_CHECK_INPUT(grazing_light_deg > 0 && grazing_light_deg <= 90, "sampler: grazing_light_deg must be in (0, 90]");
  GLINT_CHECK_INPUT(highlight_deg >= 0 && highlight_deg < 90, "sampler: highlight_deg must be in [0, 90)");
  GLINT_CHECK_INPUT(depth_tolerance_px > 0, "sampler: depth_tolerance_px must be positive");
  shadow.Check();
}

VertexGeometry ProjectVertexGeometry(const Mesh& mesh, const Camera& camera, const std::vector<ScreenVertex>& sv,
                                     const SamplerOptions& options, std::vector<DepthProbe>* probes) {
  options.Check();
  const int n = mesh.NumVertices();
  GLINT_CHECK(static_cast<int>(sv.size()) == n);
  VertexGeometry g;
  g.normal_world.resize(n);
  g.view_dir_world.resize(n);
  g.pixel.assign(n, Eigen::Vector2d(-1, -1));
  g.visible.assign(n, 0);
  g.position_world.resize(n);
  probes->assign(n, DepthProbe{});
  const double cos_view = CosDeg(options.max_view_deg);
  ParallelFor(n, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      const Eigen::Vector3d p = mesh.positions[i].cast<double>();
      g.position_world[i] = p;
      g.normal_world[i] = mesh.normals[i].cast<double>();
      g.view_dir_world[i] = p.allFinite() ? camera.ViewDirWorld(p) : Eigen::Vector3d::UnitZ();
      if (!mesh.valid.empty() && !mesh.valid[i]) continue;
      if (!sv[i].ok) continue;
      const Eigen::Vector2d px(sv[i].x, sv[i].y);
      g.pixel[i] = px;
      const double n_dot_e = g.normal_world[i].dot(g.view_dir_world[i]);
      if (!(n_dot_e > cos_view)) continue;
      if (!camera.InImage(px)) continue;  // also keeps huge coordinates out of the int casts
      const int x0 = static_cast<int>(std::floor(px.x())), y0 = static_cast<int>(std::floor(px.y()));
      if (x0 < 0 || y0 < 0 || x0 + 1 >= camera.width || y0 + 1 >= camera.height) continue;
      const double footprint =
          camera.model == CameraModel::kPinhole ? sv[i].z / camera.fx : 1.0 / camera.pixels_per_unit;
      const double tan_view = std::sqrt(std::max(0.0, 1.0 - n_dot_e * n_dot_e)) / n_dot_e;
      (*probes)[i] = {x0, y0, sv[i].z, options.depth_tolerance_px * footprint * (1.0 + tan_view)};
    }
  });
  return g;
}

uint8_t OwnSurfaceTaps(const DepthProbe& probe, const GBuffer& depth_map) {
  if (probe.tolerance < 0) return 0;
  uint8_t own = 0;
  for (int k = 0; k < 4; ++k) {
    const float d = depth_map.DepthAt(probe.x0 + (k & 1), probe.y0 + (k >> 1));
    if (std::abs(d - probe.depth) <= probe.tolerance) own |= static_cast<uint8_t>(1 << k);
  }
  return own;
}

namespace {

constexpr uint8_t kAllTaps = 0xF;

// The normal the surface shows through the read `f` (each weighted tap's face normal
// interpolated at the pixel centre, blended by weight; unit), or nullopt where a
// weighted tap shows no face.
std::optional<Eigen::Vector3d> ShownNormal(const Mesh& mesh, const GBuffer& g, const BilinearFootprint& f) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (int k = 0; k < 4; ++k) {
    if (!(f.weight[k] > 0)) continue;
    const int x = f.x0 + (k & 1), y = f.y0 + (k >> 1);
    const int fi = g.FaceAt(x, y);
    if (fi < 0) return std::nullopt;
    const Eigen::Vector2f bc = g.bary[static_cast<std::size_t>(y) * g.width + x];
    const double w[3] = {1.0 - bc.x() - bc.y(), bc.x(), bc.y()};
    for (int c = 0; c < 3; ++c) sum += f.weight[k] * w[c] * mesh.normals[mesh.faces[fi][c]].cast<double>();
  }
  if (!(sum.norm() > 1e-9)) return std::nullopt;
  return sum.normalized();
}

// Whether every weighted tap of `f` is one of the own-surface taps `own` of the 2x2 at
// (x0, y0).
bool ReadsOwnTaps(const BilinearFootprint& f, int x0, int y0, uint8_t own) {
  for (int k = 0; k < 4; ++k) {
    if (!(f.weight[k] > 0)) continue;
    const int dx = f.x0 + (k & 1) - x0, dy = f.y0 + (k >> 1) - y0;
    if (dx < 0 || dx > 1 || dy < 0 || dy > 1 || !(own & (1 << (dx + 2 * dy)))) return false;
  }
  return true;
}

// Vertex i's read moved to its own surface (SeeRimVertices); false where none is.
bool MoveReadToOwnSurface(const Mesh& mesh, const Camera& camera, const GBuffer& g, uint8_t own, double cos_view,
                          int i, VertexGeometry* geom) {
  const Eigen::Vector2d px = geom->pixel[i];
  const int x0 = static_cast<int>(std::floor(px.x())), y0 = static_cast<int>(std::floor(px.y()));
  // The projection itself, the 2x2's edges (the nearest point of each) and its corners.
  Eigen::Vector2d candidates[9] = {px,
                                   {px.x(), double(y0)},
                                   {px.x(), double(y0 + 1)},
                                   {double(x0), px.y()},
                                   {double(x0 + 1), px.y()}};
  for (int k = 0; k < 4; ++k) candidates[5 + k] = Eigen::Vector2d(x0 + (k & 1), y0 + (k >> 1));
  int order[9];
  for (int k = 0; k < 9; ++k) order[k] = k;
  std::stable_sort(order, order + 9, [&](int a, int b) {
    return (candidates[a] - px).squaredNorm() < (candidates[b] - px).squaredNorm();
  });
  const Eigen::Vector3d& view = geom->view_dir_world[i];
  for (int k : order) {
    const std::optional<BilinearFootprint> f = BilinearFootprintAt(camera.width, camera.height, candidates[k]);
    if (!f || !ReadsOwnTaps(*f, x0, y0, own)) continue;
    if (k == 0) return true;  // the projection reads its own surface alone: nothing moves
    const std::optional<Eigen::Vector3d> normal = ShownNormal(mesh, g, *f);
    if (!normal || !(normal->dot(view) > cos_view)) continue;
    geom->pixel[i] = candidates[k];
    geom->normal_world[i] = *normal;
    return true;
  }
  return false;
}

}  // namespace

void SeeRimVertices(const Mesh& mesh, const Camera& camera, const GBuffer& depth_map,
                    const std::vector<uint8_t>& own_taps, const SamplerOptions& options, VertexGeometry* geom) {
  GLINT_CHECK(static_cast<int>(own_taps.size()) == geom->NumVertices() && depth_map.width == camera.width &&
              depth_map.height == camera.height && !depth_map.face.empty());
  const double cos_view = CosDeg(options.max_view_deg);
  ParallelFor(own_taps.size(), [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      const uint8_t own = own_taps[i];
      if (own == 0 || own == kAllTaps || geom->visible[i]) continue;
      if (MoveReadToOwnSurface(mesh, camera, depth_map, own, cos_view, static_cast<int>(i), geom)) geom->visible[i] = 1;
    }
  });
}

VertexGeometry ComputeVertexGeometry(const Mesh& mesh, const Camera& camera, const SamplerOptions& options) {
  const std::vector<ScreenVertex> sv = ProjectVertices(mesh, camera);
  std::vector<DepthProbe> probes;
  VertexGeometry g = ProjectVertexGeometry(mesh, camera, sv, options, &probes);
  const GBuffer gb = Rasterize(sv, mesh.faces, camera.width, camera.height, camera.model == CameraModel::kPinhole);
  std::vector<uint8_t> own(probes.size(), 0);
  ParallelFor(probes.size(), [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      own[i] = OwnSurfaceTaps(probes[i], gb);
      g.visible[i] = own[i] == kAllTaps ? 1 : 0;
    }
  });
  if (options.sample_rim) SeeRimVertices(mesh, camera, gb, own, options, &g);
  return g;
}

PhotoSamples BeginPhotoSamples(const Camera& camera, const Photo& photo, const LightSpec& light, int num_vertices) {
  GLINT_CHECK_INPUT(photo.width() == camera.width && photo.height() == camera.height,
                    light.photo_path << ": photo is " << photo.width() << " x " << photo.height()
                                     << " but the camera is " << camera.width << " x " << camera.height);
  ValidateLightSpec(light, light.photo_path);
  PhotoSamples ps;
  ps.name = light.photo_path;
  ps.light_dir_world = camera.LightDirWorldFromRti(ValidateLightDir(light.dir_rti, light.photo_path));
  ps.light_rgb = light.Rgb();
  ps.rgb.assign(num_vertices, Eigen::Vector3f::Zero());
  ps.flags.assign(num_vertices, 0);
  return ps;
}

PhotoSamples SamplePhoto(const Mesh& mesh, const Camera& camera, const VertexGeometry& geom, const Photo& photo,
                         const LightSpec& light, const SamplerOptions& options) {
  options.Check();
  const int n = mesh.NumVertices();
  PhotoSamples ps = BeginPhotoSamples(camera, photo, light, n);
  if (light.IsNear()) {
    ps.near_lamp = NearLamp{*light.position_world, light.reference_distance};
    ps.near_dir_world.resize(n);
    ps.near_falloff.resize(n);
    for (int i = 0; i < n; ++i)
      NearLightAt(*ps.near_lamp, ps.light_dir_world, mesh.positions[i].cast<double>(), &ps.near_dir_world[i],
                  &ps.near_falloff[i]);
  }
  // A near lamp's cast shadows: a distant light along its direction from the object's
  // centre (as the renderer approximates them).
  std::optional<ShadowMap> shadow;
  if (options.cast_shadows) shadow.emplace(mesh, ps.light_dir_world, options.shadow);
  const double cos_light = CosDeg(options.grazing_light_deg);
  const double cos_highlight = CosDeg(options.highlight_deg);
  // The photo's pixels are read kPrefetchAhead vertices after they are asked for
  // (PrefetchBilinear): a 12 MP frame's reads wait on memory otherwise.
  constexpr std::size_t kPrefetchAhead = 16;
  ParallelFor(n, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      if (i + kPrefetchAhead < e && geom.visible[i + kPrefetchAhead])
        PrefetchBilinear(photo, geom.pixel[i + kPrefetchAhead]);
      uint8_t f = 0;
      if (!geom.visible[i]) f |= kSampleHidden;
      const Eigen::Vector3d& nrm = geom.normal_world[i];
      const Eigen::Vector3d l = ps.LightDirAt(static_cast<int>(i));
      const double nl = nrm.dot(l);
      if (!(nl > 0)) f |= kSampleShadowed;
      else if (nl < cos_light) f |= kSampleGrazing;
      const double re = Reflect(l, nrm).dot(geom.view_dir_world[i]);
      if (re > cos_highlight) f |= kSampleHighlight;
      if (!(f & (kSampleHidden | kSampleShadowed)) && shadow &&
          shadow->Occluded(mesh.positions[i].cast<double>(), nl))
        f |= kSampleShadowed;
      if (!(f & kSampleHidden)) {
        Eigen::Vector3f rgb;
        uint8_t pixel_flags = 0;
        if (SampleBilinear(photo, geom.pixel[i], &rgb, &pixel_flags)) {
          ps.rgb[i] = rgb;
        } else if (pixel_flags != 0) {
          if (pixel_flags & kPixelSaturated) f |= kSampleSaturated;
          if (pixel_flags & kPixelNonFinite) f |= kSampleBadPixel;
        } else {
          f |= kSampleHidden;
        }
        if (!ps.rgb[i].allFinite()) {
          ps.rgb[i].setZero();
          f |= kSampleBadPixel;
        }
      }
      ps.flags[i] = f;
    }
  });
  return ps;
}

}  // namespace glint
