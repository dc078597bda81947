#include "core/sim/effects.h"

#include <cmath>

#include "core/util/color.h"

namespace glint {

const std::array<Eigen::Vector3d, 24>& ColorCheckerLinearSrgb() {
  // sRGB codes of the ColorChecker Classic (BabelColor averages), linearised.
  static const std::array<Eigen::Vector3d, 24> table = [] {
    const int codes[24][3] = {{115, 82, 68},   {194, 150, 130}, {98, 122, 157},  {87, 108, 67},   {133, 128, 177},
                              {103, 189, 170}, {214, 126, 44},  {80, 91, 166},   {193, 90, 99},   {94, 60, 108},
                              {157, 188, 64},  {224, 163, 46},  {56, 61, 150},   {70, 148, 73},   {175, 54, 60},
                              {231, 199, 31},  {187, 86, 149},  {8, 133, 161},   {243, 243, 242}, {200, 200, 200},
                              {160, 160, 160}, {122, 122, 121}, {85, 85, 85},    {52, 52, 52}};
    std::array<Eigen::Vector3d, 24> t;
    for (int i = 0; i < 24; ++i)
      for (int c = 0; c < 3; ++c) t[i][c] = SrgbToLinear(codes[i][c] / 255.0);
    return t;
  }();
  return table;
}

namespace {

Eigen::Vector3d WorldRay(const Camera& cam, int x, int y, Eigen::Vector3d* origin_world) {
  const Eigen::Matrix3d r_wc = cam.RotationCamFromWorld().transpose();
  const Eigen::Vector3d t = cam.cam_from_world.topRightCorner<3, 1>();
  const Eigen::Vector2d px(x, y);
  *origin_world = r_wc * (cam.RayOriginCam(px) - t);
  return r_wc * cam.RayDirCam(px);
}

// Depth of a world point along the camera's view axis (what the G-buffer stores).
double ViewDepth(const Camera& cam, const Eigen::Vector3d& p) { return cam.CamFromWorld(p).z(); }

}  // namespace

void DrawChromeSphere(const ChromeSphereEffect& fx, const ChromeSphereTruth& s, const Camera& cam,
                      const Eigen::Vector3d& l, const Eigen::Vector3d& light_rgb, const GBuffer& g, cv::Mat* image) {
  const double cos_r = std::cos(fx.light_angular_radius_deg * M_PI / 180.0);
  const double sigma = 1.0 - cos_r;
  // Supersample 3x3 per pixel so the highlight has a sub-pixel accurate centre.
  for (int y = 0; y < cam.height; ++y) {
    for (int x = 0; x < cam.width; ++x) {
      Eigen::Vector3d acc = Eigen::Vector3d::Zero();
      int hits = 0;
      for (int sy = -1; sy <= 1; ++sy) {
        for (int sx = -1; sx <= 1; ++sx) {
          Eigen::Vector3d o;
          const Eigen::Vector2d px(x + sx / 3.0, y + sy / 3.0);
          const Eigen::Matrix3d r_wc = cam.RotationCamFromWorld().transpose();
          const Eigen::Vector3d t = cam.cam_from_world.topRightCorner<3, 1>();
          o = r_wc * (cam.RayOriginCam(px) - t);
          const Eigen::Vector3d d = r_wc * cam.RayDirCam(px);
          const Eigen::Vector3d oc = o - s.center_world;
          const double b = oc.dot(d), c = oc.squaredNorm() - s.radius * s.radius;
          const double disc = b * b - c;
          if (disc < 0) continue;
          const double tt = -b - std::sqrt(disc);
          if (tt <= 0) continue;
          const Eigen::Vector3d p = o + tt * d;
          if (ViewDepth(cam, p) >= g.DepthAt(x, y)) continue;
          const Eigen::Vector3d n = (p - s.center_world).normalized();
          const Eigen::Vector3d refl = d - 2.0 * d.dot(n) * n;
          const double cos_a = refl.dot(l);
          const double lamp = fx.highlight * std::exp(-0.5 * std::pow((1.0 - cos_a) / sigma, 2.0));
          acc += light_rgb * lamp + Eigen::Vector3d::Constant(fx.environment);
          ++hits;
        }
      }
      if (hits == 0) continue;
      // Blend with what is behind by coverage (anti-aliased rim).
      auto& px = image->at<cv::Vec3f>(y, x);
      const double cov = hits / 9.0;
      for (int c = 0; c < 3; ++c) px[c] = static_cast<float>((1 - cov) * px[c] + acc[c] / 9.0);
    }
  }
}

void DrawColorChecker(const ColorCheckerTruth& chart, const Camera& cam, const Eigen::Vector3d& l,
                      const Eigen::Vector3d& light_rgb, const GBuffer& g, cv::Mat* image) {
  // right x down points away from the camera (camera x right, y down, z forward): the
  // chart's front normal is down x right.
  const Eigen::Vector3d n = chart.down_world.cross(chart.right_world).normalized();  // faces the camera
  const double nl = std::max(0.0, n.dot(l));
  for (int y = 0; y < cam.height; ++y) {
    for (int x = 0; x < cam.width; ++x) {
      Eigen::Vector3d o;
      const Eigen::Vector3d d = WorldRay(cam, x, y, &o);
      const double denom = d.dot(n);
      if (std::abs(denom) < 1e-12) continue;
      const double t = (chart.center_world - o).dot(n) / denom;
      if (t <= 0) continue;
      const Eigen::Vector3d p = o + t * d;
      if (ViewDepth(cam, p) >= g.DepthAt(x, y)) continue;
      const double u = (p - chart.center_world).dot(chart.right_world) / chart.width + 0.5;
      const double v = (p - chart.center_world).dot(chart.down_world) / chart.height + 0.5;
      if (u < 0 || u > 1 || v < 0 || v > 1) continue;
      // 6 x 4 cells; each patch fills the inner 80% of its cell, the rest is black frame.
      const double cu = u * 6, cv = v * 4;
      const int col = std::min(5, static_cast<int>(cu)), row = std::min(3, static_cast<int>(cv));
      const double fu = cu - col, fv = cv - row;
      Eigen::Vector3d albedo = Eigen::Vector3d::Constant(0.01);
      if (fu > 0.1 && fu < 0.9 && fv > 0.1 && fv < 0.9) albedo = chart.patch_linear_rgb[row * 6 + col];
      const Eigen::Vector3d rgb = albedo.cwiseProduct(light_rgb) * nl;
      image->at<cv::Vec3f>(y, x) = cv::Vec3f(static_cast<float>(rgb.x()), static_cast<float>(rgb.y()),
                                             static_cast<float>(rgb.z()));
    }
  }
}

void ApplySensorEffects(const Effects& fx, const Camera& cam, std::mt19937_64* rng, cv::Mat* image) {
  const double cxn = 0.5 * (cam.width - 1), cyn = 0.5 * (cam.height - 1);
  const double r2_corner = cxn * cxn + cyn * cyn;
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int y = 0; y < image->rows; ++y) {
    auto* row = image->ptr<cv::Vec3f>(y);
    for (int x = 0; x < image->cols; ++x) {
      double v[3] = {row[x][0], row[x][1], row[x][2]};
      if (fx.vignetting) {
        const double r2 = ((x - cxn) * (x - cxn) + (y - cyn) * (y - cyn)) / r2_corner;
        for (double& c : v) c *= 1.0 - fx.vignetting->strength * r2;
      }
      if (fx.color_cast)
        for (int c = 0; c < 3; ++c) v[c] *= fx.color_cast->rgb[c];
      if (fx.sensor_noise) {
        for (double& c : v) {
          const double var = fx.sensor_noise->read_sigma * fx.sensor_noise->read_sigma +
                             fx.sensor_noise->shot_gain * std::max(0.0, c);
          c += std::sqrt(var) * normal(*rng);
        }
      }
      for (int c = 0; c < 3; ++c) row[x][c] = static_cast<float>(std::clamp(v[c], 0.0, 1.0));
    }
  }
}

cv::Mat EncodeImage(const Effects& fx, const cv::Mat& rgb) {
  const int bits = fx.quantization ? fx.quantization->bits : 16;
  const bool srgb = bits == 8 && fx.quantization && fx.quantization->srgb;
  const double levels = std::pow(2.0, bits) - 1.0;
  cv::Mat out(rgb.rows, rgb.cols, bits == 8 ? CV_8UC3 : CV_16UC3);
  for (int y = 0; y < rgb.rows; ++y) {
    const auto* in = rgb.ptr<cv::Vec3f>(y);
    for (int x = 0; x < rgb.cols; ++x) {
      for (int c = 0; c < 3; ++c) {
        double v = std::clamp(static_cast<double>(in[x][2 - c]), 0.0, 1.0);  // RGB -> BGR
        if (srgb) v = LinearToSrgb(v);
        const double q = std::round(v * levels);
        if (bits == 8) out.at<cv::Vec3b>(y, x)[c] = static_cast<uint8_t>(q);
        else out.at<cv::Vec3w>(y, x)[c] = static_cast<uint16_t>(std::lround(q * 65535.0 / levels));
      }
    }
  }
  return out;
}

}  // namespace glint
