#pragma once
// A minimal SVG line chart for the evaluation commands' plots.
#include <string>
#include <vector>

namespace glint::cli {

struct PlotSeries {
  std::string label;
  std::vector<double> x, y;
};

struct PlotPanel {
  std::string title;
  std::string x_label, y_label;
  double y_min = 0, y_max = 1;
  std::vector<PlotSeries> series;
};

// Panels side by side, shared legend; `caption` is printed under them (the command).
std::string RenderSvgPlot(const std::vector<PlotPanel>& panels, const std::string& caption);

}  // namespace glint::cli
