// Prints sample evaluations of the project's Phong formula (core/model/phong.h) as JSON,
// for tests/web/e2e.test.mjs to compare with the web page's GLSL (web/shaders/phong.glsl,
// which is core/gpu/shaders/phong.glsl) evaluated in the browser.
//
// Each sample: unit vectors n, l, e, albedo, ks, shininess, light (all rounded to float,
// as the browser receives them); value = PhongChannel(albedo, ks, shininess, N.L, R.E,
// light) and lobe = SpecularLobe(R.E, shininess) in double, with N.L and R.E exactly as
// PhongRadiance computes them.
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "core/model/phong.h"

namespace {

Eigen::Vector3d FloatRounded(const Eigen::Vector3d& v) { return v.cast<float>().cast<double>(); }
double FloatRounded(double v) { return static_cast<double>(static_cast<float>(v)); }

struct Sample {
  Eigen::Vector3d n, l, e;
  double albedo, ks, shininess, light;
};

Eigen::Vector3d RandomUnit(std::mt19937& rng) {
  std::normal_distribution<double> g;
  Eigen::Vector3d v(g(rng), g(rng), g(rng));
  return v.normalized();
}

}  // namespace

int main() {
  std::mt19937 rng(20261213);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::vector<Sample> samples;
  // Random geometry: mostly lit, some from behind, some near the mirror direction.
  for (int i = 0; i < 200; ++i) {
    Sample s;
    s.n = RandomUnit(rng);
    s.l = RandomUnit(rng);
    if (i % 4 != 0 && s.n.dot(s.l) < 0) s.l = -s.l;  // three quarters lit
    const Eigen::Vector3d mirror = glint::Reflect<double>(s.l, s.n);
    s.e = i % 3 == 0 ? (mirror + 0.15 * u01(rng) * RandomUnit(rng)).normalized() : RandomUnit(rng);
    s.albedo = u01(rng);
    s.ks = 4.0 * u01(rng) * u01(rng);
    s.shininess = std::exp(std::log(glint::kMinShininess) +
                           u01(rng) * (std::log(glint::kMaxShininess) - std::log(glint::kMinShininess)));
    s.light = 0.2 + 2.0 * u01(rng);
    samples.push_back(s);
  }
  // Edge cases: the light behind the surface, exactly at the mirror, shininess at its bounds.
  const Eigen::Vector3d z(0, 0, 1), l45 = Eigen::Vector3d(1, 0, 1).normalized(), e45 = Eigen::Vector3d(-1, 0, 1).normalized();
  samples.push_back({z, -l45, e45, 0.5, 1.0, 50, 1.0});
  samples.push_back({z, l45, e45, 0.5, 1.0, 50, 1.0});
  samples.push_back({z, l45, e45, 0.3, 2.0, glint::kMaxShininess, 1.5});
  samples.push_back({z, l45, z, 0.3, 2.0, glint::kMinShininess, 1.0});
  samples.push_back({z, l45, -e45, 0.8, 0.5, 10, 1.0});
  samples.push_back({z, z, z, 1.0, 4.0, 1000, 1.0});

  std::printf("{\"format\": \"glint-phong-samples\", \"version\": 1, \"samples\": [\n");
  for (std::size_t i = 0; i < samples.size(); ++i) {
    Sample s = samples[i];
    s.n = FloatRounded(s.n);
    s.l = FloatRounded(s.l);
    s.e = FloatRounded(s.e);
    s.albedo = FloatRounded(s.albedo);
    s.ks = FloatRounded(s.ks);
    s.shininess = FloatRounded(s.shininess);
    s.light = FloatRounded(s.light);
    const double n_dot_l = s.n.dot(s.l);
    const double r_dot_e = glint::Reflect<double>(s.l, s.n).dot(s.e);
    const double value = glint::PhongChannel(s.albedo, s.ks, s.shininess, n_dot_l, r_dot_e, s.light);
    const double lobe = glint::SpecularLobe(r_dot_e, s.shininess);
    std::printf(
        "  {\"n\": [%.9g, %.9g, %.9g], \"l\": [%.9g, %.9g, %.9g], \"e\": [%.9g, %.9g, %.9g], \"albedo\": %.9g, "
        "\"ks\": %.9g, \"shininess\": %.9g, \"light\": %.9g, \"n_dot_l\": %.17g, \"r_dot_e\": %.17g, "
        "\"value\": %.17g, \"lobe\": %.17g}%s\n",
        s.n.x(), s.n.y(), s.n.z(), s.l.x(), s.l.y(), s.l.z(), s.e.x(), s.e.y(), s.e.z(), s.albedo, s.ks, s.shininess,
        s.light, n_dot_l, r_dot_e, value, lobe, i + 1 < samples.size() ? "," : "");
  }
  std::printf("]}\n");
  return 0;
}
