#include "server/cli/svg_plot.h"

#include <algorithm>
#include <cstdio>
#include <sstream>

namespace glint::cli {

namespace {
const char* kColors[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f"};

std::string Escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '&') o += "&amp;";
    else o += c;
  }
  return o;
}
}  // namespace

std::string RenderSvgPlot(const std::vector<PlotPanel>& panels, const std::string& caption) {
  const int pw = 360, ph = 260, ml = 55, mr = 15, mt = 30, mb = 45;
  const std::size_t legend = panels.empty() ? 0 : panels[0].series.size();
  const int width = static_cast<int>(panels.size()) * (pw + ml + mr) + 20;
  int legend_chars = 0;
  for (std::size_t k = 0; k < legend; ++k) legend_chars += 30 + 7 * static_cast<int>(panels[0].series[k].label.size());
  const int legend_rows = 1 + legend_chars / std::max(1, static_cast<int>(panels.size()) * (pw + ml + mr) - ml);
  const int height = ph + mt + mb + 50 + 18 * legend_rows;
  std::ostringstream s;
  char buf[256];
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height
    << "\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  for (std::size_t p = 0; p < panels.size(); ++p) {
    const PlotPanel& panel = panels[p];
    const int x0 = 10 + static_cast<int>(p) * (pw + ml + mr) + ml, y0 = mt;
    double xmax = 0;
    for (const auto& se : panel.series)
      for (double x : se.x) xmax = std::max(xmax, x);
    if (!(xmax > 0)) xmax = 1;
    auto sx = [&](double x) { return x0 + pw * x / xmax; };
    auto sy = [&](double y) { return y0 + ph * (1.0 - (y - panel.y_min) / (panel.y_max - panel.y_min)); };
    s << "<text x=\"" << x0 + pw / 2 << "\" y=\"" << y0 - 10 << "\" text-anchor=\"middle\" font-weight=\"bold\">"
      << Escape(panel.title) << "</text>\n";
    s << "<rect x=\"" << x0 << "\" y=\"" << y0 << "\" width=\"" << pw << "\" height=\"" << ph
      << "\" fill=\"none\" stroke=\"#444\"/>\n";
    for (int t = 0; t <= 4; ++t) {
      const double yv = panel.y_min + (panel.y_max - panel.y_min) * t / 4.0;
      std::snprintf(buf, sizeof buf, "%.2f", yv);
      s << "<line x1=\"" << x0 << "\" x2=\"" << x0 + pw << "\" y1=\"" << sy(yv) << "\" y2=\"" << sy(yv)
        << "\" stroke=\"#ddd\"/><text x=\"" << x0 - 6 << "\" y=\"" << sy(yv) + 4 << "\" text-anchor=\"end\">" << buf
        << "</text>\n";
      const double xv = xmax * t / 4.0;
      std::snprintf(buf, sizeof buf, xmax >= 10 ? "%.0f" : "%.2g", xv);
      s << "<text x=\"" << sx(xv) << "\" y=\"" << y0 + ph + 16 << "\" text-anchor=\"middle\">" << buf << "</text>\n";
    }
    s << "<text x=\"" << x0 + pw / 2 << "\" y=\"" << y0 + ph + 34 << "\" text-anchor=\"middle\">"
      << Escape(panel.x_label) << "</text>\n";
    s << "<text transform=\"translate(" << x0 - 40 << "," << y0 + ph / 2 << ") rotate(-90)\" text-anchor=\"middle\">"
      << Escape(panel.y_label) << "</text>\n";
    for (std::size_t k = 0; k < panel.series.size(); ++k) {
      const auto& se = panel.series[k];
      s << "<polyline fill=\"none\" stroke-width=\"2\" stroke=\"" << kColors[k % 8] << "\" points=\"";
      for (std::size_t i = 0; i < se.x.size(); ++i) s << sx(se.x[i]) << "," << sy(se.y[i]) << " ";
      s << "\"/>\n";
    }
  }
  if (!panels.empty()) {
    // Legend rows, entries as wide as their labels.
    int lx = 10 + ml, ly = mt + ph + 50;
    for (std::size_t k = 0; k < panels[0].series.size(); ++k) {
      const int w = 30 + 7 * static_cast<int>(panels[0].series[k].label.size());
      if (lx + w > width - 10 && lx > 10 + ml) {
        lx = 10 + ml;
        ly += 18;
      }
      s << "<rect x=\"" << lx << "\" y=\"" << ly - 6 << "\" width=\"14\" height=\"4\" fill=\"" << kColors[k % 8]
        << "\"/><text x=\"" << lx + 18 << "\" y=\"" << ly << "\">" << Escape(panels[0].series[k].label)
        << "</text>\n";
      lx += w;
    }
  }
  s << "<text x=\"10\" y=\"" << height - 8 << "\" fill=\"#555\">" << Escape(caption) << "</text>\n</svg>\n";
  return s.str();
}

}  // namespace glint::cli
