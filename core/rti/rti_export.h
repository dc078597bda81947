#pragma once
// Fitted RTI models in the formats of the viewers people use, each written from its
// published description:
//
// * Legacy PTM 1.2 (`.ptm`, RTIViewer; HP Labs "Polynomial Texture Map (.ptm) File
//   Format", Malzbender et al.): a text header "PTM_1.2", the format
//   (PTM_FORMAT_RGB or PTM_FORMAT_LRGB), width, height, six scale floats and six integer
//   bias values, then raw bytes. A coefficient is (byte - bias_i) * scale_i and
//   L(lu, lv) = a0 lu^2 + a1 lv^2 + a2 lu lv + a3 lu + a4 lv + a5 in code values of full
//   scale 255 (Glint's PtmModel order). PTM_FORMAT_RGB: all red texels' a0..a5, then
//   green's, then blue's; PTM_FORMAT_LRGB: every texel's luminance a0..a5, then every
//   texel's R, G, B bytes, the colour being (L / 255) * RGB. Texels in reversed
//   scanline order (bottom row first), left to right, no separators.
// * relight's web format (relight-cli, OpenLIME's LayerRTI): info.json (written by
//   proto/rti_export_json.h) and plane_J.jpg, each JPEG holding three coefficient
//   planes as its R, G, B (row 0 the image's top). A plane's value is
//   (byte / 255 - bias_p) * scale_p; the basis (type "ptm") is
//   [1, lx, ly, lx^2, lx ly, ly^2]. colorspace "rgb": 18 planes, JPEG J holds basis
//   term J for R, G, B, colour_c = sum_J w_J plane_{3J+c}; "lrgb": 9 planes, plane_0.jpg
//   the colour (scale 1, bias 0), plane_1.jpg and plane_2.jpg the six luminance
//   coefficients, colour = L * rgb. Both give display values in [0, 1].
// * A BRDF layer of the image-space Phong fit (8-bit PNG maps named as OpenLIME's BRDF
//   layer names its channels: kd, ks, normals, gloss, with brdf.json stating the Phong
//   formula and each map's decoding; see WriteBrdfLayer).
//
// Both PTM formats share one quantisation: per coefficient a0..a5 a scale and an
// integer bias chosen so every texel's coefficient (all channels, or the luminance's)
// fits 0..255 with 0 representable; error at most half a step, scale_i / 2.
#include <Eigen/Core>
#include <array>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/rti/image_fit.h"
#include "core/rti/image_grid.h"
#include "core/rti/ptm.h"
#include "core/util/enum_names.h"

