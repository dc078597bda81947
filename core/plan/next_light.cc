#include "core/plan/next_light.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>

#include "core/model/phong.h"
#include "core/plan/coverage.h"
#include "core/render/shadow_map.h"
#include "core/util/error.h"
#include "core/util/parallel.h"

namespace glint {
namespace {

constexpr double kDeg = M_PI / 180.0;

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) / kDeg;
}

using Mat5 = Eigen::Matrix<double, 5, 5>;
using Vec5 = Eigen::Matrix<double, 5, 1>;

// Variance ratio to the threshold at which a parameter counts as unknown in the score.
constexpr double kNothingRatio = 100.0;

// Parameters at which a new sample's information is evaluated.
struct PlanParams {
  Eigen::Vector3d albedo;
  double ks, alpha;
  bool shininess_matters;
  Eigen::Vector3d tau;  // thresholds: albedo (worst channel), ks, ln alpha
  Eigen::Vector3d albedo_tau;
};

PlanParams MakePlanParams(const VertexModel& m, const FitOptions& fo, const PlannerOptions& po) {
  PlanParams p;
  const bool albedo_known = m.determined & kAlbedoDetermined;
  p.albedo = albedo_known ? m.params.Albedo() : Eigen::Vector3d::Constant(po.prior_albedo);
  const bool ks_known = m.determined & kKsDetermined;
  p.ks = (ks_known && m.params.ks > 0) ? m.params.ks : po.prior_ks;
  p.alpha = (m.determined & kShininessDetermined) ? m.params.shininess : po.prior_shininess;
  // A lobe established as absent (ks determined to be 0) leaves no shininess to learn.
  p.shininess_matters = !(ks_known && m.params.ks == 0);
  for (int c = 0; c < 3; ++c) p.albedo_tau[c] = fo.determined_rel_sigma * std::max(p.albedo[c], fo.determined_floor);
  p.tau = Eigen::Vector3d(0, fo.determined_rel_sigma * std::max(p.ks, fo.determined_floor), fo.determined_log_sigma);
  return p;
}

// Information of one sample about (a, ks, ln alpha). Outside the specular cone a
// sample informs the albedo only: the classification counts only samples near the
// mirror direction as specular, and the lobe's tails are where a prior alpha would
// promise information the photos do not hold (measured: the planner then chases
// grazing vertices it can never cover).
void AddSampleInfo(const PlanParams& p, double nl, double re, const Eigen::Vector3d& light, double inv_var,
                   double cos_cone, Mat5* h) {
  const double lobe = re > cos_cone ? SpecularLobe(re, p.alpha) : 0.0;
  const double log_re = (lobe > 0 && re < 1) ? std::log(re) : 0.0;
  for (int c = 0; c < 3; ++c) {
    Vec5 j = Vec5::Zero();
    j[c] = light[c] * nl;
    j[3] = light[c] * lobe;
    j[4] = light[c] * p.ks * lobe * log_re * p.alpha;
    *h += inv_var * j * j.transpose();
  }
}

double Score(const Mat5& h, const PlanParams& p) {
  // Small prior so that the inverse exists; its variance is far above every threshold.
  Mat5 a = h;
  for (int k = 0; k < 5; ++k) a(k, k) += 1e-6;
  const Mat5 cov = a.ldlt().solve(Mat5::Identity());
  // Per parameter, log(1 + var / tau^2) on a scale where 1 is 'nothing known'
  // (var = kNothingRatio tau^2): a first sample that makes a parameter merely estimable counts,
  // not only the last one that crosses the threshold (a capped ratio makes the
  // planner myopic; measured in plan-eval).
  auto term = [](double var, double tau) {
    const double r = var / (tau * tau);
    static const double kNothing = std::log1p(kNothingRatio);
    return std::isfinite(r) && r >= 0 ? std::min(1.0, std::log1p(r) / kNothing) : 1.0;
  };
  double albedo = 0;
  for (int c = 0; c < 3; ++c) albedo = std::max(albedo, term(cov(c, c), p.albedo_tau[c]));
  const double ks = term(cov(3, 3), p.tau[1]);
  const double shin = p.shininess_matters ? term(cov(4, 4), p.tau[2]) : 0.0;
  return (albedo + ks + shin) / 3.0;
}

std::vector<LightSuggestion> PickTop(std::vector<LightSuggestion> all, const PlannerOptions& o) {
  std::sort(all.begin(), all.end(),
            [](const LightSuggestion& a, const LightSuggestion& b) { return a.expected_gain > b.expected_gain; });
  std::vector<LightSuggestion> out;
  for (const auto& s : all) {
    if (static_cast<int>(out.size()) >= o.top_k) break;
    bool far = true;
    for (const auto& t : out) far &= AngleDeg(s.dir_rti, t.dir_rti) >= o.min_separation_deg;
    if (far) out.push_back(s);
  }
  return out;
}

