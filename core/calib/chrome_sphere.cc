#include "core/calib/chrome_sphere.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/util/error.h"

namespace glint {

namespace {

constexpr double kPi = 3.14159265358979323846;

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  return v[mid];
}

// Bilinear read of a CV_32F image; false outside.
bool Bilinear(const cv::Mat& img, double x, double y, double* v) {
  if (!(x >= 0 && y >= 0 && x <= img.cols - 1 && y <= img.rows - 1)) return false;
  const int x0 = std::min(static_cast<int>(x), img.cols - 2 < 0 ? 0 : img.cols - 2);
  const int y0 = std::min(static_cast<int>(y), img.rows - 2 < 0 ? 0 : img.rows - 2);
  const double fx = x - x0, fy = y - y0;
  const int x1 = std::min(x0 + 1, img.cols - 1), y1 = std::min(y0 + 1, img.rows - 1);
  const float* r0 = img.ptr<float>(y0);
  const float* r1 = img.ptr<float>(y1);
  *v = (1 - fy) * ((1 - fx) * r0[x0] + fx * r0[x1]) + fy * ((1 - fx) * r1[x0] + fx * r1[x1]);
  return true;
}

cv::Mat Smoothed(const cv::Mat& detection_image) {
  cv::Mat f;
  detection_image.convertTo(f, CV_32F);
  cv::GaussianBlur(f, f, cv::Size(0, 0), 1.0);
  return f;
}

struct RimPoints {
  std::vector<Eigen::Vector2d> points;
  std::vector<double> steps;
};

// The strongest brightness step along each ray, within the search band.
RimPoints CastRays(const cv::Mat& smooth, const ImageCircle& c, int rays, double search_fraction) {
  RimPoints out;
  const double r0 = c.radius_px;
  const double lo = std::max(1.0, r0 * (1.0 - search_fraction)), hi = r0 * (1.0 + search_fraction);
  const double step = 0.25;
  const int n = static_cast<int>((hi - lo) / step) + 1;
  std::vector<double> prof(n + 16);
  for (int k = 0; k < rays; ++k) {
    const double th = 2 * kPi * k / rays;
    const Eigen::Vector2d u(std::cos(th), std::sin(th));
    // Profile from lo - 2 px to hi + 2 px (8 samples of margin each side).
    bool ok = true;
    for (int i = 0; i < n + 16; ++i) {
      const double r = lo + (i - 8) * step;
      const Eigen::Vector2d p = c.center_px + r * u;
      if (!Bilinear(smooth, p.x(), p.y(), &prof[i])) {
        ok = false;
        break;
      }
    }
    if (!ok) continue;
    int best = -1;
    double best_d = 0;
    for (int i = 8; i < n + 8; ++i) {
      const double d = std::abs(prof[i + 4] - prof[i - 4]);  // over +-1 px
      if (d > best_d) {
        best_d = d;
        best = i;
      }
    }
    if (best < 0 || best_d < 2.0) continue;  // below two grey levels: no edge on this ray
    // Parabolic sub-sample peak of |D|.
    auto dval = [&](int i) { return std::abs(prof[i + 4] - prof[i - 4]); };
    double off = 0;
    if (best > 8 && best < n + 7) {
      const double a = dval(best - 1), b = dval(best), cc = dval(best + 1);
      const double den = a - 2 * b + cc;
      if (den < 0) off = std::clamp(0.5 * (a - cc) / den, -0.5, 0.5);
    }
    const double r = lo + (best - 8 + off) * step;
    out.points.push_back(c.center_px + r * u);
    out.steps.push_back(std::abs(prof[std::min(best + 8, n + 15)] - prof[std::max(best - 8, 0)]));
  }
  return out;
}

}  // namespace

