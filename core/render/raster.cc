#include "core/render/raster.h"

#include <algorithm>
#include <cmath>

#include "core/util/parallel.h"

namespace glint {

GBuffer Rasterize(const std::vector<ScreenVertex>& verts, const std::vector<Eigen::Vector3i>& faces, int width,
                  int height, bool perspective) {
  GBuffer g;
  g.width = width;
  g.height = height;
  const std::size_t n = static_cast<std::size_t>(width) * height;
  g.depth.assign(n, std::numeric_limits<float>::infinity());
  g.face.assign(n, -1);
  g.bary.assign(n, Eigen::Vector2f::Zero());
  // Rows are split into bands, one per thread; each band draws every triangle that
  // touches it, so no two threads write the same pixel.
  const int bands = std::min(NumThreads() * 4, std::max(1, height / 8));
  ParallelFor(bands, [&](std::size_t b0, std::size_t b1) {
    const int row_lo = static_cast<int>(b0 * height / bands);
    const int row_hi = static_cast<int>(b1 * height / bands) - 1;
    for (std::size_t fi = 0; fi < faces.size(); ++fi) {
      const auto& f = faces[fi];
      const ScreenVertex& a = verts[f[0]];
      const ScreenVertex& b = verts[f[1]];
      const ScreenVertex& c = verts[f[2]];
      if (!a.ok || !b.ok || !c.ok) continue;
      const double miny = std::min({a.y, b.y, c.y}), maxy = std::max({a.y, b.y, c.y});
      // Bounds clamped to the image before the cast: a huge coordinate (a vertex just
      // in front of the camera plane) must not overflow int.
      const int y0 = std::max(row_lo, static_cast<int>(std::ceil(std::max(miny, -1.0))));
      const int y1 = std::min(row_hi, static_cast<int>(std::floor(std::min(maxy, static_cast<double>(height)))));
      if (y0 > y1) continue;
      const double minx = std::min({a.x, b.x, c.x}), maxx = std::max({a.x, b.x, c.x});
      const int x0 = std::max(0, static_cast<int>(std::ceil(std::max(minx, -1.0))));
      const int x1 = std::min(width - 1, static_cast<int>(std::floor(std::min(maxx, static_cast<double>(width)))));
      if (x0 > x1) continue;
      const double area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
      if (!(std::abs(area) > 1e-12)) continue;
      const double inv_area = 1.0 / area;
      const double iza = perspective ? 1.0 / a.z : a.z;
      const double izb = perspective ? 1.0 / b.z : b.z;
      const double izc = perspective ? 1.0 / c.z : c.z;
      for (int y = y0; y <= y1; ++y) {
        for (int x = x0; x <= x1; ++x) {
          // Edge functions: weights of a, b, c in screen space.
          const double w0 = ((b.x - x) * (c.y - y) - (b.y - y) * (c.x - x)) * inv_area;
          const double w1 = ((c.x - x) * (a.y - y) - (c.y - y) * (a.x - x)) * inv_area;
          const double w2 = 1.0 - w0 - w1;
          if (w0 < -1e-9 || w1 < -1e-9 || w2 < -1e-9) continue;
          double z, l1, l2;
          if (perspective) {
            const double iz = w0 * iza + w1 * izb + w2 * izc;
            z = 1.0 / iz;
            l1 = w1 * izb * z;
            l2 = w2 * izc * z;
          } else {
            z = w0 * iza + w1 * izb + w2 * izc;
            l1 = w1;
            l2 = w2;
          }
          const std::size_t idx = static_cast<std::size_t>(y) * width + x;
          if (z < g.depth[idx]) {
            g.depth[idx] = static_cast<float>(z);
            g.face[idx] = static_cast<int>(fi);
            g.bary[idx] = Eigen::Vector2f(static_cast<float>(l1), static_cast<float>(l2));
          }
        }
      }
    }
  }, 1);
  return g;
}

}  // namespace glint
