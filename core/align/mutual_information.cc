#include "core/align/mutual_information.h"

#include <algorithm>
#include <cmath>

#include "core/util/error.h"

namespace glint {

JointHistogram::JointHistogram(int rows, int cols) : rows_(rows), cols_(cols), h_(static_cast<std::size_t>(rows) * cols, 0.0) {
  GLINT_CHECK(rows > 0 && cols > 0);
}

double JointHistogram::Total() const {
  double t = 0;
  for (double v : h_) t += v;
  return t;
}

double JointHistogram::MutualInformation() const {
  const double total = Total();
  if (!(total > 0)) return 0.0;
  std::vector<double> pr(rows_, 0.0), pc(cols_, 0.0);
  for (int r = 0; r < rows_; ++r)
    for (int c = 0; c < cols_; ++c) {
      const double v = h_[static_cast<std::size_t>(r) * cols_ + c];
      pr[r] += v;
      pc[c] += v;
    }
  double mi = 0;
  for (int r = 0; r < rows_; ++r) {
    if (pr[r] <= 0) continue;
    for (int c = 0; c < cols_; ++c) {
      const double v = h_[static_cast<std::size_t>(r) * cols_ + c];
      if (v <= 0) continue;
      mi += v * std::log(v * total / (pr[r] * pc[c]));
    }
  }
  return std::max(0.0, mi / total);
}

void SoftBin(double value01, int bins, int* lo, int* hi, double* w_hi) {
  const double x = std::clamp(value01, 0.0, 1.0) * bins - 0.5;
  int k = static_cast<int>(std::floor(x));
  double t = x - k;
  if (k < 0) {
    k = 0;
    t = 0;
  } else if (k >= bins - 1) {
    k = bins - 1;
    t = 0;
  }
  *lo = k;
  *hi = std::min(k + 1, bins - 1);
  *w_hi = t;
}

void MiOptions::Check() const {
  GLINT_CHECK_INPUT(photo_bins >= 2 && photo_bins <= 256, "mutual information: photo_bins must be in [2, 256]");
  GLINT_CHECK_INPUT(normal_bins >= 2 && normal_bins <= 32, "mutual information: normal_bins must be in [2, 32]");
  GLINT_CHECK_INPUT(occlusion_bins >= 2 && occlusion_bins <= 32, "mutual information: occlusion_bins must be in [2, 32]");
}

cv::Mat PhotoGreyForMi(const cv::Mat& rgb_linear) {
  GLINT_CHECK(rgb_linear.type() == CV_32FC3);
  cv::Mat grey(rgb_linear.size(), CV_32F);
  std::vector<float> values;
  values.reserve(rgb_linear.total());
  for (int y = 0; y < rgb_linear.rows; ++y) {
    const auto* in = rgb_linear.ptr<cv::Vec3f>(y);
    auto* out = grey.ptr<float>(y);
    for (int x = 0; x < rgb_linear.cols; ++x) {
      float v = 0.2126f * in[x][0] + 0.7152f * in[x][1] + 0.0722f * in[x][2];
      if (!std::isfinite(v)) v = 0;
      out[x] = v;
      values.push_back(v);
    }
  }
  float top = 1;
  if (!values.empty()) {
    const std::size_t k = std::min(values.size() - 1, static_cast<std::size_t>(0.995 * values.size()));
    std::nth_element(values.begin(), values.begin() + k, values.end());
    top = values[k] > 0 ? values[k] : 1.0f;
  }
  grey = cv::min(cv::max(grey / top, 0.0), 1.0);
  return grey;
}

double AlignmentMutualInformation(const AlignRender& render, const cv::Mat& grey, const cv::Mat& unusable,
                                  const MiOptions& options) {
  options.Check();
  const int s = render.supersample;
  GLINT_CHECK(grey.type() == CV_32F && grey.cols * s == render.width && grey.rows * s == render.height);
  GLINT_CHECK(unusable.empty() || (unusable.type() == CV_8U && unusable.size() == grey.size()));
  const int nb = options.normal_bins, ob = options.occlusion_bins;
  int classes = 0;
  switch (options.feature) {
    case MiFeature::kNormals: classes = nb * nb; break;
    case MiFeature::kOcclusion: classes = ob; break;
    case MiFeature::kNormalsAndOcclusion: classes = nb * nb * ob; break;
  }
  JointHistogram h(classes + 1, options.photo_bins);  // row 0: background
  const double ws = 1.0 / (s * s);
  // Up to 8 (class, weight) pairs per render sample.
  int cls[8];
  double cw[8];
  for (int y = 0; y < grey.rows; ++y) {
    const float* g = grey.ptr<float>(y);
    const uint8_t* bad = unusable.empty() ? nullptr : unusable.ptr<uint8_t>(y);
    for (int x = 0; x < grey.cols; ++x) {
      if (bad && bad[x]) continue;
      int p0, p1;
      double pw1;
      SoftBin(g[x], options.photo_bins, &p0, &p1, &pw1);
      for (int sy = 0; sy < s; ++sy) {
        for (int sx = 0; sx < s; ++sx) {
          const std::size_t i = static_cast<std::size_t>(y * s + sy) * render.width + (x * s + sx);
          int m = 0;
          if (!render.covered[i]) {
            cls[0] = 0;
            cw[0] = 1;
            m = 1;
          } else {
            int a0 = 0, a1 = 0, b0 = 0, b1 = 0, o0 = 0, o1 = 0;
            double aw = 0, bw = 0, ow = 0;
            const Eigen::Vector3f& n = render.normal_cam[i];
            SoftBin(0.5 * (n.x() + 1.0), nb, &a0, &a1, &aw);
            SoftBin(0.5 * (n.y() + 1.0), nb, &b0, &b1, &bw);
            SoftBin(render.occlusion[i], ob, &o0, &o1, &ow);
            const int as[2] = {a0, a1}, bs[2] = {b0, b1}, os[2] = {o0, o1};
            const double awv[2] = {1 - aw, aw}, bwv[2] = {1 - bw, bw}, owv[2] = {1 - ow, ow};
            if (options.feature == MiFeature::kOcclusion) {
              for (int k = 0; k < 2; ++k) {
                cls[m] = 1 + os[k];
                cw[m++] = owv[k];
              }
            } else {
              for (int ia = 0; ia < 2; ++ia)
                for (int ib = 0; ib < 2; ++ib) {
                  const int normal_class = bs[ib] * nb + as[ia];
                  if (options.feature == MiFeature::kNormals) {
                    cls[m] = 1 + normal_class;
                    cw[m++] = awv[ia] * bwv[ib];
                  } else {
                    for (int io = 0; io < 2; ++io) {
                      cls[m] = 1 + normal_class * ob + os[io];
                      cw[m++] = awv[ia] * bwv[ib] * owv[io];
                    }
                  }
                }
            }
          }
          for (int k = 0; k < m; ++k) {
            if (cw[k] <= 0) continue;
            h.Add(cls[k], p0, ws * cw[k] * (1 - pw1));
            if (pw1 > 0) h.Add(cls[k], p1, ws * cw[k] * pw1);
          }
        }
      }
    }
  }
  return h.MutualInformation();
}

}  // namespace glint
