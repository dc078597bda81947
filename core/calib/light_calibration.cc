#include "core/calib/light_calibration.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "core/lights/lp_file.h"
#include "core/util/error.h"

namespace glint {

void LightCalibrationOptions::Check() const {
  sphere.Check();
  highlight.Check();
  for (const auto& c : manual_spheres)
    GLINT_CHECK_INPUT(c.radius_px > 1 && c.center_px.allFinite(),
                      "light calibration: a manual sphere needs a finite centre and a radius above 1 pixel");
  GLINT_CHECK_INPUT(max_disagreement_deg > 0, "light calibration: max_disagreement_deg must be positive");
}

namespace {

cv::Mat Grey(const Photo& p) {
  cv::Mat g;
  cv::cvtColor(p.rgb, g, cv::COLOR_RGB2GRAY);
  return g;
}

cv::Mat SaturatedMask(const Photo& p) {
  cv::Mat m;
  if (p.unusable.empty()) return m;
  cv::bitwise_and(p.unusable, cv::Scalar(kPixelSaturated), m);
  return m;
}

}  // namespace

PhotoLightResult LightFromPhoto(const Photo& photo, const std::string& name, const std::vector<DetectedSphere>& spheres,
                                ViewRayModel view, const Camera* camera, const LightCalibrationOptions& options) {
  PhotoLightResult r;
  r.photo = name;
  const cv::Mat grey = Grey(photo), sat = SaturatedMask(photo);
  std::vector<Eigen::Vector3d> dirs;
  std::vector<std::string> flags;
  for (std::size_t s = 0; s < spheres.size(); ++s) {
    SphereLight sl;
    sl.highlight = FindHighlight(grey, sat, spheres[s].circle, options.highlight);
    if (std::isfinite(sl.highlight.center_px.x()) && sl.highlight.status != HighlightStatus::kNoHighlight &&
        sl.highlight.status != HighlightStatus::kSphereInShadow)
      sl.light_dir_rti =
          LightDirRtiFromHighlight(spheres[s].circle, sl.highlight.center_px, view, camera, &spheres[s].rim_px);
    if (sl.highlight.status != HighlightStatus::kOk) {
      std::string f = HighlightStatusName(sl.highlight.status);
      if (spheres.size() > 1) f = "sphere " + std::to_string(s + 1) + ": " + f;
      flags.push_back(f);
    }
    // Only clean highlights feed the combined direction when any sphere has one.
    if (sl.light_dir_rti && sl.highlight.status == HighlightStatus::kOk) dirs.push_back(*sl.light_dir_rti);
    r.per_sphere.push_back(sl);
  }
  if (dirs.empty())  // fall back to flagged directions (kept, but the photo is not usable)
    for (const auto& sl : r.per_sphere)
      if (sl.light_dir_rti) dirs.push_back(*sl.light_dir_rti);
  if (const auto c = CombineDirections(dirs)) {
    r.light_dir_rti = c->light_dir_rti;
    r.disagreement_deg = c->max_disagreement_deg;
    if (c->max_disagreement_deg > options.max_disagreement_deg) {
      char buf[96];
      std::snprintf(buf, sizeof buf, "spheres disagree by %.1f deg", c->max_disagreement_deg);
      flags.push_back(buf);
    }
    if (r.light_dir_rti->z() < 0) flags.push_back("light below the horizon");
  } else {
    flags.push_back("no direction");
  }
  const bool any_ok = std::any_of(r.per_sphere.begin(), r.per_sphere.end(), [](const SphereLight& sl) {
    return sl.highlight.status == HighlightStatus::kOk && sl.light_dir_rti;
  });
  // With several spheres one failed highlight is tolerated when the others agree.
  bool only_tolerable = true;
  for (const auto& f : flags)
    only_tolerable = only_tolerable && f.rfind("sphere ", 0) == 0 && spheres.size() > 1;
  r.usable = r.light_dir_rti && any_ok && (flags.empty() || only_tolerable);
  std::ostringstream fl;
  for (std::size_t i = 0; i < flags.size(); ++i) fl << (i ? "; " : "") << flags[i];
  r.flags = fl.str();
  return r;
}

std::optional<LightCalibration> CalibrateLights(const std::vector<Photo>& photos, const std::vector<std::string>& names,
                                                const Camera* camera, const LightCalibrationOptions& options,
                                                std::string* failure) {
  options.Check();
  GLINT_CHECK_INPUT(!photos.empty(), "light calibration: no photos");
  GLINT_CHECK_INPUT(names.size() == photos.size(), "light calibration: one name per photo");
  for (std::size_t i = 0; i < photos.size(); ++i)
    GLINT_CHECK_INPUT(photos[i].rgb.size() == photos[0].rgb.size(),
                      names[i] << ": " << photos[i].width() << "x" << photos[i].height() << " differs from "
                               << names[0] << " (" << photos[0].width() << "x" << photos[0].height()
                               << "); a fixed camera gives photos of one size");
  if (camera)
    GLINT_CHECK_INPUT(camera->width == photos[0].width() && camera->height == photos[0].height(),
                      "light calibration: the camera is " << camera->width << "x" << camera->height << " but the photos are "
                                                          << photos[0].width() << "x" << photos[0].height());
  LightCalibration out;
  out.view = options.view;
  if (!camera || camera->model != CameraModel::kPinhole) out.view = ViewRayModel::kOrthographic;
  if (!options.manual_spheres.empty()) {
    for (const auto& c : options.manual_spheres) {
      DetectedSphere s;
      s.circle = c;
      s.manual = true;
      out.spheres.push_back(s);
    }
  } else {
    std::vector<cv::Mat> rgb;
    for (const auto& p : photos) rgb.push_back(p.rgb);
    const SphereSearch search = FindChromeSpheres(SphereDetectionImage(rgb), options.sphere);
    if (search.spheres.empty()) {
      if (failure) *failure = search.failure;
      return std::nullopt;
    }
    out.spheres = search.spheres;
  }
  for (std::size_t i = 0; i < photos.size(); ++i)
    out.photos.push_back(LightFromPhoto(photos[i], names[i], out.spheres, out.view, camera, options));
  return out;
}

void OverrideLightDirection(LightCalibration* cal, const std::string& photo, const Eigen::Vector3d& dir) {
  const Eigen::Vector3d d = ValidateLightDir(dir, "direction for " + photo);
  PhotoLightResult* hit = nullptr;
  int matches = 0;
  for (auto& p : cal->photos) {
    const std::size_t slash = p.photo.find_last_of('/');
    const std::string base = slash == std::string::npos ? p.photo : p.photo.substr(slash + 1);
    if (p.photo == photo || base == photo) {
      hit = &p;
      ++matches;
    }
  }
  GLINT_CHECK_INPUT(matches == 1, "direction for " << photo << ": " << (matches ? "several photos" : "no photo")
                                                   << " of that name in the calibration");
  hit->light_dir_rti = d;
  hit->usable = true;
  hit->disagreement_deg = 0;
  hit->flags = hit->flags.empty() ? "given" : "given (was: " + hit->flags + ")";
}

std::vector<Eigen::Vector3d> ReadDirectionList(const std::string& path) {
  std::vector<Eigen::Vector3d> out;
  if (path.size() > 3 && path.substr(path.size() - 3) == ".lp") {
    for (const auto& l : ReadLpFile(path)) out.push_back(l.dir_rti);
    return out;
  }
  std::ifstream in(path);
  GLINT_CHECK_INPUT(in, path << ": cannot open the direction list");
  std::string line;
  int line_no = 1;
  long long n = -1;
  GLINT_CHECK_INPUT(std::getline(in, line), path << ": empty file");
  {
    std::istringstream ls(line);
    std::string rest;
    GLINT_CHECK_INPUT((ls >> n) && !(ls >> rest) && n > 0 && n <= 100000,
                      path << ":1: expected the number of directions (1..100000)");
  }
  while (static_cast<long long>(out.size()) < n && std::getline(in, line)) {
    ++line_no;
    std::istringstream ls(line);
    Eigen::Vector3d d;
    std::string rest;
    GLINT_CHECK_INPUT((ls >> d.x() >> d.y() >> d.z()) && !(ls >> rest),
                      path << ":" << line_no << ": expected three numbers x y z");
    GLINT_CHECK_INPUT(d.allFinite() && d.norm() > 1e-9, path << ":" << line_no << ": zero or non-finite direction");
    out.push_back(d.normalized());
  }
  GLINT_CHECK_INPUT(static_cast<long long>(out.size()) == n,
                    path << ": declares " << n << " directions but holds " << out.size());
  return out;
}

std::string FormatLightTable(const LightCalibration& cal, const std::vector<Eigen::Vector3d>* reference) {
  std::ostringstream out;
  char buf[512];
  for (std::size_t s = 0; s < cal.spheres.size(); ++s) {
    const auto& sp = cal.spheres[s];
    std::snprintf(buf, sizeof buf,
                  "sphere %zu: centre (%.2f, %.2f) px, radius %.2f px%s", s + 1, sp.circle.center_px.x(),
                  sp.circle.center_px.y(), sp.circle.radius_px, sp.manual ? " (given)\n" : "");
    out << buf;
    if (sp.manual) continue;
    std::snprintf(buf, sizeof buf,
                  "; rim contrast %.3f, edge RMS %.2f px to the best ellipse (axis ratio %.3f), rim found on %.0f%% "
                  "of rays\n",
                  sp.contrast, sp.edge_rms_px, sp.aspect, 100 * sp.edge_coverage);
    out << buf;
  }
  out << "view rays: " << (cal.view == ViewRayModel::kPerspective ? "perspective (camera model)" : "orthographic") << "\n";
  out << "| photo | highlight px | light x | light y | light z | azimuth deg | elevation deg |";
  if (cal.spheres.size() > 1) out << " spheres agree deg |";
  if (reference) out << " error deg |";
  out << " flags |\n|---|---|---|---|---|---|---|";
  if (cal.spheres.size() > 1) out << "---|";
  if (reference) out << "---|";
  out << "---|\n";
  std::vector<double> errors;
  for (std::size_t i = 0; i < cal.photos.size(); ++i) {
    const auto& p = cal.photos[i];
    std::string hl = "-";
    if (!p.per_sphere.empty() && std::isfinite(p.per_sphere[0].highlight.center_px.x())) {
      std::snprintf(buf, sizeof buf, "%.2f, %.2f", p.per_sphere[0].highlight.center_px.x(),
                    p.per_sphere[0].highlight.center_px.y());
      hl = buf;
    }
    out << "| " << p.photo << " | " << hl << " | ";
    if (p.light_dir_rti) {
      const Eigen::Vector3d& d = *p.light_dir_rti;
      const double az = std::atan2(d.y(), d.x()) * 180 / M_PI;
      const double el = std::asin(std::clamp(d.z(), -1.0, 1.0)) * 180 / M_PI;
      std::snprintf(buf, sizeof buf, "%.4f | %.4f | %.4f | %.1f | %.1f |", d.x(), d.y(), d.z(), az < 0 ? az + 360 : az, el);
      out << buf;
    } else {
      out << "- | - | - | - | - |";
    }
    if (cal.spheres.size() > 1) {
      std::snprintf(buf, sizeof buf, " %.2f |", p.disagreement_deg);
      out << buf;
    }
    if (reference) {
      if (p.light_dir_rti && i < reference->size()) {
        const double e = AngleDeg(*p.light_dir_rti, (*reference)[i]);
        errors.push_back(e);
        std::snprintf(buf, sizeof buf, " %.2f |", e);
        out << buf;
      } else {
        out << " - |";
      }
    }
    out << " " << (p.flags.empty() ? "ok" : p.flags) << " |\n";
  }
  if (reference && !errors.empty()) {
    std::vector<double> e = errors;
    std::sort(e.begin(), e.end());
    const double med = e.size() % 2 ? e[e.size() / 2] : 0.5 * (e[e.size() / 2 - 1] + e[e.size() / 2]);
    std::snprintf(buf, sizeof buf, "angular error against the reference: median %.2f deg, max %.2f deg (%zu photos)\n",
                  med, e.back(), e.size());
    out << buf;
  }
  return out.str();
}

}  // namespace glint