void ChromeSphereOptions::Check() const {
  GLINT_CHECK_INPUT(min_radius_fraction > 0 && max_radius_fraction > min_radius_fraction && max_radius_fraction <= 1,
                    "chrome sphere: need 0 < min_radius_fraction < max_radius_fraction <= 1");
  GLINT_CHECK_INPUT(max_spheres >= 1 && max_spheres <= 16, "chrome sphere: max_spheres must be in 1..16");
  GLINT_CHECK_INPUT(rays >= 16 && rays <= 4096, "chrome sphere: rays must be in 16..4096");
  GLINT_CHECK_INPUT(search_fraction > 0 && search_fraction < 0.5, "chrome sphere: search_fraction must be in (0, 0.5)");
  GLINT_CHECK_INPUT(min_contrast >= 0 && min_contrast < 1, "chrome sphere: min_contrast must be in [0, 1)");
  GLINT_CHECK_INPUT(max_edge_rms_fraction > 0, "chrome sphere: max_edge_rms_fraction must be positive");
  GLINT_CHECK_INPUT(min_edge_coverage > 0 && min_edge_coverage <= 1, "chrome sphere: min_edge_coverage must be in (0, 1]");
  GLINT_CHECK_INPUT(max_aspect >= 1, "chrome sphere: max_aspect must be >= 1");
  if (region) GLINT_CHECK_INPUT(region->width > 0 && region->height > 0, "chrome sphere: the region is empty");
}

cv::Mat SphereDetectionImage(const std::vector<cv::Mat>& photos) {
  GLINT_CHECK_INPUT(!photos.empty(), "chrome sphere: no photos to find the sphere in");
  cv::Mat acc;
  for (const cv::Mat& p : photos) {
    GLINT_CHECK_INPUT(p.type() == CV_32FC3 || p.type() == CV_32F, "chrome sphere: photos must be linear float images");
    cv::Mat g;
    if (p.channels() == 3) cv::cvtColor(p, g, cv::COLOR_RGB2GRAY);
    else g = p;
    if (acc.empty()) acc = cv::Mat::zeros(g.size(), CV_32F);
    GLINT_CHECK_INPUT(g.size() == acc.size(), "chrome sphere: the photos differ in size");
    cv::Mat clean;
    cv::patchNaNs(g, 0);
    cv::max(g, 0, clean);
    acc += clean;
  }
  acc /= static_cast<double>(photos.size());
  cv::sqrt(acc, acc);
  // Scale so that the 97th percentile is 255: highlights (a small part of the image) saturate,
  // and a dark sphere's rim spans enough grey levels for the edge detector.
  std::vector<float> v(acc.begin<float>(), acc.end<float>());
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(0.97 * v.size()));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  const double top = std::max(1e-12f, v[k]);
  cv::Mat out;
  acc.convertTo(out, CV_8U, 255.0 / top);
  return out;
}

std::optional<ImageCircle> FitCircle(const std::vector<Eigen::Vector2d>& pts) {
  if (pts.size() < 3) return std::nullopt;
  Eigen::MatrixXd a(pts.size(), 3);
  Eigen::VectorXd b(pts.size());
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : pts) mean += p;
  mean /= static_cast<double>(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector2d q = pts[i] - mean;
    a.row(i) << q.x(), q.y(), 1.0;
    b[i] = -q.squaredNorm();
  }
  const Eigen::Vector3d s = a.colPivHouseholderQr().solve(b);
  Eigen::Vector2d c(-0.5 * s[0], -0.5 * s[1]);
  const double r2 = c.squaredNorm() - s[2];
  if (!(r2 > 0) || !std::isfinite(r2)) return std::nullopt;
  double r = std::sqrt(r2);
  // Gauss-Newton on the geometric distance.
  for (int it = 0; it < 20; ++it) {
    Eigen::Matrix3d jtj = Eigen::Matrix3d::Zero();
    Eigen::Vector3d jtr = Eigen::Vector3d::Zero();
    for (const auto& p : pts) {
      const Eigen::Vector2d d = (p - mean) - c;
      const double dn = d.norm();
      if (dn < 1e-12) continue;
      const Eigen::Vector3d j(-d.x() / dn, -d.y() / dn, -1.0);
      const double res = dn - r;
      jtj += j * j.transpose();
      jtr += j * res;
    }
    const Eigen::Vector3d delta = jtj.ldlt().solve(-jtr);
    if (!delta.allFinite()) break;
    c += delta.head<2>();
    r += delta[2];
    if (delta.norm() < 1e-9) break;
  }
  if (!(r > 0) || !std::isfinite(r)) return std::nullopt;
  return ImageCircle{c + mean, r};
}

