// Each export format read back by a reader written here from the format's published
// description (not from the writer), rendered for a few lights and compared with
// Glint's own model. Tolerances come from the quantisation the format states: a PTM
// coefficient is within half a byte step (scale_i / 2) of the fitted one, so a
// rendering within sum_i |basis_i(l)| scale_i / 2 (plus, for LRGB, half a step of the
// colour byte); JPEG planes may move each byte a few steps more (quality 100, 4:4:4).
// Mutants of the readers (coefficients swapped, bias off, rows not reversed, planes in
// another order) must land outside the tolerance.
#include "core/rti/rti_export.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "core/rti/hybrid_fit.h"
#include "core/util/color.h"
#include "core/util/error.h"
#include "proto/rti_manifest.h"
#include "tests/core/rti/rti_test_scene.h"
#include "tests/core/test_helpers.h"

namespace glint {
namespace {

constexpr double kJpegSteps = 4;  // JPEG quality 100, 4:4:4: bytes moved at most this much
const Eigen::Vector3d kLights[] = {{0.0, 0.0, 1.0}, {0.5, 0.2, 0.8}, {-0.6, 0.3, 0.7}, {0.1, -0.7, 0.6}};

struct Capture {
  RtiStack stack;
  ImageGrid grid;
};

// A relief with a coloured albedo and (ks > 0) a white lobe.
Capture MakeCapture(PhotoEncoding encoding, double ks = 0.3) {
  testing::RtiSceneSpec spec;
  spec.size = 32;
  spec.cast_shadows = false;
  spec.material = PhongParams::FromAlbedo(Eigen::Vector3d(0.6, 0.45, 0.3), ks, 30.0);
  testing::RtiScene scene = testing::MakeRtiScene(spec);
  for (Photo& p : scene.photos) p.encoding = encoding;
  Capture c;
  c.stack = StackFromPhotos(scene.photos, scene.lights, scene.mask, {});
  c.grid = MakeImageGrid(c.stack.cell_mask);
  return c;
}

// ---- PTM 1.2, from the HP format description --------------------------------------
struct PtmFile {
  std::string format;
  int width = 0, height = 0;
  double scale[6] = {}, bias[6] = {};
  std::vector<uint8_t> data;
};

PtmFile ReadPtm(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  PtmFile p;
  std::string version;
  std::getline(f, version);
  EXPECT_EQ(version, "PTM_1.2");
  std::getline(f, p.format);
  std::string line;
  std::getline(f, line);
  p.width = std::stoi(line);
  std::getline(f, line);
  p.height = std::stoi(line);
  std::getline(f, line);
  std::istringstream scales(line);
  for (double& s : p.scale) scales >> s;
  std::getline(f, line);
  std::istringstream biases(line);
  for (double& b : p.bias) biases >> b;
  p.data.assign(std::istreambuf_iterator<char>(f), {});
  return p;
}

struct PtmMutant {
  bool swap_a0_a1 = false;    // lu^2 and lv^2 exchanged
  int bias_offset = 0;        // bias misread
  bool top_row_first = false; // scanlines not reversed
};

// Display RGB of texel (row, col) (row 0 the image's top) under light l.
Eigen::Vector3d RenderPtm(const PtmFile& p, int row, int col, const Eigen::Vector3d& l, const PtmMutant& m = {}) {
  const double u = l.x(), v = l.y();
  double basis[6] = {u * u, v * v, u * v, u, v, 1.0};
  if (m.swap_a0_a1) std::swap(basis[0], basis[1]);
  const int stored_row = m.top_row_first ? row : p.height - 1 - row;
  const std::size_t texel = static_cast<std::size_t>(stored_row) * p.width + col;
  const std::size_t n = static_cast<std::size_t>(p.width) * p.height;
  auto poly = [&](std::size_t offset) {
    double value = 0;
    for (int i = 0; i < 6; ++i) value += basis[i] * (p.data[offset + i] - (p.bias[i] + m.bias_offset)) * p.scale[i];
    return value;
  };
  Eigen::Vector3d out;
  if (p.format == "PTM_FORMAT_RGB") {
    for (int c = 0; c < 3; ++c) out[c] = poly((c * n + texel) * 6) / 255.0;
  } else {
    EXPECT_EQ(p.format, "PTM_FORMAT_LRGB");
    const double lum = poly(texel * 6) / 255.0;
    for (int c = 0; c < 3; ++c) out[c] = lum * p.data[6 * n + texel * 3 + c] / 255.0;
  }
  return out.cwiseMax(0.0).cwiseMin(1.0);
}

// The largest rendering error over the grid and kLights, and the largest
// error-to-tolerance ratio.
struct Agreement {
  double max_error = 0, max_ratio = 0;
};

template <typename Render, typename Tolerance>
Agreement Compare(const Capture& c, const PtmModel& ptm, Render render, Tolerance tolerance) {
  Agreement a;
  for (const Eigen::Vector3d& l0 : kLights) {
    const Eigen::Vector3d l = l0.normalized();
    const double tol = tolerance(l);
    for (int v = 0; v < c.grid.NumVertices(); ++v) {
      const double e = (render(c.grid.Row(v), c.grid.Col(v), l) - EvaluatePtm(ptm, v, l)).cwiseAbs().maxCoeff();
      a.max_error = std::max(a.max_error, e);
      a.max_ratio = std::max(a.max_ratio, e / tol);
    }
  }
  return a;
}

double PtmTolerance(const PtmFile& p, const Eigen::Vector3d& l, double byte_steps) {
  const double u = l.x(), v = l.y();
  const double basis[6] = {u * u, v * v, u * v, u, v, 1.0};
  double t = 1e-6;
  for (int i = 0; i < 6; ++i) t += std::abs(basis[i]) * p.scale[i] * byte_steps / 255.0;
  return t;
}

TEST(RtiExport, PtmRgbRoundTripsWithinHalfAByteStep) {
  const Capture c = MakeCapture(PhotoEncoding::kSrgb);
  const PtmModel ptm = FitPtm(c.stack, c.grid);
  const testing::TempDir tmp;
  WritePtmFile(tmp.File("m.ptm"), QuantisePtm(ptm, c.grid, PtmColorLayout::kRgb));
  const PtmFile p = ReadPtm(tmp.File("m.ptm"));
  EXPECT_EQ(p.format, "PTM_FORMAT_RGB");
  EXPECT_EQ(p.width, c.grid.cols);
  EXPECT_EQ(p.height, c.grid.rows);
  ASSERT_EQ(p.data.size(), static_cast<std::size_t>(p.width) * p.height * 18);
  auto tol = [&](const Eigen::Vector3d& l) { return PtmTolerance(p, l, 0.5); };
  const Agreement good = Compare(c, ptm, [&](int r, int col, const Eigen::Vector3d& l) { return RenderPtm(p, r, col, l); }, tol);
  EXPECT_LE(good.max_ratio, 1.0) << "max error " << good.max_error;
  EXPECT_LT(good.max_error, 3.0 / 255);
  for (const PtmMutant& m : {PtmMutant{true, 0, false}, PtmMutant{false, 6, false}, PtmMutant{false, 0, true}}) {
    const Agreement bad =
        Compare(c, ptm, [&](int r, int col, const Eigen::Vector3d& l) { return RenderPtm(p, r, col, l, m); }, tol);
    EXPECT_GT(bad.max_ratio, 2.0) << "mutant swap " << m.swap_a0_a1 << " bias " << m.bias_offset << " rows "
                                  << m.top_row_first;
  }
}

TEST(RtiExport, PtmLrgbRoundTripsOnAConstantColourSurface) {
  // Lambertian, linear display values: every channel is the same polynomial times the
  // albedo, so LRGB holds Glint's per-channel PTM exactly but for the quantisation.
  const Capture c = MakeCapture(PhotoEncoding::kLinear, 0.0);
  const PtmModel ptm = FitPtm(c.stack, c.grid);
  const testing::TempDir tmp;
  WritePtmFile(tmp.File("m.ptm"), QuantisePtm(ptm, c.grid, PtmColorLayout::kLrgb));
  const PtmFile p = ReadPtm(tmp.File("m.ptm"));
  EXPECT_EQ(p.format, "PTM_FORMAT_LRGB");
  ASSERT_EQ(p.data.size(), static_cast<std::size_t>(p.width) * p.height * 9);
  // Luminance half a step per coefficient; the colour byte half a step of L / 255 (< 1.5).
  auto tol = [&](const Eigen::Vector3d& l) { return PtmTolerance(p, l, 0.5) + 1.5 * 0.5 / 255; };
  const Agreement good = Compare(c, ptm, [&](int r, int col, const Eigen::Vector3d& l) { return RenderPtm(p, r, col, l); }, tol);
  EXPECT_LE(good.max_ratio, 1.0) << "max error " << good.max_error;
  for (const PtmMutant& m : {PtmMutant{true, 0, false}, PtmMutant{false, 6, false}, PtmMutant{false, 0, true}}) {
    const Agreement bad =
        Compare(c, ptm, [&](int r, int col, const Eigen::Vector3d& l) { return RenderPtm(p, r, col, l, m); }, tol);
    EXPECT_GT(bad.max_ratio, 2.0) << "mutant swap " << m.swap_a0_a1 << " bias " << m.bias_offset << " rows "
                                  << m.top_row_first;
  }
}

// ---- relight's web format, as relight-cli and OpenLIME's shader read it -------------
struct RelightFile {
  nlohmann::json info;
  std::vector<cv::Mat> planes;  // per JPEG, CV_8UC3 in R, G, B order
};

RelightFile ReadRelight(const std::string& dir) {
  RelightFile r;
  std::ifstream f(dir + "/info.json");
  r.info = nlohmann::json::parse(f);
  const int njpegs = (r.info["nplanes"].get<int>() + 2) / 3;
  for (int j = 0; j < njpegs; ++j) {
    cv::Mat bgr = cv::imread(dir + "/plane_" + std::to_string(j) + ".jpg", cv::IMREAD_COLOR), rgb;
    EXPECT_FALSE(bgr.empty()) << "plane_" << j << ".jpg";
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    r.planes.push_back(rgb);
  }
  return r;
}

Eigen::Vector3d RenderRelight(const RelightFile& r, int row, int col, const Eigen::Vector3d& l,
                              bool swap_x_y_planes = false) {
  double w[6] = {1.0, l.x(), l.y(), l.x() * l.x(), l.x() * l.y(), l.y() * l.y()};
  if (swap_x_y_planes) std::swap(w[1], w[2]);
  const auto& scale = r.info["materials"][0]["scale"];
  const auto& bias = r.info["materials"][0]["bias"];
  auto value = [&](int p) {
    const double byte = r.planes[p / 3].at<cv::Vec3b>(row, col)[p % 3];
    return (byte / 255.0 - bias[p].get<double>()) * scale[p].get<double>();
  };
  Eigen::Vector3d out = Eigen::Vector3d::Zero();
  if (r.info["colorspace"] == "rgb") {
    for (int j = 0; j < 6; ++j)
      for (int c = 0; c < 3; ++c) out[c] += w[j] * value(3 * j + c);
  } else {
    double lum = 0;
    for (int p = 3; p < 9; ++p) lum += w[p - 3] * value(p);
    for (int c = 0; c < 3; ++c) out[c] = lum * value(c);
  }
  return out.cwiseMax(0.0).cwiseMin(1.0);
}

// The planes at JPEG quality 100 and their info.json written into `tmp`, then read back.
RelightFile WriteAndReadRelight(const QuantisedPtm& q, const testing::TempDir& tmp) {
  RelightExportOptions o;
  o.jpeg_quality = 100;
  const RelightPlanesInfo info = WriteRelightPlanes(tmp.path().string(), q, o);
  {
    std::ofstream f(tmp.File("info.json"));
    f << proto::RelightInfoToJson(info).dump();
  }
  return ReadRelight(tmp.path().string());
}

TEST(RtiExport, RelightPlanesRoundTripWithinTheJpegAndByteSteps) {
  const Capture c = MakeCapture(PhotoEncoding::kSrgb);
  const PtmModel ptm = FitPtm(c.stack, c.grid);
  const QuantisedPtm q = QuantisePtm(ptm, c.grid, PtmColorLayout::kRgb);
  const testing::TempDir tmp;
  const RelightFile r = WriteAndReadRelight(q, tmp);
  EXPECT_EQ(r.info["type"], "ptm");
  EXPECT_EQ(r.info["nplanes"], 18);
  EXPECT_EQ(r.info["width"], c.grid.cols);
  ASSERT_EQ(r.planes.size(), 6u);
  // JPEG at quality 100 (4:4:4) moves each byte by at most kJpegSteps; the rendering is
  // then within half a step (the quantisation) plus those per coefficient.
  for (int j = 0; j < 6; ++j)
    for (int ch = 0; ch < 3; ++ch) {
      cv::Mat channel, diff;
      cv::extractChannel(r.planes[j], channel, ch);
      cv::absdiff(channel, q.planes[ch][kRelightPtmOrder[j]], diff);
      double worst = 0;
      cv::minMaxLoc(diff, nullptr, &worst);
      EXPECT_LE(worst, kJpegSteps) << "plane " << j << " channel " << ch;
    }
  auto tol = [&](const Eigen::Vector3d& l) {
    const double basis[6] = {l.x() * l.x(), l.y() * l.y(), l.x() * l.y(), l.x(), l.y(), 1.0};
    double t = 1e-6;
    for (int i = 0; i < 6; ++i) t += std::abs(basis[i]) * q.scale[i] * (0.5 + kJpegSteps) / 255.0;
    return t;
  };
  const Agreement good =
      Compare(c, ptm, [&](int row, int col, const Eigen::Vector3d& l) { return RenderRelight(r, row, col, l); }, tol);
  EXPECT_LE(good.max_ratio, 1.0) << "max error " << good.max_error;
  const Agreement bad = Compare(
      c, ptm, [&](int row, int col, const Eigen::Vector3d& l) { return RenderRelight(r, row, col, l, true); }, tol);
  EXPECT_GT(bad.max_ratio, 2.0);
}

TEST(RtiExport, RelightLrgbPlanesRoundTrip) {
  const Capture c = MakeCapture(PhotoEncoding::kLinear, 0.0);
  const PtmModel ptm = FitPtm(c.stack, c.grid);
  const QuantisedPtm q = QuantisePtm(ptm, c.grid, PtmColorLayout::kLrgb);
  const testing::TempDir tmp;
  const RelightFile r = WriteAndReadRelight(q, tmp);
  EXPECT_EQ(r.info["colorspace"], "lrgb");
  EXPECT_EQ(r.info["nplanes"], 9);
  ASSERT_EQ(r.planes.size(), 3u);
  auto tol = [&](const Eigen::Vector3d& l) {
    const double basis[6] = {l.x() * l.x(), l.y() * l.y(), l.x() * l.y(), l.x(), l.y(), 1.0};
    double t = 1e-6 + 1.5 * (0.5 + kJpegSteps) / 255;  // the colour bytes
    for (int i = 0; i < 6; ++i) t += std::abs(basis[i]) * q.scale[i] * (0.5 + kJpegSteps) / 255.0;
    return t;
  };
  const Agreement good =
      Compare(c, ptm, [&](int row, int col, const Eigen::Vector3d& l) { return RenderRelight(r, row, col, l); }, tol);
  EXPECT_LE(good.max_ratio, 1.0) << "max error " << good.max_error;
  const Agreement bad = Compare(
      c, ptm, [&](int row, int col, const Eigen::Vector3d& l) { return RenderRelight(r, row, col, l, true); }, tol);
  EXPECT_GT(bad.max_ratio, 2.0);
}

// ---- the BRDF layer, from brdf.json's own statement --------------------------------
struct BrdfMutant {
  bool normals_unshifted = false;  // n = v / 255 (no * 2 - 1)
  bool ks_unscaled = false;        // ks = v / 255
};

TEST(RtiExport, BrdfLayerRelightsLikeThePhongFit) {
  const Capture c = MakeCapture(PhotoEncoding::kSrgb);
  const ImageFit fit = FitImageSpace(c.stack, c.grid, {}, {});
  const testing::TempDir tmp;
  const BrdfLayerInfo info = WriteBrdfLayer(tmp.path().string(), c.stack, c.grid, fit);
  const nlohmann::json j = proto::BrdfLayerToJson(info);
  EXPECT_EQ(j["output_encoding"], "srgb");
  const double ks_scale = j["channels"]["ks"]["ks_scale"], gloss_scale = j["channels"]["gloss"]["log_gloss_scale"];
  const cv::Mat kd = cv::imread(tmp.File("kd.png"), cv::IMREAD_UNCHANGED);
  const cv::Mat ks = cv::imread(tmp.File("ks.png"), cv::IMREAD_UNCHANGED);
  const cv::Mat gloss = cv::imread(tmp.File("gloss.png"), cv::IMREAD_UNCHANGED);
  const cv::Mat normals = cv::imread(tmp.File("normals.png"), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(kd.type(), CV_8UC3);
  ASSERT_EQ(ks.type(), CV_8U);
  ASSERT_EQ(gloss.type(), CV_8U);
  ASSERT_EQ(normals.type(), CV_8UC3);
  auto render = [&](int r, int col, const Eigen::Vector3d& l, const BrdfMutant& m) {
    const cv::Vec3b nb = normals.at<cv::Vec3b>(r, col), kb = kd.at<cv::Vec3b>(r, col);  // BGR
    Eigen::Vector3d n(nb[2] / 255.0, nb[1] / 255.0, nb[0] / 255.0);
    if (!m.normals_unshifted) n = n * 2 - Eigen::Vector3d::Ones();
    n.normalize();
    const double k = ks.at<uint8_t>(r, col) / 255.0 * (m.ks_unscaled ? 1.0 : ks_scale);
    const double alpha = std::exp(gloss.at<uint8_t>(r, col) / 255.0 * gloss_scale);
    const double nl = n.dot(l);
    Eigen::Vector3d f = Eigen::Vector3d::Zero();
    if (nl > 0) {
      const double re = (2 * nl * n - l).z();
      const double lobe = re > 0 ? std::pow(std::min(re, 1.0), alpha) : 0.0;
      for (int ch = 0; ch < 3; ++ch) f[ch] = SrgbToLinear(kb[2 - ch] / 255.0) * nl + k * lobe;
    }
    for (int ch = 0; ch < 3; ++ch) f[ch] = LinearToSrgb(std::clamp(f[ch], 0.0, 1.0));
    return f;
  };
  // Display errors over the fitted pixels and kLights: the largest and the 99th percentile.
  auto errors = [&](const BrdfMutant& m) {
    std::vector<double> e;
    for (const Eigen::Vector3d& l0 : kLights) {
      const Eigen::Vector3d l = l0.normalized();
      LightSpec light;
      light.dir_rti = l;
      for (int v = 0; v < c.grid.NumVertices(); ++v) {
        if (!(fit.model[v].determined & kAlbedoDetermined)) continue;
        const Eigen::Vector3d lin = RelightVertex(fit, v, light);
        Eigen::Vector3d want;
        for (int ch = 0; ch < 3; ++ch) want[ch] = DisplayFromLinear(lin[ch], PhotoEncoding::kSrgb);
        e.push_back((render(c.grid.Row(v), c.grid.Col(v), l, m) - want).cwiseAbs().maxCoeff());
      }
    }
    std::sort(e.begin(), e.end());
    return std::make_pair(e.back(), e[e.size() * 99 / 100]);
  };
  const auto good = errors({}), unshifted = errors({true, false}), unscaled = errors({false, true});
  std::cerr << "brdf max/p99 x255: " << good.first * 255 << " " << good.second * 255 << " | " << unshifted.first * 255
            << " " << unshifted.second * 255 << " | " << unscaled.first * 255 << " " << unscaled.second * 255 << "\n";
  // 8-bit maps: the normal within 1/255 per component, the albedo within half an sRGB
  // step, ks within ks_scale/510, alpha within a factor exp(log_gloss_scale / 510).
  // Measured: 99% of the pixels within 1.5 display steps, the worst 6.7 (near the lobe's
  // peak, alpha 30, where the normal's step moves (r.e)^alpha by up to alpha * 2/255 of
  // ks); the mutants 183 (normals) and 40 (ks) steps at the 99th percentile.
  EXPECT_LE(good.second, 2.0 / 255);
  EXPECT_LE(good.first, 8.0 / 255);
  EXPECT_GT(unshifted.second, 4 * 2.0 / 255);
  EXPECT_GT(unscaled.first, 2 * 8.0 / 255);
}

// ---- phong+shadows and the hybrid, projected onto the PTM basis --------------------
// Neither format holds them, so they are projected (ProjectOntoPtm over
// ProjectionLights) and written as any PTM; the file, read back by the readers above
// and rendered under lights the projection never saw, is compared with the model's own
// prediction. The loss is the projection's (a biquadratic cannot hold a cast shadow's
// edge) plus the quantisation's and JPEG's: stated as a PSNR bound.
double Psnr(const std::vector<double>& squared_errors) {
  double sum = 0;
  for (double e : squared_errors) sum += e;
  return -10 * std::log10(sum / squared_errors.size());
}

TEST(RtiExport, ShadowedAndHybridModelsProjectedOntoThePtmRoundTrip) {
  testing::RtiSceneSpec spec;
  spec.size = 32;
  spec.num_lights = 30;
  spec.relief_scale = 0.3;  // cast shadows, gentle enough for the photos' normals
  spec.material = PhongParams::FromAlbedo(Eigen::Vector3d(0.6, 0.45, 0.3), 0.0, 1.0);
  testing::RtiScene scene = testing::MakeRtiScene(spec);
  Capture c;
  c.stack = StackFromPhotos(scene.photos, scene.lights, scene.mask, {});
  c.grid = MakeImageGrid(c.stack.cell_mask);
  HybridOptions choosing;
  choosing.stack_min_photos = 0;  // 30 photos: the vertices choose (else the gated PTM, trivially projected)
  const HybridImageFit hybrid = FitHybridImage(c.stack, c.grid, {}, ImageFitOptions{}, choosing);
  const std::vector<Eigen::Vector3d> lights = ProjectionLights(c.stack, 400);
  const std::vector<Eigen::Vector3d> unseen = ProjectionLights(c.stack, 37);  // other directions of the same cap
  for (const bool hybrid_model : {false, true}) {
    auto model = [&](const Eigen::Vector3d& l) {
      LightSpec light;
      light.dir_rti = l;
      std::vector<Eigen::Vector3d> d =
          hybrid_model ? RelightHybrid(hybrid, light) : BaseDisplay(hybrid.base, light, c.stack.encoding);
      for (Eigen::Vector3d& x : d) x = x.cwiseMax(0.0).cwiseMin(1.0);
      return d;
    };
    std::vector<std::vector<Eigen::Vector3d>> display;
    for (const Eigen::Vector3d& l : lights) display.push_back(model(l));
    const PtmModel ptm = ProjectOntoPtm(lights, display, c.stack.encoding);
    const QuantisedPtm q = QuantisePtm(ptm, c.grid, PtmColorLayout::kRgb);
    const testing::TempDir tmp;
    WritePtmFile(tmp.File("m.ptm"), q);
    const PtmFile p = ReadPtm(tmp.File("m.ptm"));
    const RelightFile r = WriteAndReadRelight(q, tmp);
    std::vector<double> projected, in_ptm, in_relight;
    for (const Eigen::Vector3d& l : unseen) {
      const std::vector<Eigen::Vector3d> want = model(l);
      for (int v = 0; v < c.grid.NumVertices(); ++v) {
        const int row = c.grid.Row(v), col = c.grid.Col(v);
        projected.push_back((EvaluatePtm(ptm, v, l) - want[v]).squaredNorm() / 3);
        in_ptm.push_back((RenderPtm(p, row, col, l) - want[v]).squaredNorm() / 3);
        in_relight.push_back((RenderRelight(r, row, col, l) - want[v]).squaredNorm() / 3);
      }
    }
    std::cerr << (hybrid_model ? "hybrid" : "phong+shadows") << " projected onto the PTM, PSNR against the model at "
              << unseen.size() << " unseen lights: projection " << Psnr(projected) << " dB, .ptm " << Psnr(in_ptm)
              << " dB, relight " << Psnr(in_relight) << " dB (over the 400: " << ProjectionPsnr(ptm, lights, display)
              << " dB)\n";
    // Stated bounds: the projection and both files within 35 dB of the model, the files
    // within 1 dB of the projection or above 45 dB (quantisation and JPEG 100 cap them).
    EXPECT_GT(Psnr(projected), 35.0);
    EXPECT_GT(Psnr(in_ptm), std::min(Psnr(projected) - 1.0, 45.0));
    EXPECT_GT(Psnr(in_relight), std::min(Psnr(projected) - 1.0, 45.0));
  }
}

TEST(RtiExport, ProjectionLightsCoverThePhotosCap) {
  RtiStack s;
  for (const Eigen::Vector3d& l : {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0.6, 0, 0.8), Eigen::Vector3d(0, -0.3, 0.95)}) {
    LightSpec spec;
    spec.dir_rti = l;
    s.lights.push_back(spec);
  }
  const std::vector<Eigen::Vector3d> lights = ProjectionLights(s, 200);
  ASSERT_EQ(lights.size(), 200u);
  double lowest = 1, mean_x = 0;
  for (const Eigen::Vector3d& l : lights) {
    EXPECT_NEAR(l.norm(), 1.0, 1e-12);
    lowest = std::min(lowest, l.z());
    mean_x += l.x() / lights.size();
  }
  EXPECT_GE(lowest, 0.8 - 1e-12);  // within the photos' largest polar angle (0.6, 0, 0.8)
  EXPECT_LT(lowest, 0.805);        // and reaching it
  EXPECT_NEAR(mean_x, 0.0, 0.02);  // all around the pole
  EXPECT_THROW(ProjectionLights(s, 5), InputError);
}

}  // namespace
}  // namespace glint
