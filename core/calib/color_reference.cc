#include "core/calib/color_reference.h"

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <vector>

#include "core/util/error.h"

namespace glint {

const ChartLab& ColorCheckerReferenceLabD50() {
  static const ChartLab lab = {{{37.99, 13.56, 14.06},  {65.71, 18.13, 17.81},  {49.93, -4.88, -21.93},
                                {43.14, -13.10, 21.91}, {55.11, 8.84, -25.40},  {70.72, -33.40, -0.20},
                                {62.66, 36.07, 57.10},  {40.02, 10.41, -45.96}, {51.12, 48.24, 16.25},
                                {30.33, 22.98, -21.59}, {72.53, -23.71, 57.26}, {71.94, 19.36, 67.86},
                                {28.78, 14.18, -50.30}, {55.26, -38.34, 31.37}, {42.10, 53.38, 28.19},
                                {81.73, 4.04, 79.82},   {51.94, 49.99, -14.57}, {51.04, -28.63, -28.64},
                                {96.54, -0.43, 1.19},   {81.26, -0.64, -0.34},  {66.77, -0.73, -0.50},
                                {50.87, -0.15, -0.27},  {35.66, -0.42, -1.23},  {20.46, -0.08, -0.97}}};
  return lab;
}

std::string ColorCheckerPatchName(int i) {
  std::ostringstream s;
  s << static_cast<char>('A' + i / 6) << "0" << (i % 6 + 1);
  return s.str();
}

ChartLab ReadCgatsLab(const std::string& path) {
  std::ifstream in(path);
  GLINT_CHECK_INPUT(in, path << ": cannot open the chart reference");
  std::string line;
  int line_no = 0;
  std::vector<std::string> fields;
  bool in_format = false, in_data = false;
  std::map<std::string, Eigen::Vector3d> values;
  while (std::getline(in, line)) {
    ++line_no;
    std::istringstream ls(line);
    std::string first;
    if (!(ls >> first)) continue;
    if (first == "BEGIN_DATA_FORMAT") {
      in_format = true;
      continue;
    }
    if (first == "END_DATA_FORMAT") {
      in_format = false;
      continue;
    }
    if (first == "BEGIN_DATA") {
      GLINT_CHECK_INPUT(!fields.empty(), path << ":" << line_no << ": BEGIN_DATA before any BEGIN_DATA_FORMAT");
      in_data = true;
      continue;
    }
    if (first == "END_DATA") {
      in_data = false;
      continue;
    }
    if (in_format) {
      fields.push_back(first);
      std::string f;
      while (ls >> f) fields.push_back(f);
      continue;
    }
    if (!in_data) continue;
    std::vector<std::string> tok{first};
    std::string t;
    while (ls >> t) tok.push_back(t);
    GLINT_CHECK_INPUT(tok.size() == fields.size(),
                      path << ":" << line_no << ": " << tok.size() << " values for " << fields.size() << " fields");
    std::string id;
    Eigen::Vector3d lab = Eigen::Vector3d::Constant(NAN);
    for (std::size_t i = 0; i < fields.size(); ++i) {
      if (fields[i] == "SAMPLE_ID") {
        id = tok[i];
        continue;
      }
      const int k = fields[i] == "LAB_L" ? 0 : fields[i] == "LAB_A" ? 1 : fields[i] == "LAB_B" ? 2 : -1;
      if (k < 0) continue;
      try {
        std::size_t used = 0;
        lab[k] = std::stod(tok[i], &used);
        GLINT_CHECK_INPUT(used == tok[i].size() && std::isfinite(lab[k]), "");
      } catch (const std::exception&) {
        GLINT_THROW_INPUT(path << ":" << line_no << ": " << fields[i] << " is not a number ('" << tok[i] << "')");
      }
    }
    GLINT_CHECK_INPUT(!id.empty() && lab.allFinite(),
                      path << ":" << line_no << ": needs SAMPLE_ID, LAB_L, LAB_A and LAB_B");
    values[id] = lab;
  }
  ChartLab out;
  for (int i = 0; i < 24; ++i) {
    const auto it = values.find(ColorCheckerPatchName(i));
    GLINT_CHECK_INPUT(it != values.end(), path << ": patch " << ColorCheckerPatchName(i) << " is missing");
    out[i] = it->second;
  }
  return out;
}

}  // namespace glint
