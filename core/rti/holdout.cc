#include "core/rti/holdout.h"

#include <cmath>
#include <iomanip>
#include <sstream>

#include "core/rti/hybrid_fit.h"
#include "core/rti/image_quality.h"
#include "core/util/error.h"
#include "core/util/parallel.h"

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

namespace {

Eigen::Vector3d DisplayOf(const Eigen::Vector3f& linear, PhotoEncoding encoding) {
  return Eigen::Vector3d(DisplayFromLinear(linear.x(), encoding), DisplayFromLinear(linear.y(), encoding),
                         DisplayFromLinear(linear.z(), encoding));
}

void SetPixel(cv::Mat* img, int row, int col, const Eigen::Vector3d& rgb) {
  img->at<cv::Vec3d>(row, col) = cv::Vec3d(rgb.x(), rgb.y(), rgb.z());
}

// Photo k in display values (rows x cols, RGB) and the cells usable in it.
void PhotoImage(const RtiStack& stack, int k, cv::Mat* image, cv::Mat* usable) {
  *image = cv::Mat(stack.rows, stack.cols, CV_64FC3, cv::Scalar::all(0));
  *usable = cv::Mat(stack.rows, stack.cols, CV_8U, cv::Scalar(0));
  for (int cell = 0; cell < stack.NumCells(); ++cell) {
    const int r = cell / stack.cols, c = cell % stack.cols;
    SetPixel(image, r, c, DisplayOf(stack.rgb[k][cell], stack.encoding));
    usable->at<uint8_t>(r, c) = stack.flags[k][cell] ? 0 : 255;
  }
}

ModelScore Score(const RtiStack& stack, const ImageGrid& grid, int k, const std::vector<int>& vertices,
                 const std::function<Eigen::Vector3d(int v)>& predict, const cv::Mat& photo, const cv::Mat& usable,
                 const cv::Mat& mask) {
  ModelScore s;
  DisplayError(stack, grid, k, vertices, predict, &s.rmse, &s.psnr);
  cv::Mat predicted(stack.rows, stack.cols, CV_64FC3, cv::Scalar::all(0));
  for (int v = 0; v < grid.NumVertices(); ++v) SetPixel(&predicted, grid.Row(v), grid.Col(v), predict(v));
  s.image_psnr = Psnr(predicted, photo, 1.0, usable);
  const SsimOptions ssim;
  const bool fits = stack.rows >= ssim.window && stack.cols >= ssim.window;  // else no SSIM window: NaN
  s.image_ssim = fits ? Ssim(predicted, photo, ssim) : std::nan("");
  s.ssim = fits ? Ssim(predicted, photo, ssim, mask) : std::nan("");
  return s;
}

}  // namespace