std::optional<DetectedSphere> RefineSphereCircle(const cv::Mat& detection_image, const ImageCircle& initial,
                                                 const ChromeSphereOptions& options) {
  options.Check();
  GLINT_CHECK_INPUT(!detection_image.empty(), "chrome sphere: empty detection image");
  GLINT_CHECK_INPUT(initial.radius_px > 1 && initial.center_px.allFinite(),
                    "chrome sphere: circle needs a finite centre and a radius above 1 pixel");
  const cv::Mat smooth = Smoothed(detection_image);
  ImageCircle c = initial;
  DetectedSphere out;
  double band = options.search_fraction;
  for (int pass = 0; pass < 3; ++pass) {
    RimPoints rim = CastRays(smooth, c, options.rays, band);
    if (static_cast<int>(rim.points.size()) < 8) return std::nullopt;
    // Under a pinhole camera a sphere's outline is an ellipse (elongated towards the
    // image's edge), so outliers are judged against the best ellipse, and the circle is
    // fitted to the points that remain.
    std::vector<char> keep(rim.points.size(), 1);
    std::vector<double> res(rim.points.size(), 0);
    for (int it = 0; it < 4; ++it) {
      std::vector<cv::Point2f> in;
      for (std::size_t i = 0; i < rim.points.size(); ++i)
        if (keep[i]) in.emplace_back(static_cast<float>(rim.points[i].x()), static_cast<float>(rim.points[i].y()));
      if (in.size() < 8) return std::nullopt;
      const cv::RotatedRect e = cv::fitEllipseDirect(in);
      const double a = 0.5 * e.size.width, b = 0.5 * e.size.height;
      if (!(a > 1 && b > 1) || !std::isfinite(a) || !std::isfinite(b)) return std::nullopt;
      const double th = e.angle * kPi / 180.0, ct = std::cos(th), st = std::sin(th);
      for (std::size_t i = 0; i < rim.points.size(); ++i) {
        const Eigen::Vector2d d = rim.points[i] - Eigen::Vector2d(e.center.x, e.center.y);
        const double qx = ct * d.x() + st * d.y(), qy = -st * d.x() + ct * d.y();
        const double rho = std::hypot(qx / a, qy / b);
        res[i] = rho > 1e-12 ? std::abs(rho - 1.0) * std::hypot(qx, qy) / rho : 1e9;
      }
      std::vector<double> kept_res;
      for (std::size_t i = 0; i < res.size(); ++i) kept_res.push_back(res[i]);
      const double mad = 1.4826 * Median(kept_res);
      const double cut = std::max(3.0 * mad, 0.5);
      for (std::size_t i = 0; i < res.size(); ++i) keep[i] = res[i] <= cut;
      out.aspect = std::max(a, b) / std::min(a, b);
    }
    std::vector<Eigen::Vector2d> inliers;
    for (std::size_t i = 0; i < rim.points.size(); ++i)
      if (keep[i]) inliers.push_back(rim.points[i]);
    const std::optional<ImageCircle> fit = FitCircle(inliers);
    if (!fit) return std::nullopt;
    c = *fit;
    double ss = 0;
    int n = 0;
    std::vector<double> steps;
    out.rim_px.clear();
    for (std::size_t i = 0; i < rim.points.size(); ++i) {
      if (!keep[i]) continue;
      out.rim_px.push_back(rim.points[i]);
      ss += res[i] * res[i];
      ++n;
      steps.push_back(rim.steps[i]);
    }
    if (n < 8) return std::nullopt;
    out.circle = c;
    out.edge_rms_px = std::sqrt(ss / n);
    out.edge_coverage = static_cast<double>(n) / options.rays;
    out.contrast = Median(steps) / 255.0;
    band = std::max(0.03, 0.5 * band);
  }
  return out;
}

bool ValidateSphere(const DetectedSphere& s, const ChromeSphereOptions& o, std::string* why) {
  std::ostringstream msg;
  if (s.contrast < o.min_contrast)
    msg << "rim contrast " << s.contrast << " below " << o.min_contrast;
  else if (s.edge_rms_px > o.max_edge_rms_fraction * s.circle.radius_px + 0.3)
    msg << "outline not round: edge RMS " << s.edge_rms_px << " px at radius " << s.circle.radius_px;
  else if (s.aspect > o.max_aspect)
    msg << "outline too elongated for a sphere (axis ratio " << s.aspect << ")";
  else if (s.edge_coverage < o.min_edge_coverage)
    msg << "only " << static_cast<int>(100 * s.edge_coverage) << "% of the rim found";
  if (why) *why = msg.str();
  return msg.str().empty();
}

