#include "core/sim/materials.h"

#include <algorithm>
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
    try {
      MerlMaterial m;
      m.index = std::stoi(cells[0]);
      m.name = cells[1];
      const Eigen::Vector3d kd(std::stod(cells[2]), std::stod(cells[3]), std::stod(cells[4]));
      const Eigen::Vector3d ks(std::stod(cells[5]), std::stod(cells[6]), std::stod(cells[7]));
      m.params = PhongParams::FromAlbedo(kd, ks.mean(), std::stod(cells[10]));
      out.push_back(m);
    } catch (const std::exception&) {
      GLINT_THROW_INPUT(path << ":" << line_no << ": not a number");
    }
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
