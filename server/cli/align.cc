// glint align (the camera from clicked pairs, refined by Mutual Correspondences) and
// glint bench-align (the same on simulated views with a known camera).
#include <chrono>
#include <cstdio>
#include <iomanip>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "core/align/align.h"
#include "core/align/overlay.h"
#include "core/eval/align_eval.h"
#include "core/gpu/gl_align_renderer.h"
#include "core/mesh/mesh_io.h"
#include "core/photo/photo.h"
#include "core/util/data_dir.h"
#include "core/util/error.h"
#include "proto/align_json.h"
#include "proto/camera_json.h"
#include "server/cli/args.h"
#include "server/cli/commands.h"

namespace glint::cli {
namespace {

AlignRefinement ParseRefinement(const std::string& s) {
  if (s == "none") return AlignRefinement::kNone;
  if (s == "mi") return AlignRefinement::kMutualInformation;
  if (s == "mc") return AlignRefinement::kMutualCorrespondences;
  GLINT_THROW_INPUT("--refine must be none, mi or mc (got '" << s << "')");
}

MiFeature ParseFeature(const std::string& s) {
  if (s == "normals") return MiFeature::kNormals;
  if (s == "occlusion") return MiFeature::kOcclusion;
  if (s == "combined") return MiFeature::kNormalsAndOcclusion;
  GLINT_THROW_INPUT("--feature must be normals, occlusion or combined (got '" << s << "')");
}

// The renderers: the fit backends less cpu-simd, which renders nothing.
Backend ParseRenderBackend(const std::string& s) {
  return ParseEnum(kBackendNames, s, "--renderer", {Backend::kCpu, Backend::kGl, Backend::kAuto});
}

FocalSearch ParseFocalSearch(const std::string& s) {
  if (s == "joint") return FocalSearch::kJoint;
  if (s == "dolly") return FocalSearch::kDolly;
  if (s == "line") return FocalSearch::kDollyLine;
  GLINT_THROW_INPUT("--focal-search must be joint, dolly or line (got '" << s << "')");
}

const char* FocalSearchName(FocalSearch f) {
  switch (f) {
    case FocalSearch::kJoint: return "joint";
    case FocalSearch::kDolly: return "dolly";
    case FocalSearch::kDollyLine: return "line";
  }
  return "?";
}

// The renderer the flags ask for; AO is computed only when the feature uses it.
struct RendererSetup {
  std::vector<float> occlusion;
  std::unique_ptr<AlignRenderer> renderer;
};

RendererSetup MakeRenderer(const Mesh& mesh, MiFeature feature, Backend backend, std::ostream& err) {
  RendererSetup s;
  if (feature == MiFeature::kNormals) s.occlusion.assign(mesh.NumVertices(), 1.0f);
  else s.occlusion = VertexAmbientOcclusion(mesh);
  std::string note;
  s.renderer = gpu::CreateAlignRenderer(backend, mesh, s.occlusion, &note);
  if (!note.empty()) err << "renderer: " << note << "\n";
  return s;
}

std::string Fixed(double v, int digits) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

}  // namespace

int RunAlign(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  Args args(argv,
            {"mesh", "photo", "pairs", "camera", "out", "overlay", "report", "refine", "feature", "renderer", "encoding",
             "weight", "click-sigma", "levels", "evaluations", "max-width", "focal-search"},
            {"fix-focal"});
  AlignOptions options;
  options.refine.method = ParseRefinement(args.Get("refine", "mc"));
  options.refine.mi.feature = ParseFeature(args.Get("feature", "normals"));
  options.refine.correspondence_weight = args.GetDouble("weight", options.refine.correspondence_weight);
  options.refine.click_sigma_px = args.GetDouble("click-sigma", options.refine.click_sigma_px);
  options.refine.levels = args.GetInt("levels", options.refine.levels);
  options.refine.evaluations_per_level = args.GetInt("evaluations", options.refine.evaluations_per_level);
  options.refine.max_working_width = args.GetInt("max-width", options.refine.max_working_width);
  options.refine.focal_search = ParseFocalSearch(args.Get("focal-search", "line"));
  options.init.estimate_focal = !args.Has("fix-focal");
  options.refine.refine_focal = !args.Has("fix-focal");
  GLINT_CHECK_INPUT(!args.Has("fix-focal") || args.Has("camera"), "--fix-focal needs --camera (the focal length to keep)");
  options.Check();
  MeshReport report;
  const Mesh mesh = ReadMesh(args.Get("mesh"), &report);
  err << "mesh: " << args.Get("mesh") << ": " << mesh.NumVertices() << " vertices, " << mesh.NumFaces() << " faces\n";
  for (const auto& m : report.Messages()) err << "mesh: " << m << "\n";
  PhotoOptions po;
  po.encoding = ParseEnum(kPhotoEncodingNames, args.Get("encoding", "auto"), "--encoding");
  const Photo photo = LoadPhoto(args.Get("photo"), po);
  const std::vector<ClickedPair> pairs = proto::ReadPairsFile(args.Get("pairs"));
  std::optional<Camera> initial;
  if (args.Has("camera")) initial = proto::ReadCameraFile(args.Get("camera"));
  RendererSetup rs = MakeRenderer(mesh, options.refine.mi.feature, ParseRenderBackend(args.Get("renderer", "auto")), err);
  const auto t0 = std::chrono::steady_clock::now();
  const AlignResult r = AlignMeshToPhoto(mesh, photo, pairs, initial, *rs.renderer, options);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  proto::WriteCameraFile(args.Get("out"), r.camera);
  if (args.Has("report")) proto::WriteJsonFile(args.Get("report"), proto::AlignResultToJson(r));
  std::vector<Eigen::Vector3d> points = ResolvePairPoints(mesh, pairs);
  std::vector<Eigen::Vector2d> pixels;
  for (const auto& p : pairs) pixels.push_back(p.pixel);
  if (args.Has("overlay")) {
    const cv::Mat ov = AlignmentOverlay(mesh, r.camera, photo.rgb, points, pixels, r.init.pairs);
    GLINT_CHECK_INPUT(cv::imwrite(args.Get("overlay"), ov), args.Get("overlay") << ": cannot write the overlay");
  }
  out << "aligned " << args.Get("mesh") << " to " << args.Get("photo") << " from " << pairs.size() << " pairs ("
      << r.init.pairs_used << " used; focal " << (r.init.focal_estimated ? "estimated" : "kept from --camera") << ") in "
      << Fixed(seconds, 1) << " s, renderer " << r.renderer << ", " << r.evaluations << " renders -> " << args.Get("out")
      << "\n\n| | clicks only | final |\n|---|---|---|\n"
      << "| focal length (px) | " << Fixed(r.init.camera.fx, 1) << " | " << Fixed(r.camera.fx, 1) << " |\n"
      << "| mutual information (nats) | " << Fixed(r.mi_init, 4) << " | " << Fixed(r.mi_final, 4) << " |\n"
      << "| reprojection RMS of the pairs (px) | " << Fixed(r.reprojection_rms_init_px, 2) << " | "
      << Fixed(r.reprojection_rms_final_px, 2) << " |\n\n"
      << "| pair | point | pixel | residual, clicks (px) | leave-one-out (px) | residual, final (px) | flag |\n"
      << "|---|---|---|---|---|---|---|\n";
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const PairResidual& p = r.init.pairs[i];
    out << "| " << i << " | "
        << (pairs[i].vertex >= 0 ? "vertex " + std::to_string(pairs[i].vertex) : std::string("point")) << " | "
        << Fixed(pairs[i].pixel.x(), 1) << ", " << Fixed(pairs[i].pixel.y(), 1) << " | " << Fixed(p.residual_px, 2) << " | "
        << (p.loo_residual_px > 0 ? Fixed(p.loo_residual_px, 2) : std::string("-")) << " | "
        << Fixed(r.residual_final_px[i], 2) << " | " << (p.outlier ? "LIKELY WRONG CLICK (left out)" : "") << " |\n";
  }
  return 0;
}

