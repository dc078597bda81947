#include "core/sim/materials.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/util/data_dir.h"
#include "core/util/error.h"


namespace glint {

std::vector<MerlMaterial> ReadMerlTable(const std::string& path) {
  std::ifstream in(path);
  GLINT_CHECK_INPUT(in, path << ": cannot open the MERL table");
  std::string line;
  std::getline(in, line);
  GLINT_CHECK_INPUT(line.rfind("index,material", 0) == 0, path << ":1: unexpected header");
  std::vector<MerlMaterial> out;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty()) continue;
    std::stringstream ls(line);
    std::vector<std::string> cells;
    std::string cell;
    while (std::getline(ls, cell, ',')) cells.push_back(cell);
    GLINT_CHECK_INPUT(cells.size() == 11, path << ":" << line_no << ": expected 11 columns");
    // Whole cells only: "0.3x" or "1.5" as an index is a bad row, not 0.3 or 1.
    auto number = [&](int k) {
      std::size_t used = 0;
      double v = 0;
      try {
        v = std::stod(cells[k], &used);
      } catch (const std::exception&) {
        used = 0;
      }
      GLINT_CHECK_INPUT(used > 0 && used == cells[k].size() && std::isfinite(v),
                        path << ":" << line_no << ": column " << (k + 1) << " is not a finite number ('" << cells[k]
                             << "')");
      return v;
    };
    MerlMaterial m;
    const double index = number(0);
    GLINT_CHECK_INPUT(index == std::floor(index) && std::abs(index) < 1e9,
                      path << ":" << line_no << ": index must be an integer");
    m.index = static_cast<int>(index);
    m.name = cells[1];
    const Eigen::Vector3d kd(number(2), number(3), number(4));
    const Eigen::Vector3d ks(number(5), number(6), number(7));
    const double n = number(10);
    GLINT_CHECK_INPUT((kd.array() >= 0).all() && (ks.array() >= 0).all() && n > 0,
                      path << ":" << line_no << ": kd and ks must be >= 0 and n > 0");
    m.params = PhongParams::FromAlbedo(kd, ks.mean(), n);
    out.push_back(m);
  }
  return out;
}

std::vector<PhongParams> AssignMaterials(const Mesh& mesh, const MaterialSpec& spec, const std::string& data_dir) {
  const int n = mesh.NumVertices();
  if (spec.kind == MaterialKind::kUniform) return std::vector<PhongParams>(n, spec.uniform);
  std::vector<PhongParams> palette = spec.patches;
  if (spec.kind == MaterialKind::kMerl) {
    const std::string path = !spec.merl_csv.empty() ? spec.merl_csv
                             : (data_dir.empty() ? SharedDataDir() : data_dir) +
                                   "/brdf/merl100_ngan_lafortune1.csv";
    const auto table = ReadMerlTable(path);
    palette.clear();
    for (int row : spec.merl_rows) {
      auto it = std::find_if(table.begin(), table.end(), [&](const MerlMaterial& m) { return m.index == row; });
      GLINT_CHECK_INPUT(it != table.end(), "scene.material.rows: no MERL row " << row << " in " << path);
      palette.push_back(it->params);
    }
  }
  Eigen::Vector3f lo, hi;
  mesh.Bounds(&lo, &hi);
  const double a = lo[spec.axis], b = hi[spec.axis];
  std::vector<PhongParams> out(n);
  for (int i = 0; i < n; ++i) {
    const double x = mesh.positions[i][spec.axis];
    int band = b > a ? static_cast<int>((x - a) / (b - a) * spec.bands) : 0;
    band = std::clamp(band, 0, spec.bands - 1);
    out[i] = palette[band % palette.size()];
  }
  return out;
}

}  // namespace glint