HoldoutRow EvaluateHoldout(const RtiStack& stack, const ImageGrid& grid, int k, const ImageFitInput& input,
                           const ImageFitOptions& options, const HybridOptions& hybrid_options, cv::Mat* figure) {
  GLINT_CHECK_INPUT(k >= 0 && k < stack.NumPhotos(),
                    "--holdout " << k << " is not a photo index (0.." << stack.NumPhotos() - 1 << ")");
  const RtiStack rest = stack.WithoutPhoto(k);
  ImageFitOptions plain = options;
  plain.cast_shadows = false;
  const ImageFit fit = FitImageSpace(rest, grid, input, plain);
  // phong+shadows: the same normals (from the photos without k), heights from them.
  ImageFitOptions shadowed = options;
  shadowed.cast_shadows = true;
  ImageFitInput shadow_input = input;
  shadow_input.normals = fit.normals;
  const ImageFit fit_s = FitImageSpace(rest, grid, shadow_input, shadowed);
  const int n = grid.NumVertices();
  auto display = [&](const Eigen::Vector3d& lin) {
    return Eigen::Vector3d(DisplayFromLinear(lin.x(), stack.encoding), DisplayFromLinear(lin.y(), stack.encoding),
                           DisplayFromLinear(lin.z(), stack.encoding));
  };
  const HybridImageFit hybrid_fit = FitHybridImage(rest, grid, input, options, hybrid_options, &fit_s);
  const HybridModel& hybrid = hybrid_fit.hybrid;
  const PtmModel ptm = FitPtm(rest, grid);
  const LightSpec& light = stack.lights[k];
  const std::vector<float> occlusion = FitOcclusion(fit_s, light);
  HoldoutRow row;
  row.photo = k;
  row.name = light.photo_path;
  row.light_dir_rti = light.dir_rti;
  for (int v = 0; v < n; ++v) {
    const int c = hybrid.choice[v];
    ++row.hybrid_choice[c == 0 ? 0 : hybrid.candidates[c - 1].degree];
    row.hybrid_blend += hybrid.blend[v] / std::max(n, 1);
  }
  std::vector<int> vertices;
  cv::Mat mask(stack.rows, stack.cols, CV_8U, cv::Scalar(0));
  for (int v = 0; v < n; ++v) {
    if (stack.flags[k][grid.cell_of_vertex[v]]) continue;
    if (!(fit.model[v].determined & kAlbedoDetermined)) continue;
    vertices.push_back(v);
    mask.at<uint8_t>(grid.Row(v), grid.Col(v)) = 255;
  }
  row.vertices = static_cast<int>(vertices.size());
  auto phong = [&](int v) { return display(RelightVertex(fit, v, light)); };
  auto phong_s = [&](int v) { return display(RelightVertex(fit_s, v, light, occlusion[v])); };
  auto hybrid_display = [&](int v) { return EvaluateHybrid(hybrid, v, light.dir_rti, phong_s(v)); };
  auto ptm_display = [&](int v) { return EvaluatePtm(ptm, v, light.dir_rti); };
  const std::function<Eigen::Vector3d(int)> models[kNumRtiModels] = {phong, phong_s, hybrid_display, ptm_display};
  cv::Mat photo, usable;
  PhotoImage(stack, k, &photo, &usable);
  row.image_cells = cv::countNonZero(usable);
  for (int m = 0; m < kNumRtiModels; ++m) row.score[m] = Score(stack, grid, k, vertices, models[m], photo, usable, mask);
  if (figure) {
    const int gap = 4, panels = 1 + kNumRtiModels;
    *figure = cv::Mat(grid.rows, panels * grid.cols + (panels - 1) * gap, CV_8UC3, cv::Scalar::all(255));
    for (int panel = 0; panel < panels; ++panel)
      (*figure)(cv::Rect(panel * (grid.cols + gap), 0, grid.cols, grid.rows)).setTo(cv::Scalar::all(0));
    for (int v : vertices) {
      for (int panel = 0; panel < panels; ++panel) {
        const Eigen::Vector3d d =
            panel == 0 ? DisplayOf(stack.rgb[k][grid.cell_of_vertex[v]], stack.encoding) : models[panel - 1](v);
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
                                         const HybridOptions& hybrid, const std::function<void(int, int)>& progress,
                                         std::vector<cv::Mat>* figures) {
  std::vector<HoldoutRow> rows;
  if (figures) figures->clear();
  for (std::size_t i = 0; i < photos.size(); ++i) {
    cv::Mat figure;
    rows.push_back(EvaluateHoldout(stack, grid, photos[i], input, options, hybrid, figures ? &figure : nullptr));
    if (figures) figures->push_back(figure);
    if (progress) progress(static_cast<int>(i) + 1, static_cast<int>(photos.size()));
  }
  return rows;
}

std::string FormatHoldoutTable(const std::vector<HoldoutRow>& rows) {
  std::ostringstream o;
  o << "| held out | light (x, y, z) | mask / image cells |";
  for (const auto& m : kRtiModelKindNames)
    o << " " << m.name << " PSNR mask dB | " << m.name << " PSNR image dB | " << m.name << " SSIM mask | " << m.name
      << " SSIM image |";
  o << "\n|---|---|---|";
  for (int m = 0; m < kNumRtiModels; ++m) o << "---|---|---|---|";
  o << "\n";
  std::array<ModelScore, kNumRtiModels> mean{};
  std::array<double, kHybridMaxDegree + 1> choice{};
  double blend = 0;
  int hybrid_wins = 0, hybrid_within_1db = 0, worst_photo = -1;
  double worst_gap = INFINITY;
  auto scores = [&](const std::array<ModelScore, kNumRtiModels>& score) {
    for (const ModelScore& s : score)
      o << " " << std::setprecision(2) << s.psnr << " | " << s.image_psnr << " | " << std::setprecision(4) << s.ssim
        << " | " << s.image_ssim << " |";
    o << "\n";
  };
  o << std::fixed;
  for (const HoldoutRow& r : rows) {
    o << "| " << r.photo << " | " << std::setprecision(3) << r.light_dir_rti.x() << ", " << r.light_dir_rti.y() << ", "
      << r.light_dir_rti.z() << " | " << r.vertices << " / " << r.image_cells << " |";
    scores(r.score);
    for (int m = 0; m < kNumRtiModels; ++m) {
      mean[m].psnr += r.score[m].psnr, mean[m].image_psnr += r.score[m].image_psnr;
      mean[m].ssim += r.score[m].ssim, mean[m].image_ssim += r.score[m].image_ssim;
    }
    int vertices = 0;
    for (int c : r.hybrid_choice) vertices += c;
    for (std::size_t c = 0; c < choice.size(); ++c) choice[c] += r.hybrid_choice[c] / std::max(1.0, 1.0 * vertices);
    blend += r.hybrid_blend;
    const double gap = r.Of(RtiModelKind::kHybrid).psnr - r.Of(RtiModelKind::kPtm).psnr;
    hybrid_wins += gap > 0;
    hybrid_within_1db += gap >= -1.0;
    if (gap < worst_gap) worst_gap = gap, worst_photo = r.photo;
  }
  if (!rows.empty()) {
    const double n = static_cast<double>(rows.size());
    for (ModelScore& s : mean) s.psnr /= n, s.image_psnr /= n, s.ssim /= n, s.image_ssim /= n;
    o << "| mean of " << rows.size() << " | hybrid better than ptm (mask PSNR) on " << hybrid_wins << " |  |";
    scores(mean);
    o << "\nhybrid - ptm, mask PSNR: worst " << std::setprecision(2) << worst_gap << " dB (photo " << worst_photo
      << "); within 1 dB of ptm or better on " << hybrid_within_1db << " of " << rows.size() << " photos\n";
    o << "hybrid's physical part (share of the grid's vertices, mean over the fits): base alone " << std::setprecision(1)
      << 100 * choice[0] / n << "%";
    for (int d = 1; d <= kHybridMaxDegree; ++d)
      if (choice[d] > 0) o << ", base + degree " << d << " residual " << 100 * choice[d] / n << "%";
    o << "; the zero-base polynomial's mean weight " << 100 * blend / n << "%\n";
  }
  return o.str();
}

}  // namespace glint
