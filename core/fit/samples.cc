#include "core/fit/samples.h"

#include "core/model/phong.h"

namespace glint {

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
    s.light = ps.light_rgb;
    s.n_dot_l = n.dot(ps.light_dir_world);
    s.r_dot_e = Reflect(ps.light_dir_world, n).dot(e);
    s.flags = ps.flags[v];
    s.photo = static_cast<int>(p);
    out->push_back(s);
  }
}

}  // namespace glint
