#pragma once
#include <string>
#include <vector>

#include "core/fit/vertex_model.h"

namespace glint {

// Errors of one group of vertices. ks errors are over its specularly covered
// vertices only (without a specular sample ks is not determined). Relative errors are |fit - truth| / truth over
// vertices whose true ks > 0 and that are specularly covered (num_specular > 0 in
// the fit); biases are signed means (fit - truth).
struct CompareRow {
  std::string group;           // "all", "diffuse", "specular", "well_determined", "specular-covered"
  int vertices = 0;
  double albedo_rmse = 0;      // kd*C, over channels
  double kd_rmse = 0, kd_bias = 0;
  double ks_rmse = 0, ks_bias = 0;
  int specular_vertices = 0;   // vertices entering the relative errors
  double ks_rel_error = 0;     // mean |rel|
  double ks_rel_bias = 0;      // mean signed rel
  double ks_within_10pct = 0;  // share of them with |rel| <= 10%
  double shininess_rel_error = 0;   // median |rel|
  double shininess_rel_bias = 0;    // median signed rel
};

struct CompareReport {
  std::vector<CompareRow> rows;
  int fitted_vertices = 0;   // coverage != none
  int total_vertices = 0;
};

// Compares per-vertex fits with the truth (same vertex order). Vertices whose fit
// has coverage none are left out of every group but counted.
CompareReport CompareModels(const std::vector<VertexModel>& truth, const std::vector<VertexModel>& fit);

// A fixed-width text table of the report (one row per group).
std::string FormatCompareTable(const CompareReport& report);

}  // namespace glint
