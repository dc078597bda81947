#include "core/render/raster.h"

#include <algorithm>
#include <cmath>

#include "core/util/parallel.h"

namespace glint {

namespace {

// Draws face f's pixels in rows [row_lo, row_hi]: plot(idx, z, w1, w2, izb, izc) where
// the face is nearer than depth[idx] (w1, w2: the screen-space weights of vertex 1 and
// 2; izb, izc: their 1 / z, or z without perspective).
template <typename Plot>
void DrawFace(const std::vector<ScreenVertex>& verts, const Eigen::Vector3i& f, int row_lo, int row_hi, int width,
              int height, bool perspective, const float* depth, const Plot& plot) {
  const ScreenVertex& a = verts[f[0]];
  const ScreenVertex& b = verts[f[1]];
  const ScreenVertex& c = verts[f[2]];
  if (!a.ok || !b.ok || !c.ok) return;
  const double miny = std::min({a.y, b.y, c.y}), maxy = std::max({a.y, b.y, c.y});
  // Bounds clamped to the image before the cast: a huge coordinate (a vertex just
  // in front of the camera plane) must not overflow int.
  const int y0 = std::max(row_lo, static_cast<int>(std::ceil(std::max(miny, -1.0))));
  const int y1 = std::min(row_hi, static_cast<int>(std::floor(std::min(maxy, static_cast<double>(height)))));
  if (y0 > y1) return;
  const double minx = std::min({a.x, b.x, c.x}), maxx = std::max({a.x, b.x, c.x});
  const int x0 = std::max(0, static_cast<int>(std::ceil(std::max(minx, -1.0))));
  const int x1 = std::min(width - 1, static_cast<int>(std::floor(std::min(maxx, static_cast<double>(width)))));
  if (x0 > x1) return;
  const double area = (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
  if (!(std::abs(area) > 1e-12)) return;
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
      const double iz = w0 * iza + w1 * izb + w2 * izc;
      const double z = perspective ? 1.0 / iz : iz;
      const std::size_t idx = static_cast<std::size_t>(y) * width + x;
      if (z < depth[idx]) plot(idx, z, w1, w2, izb, izc);
    }
  }
}

}  // namespace

GBuffer Rasterize(const std::vector<ScreenVertex>& verts, const std::vector<Eigen::Vector3i>& faces, int width,
                  int height, bool perspective, RasterOutput output) {
  GBuffer g;
  g.width = width;
  g.height = height;
  const std::size_t n = static_cast<std::size_t>(width) * height;
  g.depth.assign(n, std::numeric_limits<float>::infinity());
  if (output == RasterOutput::kDepth) {
    // Depth alone: the stored float is the rounded minimum whatever the order the faces
    // come in, so each thread draws its own share of the faces over the whole image
    // into its own buffer, and the buffers merge by the minimum: the same depths as
    // the GBuffer path bit for bit, each face set up once instead of once per band.
    const std::size_t parts = std::max<std::size_t>(1, std::min<std::size_t>(NumThreads(), faces.size() / 4096));
    std::vector<std::vector<float>> own(parts - 1, std::vector<float>(n, std::numeric_limits<float>::infinity()));
    ParallelFor(parts, [&](std::size_t p0, std::size_t p1) {
      for (std::size_t p = p0; p < p1; ++p) {
        float* depth = p == 0 ? g.depth.data() : own[p - 1].data();
        for (std::size_t fi = p * faces.size() / parts; fi < (p + 1) * faces.size() / parts; ++fi)
          DrawFace(verts, faces[fi], 0, height - 1, width, height, perspective, depth,
                   [&](std::size_t idx, double z, double, double, double, double) { depth[idx] = static_cast<float>(z); });
      }
    }, 1);
    ParallelFor(n, [&](std::size_t b, std::size_t e) {
      for (const std::vector<float>& d : own)
        for (std::size_t i = b; i < e; ++i) g.depth[i] = std::min(g.depth[i], d[i]);
    }, 1 << 16);
    return g;
  }
  g.face.assign(n, -1);
  g.bary.assign(n, Eigen::Vector2f::Zero());
  // Rows are split into bands, one per thread; each band draws every triangle that
  // touches it, so no two threads write the same pixel.
  const int bands = std::min(NumThreads() * 4, std::max(1, height / 8));
  ParallelFor(bands, [&](std::size_t b0, std::size_t b1) {
    const int row_lo = static_cast<int>(b0 * height / bands);
    const int row_hi = static_cast<int>(b1 * height / bands) - 1;
    for (std::size_t fi = 0; fi < faces.size(); ++fi)
      DrawFace(verts, faces[fi], row_lo, row_hi, width, height, perspective, g.depth.data(),
               [&](std::size_t idx, double z, double w1, double w2, double izb, double izc) {
                 // Perspective-correct weights of vertex 1 and 2.
                 const double l1 = perspective ? w1 * izb * z : w1, l2 = perspective ? w2 * izc * z : w2;
                 g.depth[idx] = static_cast<float>(z);
                 g.face[idx] = static_cast<int>(fi);
                 g.bary[idx] = Eigen::Vector2f(static_cast<float>(l1), static_cast<float>(l2));
               });
  }, 1);
  return g;
}

}  // namespace glint
