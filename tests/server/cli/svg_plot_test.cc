#include "server/cli/svg_plot.h"

#include <gtest/gtest.h>

namespace glint::cli {
namespace {

TEST(SvgPlot, DrawsEverySeriesWithItsLabelAndEscapesText) {
  PlotPanel p;
  p.title = "sphere <1>";
  p.x_label = "photos";
  p.y_label = "fraction";
  p.series = {{"spiral", {1, 2, 3}, {0.1, 0.5, 0.9}}, {"uncertainty & co", {1, 2, 3}, {0.2, 0.6, 1.0}}};
  const std::string svg = RenderSvgPlot({p, p}, "glint plan-eval");
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_NE(svg.find("</svg>"), std::string::npos);
  std::size_t lines = 0, at = 0;
  while ((at = svg.find("<polyline", at)) != std::string::npos) ++lines, ++at;
  EXPECT_EQ(lines, 4u);  // 2 panels x 2 series
  EXPECT_NE(svg.find("sphere &lt;1&gt;"), std::string::npos);
  EXPECT_NE(svg.find("uncertainty &amp; co"), std::string::npos);
  EXPECT_NE(svg.find("glint plan-eval"), std::string::npos);
  EXPECT_EQ(svg.find("<1>"), std::string::npos);
}

}  // namespace
}  // namespace glint::cli
