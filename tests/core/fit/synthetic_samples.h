#pragma once
// Synthetic per-vertex samples for the fit tests: known Phong parameters seen under
// a set of light directions, flagged the way the sampler flags them. No images.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <vector>

#include "core/fit/samples.h"
#include "core/fit/vertex_model.h"
#include "core/model/phong.h"

namespace glint::testing {

// A unit vector at polar angle theta_deg from axis, azimuth phi_deg around it.
inline Eigen::Vector3d AroundAxis(const Eigen::Vector3d& axis, double theta_deg, double phi_deg) {
  const Eigen::Vector3d helper = std::abs(axis.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d u = axis.cross(helper).normalized(), v = axis.cross(u);
  const double t = theta_deg * M_PI / 180, p = phi_deg * M_PI / 180;
  return (std::cos(t) * axis + std::sin(t) * (std::cos(p) * u + std::sin(p) * v)).normalized();
}

// The vertex geometry every synthetic set uses: a normal and a view 25 degrees off it.
struct SynthGeometry {
  Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d e = AroundAxis(Eigen::Vector3d::UnitZ(), 25, 0);
  // Mirror direction of E: lights here put the highlight on the camera.
  Eigen::Vector3d Mirror() const { return Reflect(e, n); }
};

// Lights over the whole upper hemisphere (a Fibonacci spiral, `broad` of them) and
// `cone` more within `cone_deg` of the mirror direction (good specular coverage).
inline std::vector<Eigen::Vector3d> LightSet(const SynthGeometry& g, int broad = 60, int cone = 24,
                                             double cone_deg = 12) {
  std::vector<Eigen::Vector3d> out;
  const double golden = M_PI * (3 - std::sqrt(5.0));
  for (int i = 0; i < broad; ++i) {
    const double z = 0.12 + 0.88 * (i + 0.5) / broad;  // above ~83 degrees from the normal
    const double r = std::sqrt(1 - z * z);
    const double phi = golden * i;
    out.push_back(Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), z).normalized());
  }
  const Eigen::Vector3d m = g.Mirror();
  for (int i = 0; i < cone; ++i) {
    const double theta = cone_deg * std::sqrt((i + 0.5) / cone);
    out.push_back(AroundAxis(m, theta, 137.5 * i));
  }
  return out;
}

struct SynthOptions {
  double noise = 0.0;  // Gaussian, per channel, linear radiance
  unsigned seed = 1;
  Eigen::Vector3d light = Eigen::Vector3d::Ones();  // S
  double grazing_light_deg = 82;
  double highlight_deg = 20;
  bool clip = false;  // clip at 1 and flag kSampleSaturated (a camera that saturates)
};

// One sample per light, flagged like SamplePhoto flags them (shadowed, grazing, highlight).
inline std::vector<VertexSample> Synthesize(const PhongParams& truth, const SynthGeometry& g,
                                            const std::vector<Eigen::Vector3d>& lights, const SynthOptions& o = {}) {
  std::mt19937 rng(o.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::vector<VertexSample> out;
  for (std::size_t i = 0; i < lights.size(); ++i) {
    VertexSample s;
    s.light = o.light;
    s.n_dot_l = g.n.dot(lights[i]);
    s.r_dot_e = Reflect(lights[i], g.n).dot(g.e);
    s.photo = static_cast<int>(i);
    s.rgb = PredictSample(truth, s);
    if (o.noise > 0)
      for (int c = 0; c < 3; ++c) s.rgb[c] += o.noise * gauss(rng);
    if (!(s.n_dot_l > 0)) {
      s.flags |= kSampleShadowed;
      s.rgb.setZero();
    } else if (s.n_dot_l < std::cos(o.grazing_light_deg * M_PI / 180)) {
      s.flags |= kSampleGrazing;
    }
    if (s.r_dot_e > std::cos(o.highlight_deg * M_PI / 180)) s.flags |= kSampleHighlight;
    if (o.clip && s.rgb.maxCoeff() >= 1.0) {
      s.rgb = s.rgb.cwiseMin(1.0);
      s.flags |= kSampleSaturated;
    }
    out.push_back(s);
  }
  return out;
}

// A sample with explicit cosines (for the degenerate cases), rgb from the model.
inline VertexSample MakeSample(const PhongParams& truth, double n_dot_l, double r_dot_e, uint8_t flags = 0,
                               const Eigen::Vector3d& light = Eigen::Vector3d::Ones()) {
  VertexSample s;
  s.light = light;
  s.n_dot_l = n_dot_l;
  s.r_dot_e = r_dot_e;
  s.flags = flags;
  s.rgb = PredictSample(truth, s);
  return s;
}

// Every output of a fit is finite and within the model's bounds (ks below kMaxKs
// too, when `ks_capped`: the robust fit's bound; the seed method has none).
inline void ExpectSane(const VertexModel& m, bool ks_capped = true) {
  const PhongParams& p = m.params;
  EXPECT_TRUE(std::isfinite(p.kd) && p.kd >= 0) << "kd " << p.kd;
  EXPECT_TRUE(p.color.allFinite()) << p.color.transpose();
  EXPECT_GE(p.color.minCoeff(), 0.0);
  EXPECT_NEAR(p.color.maxCoeff(), 1.0, 1e-12) << "gauge: max colour component 1";
  EXPECT_TRUE(std::isfinite(p.ks) && p.ks >= 0) << "ks " << p.ks;
  if (ks_capped) {
    EXPECT_LE(p.ks, kMaxKs);
  }
  EXPECT_TRUE(std::isfinite(p.shininess) && p.shininess >= kMinShininess && p.shininess <= kMaxShininess)
      << "shininess " << p.shininess;
  EXPECT_TRUE(m.albedo_sigma.allFinite()) << m.albedo_sigma.transpose();
  EXPECT_GE(m.albedo_sigma.minCoeff(), 0.0);
  EXPECT_TRUE(std::isfinite(m.kd_sigma) && m.kd_sigma >= 0) << m.kd_sigma;
  EXPECT_TRUE(std::isfinite(m.ks_sigma) && m.ks_sigma >= 0) << m.ks_sigma;
  EXPECT_TRUE(std::isfinite(m.log_shininess_sigma) && m.log_shininess_sigma >= 0) << m.log_shininess_sigma;
  EXPECT_TRUE(std::isfinite(m.rms) && m.rms >= 0) << m.rms;
  EXPECT_TRUE(std::isfinite(m.cost) && m.cost >= 0) << m.cost;
  EXPECT_TRUE(m.fitted);
  EXPECT_EQ(m.determined & ~(kAlbedoDetermined | kKsDetermined | kShininessDetermined | kLobePresent), 0);
  if (m.determined & kLobePresent) {
    EXPECT_GT(p.ks, 0.0);
  }
  // The coverage class agrees with the determined bits.
  EXPECT_EQ(m.coverage != Coverage::kNone, (m.determined & kAlbedoDetermined) != 0);
  if (m.coverage == Coverage::kWellDetermined) {
    EXPECT_TRUE(m.determined & kKsDetermined);
  }
  if (m.determined & kShininessDetermined) {
    EXPECT_TRUE(m.determined & kKsDetermined);
  }
}

inline int CountUsable(const std::vector<VertexSample>& s) {
  int n = 0;
  for (const auto& x : s) n += IsUsable(x);
  return n;
}

}  // namespace glint::testing
