// Alignment recovery on simulated views with a known camera (issue 9): the bunny and
// a DiLiGenT relief, shaded photos, noisy clicks (3 px per axis) and a perturbed
// camera (5-10 deg, 5-10% focal); the Mutual Correspondences refinement must beat the
// clicks alone on fixed seeds. Small photos and budgets keep each test a few seconds;
// `glint bench-align` runs the full-size version. Skips when the shared data is absent.
#include <gtest/gtest.h>

#include "core/align/align.h"
#include "core/eval/align_eval.h"
#include "tests/core/test_helpers.h"

namespace glint {
namespace {

struct Bounds {
  double held_out_px;       // refined held-out RMS below this
  double held_out_ratio;    // ... and below this times the clicks-only one
  double rotation_deg;      // refined rotation error below this
};

void CheckScene(AlignScene scene, const std::vector<uint64_t>& seeds, int width, int height, const Bounds& b) {
  const Mesh mesh = AlignSceneMesh(scene, testing::SharedDataDir());
  const std::vector<float> ao(mesh.NumVertices(), 1.0f);
  auto renderer = MakeCpuAlignRenderer(mesh, ao);
  for (uint64_t seed : seeds) {
    AlignCaseOptions co = AlignSceneOptions(scene, width, height);
    co.seed = seed;
    co.held_out = 200;
    const AlignCase c = MakeAlignCase(mesh, co);
    AlignOptions o;
    o.refine.levels = 2;
    o.refine.evaluations_per_level = 90;
    o.refine.restarts = 0;
    const AlignRun run = RunAlignCase(mesh, c, *renderer, o);
    SCOPED_TRACE(std::string(AlignSceneName(scene)) + " seed " + std::to_string(seed));
    // The clicks alone already beat the perturbed start in the image...
    EXPECT_LT(run.clicks.held_out_px, run.start.held_out_px);
    // ...and the refinement beats the clicks clearly.
    EXPECT_LT(run.refined.held_out_px, b.held_out_px);
    EXPECT_LT(run.refined.held_out_px, b.held_out_ratio * run.clicks.held_out_px);
    EXPECT_LT(run.refined.rotation_deg, b.rotation_deg);
    EXPECT_LT(run.refined.rotation_deg, run.clicks.rotation_deg);
    EXPECT_GT(run.result.mi_final, run.result.mi_init);
    std::cout << AlignSceneName(scene) << " seed " << seed << ": held-out " << run.clicks.held_out_px << " -> "
              << run.refined.held_out_px << " px, rotation " << run.clicks.rotation_deg << " -> "
              << run.refined.rotation_deg << " deg, focal " << run.clicks.focal_pct << " -> " << run.refined.focal_pct
              << " %, " << run.seconds << " s\n";
  }
}

TEST(AlignRecovery, BunnyRefinementBeatsClicks) {
  GLINT_SHARED_FILE_OR_SKIP(bunny, "meshes/stanford-bunny.obj");
  CheckScene(AlignScene::kBunny, {1, 2}, 160, 120, {0.8, 0.6, 2.0});
}

TEST(AlignRecovery, DiligentReliefRefinementBeatsClicks) {
  GLINT_SHARED_FILE_OR_SKIP(relief, "normals/diligent/bear/depth_gt.npz");
  CheckScene(AlignScene::kRelief, {1, 2, 3}, 160, 120, {0.8, 0.6, 2.0});
}

}  // namespace
}  // namespace glint
