// `glint fit --rti`, `glint evaluate` and `glint export-rti` end to end on a simulated relief written as
// 16-bit PNGs with an .lp file.
#include "server/cli/rti_commands.h"

#include <algorithm>
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "core/fit/model_io.h"
#include "core/lights/lp_file.h"
#include "core/rti/normal_maps.h"
#include "core/util/error.h"
#include "proto/camera_json.h"
#include "proto/strict_json.h"
#include "server/cli/commands.h"
#include "tests/core/rti/rti_test_scene.h"
#include "tests/core/test_helpers.h"

namespace glint::cli {
namespace {

class RtiCommands : public ::testing::Test {
 protected:
  void SetUp() override {
    testing::RtiSceneSpec spec;
    spec.size = 40;
    spec.num_lights = 16;
    spec.material = PhongParams::FromAlbedo(Eigen::Vector3d(0.5, 0.4, 0.3), 0.3, 30.0);
    scene_ = testing::MakeRtiScene(spec);
    std::vector<LightSpec> lights = scene_.lights;
    for (std::size_t k = 0; k < lights.size(); ++k) {
      lights[k].photo_path = tmp_.File("p" + std::to_string(k) + ".png");
      WriteLinearImage(lights[k].photo_path, scene_.photos[k].rgb);
    }
    lp_ = tmp_.File("dirs.lp");
    WriteLpFile(lp_, lights);
    mask_ = tmp_.File("mask.png");
    cv::imwrite(mask_, scene_.mask);
  }
  testing::TempDir tmp_;
  testing::RtiScene scene_;
  std::string lp_, mask_;
};

TEST_F(RtiCommands, FitWritesMapsPlyAndManifest) {
  std::ostringstream out, err;
  const std::string dir = tmp_.File("out");
  // Through `glint fit`, which hands --rti over.
  ASSERT_EQ(RunFit({"--rti", lp_, "--mask", mask_, "--out", dir}, out, err), 0);
  EXPECT_NE(out.str().find("photometric stereo:"), std::string::npos) << out.str();
  for (const char* f : {"normal.png", "albedo.png", "ks.png", "shininess.png", "determined.png", "model.ply"})
    EXPECT_TRUE(std::filesystem::exists(dir + "/" + f)) << f;
  const proto::Json manifest = proto::ReadJsonFile(dir + "/manifest.json");
  EXPECT_EQ(manifest.at("width"), 40);
  EXPECT_EQ(manifest.at("output_encoding"), "linear");
  const ModelFile model = ReadModelPly(dir + "/model.ply");
  EXPECT_EQ(model.mesh.NumVertices(), cv::countNonZero(scene_.mask));
  // The normal map written is the photometric-stereo solution.
  const cv::Mat n = ReadNormalMapImage(dir + "/normal.png", 40, 40);
  const ImageGrid grid = MakeImageGrid(scene_.mask);
  const AngularErrorStats e = AngularError(NormalsFromImage(n, grid, 1), NormalsFromImage(scene_.truth_normals, grid, 1));
  EXPECT_LT(e.median_deg, 2.0);
}

TEST_F(RtiCommands, FitWithAGivenNormalMapAndBlocks) {
  std::ostringstream out, err;
  const ImageGrid grid = MakeImageGrid(scene_.mask);
  WriteNormalMap(tmp_.File("truth_n.png"), grid, NormalsFromImage(scene_.truth_normals, grid, 1));
  ASSERT_EQ(RunFitRti({"--rti", lp_, "--normals", tmp_.File("truth_n.png"), "--block", "2", "--out", tmp_.File("o2")},
                      out, err),
            0);
  EXPECT_EQ(out.str().find("photometric stereo:"), std::string::npos);
  EXPECT_EQ(cv::imread(tmp_.File("o2/albedo.png"), cv::IMREAD_UNCHANGED).cols, 20);
}

TEST_F(RtiCommands, FitFromADepthMapUsesItsNormalsAndHeights) {
  // A tilted plane, height = 0.5 px per column: normal (-0.5, 0, 1) / |.| everywhere.
  cv::Mat depth(40, 40, CV_16U);
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 40; ++x) depth.at<uint16_t>(y, x) = static_cast<uint16_t>(100 + 5 * x);
  cv::imwrite(tmp_.File("depth.png"), depth);
  std::ostringstream out, err;
  ASSERT_EQ(RunFitRti({"--rti", lp_, "--mask", mask_, "--depth", tmp_.File("depth.png"), "--depth-scale", "0.1",
                       "--out", tmp_.File("od")},
                      out, err),
            0);
  const ImageGrid grid = MakeImageGrid(scene_.mask);
  const std::vector<Eigen::Vector3d> n =
      NormalsFromImage(ReadNormalMapImage(tmp_.File("od/normal.png"), 40, 40), grid, 1);
  const Eigen::Vector3d want = Eigen::Vector3d(-0.5, 0, 1).normalized();
  for (int v = 0; v < grid.NumVertices(); v += 17) EXPECT_LT((n[v] - want).norm(), 1e-3) << v;
  const ModelFile model = ReadModelPly(tmp_.File("od/model.ply"));
  EXPECT_NEAR(model.mesh.positions[1].z() - model.mesh.positions[0].z(), 0.5, 1e-4);
}

// --heights: model.ply carries the heights integrated from the fitted normals, whose
// slopes are the truth's (dz/dx = -nx/nz between neighbours along a row).
TEST_F(RtiCommands, FitWithHeightsWritesTheIntegratedSurface) {
  std::ostringstream out, err;
  ASSERT_EQ(RunFitRti({"--rti", lp_, "--mask", mask_, "--out", tmp_.File("flat")}, out, err), 0);
  for (const auto& p : ReadModelPly(tmp_.File("flat/model.ply")).mesh.positions) ASSERT_EQ(p.z(), 0.f);
  ASSERT_EQ(RunFitRti({"--rti", lp_, "--mask", mask_, "--heights", "--out", tmp_.File("hz")}, out, err), 0);
  const ModelFile model = ReadModelPly(tmp_.File("hz/model.ply"));
  const ImageGrid grid = MakeImageGrid(scene_.mask);
  const std::vector<Eigen::Vector3d> truth = NormalsFromImage(scene_.truth_normals, grid, 1);
  const auto& pos = model.mesh.positions;
  ASSERT_EQ(pos.size(), truth.size());
  std::vector<double> slope_error;
  float z_min = pos[0].z(), z_max = pos[0].z();
  for (std::size_t v = 0; v + 1 < pos.size(); ++v) {
    z_min = std::min(z_min, pos[v].z());
    z_max = std::max(z_max, pos[v].z());
    if (pos[v + 1].x() != pos[v].x() + 1 || pos[v + 1].y() != pos[v].y()) continue;  // not the next in its row
    const Eigen::Vector3d n = (truth[v] + truth[v + 1]).normalized();
    const double dz = double(pos[v + 1].z()) - double(pos[v].z());
    if (n.z() < 0.5) continue;
    slope_error.push_back(std::abs(dz + n.x() / n.z()));
  }
  ASSERT_GT(slope_error.size(), 500u);
  std::nth_element(slope_error.begin(), slope_error.begin() + slope_error.size() / 2, slope_error.end());
  EXPECT_LT(slope_error[slope_error.size() / 2], 0.1) << "median |dz/dx + nx/nz| along the rows";
  EXPECT_GT(z_max - z_min, 1.0) << "a relief, not a plane";
  // The height and shadow options: another integrator gives other heights; bad values are input errors.
  ASSERT_EQ(RunFitRti({"--rti", lp_, "--mask", mask_, "--heights", "--height-method", "frankot-chellappa",
                       "--shadow-texels", "2", "--out", tmp_.File("fc")},
                      out, err),
            0);
  const auto& fc = ReadModelPly(tmp_.File("fc/model.ply")).mesh.positions;
  ASSERT_EQ(fc.size(), pos.size());
  double moved = 0;
  for (std::size_t v = 0; v < pos.size(); ++v) moved = std::max(moved, std::abs(double(fc[v].z()) - pos[v].z()));
  EXPECT_GT(moved, 1e-3) << "frankot-chellappa's heights are not the robust ones";
  for (const std::vector<std::string>& bad : {std::vector<std::string>{"--height-min-nz", "0"},
                                              {"--height-method", "poisson"},
                                              {"--height-edge-sigma", "-1"},
                                              {"--shadow-texels", "0"}}) {
    std::vector<std::string> argv = {"--rti", lp_, "--mask", mask_, "--heights", "--out", tmp_.File("bad")};
    argv.insert(argv.end(), bad.begin(), bad.end());
    EXPECT_THROW(RunFitRti(argv, out, err), InputError) << bad[0] << " " << bad[1];
  }
}

TEST_F(RtiCommands, EvaluatePrintsTheHoldoutTableAndNormalError) {
  std::ostringstream out, err;
  const ImageGrid grid = MakeImageGrid(scene_.mask);
  WriteNormalMap(tmp_.File("ref.png"), grid, NormalsFromImage(scene_.truth_normals, grid, 1));
  ASSERT_EQ(RunEvaluate({"--rti", lp_, "--mask", mask_, "--holdout", "all", "--stride", "8", "--reference-normals",
                         tmp_.File("ref.png")},
                        out, err),
            0);
  EXPECT_NE(out.str().find("| mean of 2 |"), std::string::npos) << out.str();
  EXPECT_NE(out.str().find("median deg"), std::string::npos);
  std::ostringstream out1;
  ASSERT_EQ(RunEvaluate({"--rti", lp_, "--mask", mask_, "--holdout", "3"}, out1, err), 0);
  EXPECT_NE(out1.str().find("| 3 |"), std::string::npos) << out1.str();
  std::ostringstream out2;
  ASSERT_EQ(RunEvaluate({"--rti", lp_, "--holdout", "5", "--figure", tmp_.File("fig.png")}, out2, err), 0);
  const cv::Mat fig = cv::imread(tmp_.File("fig.png"));
  EXPECT_EQ(fig.cols, 5 * 40 + 4 * 4);
  EXPECT_EQ(fig.rows, 40);
  // With several photos held out, one figure row per photo.
  std::ostringstream out3;
  ASSERT_EQ(RunEvaluate({"--rti", lp_, "--holdout", "all", "--stride", "8", "--figure", tmp_.File("f2.png")}, out3,
                        err),
            0);
  EXPECT_EQ(cv::imread(tmp_.File("f2.png")).rows, 2 * 40);
  EXPECT_NE(out3.str().find("phong SSIM mask"), std::string::npos) << out3.str();
  EXPECT_NE(out3.str().find("ptm PSNR image dB"), std::string::npos) << out3.str();
  EXPECT_NE(out3.str().find("phong+shadows PSNR mask dB"), std::string::npos) << out3.str();
  EXPECT_NE(out3.str().find("hybrid SSIM image"), std::string::npos) << out3.str();
  EXPECT_NE(out3.str().find("within 1 dB of ptm or better on"), std::string::npos) << out3.str();
}

TEST_F(RtiCommands, ExportRtiWritesEachViewerFormat) {
  std::ostringstream out, err;
  const std::string relight = tmp_.File("relight");
  ASSERT_EQ(RunExportRti({"--rti", lp_, "--mask", mask_, "--format", "relight", "--out", relight}, out, err), 0);
  const proto::Json info = proto::ReadJsonFile(relight + "/info.json");
  EXPECT_EQ(info.at("type"), "ptm");
  EXPECT_EQ(info.at("colorspace"), "rgb");
  EXPECT_EQ(info.at("nplanes"), 18);
  for (int j = 0; j < 6; ++j) {
    const cv::Mat plane = cv::imread(relight + "/plane_" + std::to_string(j) + ".jpg");
    EXPECT_EQ(plane.cols, 40) << j;
  }
  ASSERT_EQ(RunExportRti({"--rti", lp_, "--format", "ptm-lrgb", "--out", tmp_.File("m.ptm")}, out, err), 0);
  EXPECT_EQ(std::filesystem::file_size(tmp_.File("m.ptm")) > 40u * 40u * 9u, true);
  const std::string brdf = tmp_.File("brdf");
  ASSERT_EQ(RunExportRti({"--rti", lp_, "--mask", mask_, "--model", "phong", "--format", "brdf", "--out", brdf}, out,
                         err),
            0);
  EXPECT_EQ(proto::ReadJsonFile(brdf + "/brdf.json").at("format"), "glint-phong-brdf");
  for (const char* f : {"kd.png", "ks.png", "gloss.png", "normals.png"})
    EXPECT_TRUE(std::filesystem::exists(brdf + "/" + f)) << f;
  EXPECT_THROW(RunExportRti({"--rti", lp_, "--model", "ptm", "--format", "brdf", "--out", brdf}, out, err),
               InputError);
  EXPECT_THROW(RunExportRti({"--rti", lp_, "--model", "hybrid", "--format", "brdf", "--out", brdf}, out, err),
               InputError);
  EXPECT_THROW(RunExportRti({"--rti", lp_, "--format", "tiff", "--out", relight}, out, err), InputError);
  // The models no format holds are projected onto the PTM basis, the loss printed.
  for (const char* model : {"hybrid", "phong+shadows"}) {
    std::ostringstream projected;
    const std::string dir = tmp_.File(std::string("projected-") + model);
    ASSERT_EQ(RunExportRti({"--rti", lp_, "--mask", mask_, "--model", model, "--format", "relight", "--out", dir,
                            "--projection-lights", "100"},
                           projected, err),
              0);
    EXPECT_NE(projected.str().find(std::string(model) + " projected onto the PTM basis over 100 lights"),
              std::string::npos)
        << projected.str();
    EXPECT_EQ(proto::ReadJsonFile(dir + "/info.json").at("nplanes"), 18);
  }
  ASSERT_EQ(RunExportRti({"--rti", lp_, "--model", "hybrid", "--format", "ptm-rgb", "--out", tmp_.File("h.ptm")}, out,
                         err),
            0);
  EXPECT_THROW(RunExportRti({"--rti", lp_, "--model", "hybrid", "--format", "relight", "--projection-lights", "5",
                             "--out", relight},
                            out, err),
               InputError);
  EXPECT_THROW(RunExportRti({"--rti", lp_, "--format", "relight", "--quality", "0", "--out", relight}, out, err),
               InputError);
}

TEST_F(RtiCommands, FitWritesAMeshCaptureThatEvaluateMeshReads) {
  std::ostringstream out, err;
  const std::string dir = tmp_.File("out");
  ASSERT_EQ(RunFit({"--rti", lp_, "--mask", mask_, "--out", dir}, out, err), 0);
  EXPECT_NE(out.str().find("camera.json, lights.lp"), std::string::npos) << out.str();
  const Camera cam = proto::ReadCameraFile(dir + "/camera.json");
  EXPECT_EQ(cam.model, CameraModel::kOrthographic);
  EXPECT_EQ(cam.width, 40);
  EXPECT_EQ(ReadLpFile(dir + "/lights.lp").size(), 16u);
  std::ostringstream eval;
  ASSERT_EQ(RunEvaluate({"--mesh", dir + "/model.ply", "--camera", dir + "/camera.json", "--lights",
                         dir + "/lights.lp", "--models", "per-vertex", "--no-shadows"},
                        eval, err),
            0)
      << err.str();
  EXPECT_NE(eval.str().find("held out 4 (photos 0, 4, 8, 12), fitted on the other 12"), std::string::npos)
      << eval.str();
  EXPECT_NE(eval.str().find("| mean of 4 |"), std::string::npos) << eval.str();
  // With --block 2 the grid's camera is not the photos': no mesh capture.
  std::ostringstream out2;
  ASSERT_EQ(RunFit({"--rti", lp_, "--mask", mask_, "--block", "2", "--out", tmp_.File("b2")}, out2, err), 0);
  EXPECT_FALSE(std::filesystem::exists(tmp_.File("b2") + "/camera.json"));
}

TEST_F(RtiCommands, BadArgumentsAreInputErrors) {
  std::ostringstream out, err;
  EXPECT_THROW(RunEvaluate({"--rti", lp_, "--holdout", "99"}, out, err), InputError);
  EXPECT_THROW(RunEvaluate({"--rti", lp_, "--holdout", "x"}, out, err), InputError);
  EXPECT_THROW(RunFitRti({"--rti", lp_, "--block", "0", "--out", tmp_.File("b")}, out, err), InputError);
  EXPECT_THROW(RunFitRti({"--rti", lp_, "--normals", tmp_.File("none.png"), "--out", tmp_.File("b")}, out, err),
               InputError);
  EXPECT_THROW(RunFitRti({"--rti", lp_, "--depth", "d.png", "--normals", "n.png", "--out", tmp_.File("b")}, out, err),
               InputError);
  EXPECT_THROW(RunFitRti({"--rti", tmp_.File("missing.lp"), "--out", tmp_.File("b")}, out, err), InputError);
}

}  // namespace
}  // namespace glint::cli