SphereSearch FindChromeSpheres(const cv::Mat& detection_image, const ChromeSphereOptions& options) {
  options.Check();
  GLINT_CHECK_INPUT(!detection_image.empty() && detection_image.type() == CV_8U,
                    "chrome sphere: the detection image must be a non-empty 8-bit grey image");
  cv::Rect roi(0, 0, detection_image.cols, detection_image.rows);
  if (options.region) {
    GLINT_CHECK_INPUT((*options.region & roi) == *options.region,
                      "chrome sphere: the region " << options.region->x << "," << options.region->y << " "
                                                   << options.region->width << "x" << options.region->height
                                                   << " leaves the " << roi.width << "x" << roi.height << " image");
    roi = *options.region;
  }
  const cv::Mat crop = detection_image(roi);
  const double shorter = std::min(detection_image.cols, detection_image.rows);
  const int min_r = std::max(3, static_cast<int>(options.min_radius_fraction * shorter));
  const int max_r = std::max(min_r + 1, static_cast<int>(options.max_radius_fraction * shorter));
  cv::Mat blurred;
  cv::GaussianBlur(crop, blurred, cv::Size(0, 0), 1.5);
  SphereSearch out;
  std::vector<std::string> rejections;
  // Candidates from a ladder of accumulator thresholds (a dim sphere's rim votes weakly;
  // a cluster of highlights votes strongly for a small circle), each refined and
  // validated; the validated ones are ranked by rim strength (median step x found
  // fraction x circumference), so the sphere beats the small circles inside it.
  std::vector<ImageCircle> guesses;
  for (double acc_threshold : {60.0, 40.0, 25.0}) {
    std::vector<cv::Vec3f> circles;
    cv::HoughCircles(blurred, circles, cv::HOUGH_GRADIENT, 1, min_r, 80, acc_threshold, min_r, max_r);
    for (std::size_t i = 0; i < circles.size() && i < 12; ++i) {
      const ImageCircle g{Eigen::Vector2d(circles[i][0] + roi.x, circles[i][1] + roi.y), circles[i][2]};
      bool seen = false;
      for (const auto& q : guesses)
        seen = seen || ((q.center_px - g.center_px).norm() < 2 && std::abs(q.radius_px - g.radius_px) < 2);
      if (!seen) guesses.push_back(g);
    }
  }
  std::vector<DetectedSphere> valid;
  for (const ImageCircle& guess : guesses) {
    const auto refined = RefineSphereCircle(detection_image, guess, options);
    std::string why;
    if (!refined) {
      rejections.push_back("no rim found around the candidate");
      continue;
    }
    if (!ValidateSphere(*refined, options, &why)) {
      rejections.push_back(why);
      continue;
    }
    const auto& c = refined->circle;
    if (c.radius_px < min_r * 0.9 || c.radius_px > max_r * 1.1 || c.center_px.x() < roi.x ||
        c.center_px.y() < roi.y || c.center_px.x() > roi.x + roi.width || c.center_px.y() > roi.y + roi.height)
      continue;
    valid.push_back(*refined);
  }
  auto strength = [](const DetectedSphere& d) { return d.contrast * d.edge_coverage * d.circle.radius_px; };
  std::sort(valid.begin(), valid.end(),
            [&](const DetectedSphere& a, const DetectedSphere& b) { return strength(a) > strength(b); });
  for (const DetectedSphere& d : valid) {
    if (static_cast<int>(out.spheres.size()) >= options.max_spheres) break;
    bool overlaps = false;
    for (const auto& s : out.spheres)
      overlaps = overlaps || (s.circle.center_px - d.circle.center_px).norm() < s.circle.radius_px + d.circle.radius_px;
    if (!overlaps) out.spheres.push_back(d);
  }
  if (out.spheres.empty()) {
    std::ostringstream msg;
    msg << "no chrome sphere found (radius " << min_r << ".." << max_r << " px";
    if (options.region) msg << ", inside the given region";
    msg << ")";
    if (!rejections.empty()) msg << "; best candidate rejected: " << rejections.front();
    out.failure = msg.str();
  }
  return out;
}

}  // namespace glint
