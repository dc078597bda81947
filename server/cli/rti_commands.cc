#include "server/cli/rti_commands.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iomanip>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <set>

#include "core/fit/model_io.h"
#include "core/lights/lp_file.h"
#include "core/rti/holdout.h"
#include "core/rti/hybrid_fit.h"
#include "core/rti/image_fit.h"
#include "core/rti/maps_io.h"
#include "core/rti/normal_maps.h"
#include "core/rti/rti_export.h"
#include "core/util/error.h"
#include "proto/camera_json.h"
#include "proto/rti_manifest.h"
#include "server/cli/commands.h"

namespace glint::cli {

namespace fs = std::filesystem;

namespace {

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

// What both commands load: the capture at cell resolution, its grid, the geometry input.
struct RtiSetup {
  RtiStack stack;
  ImageGrid grid;
  ImageFitInput input;
  ImageFitOptions options;
  std::string normals_from;  // for messages
};

// The flags of both commands: the capture, its geometry, its mask and the fit.
std::vector<Flag> RtiFlags() {
  const MaskFromPhotosOptions mo;
  std::vector<Flag> flags = {
      Text("rti", "DIR/dirs.lp|LIGHTS.txt", "the capture's light list").Required(),
      Text("photo-pattern", "'obj.{K}.png'", "the photos' names for a list without them ({K}: the photo's number)"),
      Text("normals", "from-photos|NORMALMAP.png", "the surface normals: photometric stereo or a normal map")
          .Default("from-photos"),
      Text("depth", "D.png", "normals (and heights) from a depth map instead"),
      Number("depth-scale", "the depth map's height per unit value").Default(1.0),
      Int("block", "pixels per grid cell side (1: one vertex per pixel)").Default(1),
      Text("mask", "M.png", "the cells to fit (default: lit and unsaturated in enough photos)"),
      Number("lit-level", "a cell is lit in a photo above this linear grey value (without --mask)").Default(mo.lit_level),
      Int("min-lit-photos", "a cell is fitted when lit and unsaturated in this many photos (without --mask)")
          .Default(mo.min_lit_photos),
      EncodingFlag()};
  for (const Flag& f : FitMethodFlags()) flags.push_back(f);
  // Heights and cast shadows (fit --heights, the phong+shadows and hybrid models).
  const HeightOptions ho;
  const CastShadowOptions co;
  for (const Flag& f :
       {Choice("height-method", kHeightMethodNames, ho.method,
               "heights from the normals: robust (reweighted least squares, discontinuities stay local) or "
               "frankot-chellappa (FFT)"),
        Number("height-min-nz", "the normals' nz floor when integrating (slopes at most sqrt(1 - X^2) / X a cell)")
            .Default(ho.min_nz),
        Number("height-edge-sigma", "robust heights: Cauchy scale of an edge's residual, cells of height")
            .Default(ho.edge_sigma),
        Int("shadow-texels", "cast shadows: shadow-map texels per grid cell (1..16)").Default(co.texels_per_cell)})
    flags.push_back(f);
  return flags;
}

RtiSetup LoadSetup(const Args& args, std::ostream& err) {
  RtiSetup s;
  const std::string lights_path = args.Get("rti");
  const std::vector<LightSpec> lights = args.Has("photo-pattern")
                                            ? ReadLightListWithPattern(lights_path, args.Get("photo-pattern"))
                                            : ReadLpFile(lights_path);
  RtiStackOptions so;
  so.block = args.GetInt("block");
  so.photo.encoding = args.GetEnum(kPhotoEncodingNames, "encoding");
  so.Check();
  std::optional<cv::Mat> mask;
  if (args.Has("mask")) {
    // The mask's size is checked against the first photo's.
    const Photo first = LoadPhoto(lights.at(0).photo_path, so.photo);
    mask = ReadMaskImage(args.Get("mask"), first.width(), first.height());
  }
  const auto t0 = std::chrono::steady_clock::now();
  s.stack = LoadRtiStack(lights, mask, so);
  err << "loaded " << s.stack.NumPhotos() << " photos of " << s.stack.image_width << " x " << s.stack.image_height
      << " (" << std::fixed << std::setprecision(1) << Seconds(t0) << " s)\n";
  cv::Mat cell_mask = s.stack.cell_mask;
  if (!mask) {
    MaskFromPhotosOptions mo;
    mo.lit_level = args.GetDouble("lit-level");
    mo.min_lit_photos = args.GetInt("min-lit-photos");
    cell_mask = CellMaskFromPhotos(s.stack, mo);
  }
  s.grid = MakeImageGrid(cell_mask);

  FitterOptions& fo = s.options.fitter;
  fo.fit.method = args.GetEnum(kFitMethodNames, "method");
  fo.fit.loss = args.GetEnum(kRobustLossNames, "loss");
  fo.fit.max_cycles = args.GetInt("cycles");
  fo.fit.loss_scale = args.GetDouble("loss-scale");
  s.options.heights.method = args.GetEnum(kHeightMethodNames, "height-method");
  s.options.heights.min_nz = args.GetDouble("height-min-nz");
  s.options.heights.edge_sigma = args.GetDouble("height-edge-sigma");
  s.options.shadows.texels_per_cell = args.GetInt("shadow-texels");
  s.options.Check();

  const std::string normals = args.Get("normals");
  GLINT_CHECK_INPUT(!(args.Has("depth") && args.Has("normals")), "give --normals or --depth, not both");
  if (args.Has("depth")) {
    DepthNormalsOptions dopt;
    dopt.height_per_unit = args.GetDouble("depth-scale");
    const cv::Mat depth = ReadDepthImage(args.Get("depth"), s.stack.image_width, s.stack.image_height);
    NormalsFromDepth(depth, s.grid, s.stack.block, dopt, &s.input.normals, &s.input.heights);
    s.normals_from = "depth map " + args.Get("depth");
  } else if (normals != "from-photos") {
    const cv::Mat map = ReadNormalMapImage(normals, s.stack.image_width, s.stack.image_height);
    s.input.normals = NormalsFromImage(map, s.grid, s.stack.block);
    s.normals_from = "normal map " + normals;
  } else {
    s.normals_from = "photometric stereo";
  }
  err << "grid: " << s.grid.cols << " x " << s.grid.rows << " cells of " << s.stack.block << " px, "
      << s.grid.NumVertices() << " inside the " << (mask ? "mask" : "photos' lit mask") << "; normals from "
      << s.normals_from << "\n";
  return s;
}

void PrintFitSummary(const ImageFit& fit, std::ostream& out) {
  int albedo = 0, ks = 0, well = 0;
  for (const VertexModel& m : fit.model) {
    albedo += (m.determined & kAlbedoDetermined) != 0;
    ks += (m.determined & kKsDetermined) != 0;
    well += m.coverage == Coverage::kWellDetermined;
  }
  const int n = static_cast<int>(fit.model.size());
  out << "vertices: " << n << "; with a normal: " << fit.mesh.NumVertices() - std::count(fit.mesh.valid.begin(), fit.mesh.valid.end(), 0)
      << "; albedo determined: " << albedo << "; ks determined: " << ks << "; well determined: " << well << "\n";
  if (fit.stereo) {
    long long shadow = 0, highlight = 0, total = 0;
    for (const auto& photo : fit.stereo->sample)
      for (StereoSample c : photo) {
        if (c == StereoSample::kUnusable) continue;
        ++total;
        shadow += c == StereoSample::kShadow;
        highlight += c == StereoSample::kHighlight;
      }
    out << "photometric stereo: " << fit.stereo->NumDetermined() << " normals; of " << total << " usable samples "
        << std::fixed << std::setprecision(1) << 100.0 * shadow / std::max(1LL, total) << "% shadow outliers "
        << "(flagged shadowed for the Phong fit), " << 100.0 * highlight / std::max(1LL, total)
        << "% highlight outliers (kept for the lobe)\n";
  }
}

constexpr int kDefaultProjectionLights = 400;

// A model other than the PTM fitted to every photo of the setup: phong or
// phong+shadows (the base alone) or the hybrid.
HybridImageFit FitForExport(const RtiSetup& s, RtiModelKind model) {
  GLINT_CHECK(model != RtiModelKind::kPtm);
  if (model == RtiModelKind::kHybrid) return FitHybridImage(s.stack, s.grid, s.input, s.options, HybridOptions{});
  ImageFitOptions o = s.options;
  o.cast_shadows = model == RtiModelKind::kPhongShadows;
  HybridImageFit fit;
  fit.base = FitImageSpace(s.stack, s.grid, s.input, o);
  fit.encoding = s.stack.encoding;
  return fit;
}

// Its display RGB of every grid vertex under each light (unit white, RTI frame).
std::vector<std::vector<Eigen::Vector3d>> RelightForExport(const HybridImageFit& fit, RtiModelKind model,
                                                           const std::vector<Eigen::Vector3d>& lights_rti) {
  std::vector<std::vector<Eigen::Vector3d>> out;
  for (const Eigen::Vector3d& l : lights_rti) {
    LightSpec light;
    light.dir_rti = l;
    out.push_back(model == RtiModelKind::kHybrid ? RelightHybrid(fit, light) : BaseDisplay(fit.base, light, fit.encoding));
  }
  return out;
}

}  // namespace

const Command& FitRtiCommand() {
  static const Command c = [] {
    Command c{"fit --rti",
              "image-space fit of an RTI capture: normal, albedo, ks, shininess maps (16-bit PNG), model.ply and "
              "manifest.json",
              "", 0, RtiFlags()};
    c.flags.insert(c.flags.begin() + 1, Text("out", "DIR", "the maps' folder").Required());
    c.flags.push_back(Switch("heights", "integrate heights from the normals (robust) into model.ply and fit with the cast "
                                        "shadows they predict (the phong+shadows model)"));
    c.description =
        "The manifest says how a viewer relights the maps; with --block 1 also camera.json and lights.lp "
        "(model.ply + camera.json + lights.lp: a capture for glint evaluate --mesh; with --heights the mesh "
        "has the integrated heights, so its shadow maps cast shadows).";
    return c;
  }();
  return c;
}

const Command& EvaluateCommand() {
  static const Command c = [] {
    Command c{"evaluate --rti", "leave-one-out per model side by side (phong, phong+shadows, hybrid, ptm): PSNR over the mask and the whole image, SSIM (Wang et al. 2004) over both; normal error",
              "", 0, RtiFlags()};
    for (const Flag& f :
         {Text("holdout", "K|all", "the photo held out, or all: photos 0, N, 2N, ... of --stride N").Default("all"),
          Int("stride", "with --holdout all: every N-th photo is held out").Default(1),
          Text("reference-normals", "F.dat|F.png", "also report the normals' error against these"),
          Text("figure", "F.png", "one row per held-out photo: photo | phong | phong+shadows | hybrid | ptm side by side"),
          Int("hybrid-degree", "the hybrid's residual: polynomials of degree 2 up to N (at most 4) in the light's (lu, lv), "
                               "each where the photos give it 4 per term").Default(HybridOptions{}.degrees.back()),
          Int("hybrid-radius", "the hybrid chooses per vertex by the leave-one-out error over the vertices within N "
                               "cells (0: its own)").Default(HybridOptions{}.choice_radius),
          Number("hybrid-gate", "the hybrid's residual fades to the physical base at lights whose leverage exceeds X "
                                "times the mean (beyond the photos' lights; 0: never)").Default(HybridOptions{}.leverage_gate),
          Int("hybrid-stack-min-photos", "with fewer photos each vertex takes the gated polynomial instead of choosing "
                                         "by leave-one-out (0: always choose)").Default(HybridOptions{}.stack_min_photos),
          Int("hybrid-refit-base", "where vertices choose, refit the physical base without each photo for the "
                                   "choice with at most N photos (0: never)").Default(HybridOptions{}.refit_base_photos)})
      c.flags.push_back(f);
    c.description = "Without --rti: held-out relighting of a mesh capture (glint evaluate --help).";
    return c;
  }();
  return c;
}

int RunFitRti(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  const Args args(FitRtiCommand(), argv);
  const auto t0 = std::chrono::steady_clock::now();
  RtiSetup s = LoadSetup(args, err);
  s.options.cast_shadows = args.Has("heights");
  const ImageFit fit = FitImageSpace(s.stack, s.grid, s.input, s.options);
  const std::string dir = args.Get("out");
  const RtiMapsInfo info = WriteImageFitMaps(dir, s.stack, s.grid, fit);
  WriteModelPly((fs::path(dir) / "model.ply").string(), fit.mesh, fit.model);
  proto::WriteJsonFile((fs::path(dir) / "manifest.json").string(), proto::RtiManifestToJson(info));
  // With one cell per pixel the grid's orthographic camera sees the photos pixel for
  // pixel: model.ply (the grid mesh and its normals), camera.json and lights.lp are then
  // a mesh capture that `glint evaluate --mesh` and `glint fit --mesh` read.
  std::string mesh_capture;
  if (s.stack.block == 1) {
    proto::WriteCameraFile((fs::path(dir) / "camera.json").string(), fit.camera);
    std::vector<LightSpec> lights = s.stack.lights;
    for (LightSpec& l : lights) l.photo_path = fs::absolute(l.photo_path).string();
    WriteLpFile((fs::path(dir) / "lights.lp").string(), lights);
    mesh_capture = ", camera.json, lights.lp";
  }
  out << "fitted " << s.grid.NumVertices() << " grid vertices from " << s.stack.NumPhotos() << " photos in "
      << std::fixed << std::setprecision(2) << Seconds(t0) << " s -> " << dir
      << "/{normal,albedo,ks,shininess,determined}.png, model.ply, manifest.json" << mesh_capture << "\n";
  PrintFitSummary(fit, out);
  return 0;
}

int RunEvaluate(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  if (std::find(argv.begin(), argv.end(), "--rti") == argv.end()) return RunEvaluateMesh(argv, out, err);
  const Args args(EvaluateCommand(), argv);
  const RtiSetup s = LoadSetup(args, err);
  out << "capture " << args.Get("rti") << ": " << s.stack.NumPhotos() << " photos, " << s.stack.image_width << " x "
      << s.stack.image_height << ", block " << s.stack.block << ", " << s.grid.NumVertices()
      << " grid vertices; normals from " << s.normals_from << "\n";
  const auto t0 = std::chrono::steady_clock::now();
  const ImageFit full = FitImageSpace(s.stack, s.grid, s.input, s.options);
  out << "fit on all photos (" << std::fixed << std::setprecision(2) << Seconds(t0) << " s): ";
  PrintFitSummary(full, out);
  if (args.Has("reference-normals")) {
    const std::string ref_path = args.Get("reference-normals");
    const cv::Mat ref = fs::path(ref_path).extension() == ".dat"
                            ? ReadUwNormalsDat(ref_path)
                            : ReadNormalMapImage(ref_path, s.stack.image_width, s.stack.image_height);
    GLINT_CHECK_INPUT(ref.cols == s.stack.image_width && ref.rows == s.stack.image_height,
                      ref_path << ": reference normals are " << ref.cols << " x " << ref.rows << " but the photos are "
                               << s.stack.image_width << " x " << s.stack.image_height);
    const AngularErrorStats e = AngularError(full.normals, NormalsFromImage(ref, s.grid, s.stack.block));
    out << "\nnormal error against " << ref_path << "\n\n"
        << "| vertices | mean deg | median deg | 90th pct deg | within 10 deg |\n|---|---|---|---|---|\n"
        << "| " << e.count << " | " << std::setprecision(2) << e.mean_deg << " | " << e.median_deg << " | "
        << e.p90_deg << " | " << std::setprecision(1) << 100 * e.within_10deg << "% |\n";
  }
  const std::string holdout = args.Get("holdout");
  std::vector<int> photos;
  if (holdout == "all") {
    photos = HoldoutPhotos(s.stack.NumPhotos(), args.GetInt("stride"));
  } else {
    GLINT_CHECK_INPUT(!args.Has("stride"), "--stride goes with --holdout all");
    try {
      std::size_t used = 0;
      photos.push_back(std::stoi(holdout, &used));
      if (used != holdout.size()) throw std::invalid_argument(holdout);
    } catch (const std::exception&) {
      GLINT_THROW_INPUT("--holdout must be a photo index or all (got '" << holdout << "')");
    }
  }
  HybridOptions hybrid;
  const int max_degree = args.GetInt("hybrid-degree");
  GLINT_CHECK_INPUT(max_degree >= 2 && max_degree <= kHybridMaxDegree,
                    "--hybrid-degree must be in [2, " << kHybridMaxDegree << "] (got " << max_degree << ")");
  hybrid.degrees.clear();
  for (int d = 2; d <= max_degree; ++d) hybrid.degrees.push_back(d);
  hybrid.choice_radius = args.GetInt("hybrid-radius");
  hybrid.leverage_gate = args.GetDouble("hybrid-gate");
  hybrid.stack_min_photos = args.GetInt("hybrid-stack-min-photos");
  hybrid.refit_base_photos = args.GetInt("hybrid-refit-base");
  hybrid.Check();
  const auto t1 = std::chrono::steady_clock::now();
  std::vector<cv::Mat> figures;
  const std::vector<HoldoutRow> rows = EvaluateHoldouts(
      s.stack, s.grid, photos, s.input, s.options, hybrid,
      [&](int done, int total) {
        err << "\rleave-one-out " << done << "/" << total << (done == total ? "\n" : "") << std::flush;
      },
      args.Has("figure") ? &figures : nullptr);
  out << "\nleave-one-out (" << std::setprecision(1) << Seconds(t1) << " s): display values; mask: vertices with a "
      << "determined albedo and an unsaturated held-out pixel; image: every unsaturated cell, black where no model\n\n"
      << FormatHoldoutTable(rows);
  if (args.Has("figure")) {
    cv::Mat figure;
    cv::vconcat(figures, figure);
    GLINT_CHECK_INPUT(cv::imwrite(args.Get("figure"), figure), args.Get("figure") << ": cannot write the figure");
    out << "\nfigure (one row per held-out photo: photo | phong | phong+shadows | hybrid | ptm) -> " << args.Get("figure") << "\n";
  }
  return 0;
}

const Command& ExportRtiCommand() {
  static const Command c = [] {
    Command c{"export-rti",
              "an RTI capture's fit in the viewers' formats: relight's web format (OpenLIME), legacy PTM 1.2 "
              "(Phong+shadows and the hybrid projected onto the PTM basis), a BRDF layer",
              "", 0, RtiFlags()};
    const RelightExportOptions ro;
    Flag format = Text("format", "F", "phong: brdf; every model: relight, relight-lrgb, ptm-rgb, ptm-lrgb").Required();
    format.Choices(common::ChoiceNames(kRtiExportFormatNames));
    c.flags.insert(c.flags.begin() + 1, Text("out", "PATH", "the folder (relight, brdf) or .ptm file").Required());
    for (const Flag& f : {Choice("model", kRtiModelKindNames, RtiModelKind::kPtm, "the model exported (ptm as fitted; "
                                                                                  "the others projected onto the PTM basis, or phong as a brdf layer)"),
                          format,
                          Int("quality", "JPEG quality of relight's planes (1..100)").Default(ro.jpeg_quality),
                          Int("projection-lights", "phong, phong+shadows, hybrid in a PTM format: projected onto the "
                                                   "PTM basis by least squares over N lights within the photos' "
                                                   "cone").Default(kDefaultProjectionLights)})
      c.flags.push_back(f);
    return c;
  }();
  return c;
}

int RunExportRti(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  const Args args(ExportRtiCommand(), argv);
  const RtiModelKind model = args.GetEnum(kRtiModelKindNames, "model");
  const RtiExportFormat format = args.GetEnum(kRtiExportFormatNames, "format");
  GLINT_CHECK_INPUT((model == RtiModelKind::kPhong) == (format == RtiExportFormat::kBrdf) ||
                        (model != RtiModelKind::kPtm && format != RtiExportFormat::kBrdf),
                    "--format " << NameOf(kRtiExportFormatNames, format) << " does not hold --model "
                                << NameOf(kRtiModelKindNames, model)
                                << " (phong: brdf; every model: relight, relight-lrgb, ptm-rgb, ptm-lrgb)");
  const int projection_lights = args.GetInt("projection-lights");
  GLINT_CHECK_INPUT(projection_lights >= 6 && projection_lights <= 100000,
                    "--projection-lights must be in [6, 100000] (got " << projection_lights << ")");
  RelightExportOptions ro;
  ro.jpeg_quality = args.GetInt("quality");
  ro.Check();
  const std::string dest = args.Get("out");
  const RtiSetup s = LoadSetup(args, err);
  if (format == RtiExportFormat::kBrdf) {
    const ImageFit fit = FitImageSpace(s.stack, s.grid, s.input, s.options);
    const BrdfLayerInfo info = WriteBrdfLayer(dest, s.stack, s.grid, fit);
    proto::WriteJsonFile((fs::path(dest) / "brdf.json").string(), proto::BrdfLayerToJson(info));
    out << "BRDF layer of " << info.fitted_pixels << " fitted pixels -> " << dest
        << "/{kd,ks,gloss,normals}.png, brdf.json\n";
    return 0;
  }
  PtmModel ptm;
  if (model == RtiModelKind::kPtm) {
    ptm = FitPtm(s.stack, s.grid);
  } else {
    // A model the formats cannot hold: relit under a dense cap of lights and projected
    // onto the PTM's biquadratic; the loss is printed.
    const HybridImageFit fit = FitForExport(s, model);
    const std::vector<Eigen::Vector3d> lights = ProjectionLights(s.stack, projection_lights);
    const std::vector<std::vector<Eigen::Vector3d>> display = RelightForExport(fit, model, lights);
    ptm = ProjectOntoPtm(lights, display, s.stack.encoding);
    std::vector<Eigen::Vector3d> photo_lights;
    for (const LightSpec& l : s.stack.lights) photo_lights.push_back(l.dir_rti);
    const double at_photos = ProjectionPsnr(ptm, photo_lights, RelightForExport(fit, model, photo_lights));
    out << NameOf(kRtiModelKindNames, model) << " projected onto the PTM basis over " << lights.size()
        << " lights: PSNR against the model's own prediction " << std::fixed << std::setprecision(2)
        << ProjectionPsnr(ptm, lights, display) << " dB (" << at_photos << " dB at the photos' lights)\n";
  }
  const bool lrgb = format == RtiExportFormat::kRelightLrgb || format == RtiExportFormat::kPtmLrgb;
  const QuantisedPtm q = QuantisePtm(ptm, s.grid, lrgb ? PtmColorLayout::kLrgb : PtmColorLayout::kRgb);
  if (format == RtiExportFormat::kPtmRgb || format == RtiExportFormat::kPtmLrgb) {
    WritePtmFile(dest, q);
    out << "PTM 1.2 (" << (lrgb ? "PTM_FORMAT_LRGB" : "PTM_FORMAT_RGB") << ") of " << q.width << " x " << q.height
        << " texels -> " << dest << "\n";
    return 0;
  }
  const RelightPlanesInfo info = WriteRelightPlanes(dest, q, ro);
  proto::WriteJsonFile((fs::path(dest) / "info.json").string(), proto::RelightInfoToJson(info));
  out << "relight PTM (" << NameOf(kPtmColorLayoutNames, info.colorspace) << ", " << info.nplanes << " planes, JPEG "
      << info.quality << ") of " << q.width << " x " << q.height << " -> " << dest << "/info.json, plane_*.jpg\n";
  return 0;
}

}  // namespace glint::cli
