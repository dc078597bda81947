// Tests of server/cli/commands.h end to end: a small scene file is simulated into a
// temporary folder once, then fitted (robust, seed, incremental, JSON), compared and
// relit through the command functions; bad inputs give InputErrors naming the fault.
#include "server/cli/commands.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <sstream>

#include "core/eval/compare.h"
#include "core/fit/model_io.h"
#include "core/lights/lp_file.h"
#include "core/mesh/mesh.h"
#include "core/photo/photo.h"
#include "core/util/error.h"
#include "proto/camera_json.h"
#include "proto/strict_json.h"
#include "tests/core/test_helpers.h"

namespace glint::cli {
namespace {

namespace fs = std::filesystem;

const char* kScene = R"({
  "version": 1, "seed": 3,
  "mesh": {"builtin": "sphere", "subdivisions": 4, "radius": 1.0},
  "material": {"type": "patches", "axis": "y", "materials": [
      {"kd": 0.7, "color": [1.0, 0.6, 0.4], "ks": 0.3, "shininess": 40},
      {"kd": 0.5, "color": [0.4, 0.7, 1.0], "ks": 0.2, "shininess": 15}]},
  "camera": {"width": 160, "height": 160},
  "lights": {"pattern": "spiral", "count": 12, "min_elevation_deg": 20},
  "effects": {"cast_shadows": {}, "specular": {}}
})";

using glint::testing::InputErrorOf;

struct Streams {
  std::ostringstream out, err;
};

// One simulated capture shared by every test (read-only; tests that spoil it copy it).
class Commands : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tmp_ = new glint::testing::TempDir();
    dir_ = (tmp_->path() / "capture").string();
    const std::string scene = tmp_->File("scene.json");
    glint::testing::WriteTextFile(scene, kScene);
    Streams s;
    simulate_rc_ = RunSimulate({scene, "--out", dir_}, s.out, s.err);
    simulate_out_ = s.out.str();
  }
  static void TearDownTestSuite() {
    delete tmp_;
    tmp_ = nullptr;
  }
  void SetUp() override { ASSERT_EQ(simulate_rc_, 0) << "simulate failed: " << simulate_out_; }

  static std::string In(const std::string& name) { return (fs::path(dir_) / name).string(); }
  // A fresh copy of the capture that a test may spoil.
  std::string CopyCapture(const glint::testing::TempDir& where) const {
    const fs::path to = where.path() / "capture";
    fs::copy(dir_, to, fs::copy_options::recursive);
    return to.string();
  }
  static std::vector<std::string> FitArgs(const std::string& dir, const std::string& out) {
    return {"--mesh", dir + "/mesh.ply", "--camera", dir + "/camera.json", "--lights", dir + "/lights.lp",
            "--out", out};
  }
  static CompareRow AllRow(const std::string& fit_path) {
    const ModelFile truth = ReadModelPly(In("truth.ply"));
    const ModelFile fit = ReadModelPly(fit_path);
    return CompareModels(truth.model, fit.model).rows.at(0);
  }

  static glint::testing::TempDir* tmp_;
  static std::string dir_;
  static int simulate_rc_;
  static std::string simulate_out_;
};

glint::testing::TempDir* Commands::tmp_ = nullptr;
std::string Commands::dir_;
int Commands::simulate_rc_ = -1;
std::string Commands::simulate_out_;

TEST_F(Commands, SimulateWritesTheWholeCapture) {
  EXPECT_NE(simulate_out_.find("simulated 12 photos of 2562 vertices"), std::string::npos) << simulate_out_;
  for (const char* f : {"lights.lp", "lights.json", "camera.json", "mesh.ply", "truth.ply", "scene_truth.json"})
    EXPECT_TRUE(fs::is_regular_file(In(f))) << f;
  for (int i = 0; i < 12; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "photos/%04d.png", i);
    const Photo p = LoadPhoto(In(name));
    EXPECT_EQ(p.width(), 160);
    EXPECT_EQ(p.height(), 160);
  }
  EXPECT_EQ(ReadLpFile(In("lights.lp")).size(), 12u);
  const Camera cam = proto::ReadCameraFile(In("camera.json"));
  EXPECT_EQ(cam.width, 160);
  EXPECT_EQ(ReadModelPly(In("truth.ply")).model.size(), 2562u);
}

