#include "core/rti/photometric_stereo.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "core/util/error.h"
#include "core/util/parallel.h"

namespace glint {

void PhotometricStereoOptions::Check() const {
  GLINT_CHECK_INPUT(dark_fraction >= 0 && dark_fraction < 1, "photometric stereo: dark_fraction must be in [0, 1)");
  GLINT_CHECK_INPUT(dark_floor >= 0, "photometric stereo: dark_floor must be >= 0");
  GLINT_CHECK_INPUT(tukey_c > 1, "photometric stereo: tukey_c must be > 1");
  GLINT_CHECK_INPUT(sigma_floor_fraction > 0, "photometric stereo: sigma_floor_fraction must be > 0");
  GLINT_CHECK_INPUT(max_iterations >= 1, "photometric stereo: max_iterations must be >= 1");
  GLINT_CHECK_INPUT(min_inliers >= 3, "photometric stereo: min_inliers must be >= 3");
  GLINT_CHECK_INPUT(min_light_spread > 0, "photometric stereo: min_light_spread must be > 0");
}

int PhotometricStereoResult::NumDetermined() const {
  int n = 0;
  for (const auto& v : normal) n += v.norm() > 0.5;
  return n;
}

namespace {

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Weighted least squares b = argmin sum w (I - l.b)^2; false when the weighted lights
// do not span three dimensions well enough.
bool SolveWeighted(const std::vector<Eigen::Vector3d>& l, const std::vector<double>& intensity,
                   const std::vector<double>& w, double min_spread, Eigen::Vector3d* b) {
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
  double wsum = 0;
  int count = 0;
  for (std::size_t k = 0; k < l.size(); ++k) {
    if (!(w[k] > 0)) continue;
    a += w[k] * l[k] * l[k].transpose();
    rhs += w[k] * intensity[k] * l[k];
    wsum += w[k];
    ++count;
  }
  if (count < 3 || !(wsum > 0)) return false;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(a / wsum, Eigen::EigenvaluesOnly);
  if (!(eig.eigenvalues()(0) > min_spread)) return false;
  *b = a.ldlt().solve(rhs);
  return b->allFinite();
}

}  // namespace

PhotometricStereoResult RunPhotometricStereo(const RtiStack& stack, const ImageGrid& grid,
                                             const PhotometricStereoOptions& options) {
  options.Check();
  const int n = grid.NumVertices();
  const int np = stack.NumPhotos();
  GLINT_CHECK_INPUT(np >= 3, "photometric stereo needs at least 3 photos (got " << np << ")");
  PhotometricStereoResult res;
  res.normal.assign(n, Eigen::Vector3d::Zero());
  res.albedo.assign(n, 0.f);
  res.rms.assign(n, 0.f);
  res.num_inliers.assign(n, 0);
  res.sample.assign(np, std::vector<StereoSample>(n, StereoSample::kUnusable));
  std::vector<Eigen::Vector3d> lights(np);
  for (int k = 0; k < np; ++k) lights[k] = stack.lights[k].dir_rti.normalized();

  ParallelFor(n, [&](std::size_t vb, std::size_t ve) {
    std::vector<double> grey(np), w(np), usable_grey;
    std::vector<uint8_t> usable(np), dark(np);
    std::vector<double> abs_res;
    for (std::size_t v = vb; v < ve; ++v) {
      const int cell = grid.cell_of_vertex[v];
      usable_grey.clear();
      for (int k = 0; k < np; ++k) {
        // The light's colour and intensity scale what it delivers: divide them out.
        const double s = stack.lights[k].Rgb().mean();
        grey[k] = stack.rgb[k][cell].cast<double>().mean() / s;
        usable[k] = stack.flags[k][cell] == 0 && std::isfinite(grey[k]);
        if (usable[k]) usable_grey.push_back(grey[k]);
      }
      if (static_cast<int>(usable_grey.size()) < options.min_inliers) continue;
      std::sort(usable_grey.begin(), usable_grey.end());
      const double p75 = usable_grey[std::min(usable_grey.size() - 1, (usable_grey.size() * 3) / 4)];
      const double dark_level = std::max(options.dark_floor, options.dark_fraction * p75);
      for (int k = 0; k < np; ++k) {
        dark[k] = usable[k] && grey[k] < dark_level;
        w[k] = usable[k] && !dark[k] ? 1.0 : 0.0;
      }
      Eigen::Vector3d b;
      if (!SolveWeighted(lights, grey, w, options.min_light_spread, &b)) continue;
      double sigma = 0;
      bool ok = true;
      for (int it = 0; it < options.max_iterations; ++it) {
        abs_res.clear();
        for (int k = 0; k < np; ++k)
          if (usable[k] && !dark[k]) abs_res.push_back(std::abs(grey[k] - lights[k].dot(b)));
        sigma = std::max(1.4826 * Median(abs_res), options.sigma_floor_fraction * b.norm());
        if (!(sigma > 0)) sigma = 1e-6;
        const double cut = options.tukey_c * sigma;
        for (int k = 0; k < np; ++k) {
          if (!usable[k] || dark[k]) continue;
          const double u = (grey[k] - lights[k].dot(b)) / cut;
          w[k] = std::abs(u) < 1 ? (1 - u * u) * (1 - u * u) : 0.0;
        }
        Eigen::Vector3d next;
        if (!SolveWeighted(lights, grey, w, options.min_light_spread, &next)) {
          ok = false;
          break;
        }
        const double change = (next - b).norm();
        b = next;
        if (change < 1e-7 * std::max(1e-6, b.norm())) break;
      }
      if (!ok || !(b.z() > 0) || !(b.norm() > 0)) continue;
      // Final classes against the converged model (dark samples rejoin when consistent).
      const double cut = options.tukey_c * sigma;
      int inliers = 0;
      double sse = 0;
      for (int k = 0; k < np; ++k) {
        if (!usable[k]) continue;
        const double pred = std::max(0.0, lights[k].dot(b));
        const double r = grey[k] - pred;
        StereoSample cls = StereoSample::kInlier;
        if (r < -cut || (dark[k] && lights[k].dot(b) <= 0)) cls = StereoSample::kShadow;
        else if (r > cut) cls = StereoSample::kHighlight;
        res.sample[k][v] = cls;
        if (cls == StereoSample::kInlier) ++inliers, sse += r * r;
      }
      if (inliers < options.min_inliers) {
        for (int k = 0; k < np; ++k) res.sample[k][v] = StereoSample::kUnusable;
        continue;
      }
      res.normal[v] = b.normalized();
      res.albedo[v] = static_cast<float>(b.norm());
      res.rms[v] = static_cast<float>(std::sqrt(sse / inliers));
      res.num_inliers[v] = static_cast<uint16_t>(inliers);
    }
  }, 64);
  return res;
}

}  // namespace glint
