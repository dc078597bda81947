#include "core/rti/holdout.h"

#include <cmath>
#include <iomanip>
#include <sstream>

#include "core/util/error.h"

namespace glint {

void DisplayError(const RtiStack& stack, const ImageGrid& grid, int k, const std::vector<int>& vertices,
                  const std::function<Eigen::Vector3d(int v)>& predict_display, double* rmse, double* psnr) {
  double sse = 0;
  for (int v : vertices) {
    const Eigen::Vector3f& m = stack.rgb[k][grid.cell_of_vertex[v]];
    const Eigen::Vector3d p = predict_display(v);
    for (int c = 0; c < 3; ++c) {
      const double d = p[c] - DisplayFromLinear(m[c], stack.encoding);
      sse += d * d;
    }
  }
  *rmse = vertices.empty() ? 0 : std::sqrt(sse / (3.0 * vertices.size()));
  *psnr = *rmse > 0 ? 20 * std::log10(1.0 / *rmse) : INFINITY;
}

HoldoutRow EvaluateHoldout(const RtiStack& stack, const ImageGrid& grid, int k, const ImageFitInput& input,
                           const ImageFitOptions& options, cv::Mat* figure) {
  GLINT_CHECK_INPUT(k >= 0 && k < stack.NumPhotos(),
                    "--holdout " << k << " is not a photo index (0.." << stack.NumPhotos() - 1 << ")");
  const RtiStack rest = stack.WithoutPhoto(k);
  const ImageFit fit = FitImageSpace(rest, grid, input, options);
  const PtmModel ptm = FitPtm(rest, grid);
  const LightSpec& light = stack.lights[k];
  HoldoutRow row;
  row.photo = k;
  row.name = light.photo_path;
  row.light_dir_rti = light.dir_rti;
  std::vector<int> vertices;
  for (int v = 0; v < grid.NumVertices(); ++v) {
    if (stack.flags[k][grid.cell_of_vertex[v]]) continue;
    if (!(fit.model[v].determined & kAlbedoDetermined)) continue;
    vertices.push_back(v);
  }
  row.vertices = static_cast<int>(vertices.size());
  auto phong = [&](int v) {
    const Eigen::Vector3d lin = RelightVertex(fit, v, light);
    return Eigen::Vector3d(DisplayFromLinear(lin.x(), stack.encoding), DisplayFromLinear(lin.y(), stack.encoding),
                           DisplayFromLinear(lin.z(), stack.encoding));
  };
  auto ptm_display = [&](int v) { return EvaluatePtm(ptm, v, light.dir_rti); };
  DisplayError(stack, grid, k, vertices, phong, &row.phong_rmse, &row.phong_psnr);
  DisplayError(stack, grid, k, vertices, ptm_display, &row.ptm_rmse, &row.ptm_psnr);
  if (figure) {
    const int gap = 4;
    *figure = cv::Mat(grid.rows, 3 * grid.cols + 2 * gap, CV_8UC3, cv::Scalar::all(255));
    for (int panel = 0; panel < 3; ++panel)
      (*figure)(cv::Rect(panel * (grid.cols + gap), 0, grid.cols, grid.rows)).setTo(cv::Scalar::all(0));
    for (int v : vertices) {
      const Eigen::Vector3f& m = stack.rgb[k][grid.cell_of_vertex[v]];
      const Eigen::Vector3d real(DisplayFromLinear(m.x(), stack.encoding), DisplayFromLinear(m.y(), stack.encoding),
                                 DisplayFromLinear(m.z(), stack.encoding));
      const Eigen::Vector3d values[3] = {real, phong(v), ptm_display(v)};
      for (int panel = 0; panel < 3; ++panel) {
        const Eigen::Vector3d& d = values[panel];
        figure->at<cv::Vec3b>(grid.Row(v), panel * (grid.cols + gap) + grid.Col(v)) =
            cv::Vec3b(cv::saturate_cast<uchar>(255 * d.z()), cv::saturate_cast<uchar>(255 * d.y()),
                      cv::saturate_cast<uchar>(255 * d.x()));  // BGR
      }
    }
  }
  return row;
}

std::vector<int> HoldoutPhotos(int num_photos, int stride) {
  GLINT_CHECK_INPUT(stride >= 1, "--stride must be >= 1");
  std::vector<int> out;
  for (int k = 0; k < num_photos; k += stride) out.push_back(k);
  return out;
}

std::vector<HoldoutRow> EvaluateHoldouts(const RtiStack& stack, const ImageGrid& grid, const std::vector<int>& photos,
                                         const ImageFitInput& input, const ImageFitOptions& options,
                                         const std::function<void(int, int)>& progress) {
  std::vector<HoldoutRow> rows;
  for (std::size_t i = 0; i < photos.size(); ++i) {
    rows.push_back(EvaluateHoldout(stack, grid, photos[i], input, options));
    if (progress) progress(static_cast<int>(i) + 1, static_cast<int>(photos.size()));
  }
  return rows;
}

std::string FormatHoldoutTable(const std::vector<HoldoutRow>& rows) {
  std::ostringstream o;
  o << "| held out | light (x, y, z) | vertices | Phong RMSE | Phong PSNR dB | PTM RMSE | PTM PSNR dB |\n"
    << "|---|---|---|---|---|---|---|\n";
  double pr = 0, pp = 0, tr = 0, tp = 0;
  int wins = 0;
  for (const HoldoutRow& r : rows) {
    o << "| " << r.photo << " | " << std::fixed << std::setprecision(3) << r.light_dir_rti.x() << ", "
      << r.light_dir_rti.y() << ", " << r.light_dir_rti.z() << " | " << r.vertices << " | " << std::setprecision(4)
      << r.phong_rmse << " | " << std::setprecision(2) << r.phong_psnr << " | " << std::setprecision(4) << r.ptm_rmse
      << " | " << std::setprecision(2) << r.ptm_psnr << " |\n";
    pr += r.phong_rmse, pp += r.phong_psnr, tr += r.ptm_rmse, tp += r.ptm_psnr;
    wins += r.phong_psnr > r.ptm_psnr;
  }
  if (!rows.empty()) {
    const double n = static_cast<double>(rows.size());
    o << "| mean of " << rows.size() << " | Phong better on " << wins << " |  | " << std::setprecision(4) << pr / n
      << " | " << std::setprecision(2) << pp / n << " | " << std::setprecision(4) << tr / n << " | "
      << std::setprecision(2) << tp / n << " |\n";
  }
  return o.str();
}

}  // namespace glint