TEST_F(Commands, FitRobustRecoversTheTruthAndCompareReportsIt) {
  const std::string fit = tmp_->File("fit_robust.ply");
  Streams s;
  ASSERT_EQ(RunFit(FitArgs(dir_, fit), s.out, s.err), 0);
  EXPECT_NE(s.out.str().find("fitted 2562 vertices from 12 photos"), std::string::npos) << s.out.str();
  EXPECT_NE(s.out.str().find("coverage: none"), std::string::npos) << s.out.str();
  EXPECT_EQ(s.out.str().find("skipped"), std::string::npos);
  const CompareRow all = AllRow(fit);
  EXPECT_GT(all.vertices, 600);  // about the visible, lit half of the front hemisphere
  EXPECT_LT(all.albedo_rmse, 0.015) << "noise-free capture";
  Streams c;
  ASSERT_EQ(RunCompare({"--truth", In("truth.ply"), "--fit", fit}, c.out, c.err), 0);
  const std::string table = c.out.str();
  EXPECT_NE(table.find("fitted vertices: " + std::to_string(all.vertices) + " of 2562"), std::string::npos) << table;
  for (const char* g : {"all", "diffuse", "specular", "well_determined", "specular-covered"})
    EXPECT_NE(table.find(g), std::string::npos) << g;
}

TEST_F(Commands, FitSeedWithJsonAndLightsJson) {
  const std::string fit = tmp_->File("fit_seed.ply"), json = tmp_->File("fit_seed.json");
  std::vector<std::string> args = {"--mesh", In("mesh.ply"), "--camera", In("camera.json"), "--lights",
                                   In("lights.json"), "--out", fit, "--method", "seed", "--json", json};
  Streams s;
  ASSERT_EQ(RunFit(args, s.out, s.err), 0);
  EXPECT_NE(s.out.str().find("from 12 photos"), std::string::npos) << s.out.str();
  EXPECT_LT(AllRow(fit).albedo_rmse, 0.015);
  const proto::Json j = proto::ReadJsonFile(json);
  EXPECT_EQ(j["format"], "glint-model");
  EXPECT_EQ(j["num_vertices"], 2562);
  const ModelFile m = ReadModelPly(fit);
  ASSERT_EQ(j["kd"].size(), m.model.size());
  int nulls = 0;
  for (std::size_t i = 0; i < m.model.size(); ++i) {
    const bool albedo = m.model[i].determined & kAlbedoDetermined;
    EXPECT_EQ(j["kd"][i].is_null(), !albedo) << "vertex " << i;
    nulls += !albedo;
  }
  EXPECT_GT(nulls, 0) << "the back of the sphere is never seen";
}

TEST_F(Commands, FitIncrementalMatchesBatchQuality) {
  const std::string fit = tmp_->File("fit_incremental.ply");
  std::vector<std::string> args = FitArgs(dir_, fit);
  args.push_back("--incremental");
  Streams s;
  ASSERT_EQ(RunFit(args, s.out, s.err), 0);
  EXPECT_NE(s.out.str().find("from 12 photos"), std::string::npos);
  EXPECT_LT(AllRow(fit).albedo_rmse, 0.015);
}

