#include "core/fit/samples.h"

#include "core/lights/lights.h"
#include "core/model/phong.h"

namespace glint {

void NearLightAt(const NearLamp& lamp, const Eigen::Vector3d& light_dir_world, const Eigen::Vector3d& point_world,
                 Eigen::Vector3f* dir_world, float* falloff) {
  const LightAtPoint at = NearLampAt(lamp.position_world, lamp.reference_distance, light_dir_world, point_world);
  *dir_world = at.dir_world.cast<float>();
  *falloff = static_cast<float>(at.falloff);
}

void GatherVertexSamples(const VertexGeometry& geom, const std::vector<PhotoSamples>& photos, int v,
                         std::vector<VertexSample>* out) {
  out->clear();
  out->reserve(photos.size());
  const Eigen::Vector3d& n = geom.normal_world[v];
  const Eigen::Vector3d& e = geom.view_dir_world[v];
  for (std::size_t p = 0; p < photos.size(); ++p) {
    const PhotoSamples& ps = photos[p];
    VertexSample s;
    s.rgb = ps.rgb[v].cast<double>();
    const Eigen::Vector3d l = ps.LightDirAt(v);
    s.light = ps.LightRgbAt(v);
    s.light_dir = l;
    s.n_dot_l = n.dot(l);
    s.r_dot_e = Reflect(l, n).dot(e);
    s.flags = ps.flags[v];
    s.photo = static_cast<int>(p);
    out->push_back(s);
  }
}

}  // namespace glint