Eigen::Vector3d Nearest(const std::vector<Eigen::Vector3d>& cands, const Eigen::Vector3d& d) {
  Eigen::Vector3d best = cands.front();
  double bd = -2;
  for (const auto& c : cands) {
    const double dot = c.dot(d);
    if (dot > bd) {
      bd = dot;
      best = c;
    }
  }
  return best;
}

}  // namespace

AzEl AzElFromRti(const Eigen::Vector3d& d) {
  const Eigen::Vector3d u = d.normalized();
  AzEl a;
  a.elevation_deg = std::asin(std::clamp(u.z(), -1.0, 1.0)) / kDeg;
  a.azimuth_deg = std::atan2(u.y(), u.x()) / kDeg;
  if (a.azimuth_deg < 0) a.azimuth_deg += 360.0;
  return a;
}

Eigen::Vector3d RtiFromAzEl(double az, double el) {
  return Eigen::Vector3d(std::cos(el * kDeg) * std::cos(az * kDeg), std::cos(el * kDeg) * std::sin(az * kDeg),
                         std::sin(el * kDeg));
}

bool RigLimits::Allows(const Eigen::Vector3d& d) const {
  if (!d.allFinite() || d.norm() < 1e-12) return false;
  const AzEl a = AzElFromRti(d);
  if (a.elevation_deg < min_elevation_deg - 1e-9 || a.elevation_deg > max_elevation_deg + 1e-9) return false;
  for (const auto& b : blocked)
    if (AngleDeg(d, b.dir_rti) < b.half_angle_deg) return false;
  return true;
}

void RigLimits::Check() const {
  GLINT_CHECK_INPUT(min_elevation_deg >= 0 && max_elevation_deg <= 90 && min_elevation_deg < max_elevation_deg,
                    "rig limits: need 0 <= min_elevation_deg < max_elevation_deg <= 90");
  for (const auto& b : blocked)
    GLINT_CHECK_INPUT(b.dir_rti.allFinite() && b.dir_rti.norm() > 0 && b.half_angle_deg > 0 && b.half_angle_deg < 180,
                      "rig limits: a blocked cone needs a direction and a half angle in (0, 180)");
  for (const auto& r : reachable)
    GLINT_CHECK_INPUT(r.allFinite() && r.norm() > 0, "rig limits: a reachable direction is zero or not finite");
}

void PlannerOptions::Check() const {
  limits.Check();
  GLINT_CHECK_INPUT(num_candidates >= 8 && num_candidates <= 20000, "planner: num_candidates must be in 8..20000");
  GLINT_CHECK_INPUT(top_k >= 1 && top_k <= 100, "planner: top_k must be in 1..100");
  GLINT_CHECK_INPUT(bin_size_deg >= 1 && bin_size_deg <= 45, "planner: bin_size_deg must be in 1..45");
  GLINT_CHECK_INPUT(noise_sigma > 0 && stop_gain >= 0 && min_separation_deg >= 0, "planner: bad noise or thresholds");
  GLINT_CHECK_INPUT(shadow_resolution >= 16 && shadow_resolution <= 4096, "planner: shadow_resolution in 16..4096");
  GLINT_CHECK_INPUT(max_plan_vertices >= 0, "planner: max_plan_vertices must be >= 0");
}

std::vector<Eigen::Vector3d> CandidateDirections(const PlannerOptions& o) {
  std::vector<Eigen::Vector3d> out;
  if (!o.limits.reachable.empty()) {
    for (const auto& r : o.limits.reachable)
      if (o.limits.Allows(r)) out.push_back(r.normalized());
    return out;
  }
  const double zmin = std::sin(o.limits.min_elevation_deg * kDeg), zmax = std::sin(o.limits.max_elevation_deg * kDeg);
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < o.num_candidates; ++i) {
    const double z = zmax - (zmax - zmin) * (i + 0.5) / o.num_candidates;
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const Eigen::Vector3d d(r * std::cos(golden * i), r * std::sin(golden * i), z);
    if (o.limits.Allows(d)) out.push_back(d);
  }
  return out;
}