int RunBenchAlign(const std::vector<std::string>& argv, std::ostream& out, std::ostream& err) {
  Args args(argv, {"scenes", "seeds", "clicks", "width", "height", "click-noise", "renderer", "feature", "relief",
                   "wrong-clicks", "weight", "levels", "evaluations", "max-width", "restarts", "methods", "focal-search"},
            {"focal-study"});
  const bool focal_study = args.Has("focal-study");
  std::ostringstream study;
  std::vector<AlignRefinement> methods;
  {
    std::stringstream ss(args.Get("methods", "none,mi,mc"));
    std::string m;
    while (std::getline(ss, m, ',')) methods.push_back(ParseRefinement(m));
    GLINT_CHECK_INPUT(!methods.empty() && methods.front() == AlignRefinement::kNone,
                      "--methods must start with none (the clicks' camera is every row's reference)");
  }
  std::vector<FocalSearch> searches;
  {
    std::stringstream ss(args.Get("focal-search", "line"));
    std::string f;
    while (std::getline(ss, f, ',')) searches.push_back(ParseFocalSearch(f));
    GLINT_CHECK_INPUT(!searches.empty(), "--focal-search needs at least one of joint, dolly, line");
  }
  AlignOptions base;
  base.refine.levels = args.GetInt("levels", base.refine.levels);
  base.refine.evaluations_per_level = args.GetInt("evaluations", base.refine.evaluations_per_level);
  base.refine.max_working_width = args.GetInt("max-width", base.refine.max_working_width);
  base.refine.restarts = args.GetInt("restarts", base.refine.restarts);
  base.Check();
  const int seeds = args.GetInt("seeds", 5);
  const int width = args.GetInt("width", 320), height = args.GetInt("height", 240);
  GLINT_CHECK_INPUT(seeds >= 1, "--seeds must be >= 1");
  std::vector<AlignScene> scenes;
  {
    std::stringstream ss(args.Get("scenes", "bunny,relief"));
    std::string s;
    while (std::getline(ss, s, ',')) {
      if (s == "bunny") scenes.push_back(AlignScene::kBunny);
      else if (s == "relief") scenes.push_back(AlignScene::kRelief);
      else GLINT_THROW_INPUT("--scenes: unknown scene '" << s << "' (bunny, relief)");
    }
  }
  const MiFeature feature = ParseFeature(args.Get("feature", "normals"));
  out << "alignment from noisy clicks and a perturbed camera (rotation 5-10 deg about the object, centre 3% of the "
         "distance, focal 5-10%), "
      << width << "x" << height << " shaded photos (Phong, cast shadows, 1% noise), " << args.GetInt("clicks", 8)
      << " clicks with " << args.GetDouble("click-noise", 3.0) << " px noise per axis, " << args.GetInt("wrong-clicks", 0)
      << " wrong clicks, " << seeds << " seeds; errors as median (max) over seeds; held-out: RMS reprojection of 300 "
      << "visible vertices not clicked; refinement: " << base.refine.levels << " levels, "
      << base.refine.evaluations_per_level << " evaluations per level and restart, " << base.refine.restarts
      << " restarts, finest level at most " << base.refine.max_working_width << " px wide; focal search "
      << args.Get("focal-search", "line") << "; renderer "
      << args.Get("renderer", "cpu") << "\n\n"
      << "| scene | camera | rotation (deg) | centre (% of distance) | focal (%) | held-out RMS (px) | s per photo |\n"
      << "|---|---|---|---|---|---|---|\n";
  for (AlignScene scene : scenes) {
    const Mesh mesh = AlignSceneMesh(scene, SharedDataDir(), args.Get("relief", "bear"));
    RendererSetup rs = MakeRenderer(mesh, feature, ParseRenderBackend(args.Get("renderer", "cpu")), err);
    err << AlignSceneName(scene) << ": renderer " << rs.renderer->Name() << "\n";
    struct Acc {
      std::vector<double> rot, ctr, foc, px, sec;
      void Add(const CameraErrors& e, double s) {
        rot.push_back(e.rotation_deg);
        ctr.push_back(e.center_pct);
        foc.push_back(e.focal_pct);
        px.push_back(e.held_out_px);
        sec.push_back(s);
      }
    };
    std::vector<std::pair<std::string, Acc>> rows = {{"perturbed start", {}}, {"clicks only (PnP + focal search)", {}}};
    auto row = [&](const std::string& name) -> Acc& {
      for (auto& [n, a] : rows)
        if (n == name) return a;
      rows.emplace_back(name, Acc{});
      return rows.back().second;
    };
    for (int seed = 1; seed <= seeds; ++seed) {
      AlignCaseOptions co = AlignSceneOptions(scene, width, height);
      co.seed = static_cast<uint64_t>(seed);
      co.clicks = args.GetInt("clicks", 8);
      co.click_noise_px = args.GetDouble("click-noise", 3.0);
      co.wrong_clicks = args.GetInt("wrong-clicks", 0);
      const AlignCase c = MakeAlignCase(mesh, co);
      for (AlignRefinement m : methods)
      for (FocalSearch fs : searches) {
        if (m == AlignRefinement::kNone && fs != searches.front()) continue;
        AlignOptions ao = base;
        ao.refine.method = m;
        ao.refine.focal_search = fs;
        ao.refine.mi.feature = feature;
        ao.refine.correspondence_weight = args.GetDouble("weight", ao.refine.correspondence_weight);
        const AlignRun run = RunAlignCase(mesh, c, *rs.renderer, ao);
        if (m == AlignRefinement::kNone) {
          rows[0].second.Add(run.start, 0);
          rows[1].second.Add(run.clicks, run.seconds);
        } else {
          std::string name = m == AlignRefinement::kMutualInformation ? "clicks + MI (Corsini)"
                                                                     : "clicks + MI + correspondences (Mutual Correspondences)";
          if (searches.size() > 1) name += std::string(", focal search ") + FocalSearchName(fs);
          row(name).Add(run.refined, run.seconds);
        }
        if (focal_study && m == AlignRefinement::kMutualCorrespondences) {
          // Is the focal error the objective's or the optimiser's? MI at the true camera
          // against MI at the refined one, and the same refinement with the focal length
          // fixed at the truth.
          RefineInput in;
          in.photo_rgb = c.photo.rgb;
          in.unusable = c.photo.unusable;
          const double mi_truth = MutualInformationAt(*rs.renderer, c.truth, in, ao.refine);
          const double mi_refined = MutualInformationAt(*rs.renderer, run.result.camera, in, ao.refine);
          AlignCase fixed = c;
          fixed.initial.fx = c.truth.fx;
          fixed.initial.fy = c.truth.fy;
          AlignOptions af = ao;
          af.init.estimate_focal = false;
          af.refine.refine_focal = false;
          const AlignRun rf = RunAlignCase(mesh, fixed, *rs.renderer, af);
          const double mi_fixed = MutualInformationAt(*rs.renderer, rf.result.camera, in, ao.refine);
          study << "| " << AlignSceneName(scene) << " | " << seed << " | " << FocalSearchName(fs) << " | " << Fixed(run.start.focal_pct, 2) << " | "
                << Fixed(run.clicks.focal_pct, 2) << " | " << Fixed(run.refined.focal_pct, 2) << " | "
                << Fixed(run.refined.center_pct, 2) << " | " << Fixed(run.refined.held_out_px, 2) << " | "
                << Fixed(mi_truth, 4) << " | " << Fixed(mi_refined, 4) << " | " << Fixed(rf.refined.rotation_deg, 2)
                << " | " << Fixed(rf.refined.center_pct, 2) << " | " << Fixed(rf.refined.held_out_px, 2) << " | "
                << Fixed(mi_fixed, 4) << " |\n";
        }
        err << AlignSceneName(scene) << " seed " << seed << " refine " << static_cast<int>(m) << " focal search "
            << FocalSearchName(fs) << ": rot "
            << Fixed(run.refined.rotation_deg, 3) << " deg, focal " << Fixed(run.refined.focal_pct, 2) << "%, held-out "
            << Fixed(run.refined.held_out_px, 2) << " px, " << Fixed(run.seconds, 1) << " s\n";
      }
    }
    auto med = [](std::vector<double> v) {
      std::sort(v.begin(), v.end());
      return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
    };
    auto mx = [](const std::vector<double>& v) { return *std::max_element(v.begin(), v.end()); };
    auto cell = [&](const std::vector<double>& v, int d) { return Fixed(med(v), d) + " (" + Fixed(mx(v), d) + ")"; };
    for (const auto& [name, a] : rows) {
      if (a.rot.empty()) continue;
      out << "| " << AlignSceneName(scene) << " (" << mesh.NumVertices() << " vertices) | " << name << " | "
          << cell(a.rot, 2) << " | " << cell(a.ctr, 2) << " | " << cell(a.foc, 2) << " | " << cell(a.px, 2) << " | "
          << (name == "perturbed start" ? std::string("-") : Fixed(med(a.sec), 1)) << " |\n";
    }
  }
  if (focal_study)
    out << "\nfocal study (Mutual Correspondences; MI in nats at the finest level; last four columns: the same "
           "refinement with the focal length fixed at the truth)\n\n"
        << "| scene | seed | focal search | focal err start (%) | clicks (%) | refined (%) | refined centre (% of distance) | refined "
           "held-out (px) | MI at the truth | MI refined | fixed-focal rotation (deg) | fixed-focal centre (%) | "
           "fixed-focal held-out (px) | MI fixed-focal |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n"
        << study.str();
  return 0;
}

}  // namespace glint::cli
