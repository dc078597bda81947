#include "core/eval/compare.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <sstream>

#include "core/util/error.h"

namespace glint {
namespace {

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

CompareRow Row(const std::string& name, const std::vector<VertexModel>& truth, const std::vector<VertexModel>& fit,
               const std::function<bool(const VertexModel&)>& in_group) {
  CompareRow r;
  r.group = name;
  double sa = 0, skd = 0, bkd = 0, sks = 0, bks = 0, rks = 0, brks = 0, within = 0;
  int ks_n = 0;
  std::vector<double> shin_abs, shin_signed;
  for (std::size_t i = 0; i < fit.size(); ++i) {
    const VertexModel& f = fit[i];
    const VertexModel& t = truth[i];
    if (f.coverage == Coverage::kNone || !in_group(f)) continue;
    ++r.vertices;
    sa += (f.params.Albedo() - t.params.Albedo()).squaredNorm() / 3.0;
    const double dkd = f.params.kd - t.params.kd, dks = f.params.ks - t.params.ks;
    skd += dkd * dkd;
    bkd += dkd;
    if (f.num_specular == 0) continue;  // ks is not determined without a specular sample
    ++ks_n;
    sks += dks * dks;
    bks += dks;
    if (t.params.ks > 0) {
      ++r.specular_vertices;
      rks += std::abs(dks) / t.params.ks;
      within += std::abs(dks) <= 0.1 * t.params.ks;
      brks += dks / t.params.ks;
      const double rel = (f.params.shininess - t.params.shininess) / t.params.shininess;
      shin_abs.push_back(std::abs(rel));
      shin_signed.push_back(rel);
    }
  }
  if (r.vertices > 0) {
    r.albedo_rmse = std::sqrt(sa / r.vertices);
    r.kd_rmse = std::sqrt(skd / r.vertices);
    r.kd_bias = bkd / r.vertices;
  }
  if (ks_n > 0) {
    r.ks_rmse = std::sqrt(sks / ks_n);
    r.ks_bias = bks / ks_n;
  }
  if (r.specular_vertices > 0) {
    r.ks_rel_error = rks / r.specular_vertices;
    r.ks_rel_bias = brks / r.specular_vertices;
    r.ks_within_10pct = within / r.specular_vertices;
    r.shininess_rel_error = Median(shin_abs);
    r.shininess_rel_bias = Median(shin_signed);
  }
  return r;
}

}  // namespace

CompareReport CompareModels(const std::vector<VertexModel>& truth, const std::vector<VertexModel>& fit) {
  GLINT_CHECK_INPUT(truth.size() == fit.size(), "compare: truth has " << truth.size() << " vertices but the fit has "
                                                                      << fit.size());
  CompareReport rep;
  rep.total_vertices = static_cast<int>(fit.size());
  for (const auto& f : fit) rep.fitted_vertices += f.coverage != Coverage::kNone;
  rep.rows.push_back(Row("all", truth, fit, [](const VertexModel&) { return true; }));
  rep.rows.push_back(Row("diffuse", truth, fit, [](const VertexModel& m) { return m.coverage == Coverage::kDiffuse; }));
  rep.rows.push_back(Row("specular", truth, fit, [](const VertexModel& m) { return m.coverage == Coverage::kSpecular; }));
  rep.rows.push_back(Row("well_determined", truth, fit,
                         [](const VertexModel& m) { return m.coverage == Coverage::kWellDetermined; }));
  rep.rows.push_back(Row("specular-covered", truth, fit, [](const VertexModel& m) { return m.num_specular > 0; }));
  return rep;
}

std::string FormatCompareTable(const CompareReport& rep) {
  std::ostringstream out;
  char buf[512];
  std::snprintf(buf, sizeof buf, "fitted vertices: %d of %d\n", rep.fitted_vertices, rep.total_vertices);
  out << buf;
  std::snprintf(buf, sizeof buf, "| %-16s | %8s | %11s | %8s | %8s | %8s | %8s | %6s | %10s | %11s | %8s | %10s | %10s |\n",
                "group", "vertices", "albedo RMSE", "kd RMSE", "kd bias", "ks RMSE", "ks bias", "n spec",
                "ks rel.err", "ks rel.bias", "ks <=10%", "shin |rel|", "shin rel");
  out << buf;
  out << "|" << std::string(18, '-') << "|" << std::string(10, '-') << "|" << std::string(13, '-') << "|"
      << std::string(10, '-') << "|" << std::string(10, '-') << "|" << std::string(10, '-') << "|"
      << std::string(10, '-') << "|" << std::string(8, '-') << "|" << std::string(12, '-') << "|"
      << std::string(13, '-') << "|" << std::string(10, '-') << "|" << std::string(12, '-') << "|"
      << std::string(12, '-') << "|\n";
  for (const auto& r : rep.rows) {
    std::snprintf(buf, sizeof buf,
                  "| %-16s | %8d | %11.4f | %8.4f | %+8.4f | %8.4f | %+8.4f | %6d | %10.3f | %+11.3f | %7.1f%% | %10.3f | "
                  "%+10.3f |\n",
                  r.group.c_str(), r.vertices, r.albedo_rmse, r.kd_rmse, r.kd_bias, r.ks_rmse, r.ks_bias,
                  r.specular_vertices, r.ks_rel_error, r.ks_rel_bias, 100 * r.ks_within_10pct, r.shininess_rel_error,
                  r.shininess_rel_bias);
    out << buf;
  }
  return out.str();
}

}  // namespace glint