TEST_F(Commands, RelightReproducesAPhotoUnderItsLight) {
  const std::string fit = tmp_->File("fit_for_relight.ply");
  Streams f;
  ASSERT_EQ(RunFit(FitArgs(dir_, fit), f.out, f.err), 0);
  const LightSpec light = ReadLpFile(In("lights.lp"))[2];
  std::ostringstream dir;
  dir.precision(17);
  dir << light.dir_rti.x() << "," << light.dir_rti.y() << "," << light.dir_rti.z();
  const std::string img16 = tmp_->File("relit16.png"), img8 = tmp_->File("relit8.png");
  Streams s;
  ASSERT_EQ(RunRelight({"--fit", fit, "--camera", In("camera.json"), "--light", dir.str(), "--out", img16, "--linear16"},
                       s.out, s.err),
            0);
  EXPECT_NE(s.out.str().find(img16), std::string::npos);
  ASSERT_EQ(RunRelight({"--fit", fit, "--camera", In("camera.json"), "--light", "0,0,1", "--out", img8}, s.out, s.err), 0);
  const cv::Mat raw8 = cv::imread(img8, cv::IMREAD_UNCHANGED), raw16 = cv::imread(img16, cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(raw8.empty());
  ASSERT_FALSE(raw16.empty());
  EXPECT_EQ(raw8.type(), CV_8UC3);
  EXPECT_EQ(raw16.type(), CV_16UC3);
  EXPECT_EQ(raw8.cols, 160);
  EXPECT_EQ(raw8.rows, 160);
  EXPECT_EQ(raw16.cols, 160);
  EXPECT_EQ(raw16.rows, 160);
  // The relit image under photo 2's light matches photo 2 where the fit is determined.
  const Photo relit = LoadPhoto(img16), photo = LoadPhoto(light.photo_path);
  double sum = 0;
  int n = 0;
  for (int y = 0; y < 160; ++y)
    for (int x = 0; x < 160; ++x) {
      const cv::Vec3f a = photo.rgb.at<cv::Vec3f>(y, x), b = relit.rgb.at<cv::Vec3f>(y, x);
      if (a[1] < 0.05f) continue;  // background and shadow
      sum += std::abs(a[1] - b[1]);
      ++n;
    }
  ASSERT_GT(n, 3000);
  EXPECT_LT(sum / n, 0.02);
}

TEST_F(Commands, MissingMeshFileIsNamed) {
  std::vector<std::string> args = FitArgs(dir_, tmp_->File("never.ply"));
  args[1] = tmp_->File("no_such_mesh.ply");
  Streams s;
  const std::string msg = InputErrorOf([&] { RunFit(args, s.out, s.err); });
  EXPECT_NE(msg.find("no_such_mesh.ply"), std::string::npos) << msg;
  EXPECT_FALSE(fs::exists(tmp_->File("never.ply")));
}

TEST_F(Commands, BadOptionsAreNamed) {
  Streams s;
  auto with = [&](std::vector<std::string> extra) {
    std::vector<std::string> a = FitArgs(dir_, tmp_->File("bad_opts.ply"));
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  std::string msg = InputErrorOf([&] { RunFit(with({"--method", "fast"}), s.out, s.err); });
  EXPECT_NE(msg.find("--method must be seed or robust (got 'fast')"), std::string::npos) << msg;
  msg = InputErrorOf([&] { RunFit(with({"--loss", "l1"}), s.out, s.err); });
  EXPECT_NE(msg.find("--loss"), std::string::npos) << msg;
  msg = InputErrorOf([&] { RunFit(with({"--encoding", "gamma"}), s.out, s.err); });
  EXPECT_NE(msg.find("--encoding"), std::string::npos) << msg;
  msg = InputErrorOf([&] { RunFit(with({"--cycles", "many"}), s.out, s.err); });
  EXPECT_NE(msg.find("--cycles"), std::string::npos) << msg;
  msg = InputErrorOf([&] { RunFit(with({"--shadows"}), s.out, s.err); });
  EXPECT_NE(msg.find("unknown option --shadows"), std::string::npos) << msg;
  msg = InputErrorOf([&] { RunFit(with({"stray"}), s.out, s.err); });
  EXPECT_NE(msg.find("'stray'"), std::string::npos) << msg;
  msg = InputErrorOf([&] { RunFit({"--mesh", In("mesh.ply")}, s.out, s.err); });
  EXPECT_NE(msg.find("is required"), std::string::npos) << msg;
  msg = InputErrorOf([&] { RunSimulate({"--out", tmp_->File("x")}, s.out, s.err); });
  EXPECT_NE(msg.find("usage"), std::string::npos) << msg;
  EXPECT_FALSE(fs::exists(tmp_->File("bad_opts.ply")));
}

TEST_F(Commands, CorruptPhotoIsNamedAndCanBeSkipped) {
  glint::testing::TempDir where;
  const std::string dir = CopyCapture(where);
  std::vector<unsigned char> junk(3000);
  std::mt19937 rng(7);
  for (auto& b : junk) b = static_cast<unsigned char>(rng());
  glint::testing::WriteBinaryFile(dir + "/photos/0003.png", junk);
  Streams s;
  const std::string out = where.File("fit.ply");
  const std::string msg = InputErrorOf([&] { RunFit(FitArgs(dir, out), s.out, s.err); });
  EXPECT_NE(msg.find("0003.png"), std::string::npos) << msg;
  EXPECT_FALSE(fs::exists(out));

  std::vector<std::string> args = FitArgs(dir, out);
  args.push_back("--skip-bad-photos");
  Streams k;
  ASSERT_EQ(RunFit(args, k.out, k.err), 0);
  EXPECT_NE(k.out.str().find("from 11 photos (1 skipped)"), std::string::npos) << k.out.str();
  EXPECT_NE(k.err.str().find("skipping photo"), std::string::npos);
  EXPECT_NE(k.err.str().find("0003.png"), std::string::npos);
  EXPECT_TRUE(fs::exists(out));
  EXPECT_LT(AllRow(out).albedo_rmse, 0.02);
}

TEST_F(Commands, PhotoOfTheWrongSizeIsNamed) {
  glint::testing::TempDir where;
  const std::string dir = CopyCapture(where);
  ASSERT_TRUE(cv::imwrite(dir + "/photos/0005.png", cv::Mat(80, 96, CV_16UC3, cv::Scalar(1000, 2000, 3000))));
  Streams s;
  for (bool incremental : {false, true}) {
    std::vector<std::string> args = FitArgs(dir, where.File("fit.ply"));
    if (incremental) args.push_back("--incremental");
    const std::string msg = InputErrorOf([&] { RunFit(args, s.out, s.err); });
    EXPECT_NE(msg.find("0005.png"), std::string::npos) << msg;
    EXPECT_NE(msg.find("96 x 80"), std::string::npos) << msg;
    EXPECT_NE(msg.find("160 x 160"), std::string::npos) << msg;
  }
}

TEST_F(Commands, LightFileWithANanDirectionIsNamed) {
  glint::testing::TempDir where;
  const std::string lp = where.File("bad.lp");
  glint::testing::WriteTextFile(lp, "3\n" + In("photos/0000.png") + " 0.1 0.2 0.97\n" + In("photos/0001.png") +
                                        " nan 0 1\n" + In("photos/0002.png") + " 0 0 1\n");
  std::vector<std::string> args = FitArgs(dir_, where.File("fit.ply"));
  args[5] = lp;
  Streams s;
  const std::string msg = InputErrorOf([&] { RunFit(args, s.out, s.err); });
  EXPECT_NE(msg.find("bad.lp:3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("0001.png"), std::string::npos) << msg;
  EXPECT_NE(msg.find("not finite"), std::string::npos) << msg;
}

TEST_F(Commands, UnknownSceneKeyIsNamed) {
  glint::testing::TempDir where;
  const std::string scene = where.File("bad_scene.json");
  glint::testing::WriteTextFile(scene, R"({"version": 1, "mesh": {"builtin": "sphere", "subdivisions": 1},
      "camera": {"width": 32, "height": 32}, "lights": {"pattern": "spiral", "count": 2},
      "effects": {"specular": {}, "noise": {"sigma": 0.01}}})");
  Streams s;
  const std::string out = where.File("out");
  const std::string msg = InputErrorOf([&] { RunSimulate({scene, "--out", out}, s.out, s.err); });
  EXPECT_NE(msg.find("effects.noise"), std::string::npos) << msg;
  EXPECT_NE(msg.find("bad_scene.json"), std::string::npos) << msg;
  EXPECT_FALSE(fs::exists(out)) << "nothing is written for a bad scene";
}

TEST_F(Commands, RelightAndCompareRejectBadInput) {
  Streams s;
  const std::vector<std::string> base = {"--fit", In("truth.ply"), "--camera", In("camera.json"), "--out",
                                         tmp_->File("relit_bad.png")};
  auto relight = [&](const std::string& light) {
    std::vector<std::string> a = base;
    a.push_back("--light");
    a.push_back(light);
    return InputErrorOf([&] { RunRelight(a, s.out, s.err); });
  };
  EXPECT_NE(relight("1,2").find("--light: expected x,y,z"), std::string::npos);
  EXPECT_NE(relight("a,b,c").find("--light: expected x,y,z"), std::string::npos);
  EXPECT_NE(relight("0,0,0").find("zero"), std::string::npos);
  EXPECT_NE(relight("0,0.5,-1").find("below the horizon"), std::string::npos);
  EXPECT_FALSE(fs::exists(tmp_->File("relit_bad.png")));
  // The truth of another mesh: a size mismatch.
  glint::testing::TempDir where;
  const std::string small = where.File("small.ply");
  WriteTruthPly(small, glint::testing::MakeIcosphere(1), std::vector<PhongParams>(42));
  const std::string msg = InputErrorOf([&] { RunCompare({"--truth", In("truth.ply"), "--fit", small}, s.out, s.err); });
  EXPECT_NE(msg.find("2562"), std::string::npos) << msg;
  EXPECT_NE(msg.find("42"), std::string::npos) << msg;
  const std::string missing = InputErrorOf([&] { RunCompare({"--truth", In("truth.ply")}, s.out, s.err); });
  EXPECT_NE(missing.find("--fit is required"), std::string::npos) << missing;
}

TEST(DemoScene, IsAValidSceneFile) {
  EXPECT_NO_THROW(proto::ParseJson(DemoSceneJson(), "demo"));
  EXPECT_NE(std::string(DemoSceneJson()).find("\"version\": 1"), std::string::npos);
}

}  // namespace
}  // namespace glint::cli