namespace glint {

// What `glint export-rti --format` writes: relight's web format (rgb or lrgb planes),
// a legacy .ptm (RGB or LRGB), or the Phong fit's BRDF layer.
enum class RtiExportFormat { kRelight, kRelightLrgb, kPtmRgb, kPtmLrgb, kBrdf };
inline constexpr EnumName<RtiExportFormat> kRtiExportFormatNames[] = {{RtiExportFormat::kRelight, "relight"},
                                                                      {RtiExportFormat::kRelightLrgb, "relight-lrgb"},
                                                                      {RtiExportFormat::kPtmRgb, "ptm-rgb"},
                                                                      {RtiExportFormat::kPtmLrgb, "ptm-lrgb"},
                                                                      {RtiExportFormat::kBrdf, "brdf"}};

enum class PtmColorLayout { kRgb, kLrgb };
inline constexpr EnumName<PtmColorLayout> kPtmColorLayoutNames[] = {{PtmColorLayout::kRgb, "rgb"},
                                                                    {PtmColorLayout::kLrgb, "lrgb"}};

struct QuantisedPtm {
  int width = 0, height = 0;  // cells (the grid's cols x rows); texels outside the grid are 0
  PtmColorLayout layout = PtmColorLayout::kRgb;
  std::array<float, 6> scale{};  // per coefficient a0..a5, code values (of 255) per byte step
  std::array<int, 6> bias{};     // per coefficient, 0..255
  // planes[c][i]: CV_8U height x width (row 0 the top) of coefficient a_i of channel c
  // (R, G, B) for kRgb; of the luminance in planes[0] for kLrgb.
  std::array<std::array<cv::Mat, 6>, 3> planes;
  cv::Mat rgb;  // kLrgb: CV_8UC3, channels R, G, B (not OpenCV's BGR)
};

// LRGB from Glint's per-channel PTM: the luminance L is the channels' mean polynomial
// and channel c's colour the least-squares ratio of its coefficients to L's, scaled so
// the largest of the three is 255 (L scaled up to match): exact when the channels'
// polynomials are proportional (a grey or constant-colour surface in linear values).
QuantisedPtm QuantisePtm(const PtmModel& ptm, const ImageGrid& grid, PtmColorLayout layout);

// ---- Models the formats cannot hold (phong+shadows, hybrid): projected onto the PTM --
// The viewers' formats hold a basis the viewer knows (PTM's biquadratic here), so a
// model outside it is projected: its display values relit under many lights, fitted
// per vertex and channel by least squares with the PTM's basis (one pseudo-inverse for
// all vertices). The loss is the model's own structure the biquadratic cannot hold
// (cast shadow edges, higher-degree residuals); ProjectionPsnr states it.

// `count` light directions (RTI frame) on a Fibonacci spiral over the cap of the
// hemisphere up to the photos' largest polar angle: the lights a viewer relights with,
// inside what the capture photographed (count >= 6; InputError otherwise).
std::vector<Eigen::Vector3d> ProjectionLights(const RtiStack& stack, int count);

// display[i][v]: the model's display RGB of vertex v under lights_rti[i].
PtmModel ProjectOntoPtm(const std::vector<Eigen::Vector3d>& lights_rti,
                        const std::vector<std::vector<Eigen::Vector3d>>& display, PhotoEncoding encoding);

// PSNR (dB, display values, clamped) of the PTM against `display` over every light and vertex.
double ProjectionPsnr(const PtmModel& ptm, const std::vector<Eigen::Vector3d>& lights_rti,
                      const std::vector<std::vector<Eigen::Vector3d>>& display);

// Writes `path` (.ptm, PTM 1.2, raw bytes). InputError when it cannot be written.
void WritePtmFile(const std::string& path, const QuantisedPtm& q);

// What info.json states about the planes WriteRelightPlanes wrote.
struct RelightPlanesInfo {
  int width = 0, height = 0;
  PtmColorLayout colorspace = PtmColorLayout::kRgb;
  int nplanes = 0;           // 18 (rgb) or 9 (lrgb)
  int quality = 0;           // JPEG quality
  std::vector<double> scale, bias;  // per plane: value = (byte / 255 - bias) * scale
};

struct RelightExportOptions {
  int jpeg_quality = 95;  // 1..100; chroma is never subsampled (each channel is a coefficient plane)
  void Check() const;
};

// Writes plane_0.jpg ... into `dir` (created).
RelightPlanesInfo WriteRelightPlanes(const std::string& dir, const QuantisedPtm& q,
                                     const RelightExportOptions& options = {});

// relight's PTM basis order [1, lx, ly, lx^2, lx ly, ly^2] as indices into a0..a5.
inline constexpr std::array<int, 6> kRelightPtmOrder = {5, 3, 4, 0, 2, 1};

// Encodes a CV_8UC3 image whose channels are R, G, B as a baseline JPEG, 4:4:4 (libjpeg).
void WriteJpeg444(const std::string& path, const cv::Mat& rgb, int quality);

// The BRDF layer of an image-space Phong fit (8-bit PNG at the grid's size, 0 outside it):
//   kd.png       RGB  albedo kd*C, sRGB-encoded: kd = srgb_to_linear(v / 255)
//   ks.png       grey ks = v / 255 * ks_scale
//   gloss.png    grey alpha = exp(v / 255 * log_gloss_scale)
//   normals.png  RGB  n = v / 255 * 2 - 1 (RTI frame); (0, 0, 0): no normal
struct BrdfLayerInfo {
  int width = 0, height = 0;
  PhotoEncoding output_encoding = PhotoEncoding::kLinear;  // of the photos (the relit display values)
  double ks_scale = 0;         // the largest fitted ks (1 when none)
  double log_gloss_scale = 0;  // ln of the largest fitted shininess (ln 2 at least)
  int fitted_pixels = 0;       // albedo determined
};
BrdfLayerInfo WriteBrdfLayer(const std::string& dir, const RtiStack& stack, const ImageGrid& grid,
                             const ImageFit& fit);

}  // namespace glint