PlanResult SuggestLights(const Mesh& mesh, const Camera& camera, const VertexGeometry& geom,
                         const SampleSet& photos, const std::vector<VertexModel>& model,
                         const FitOptions& fo, const SamplerOptions& so, const PlannerOptions& po,
                         PlannerCache* cache) {
  po.Check();
  PlanResult result;
  const std::vector<Eigen::Vector3d> cands = CandidateDirections(po);
  if (cands.empty()) {
    result.stop = true;
    result.reason = "the rig limits allow no light direction";
    return result;
  }
  const int n = mesh.NumVertices();
  const std::vector<double> area = VertexAreas(mesh);
  std::vector<int> verts;
  double visible_area = 0;
  for (int v = 0; v < n; ++v) {
    if (!geom.visible[v] || (!mesh.valid.empty() && !mesh.valid[v]) || area[v] <= 0) continue;
    verts.push_back(v);
    visible_area += area[v];
  }
  if (verts.empty()) {
    result.stop = true;
    result.reason = "the camera sees no part of the mesh";
    return result;
  }
  auto world_dir = [&](const Eigen::Vector3d& rti) { return camera.LightDirWorldFromRti(rti); };
  std::vector<LightSuggestion> all;

  if (po.method == PlannerMethod::kSeedBins) {
    // Wanted directions: the mirror of the view for vertices without a determined
    // lobe; a well-lit direction far from the lights used so far for vertices
    // without a determined albedo.
    std::vector<Eigen::Vector3d> used;
    for (std::size_t p = 0; p < photos.size(); ++p) used.push_back(camera.RtiFromLightDirWorld(photos.LightDirWorld(p)));
    const int bands = std::max(1, static_cast<int>(std::ceil(90.0 / po.bin_size_deg)));
    std::map<std::pair<int, int>, std::pair<double, Eigen::Vector3d>> bins;
    const double cos_lit = std::cos(45.0 * kDeg);
    for (int v : verts) {
      const VertexModel& m = model[v];
      const Eigen::Vector3d& nrm = geom.normal_world[v];
      const Eigen::Vector3d& e = geom.view_dir_world[v];
      Eigen::Vector3d want_rti = Eigen::Vector3d::Zero();
      // The seed's notion of lacking coverage: too few lit samples for the diffuse
      // part, or no light near the mirror direction for the specular part.
      if (m.num_usable < fo.min_diffuse_samples) {
        double best = -1;
        for (const auto& c : cands) {
          if (nrm.dot(world_dir(c)) < cos_lit) continue;
          double dmin = 180;
          for (const auto& u : used) dmin = std::min(dmin, AngleDeg(c, u));
          if (dmin > best) {
            best = dmin;
            want_rti = c;
          }
        }
      } else if (m.num_specular == 0) {
        const Eigen::Vector3d mirror = Reflect(e, nrm);
        want_rti = camera.RtiFromLightDirWorld(mirror);
      }
      if (want_rti.norm() < 0.5 || !po.limits.Allows(want_rti)) continue;
      const AzEl a = AzElFromRti(want_rti);
      const int band = std::min(bands - 1, static_cast<int>(a.elevation_deg / po.bin_size_deg));
      const double el_mid = (band + 0.5) * po.bin_size_deg;
      const int naz = std::max(1, static_cast<int>(std::round(360.0 * std::cos(el_mid * kDeg) / po.bin_size_deg)));
      const int az = std::min(naz - 1, static_cast<int>(a.azimuth_deg / 360.0 * naz));
      auto it = bins.find({band, az});
      if (it == bins.end()) it = bins.emplace(std::make_pair(band, az), std::make_pair(0.0, Eigen::Vector3d::Zero())).first;
      it->second.first += area[v];
      it->second.second += area[v] * want_rti;
    }
    for (const auto& [key, value] : bins) {
      LightSuggestion s;
      Eigen::Vector3d d = value.second.normalized();
      if (!po.limits.Allows(d) || !po.limits.reachable.empty()) d = Nearest(cands, d);
      s.dir_rti = d;
      s.azel = AzElFromRti(d);
      s.expected_gain = value.first;
      s.gain_fraction = value.first / visible_area;
      all.push_back(s);
    }
  } else {
    // The evaluated vertices and the area each stands for: every visible vertex with
    // its own area, or a systematic area-proportional sample of max_plan_vertices
    // draws (a vertex drawn k times stands for k equal shares of the visible area).
    std::vector<double> weight;
    if (po.max_plan_vertices > 0 && static_cast<int>(verts.size()) > po.max_plan_vertices) {
      const int m = po.max_plan_vertices;
      const double share = visible_area / m;
      std::vector<int> sel;
      double cum = 0;
      int next = 0;
      for (int v : verts) {
        cum += area[v];
        int k = 0;
        while (next < m && (next + 0.5) * share < cum) {
          ++k;
          ++next;
        }
        if (k > 0) {
          sel.push_back(v);
          weight.push_back(k * share);
        }
      }
      verts = std::move(sel);
    } else {
      for (int v : verts) weight.push_back(area[v]);
    }
    // Current information per vertex from its usable samples, at the plan parameters.
    std::vector<Mat5> info(verts.size());
    std::vector<PlanParams> pp(verts.size());
    std::vector<double> score(verts.size());
    const double inv_var = 1.0 / (po.noise_sigma * po.noise_sigma);
    const double cos_cone = std::cos(fo.specular_cone_deg * kDeg);
    photos.ForEachVertex(geom, &verts, [&](std::size_t i, const std::vector<VertexSample>& samples) {
      pp[i] = MakePlanParams(model[verts[i]], fo, po);
      Mat5 h = Mat5::Zero();
      for (const auto& s : samples)
        if (IsUsable(s) && s.n_dot_l > 0) AddSampleInfo(pp[i], s.n_dot_l, s.r_dot_e, s.light, inv_var, cos_cone, &h);
      info[i] = h;
      score[i] = Score(h, pp[i]);
    });
    const double cos_grazing = std::cos(so.grazing_light_deg * kDeg);
    ShadowMapOptions smo = so.shadow;
    smo.resolution = po.shadow_resolution;
    const Eigen::Vector3d light_rgb = photos.empty() ? Eigen::Vector3d::Ones() : photos.LightRgb(photos.size() - 1);
    PlannerCache local;
    PlannerCache& pc = cache ? *cache : local;
    const bool reuse = pc.mesh == &mesh && pc.num_vertices == n && pc.shadow_resolution == smo.resolution &&
                       pc.cast_shadows == so.cast_shadows && pc.candidates == cands && pc.vertices == verts;
    if (!reuse) {
      pc.mesh = &mesh;
      pc.num_vertices = n;
      pc.shadow_resolution = smo.resolution;
      pc.cast_shadows = so.cast_shadows;
      pc.candidates = cands;
      pc.vertices = verts;
      pc.occluded.assign(cands.size(), std::vector<uint8_t>(verts.size(), 0));
      if (so.cast_shadows) {
        for (std::size_t ci = 0; ci < cands.size(); ++ci) {
          const Eigen::Vector3d l = world_dir(cands[ci]);
          const ShadowMap shadow(mesh, l, smo);
          ParallelFor(verts.size(), [&](std::size_t b, std::size_t e) {
            for (std::size_t i = b; i < e; ++i) {
              const int v = verts[i];
              const double nl = geom.normal_world[v].dot(l);
              pc.occluded[ci][i] = nl > 0 && shadow.Occluded(mesh.positions[v].cast<double>(), nl) ? 1 : 0;
            }
          }, 1024);
        }
      }
    }
    for (std::size_t ci = 0; ci < cands.size(); ++ci) {
      const Eigen::Vector3d& c = cands[ci];
      const Eigen::Vector3d l = world_dir(c);
      const std::vector<uint8_t>& occluded = pc.occluded[ci];
      std::mutex mu;
      double gain = 0;
      ParallelFor(verts.size(), [&](std::size_t b, std::size_t e) {
        double g = 0;
        for (std::size_t i = b; i < e; ++i) {
          if (score[i] <= 0) continue;
          const int v = verts[i];
          const Eigen::Vector3d& nrm = geom.normal_world[v];
          const double nl = nrm.dot(l);
          if (nl < cos_grazing) continue;
          const double re = Reflect(l, nrm).dot(geom.view_dir_world[v]);
          // A sample that would saturate brings nothing.
          const double peak = (pp[i].albedo.maxCoeff() * nl + pp[i].ks * SpecularLobe(re, pp[i].alpha)) *
                              light_rgb.maxCoeff();
          if (peak >= 0.98) continue;
          if (occluded[i]) continue;
          Mat5 h = info[i];
          AddSampleInfo(pp[i], nl, re, light_rgb, inv_var, cos_cone, &h);
          g += weight[i] * (score[i] - Score(h, pp[i]));
        }
        std::lock_guard<std::mutex> lock(mu);
        gain += g;
      }, 512);
      LightSuggestion s;
      s.dir_rti = c;
      s.azel = AzElFromRti(c);
      s.expected_gain = gain;
      s.gain_fraction = gain / visible_area;
      all.push_back(s);
    }
  }
  result.suggestions = PickTop(std::move(all), po);
  if (result.suggestions.empty() || result.suggestions.front().gain_fraction < po.stop_gain) {
    result.stop = true;
    result.reason = "the best direction's expected gain is below the stop threshold";
  }
  return result;
}

}  // namespace glint
