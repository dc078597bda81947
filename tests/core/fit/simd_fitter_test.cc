// The vectorised float CPU path (SimdFitter) against the double reference
// (FitVertexRobust) on identical half-quantised inputs, parameter by parameter, for
// both compiled kernels (SSE2 always; AVX2 where the CPU has it, else a visible skip).
#include "core/fit/simd_fitter.h"

#include <gtest/gtest.h>

#include <functional>

#include <algorithm>
#include <cmath>

#include "core/fit/fitter.h"
#include "core/fit/robust_fit.h"
#include "core/fit/sampler.h"
#include "core/photo/photo.h"
#include "core/sim/simulator.h"
#include "core/util/error.h"
#include "tests/core/fit/parity_scenes.h"
#include "tests/core/fit/simd_isa_test.h"
#include "core/sim/synthetic_samples.h"

namespace glint {
namespace {

using glint::testing::ParityCase;

std::vector<ParityCase> Cases() { return glint::testing::ParityCases(); }

struct Sampled {
  Mesh mesh;
  VertexGeometry geom;
  std::vector<PhotoSamples> photos;
};

Sampled SampleScene(const Scene& scene) {
  const SimulatedCapture cap = Simulate(scene);
  const SamplerOptions so;
  Sampled s{cap.mesh, ComputeVertexGeometry(cap.mesh, cap.camera, so), {}};
  for (const auto& p : cap.photos) {
    PhotoSamples ps =
        SamplePhoto(s.mesh, cap.camera, s.geom, PhotoFromImage(p.image, {}, p.light.photo_path), p.light, so);
    QuantizeSamplesToHalf(&ps);
    s.photos.push_back(std::move(ps));
  }
  return s;
}

class SimdParity : public testing::SimdIsaTest {};

// Stated tolerance (docs/performance.md, "Vectorised CPU path"; the same as the GL parity test):
// discrete decisions (coverage class; lobe kept or removed as insignificant) agree on
// >= 98% of the visible vertices (float rounding can move a vertex across a
// threshold); where they agree, per parameter: albedo within 2e-3 + 1% of kd where
// the albedo is determined, ks within max(5e-3 + 2%, 1.5 sigma) where both determine
// it, ln(shininess) within max(0.05, 1.5 sigma) where both determine it.
TEST_P(SimdParity, EqualsTheDoubleReferenceOnSimulatedScenes) {
  for (const ParityCase& c : Cases()) {
    SCOPED_TRACE(c.name);
    const Sampled s = SampleScene(c.scene);
    const FitOptions fo;
    SimdFitter f(GetParam());
    f.SetGeometry(s.geom);
    f.AddPhotos(s.photos, 0);
    const std::vector<VertexModel> fast = f.Fit(s.geom, s.photos, fo, false, fo.max_cycles);
    int compared = 0, mismatch = 0, with_lobe = 0, grazing_samples = 0, saturated_samples = 0, shadowed = 0;
    double worst_albedo = 0;
    std::vector<VertexSample> vs;
    for (int v = 0; v < s.mesh.NumVertices(); ++v) {
      if (!s.geom.visible[v]) continue;
      GatherVertexSamples(s.geom, s.photos, v, &vs);
      for (const auto& x : vs) {
        grazing_samples += (x.flags & kSampleGrazing) != 0;
        saturated_samples += (x.flags & kSampleSaturated) != 0;
        shadowed += (x.flags & kSampleShadowed) != 0;
      }
      const VertexModel ref = FitVertexRobust(vs, fo, nullptr, fo.max_cycles);
      const VertexModel& g = fast[v];
      ++compared;
      ASSERT_TRUE(g.params.Albedo().allFinite() && std::isfinite(g.params.ks) && std::isfinite(g.params.shininess))
          << "vertex " << v;
      ASSERT_GE(g.params.ks, 0);
      ASSERT_LE(g.params.ks, kMaxKs);
      ASSERT_GE(g.params.shininess, kMinShininess);
      ASSERT_LE(g.params.shininess, kMaxShininess);
      const bool same = ref.coverage == g.coverage && (ref.params.ks > 0) == (g.params.ks > 0);
      mismatch += !same;
      with_lobe += ref.params.ks > 0;
      if (!same || !(ref.determined & kAlbedoDetermined)) continue;
      const double da = (ref.params.Albedo() - g.params.Albedo()).cwiseAbs().maxCoeff();
      worst_albedo = std::max(worst_albedo, da);
      EXPECT_LT(da, std::max(2e-3 + 0.01 * ref.params.kd, 1.5 * ref.albedo_sigma.maxCoeff())) << "vertex " << v;
      if (ref.determined & g.determined & kKsDetermined)
        EXPECT_LT(std::abs(ref.params.ks - g.params.ks), std::max(5e-3 + 0.02 * ref.params.ks, 1.5 * ref.ks_sigma))
            << "vertex " << v << " ref ks " << ref.params.ks << " +- " << ref.ks_sigma << " alpha "
            << ref.params.shininess << " | simd ks " << g.params.ks << " alpha " << g.params.shininess;
      if (ref.determined & g.determined & kShininessDetermined)
        EXPECT_LT(std::abs(std::log(ref.params.shininess / g.params.shininess)),
                  std::max(0.05, 1.5 * ref.log_shininess_sigma))
            << "vertex " << v;
    }
    ASSERT_GT(compared, 300);
    EXPECT_LE(mismatch, compared / 50) << mismatch << " of " << compared << " decisions differ";
    // The scenes exercise what they are named for.
    const std::string name = c.name;
    if (name == "grazing") {
      EXPECT_GT(grazing_samples, 1000);
    } else if (name == "saturated") {
      EXPECT_GT(saturated_samples, 50);
    } else if (name == "concave_shadowed") {
      EXPECT_GT(shadowed, 1000);
    } else if (name == "pure_diffuse") {
      EXPECT_LT(with_lobe, compared / 20);
    } else if (name == "sphere") {
      EXPECT_GT(with_lobe, 100);
    }
    std::cout << c.name << " (" << f.IsaName() << "): " << compared << " vertices, " << mismatch
              << " differing decisions, worst albedo difference " << worst_albedo << "\n";
  }
}

// The benchmark kernel (fixed cycles, no early exit) does what the reference's
// RunFixedCycles does: from the same warm start, the same final cost.
TEST_P(SimdParity, FixedCyclesReachTheReferenceCost) {
  const SyntheticSamples syn = MakeSyntheticSamples(2000, 48, 5);
  std::vector<PhotoSamples> photos = syn.photos;
  for (auto& p : photos) QuantizeSamplesToHalf(&p);
  const std::vector<VertexModel> warm = NearbyWarmStart(syn);
  SimdFitter f(GetParam());
  f.SetGeometry(syn.geometry);
  f.AddPhotos(photos, 0);
  f.SetStates(warm);
  const FitOptions fo;
  f.RunFixedCycles(fo, 6);
  int close = 0;
  double sum_fast = 0, sum_ref = 0;
  std::vector<VertexSample> vs;
  for (int v = 0; v < 2000; ++v) {
    GatherVertexSamples(syn.geometry, photos, v, &vs);
    double ref_cost = 0;
    RunFixedCycles(vs, fo, RobustParamsFromPhong(warm[v].params), 6, &ref_cost);
    float theta[5], cost;
    f.State(v, theta, &cost);
    const double exact = RobustCost(vs, RobustTheta(theta[0], theta[1], theta[2], theta[3], theta[4]), fo);
    // The kernel's own float cost is the cost of its theta.
    EXPECT_NEAR(cost, exact, 1e-4 * exact + 1e-7) << "vertex " << v;
    close += exact <= ref_cost * (1 + 1e-3) + 1e-7;
    sum_fast += exact;
    sum_ref += ref_cost;
  }
  // Float and double take the same accept/reject decisions almost everywhere; where
  // a trial's cost change is below float resolution they part for a cycle or two.
  EXPECT_GE(close, 1900) << "of 2000 vertices reach the reference's cost (within 0.1%)";
  EXPECT_LT(sum_fast, sum_ref * (1 + 2e-3)) << "total cost";
}

// Warm-started bounded refinement per photo, then convergence, equals a full fit.
TEST_P(SimdParity, IncrementalWarmStartMatchesAFullFit) {
  const SimulatedCapture cap = Simulate(glint::testing::ParityBaseScene());
  const SamplerOptions so;
  const VertexGeometry geom = ComputeVertexGeometry(cap.mesh, cap.camera, so);
  std::vector<PhotoSamples> photos;
  const FitOptions fo;
  SimdFitter f(GetParam());
  f.SetGeometry(geom);
  std::vector<VertexModel> inc;
  for (const auto& p : cap.photos) {
    PhotoSamples ps = SamplePhoto(cap.mesh, cap.camera, geom, PhotoFromImage(p.image, {}, p.light.photo_path), p.light, so);
    QuantizeSamplesToHalf(&ps);
    photos.push_back(std::move(ps));
    f.AddPhotos(photos, photos.size() - 1);
    inc = f.Fit(geom, photos, fo, /*warm=*/true, 4);
  }
  EXPECT_EQ(f.NumPhotos(), static_cast<int>(cap.photos.size()));
  // 8 bytes a sample, the vertices padded to a whole number of the widest kernel's batches.
  EXPECT_EQ(f.StoreBytes(), static_cast<std::size_t>(f.NumPhotos()) *
                                ((cap.mesh.NumVertices() + simd::kMaxLanes - 1) / simd::kMaxLanes) * simd::kMaxLanes * 8);
  inc = f.Fit(geom, photos, fo, true, fo.max_cycles);
  const std::vector<VertexModel> full = f.Fit(geom, photos, fo, false, fo.max_cycles);
  int compared = 0, differ = 0;
  for (int v = 0; v < cap.mesh.NumVertices(); ++v) {
    if (!(full[v].determined & kAlbedoDetermined)) continue;
    ++compared;
    differ += (inc[v].params.Albedo() - full[v].params.Albedo()).norm() > 3e-3 ||
              std::abs(inc[v].params.ks - full[v].params.ks) > 5e-3;
  }
  ASSERT_GT(compared, 300);
  EXPECT_LE(differ, compared / 50);
}

// The fused cycle (one pass per trial: the candidate's cost and normal equations
// together) takes exactly the decisions of the two-pass cycle: both compute every
// shared quantity with the same expressions, so theta, cost and step counts agree
// bit for bit, in the LM fit and in the benchmark's fixed cycles.
TEST_P(SimdParity, FusedCycleTakesTheTwoPassDecisions) {
  const std::vector<ParityCase> cases = Cases();
  for (const ParityCase& c : cases) {
    const std::string name = c.name;
    if (name != "concave_shadowed" && name != "heavy_noise") continue;  // (test time)
    SCOPED_TRACE(name);
    const Sampled s = SampleScene(c.scene);
    const FitOptions fo;
    SimdFitter fused(GetParam(), SimdCycle::kFused), two(GetParam(), SimdCycle::kTwoPass);
    for (SimdFitter* f : {&fused, &two}) {
      f->SetGeometry(s.geom);
      f->AddPhotos(s.photos, 0);
    }
    const std::vector<VertexModel> a = fused.Fit(s.geom, s.photos, fo, false, fo.max_cycles);
    const std::vector<VertexModel> b = two.Fit(s.geom, s.photos, fo, false, fo.max_cycles);
    int fitted = 0;
    for (int v = 0; v < s.mesh.NumVertices(); ++v) {
      float ta[5], tb[5], ca, cb;
      fused.State(v, ta, &ca);
      two.State(v, tb, &cb);
      for (int k = 0; k < 5; ++k) ASSERT_EQ(ta[k], tb[k]) << "vertex " << v << " parameter " << k;
      ASSERT_EQ(ca, cb) << "vertex " << v;
      ASSERT_EQ(a[v].iterations, b[v].iterations) << "vertex " << v;
      ASSERT_EQ(a[v].converged, b[v].converged) << "vertex " << v;
      fitted += a[v].iterations > 0;
    }
    EXPECT_GT(fitted, 100);
  }
  const SyntheticSamples syn = MakeSyntheticSamples(1000, 32, 9);
  std::vector<PhotoSamples> photos = syn.photos;
  for (auto& p : photos) QuantizeSamplesToHalf(&p);
  std::vector<VertexModel> warm(1000);
  for (int v = 0; v < 1000; ++v) {
    warm[v].params = syn.truth[v];
    warm[v].params.ks *= 0.7;
    warm[v].params.shininess *= 1.3;
  }
  SimdFitter fused(GetParam(), SimdCycle::kFused), two(GetParam(), SimdCycle::kTwoPass);
  for (SimdFitter* f : {&fused, &two}) {
    f->SetGeometry(syn.geometry);
    f->AddPhotos(photos, 0);
    f->SetStates(warm);
    f->RunFixedCycles(FitOptions{}, 5);
  }
  for (int v = 0; v < 1000; ++v) {
    float ta[5], tb[5], ca, cb;
    fused.State(v, ta, &ca);
    two.State(v, tb, &cb);
    for (int k = 0; k < 5; ++k) ASSERT_EQ(ta[k], tb[k]) << "fixed cycles, vertex " << v;
    ASSERT_EQ(ca, cb) << "fixed cycles, vertex " << v;
  }
}

// Refitting only some vertices (the ones a new photo touches) gives those vertices
// exactly what a refit of every vertex gives them, and leaves every other vertex's
// model and kernel state bit for bit.
// A warm refit of the vertices `pick` chooses (touched: a usable sample in the last
// photo) against a refit of every vertex: the same state and model bit for bit where
// refitted, nothing changed elsewhere. `compacted`: the subset must have run gathered
// into dense batches (SimdFitter::LastCompactedVertices), else in place.
void ExpectSubsetRefitIsTheFullRefit(SimdIsa isa, const std::function<bool(int v, bool touched)>& pick,
                                     bool compacted) {
  const SimulatedCapture cap = Simulate(glint::testing::ParityBaseScene());
  const SamplerOptions so;
  const VertexGeometry geom = ComputeVertexGeometry(cap.mesh, cap.camera, so);
  std::vector<PhotoSamples> photos;
  for (const auto& p : cap.photos) {
    PhotoSamples ps = SamplePhoto(cap.mesh, cap.camera, geom, PhotoFromImage(p.image, {}, p.light.photo_path), p.light, so);
    QuantizeSamplesToHalf(&ps);
    photos.push_back(std::move(ps));
  }
  const int n = cap.mesh.NumVertices(), last = static_cast<int>(photos.size()) - 1;
  const FitOptions fo;
  SimdFitter full(isa), part(isa);
  std::vector<PhotoSamples> first(photos.begin(), photos.end() - 1);
  std::vector<VertexModel> full_model, part_model;
  for (SimdFitter* f : {&full, &part}) {
    f->SetGeometry(geom);
    f->AddPhotos(first, 0);
  }
  full_model = full.Fit(geom, first, fo, false, fo.max_cycles);
  part_model = part.Fit(geom, first, fo, false, fo.max_cycles);
  const std::vector<VertexModel> before = part_model;
  for (SimdFitter* f : {&full, &part}) f->AddPhotos(photos, last);
  std::vector<uint8_t> refine(n, 0);
  int touched = 0, untouched = 0;
  for (int v = 0; v < n; ++v) {
    refine[v] = pick(v, (photos[last].flags[v] & kSampleUnusable) == 0) ? 1 : 0;
    touched += refine[v];
  }
  std::vector<float> theta_before(5 * n), cost_before(n);
  for (int v = 0; v < n; ++v) part.State(v, &theta_before[5 * v], &cost_before[v]);
  full.FitInto(geom, photos, fo, true, 4, nullptr, &full_model);
  part.FitInto(geom, photos, fo, true, 4, &refine, &part_model);
  EXPECT_EQ(full.LastCompactedVertices(), 0u);
  EXPECT_EQ(part.LastCompactedVertices(), compacted ? static_cast<std::size_t>(touched) : 0u);
  auto same = [](const VertexModel& a, const VertexModel& b) {
    return a.params.kd == b.params.kd && a.params.color == b.params.color && a.params.ks == b.params.ks &&
           a.params.shininess == b.params.shininess && a.albedo_sigma == b.albedo_sigma && a.ks_sigma == b.ks_sigma &&
           a.log_shininess_sigma == b.log_shininess_sigma && a.rms == b.rms && a.cost == b.cost &&
           a.determined == b.determined && a.coverage == b.coverage && a.iterations == b.iterations &&
           a.converged == b.converged && a.num_usable == b.num_usable && a.fitted == b.fitted;
  };
  for (int v = 0; v < n; ++v) {
    float t[5], c;
    part.State(v, t, &c);
    if (refine[v]) {
      float tf[5], cf;
      full.State(v, tf, &cf);
      for (int k = 0; k < 5; ++k) ASSERT_EQ(t[k], tf[k]) << "refitted vertex " << v;
      ASSERT_EQ(c, cf) << "refitted vertex " << v;
      ASSERT_TRUE(same(part_model[v], full_model[v])) << "refitted vertex " << v;
    } else {
      ++untouched;
      for (int k = 0; k < 5; ++k) ASSERT_EQ(t[k], theta_before[5 * v + k]) << "untouched vertex " << v;
      ASSERT_EQ(c, cost_before[v]) << "untouched vertex " << v;
      ASSERT_TRUE(same(part_model[v], before[v])) << "untouched vertex " << v;
    }
  }
  EXPECT_GT(touched, 20);
  EXPECT_GT(untouched, 50) << "the scene must leave some vertices out of the refit";
}

TEST_P(SimdParity, SubsetRefitEqualsTheFullRefitAndLeavesTheRest) {
  // Touched by the last photo, and four vertices of five besides: dense (most batches
  // full), fitted in place.
  ExpectSubsetRefitIsTheFullRefit(GetParam(), [](int v, bool touched) { return touched || v % 5 != 0; }, false);
}

TEST_P(SimdParity, SparseSubsetRefitRunsCompactedAndEqualsTheFullRefit) {
  // A few touched vertices spread over the mesh (as the verified fits after a photo):
  // gathered into dense batches, with the same results.
  ExpectSubsetRefitIsTheFullRefit(GetParam(), [](int v, bool touched) { return touched && v % 23 == 0; }, true);
}

// The finishing from the kernel's float sums against FinishVertexModel on the same
// final theta (SimdFinish::kDouble). Stated tolerance (docs/performance.md, "Vectorised CPU path"):
// every sigma below the cap within 1% (float sums over <= 3 x photos residuals; the
// median |r| to 2^-9), rms within 1e-4 relative, parameters equal; determined bits
// and coverage class equal on >= 99% of the fitted vertices (a sigma within 1% of a
// threshold may cross it).
TEST_P(SimdParity, FloatSumsFinishingMatchesFinishVertexModel) {
  for (const ParityCase& c : Cases()) {
    const std::string name = c.name;
    // Specular, shadowed, and noise many loss scales wide (the MAD floor decides).
    if (name != "sphere" && name != "concave_shadowed" && name != "heavy_noise") continue;  // (test time)
    SCOPED_TRACE(c.name);
    const Sampled s = SampleScene(c.scene);
    const FitOptions fo;
    SimdFitter fast(GetParam()), ref(GetParam());
    ref.SetFinish(SimdFinish::kDouble);
    for (SimdFitter* f : {&fast, &ref}) {
      f->SetGeometry(s.geom);
      f->AddPhotos(s.photos, 0);
    }
    const std::vector<VertexModel> a = fast.Fit(s.geom, s.photos, fo, false, fo.max_cycles);
    const std::vector<VertexModel> b = ref.Fit(s.geom, s.photos, fo, false, fo.max_cycles);
    int fitted = 0, differ = 0;
    auto near = [](double x, double y) { return (x >= 1e3 && y >= 1e3) || std::abs(x - y) <= 0.01 * std::abs(y) + 1e-12; };
    for (int v = 0; v < s.mesh.NumVertices(); ++v) {
      if (!b[v].fitted || b[v].num_usable == 0) continue;
      ++fitted;
      ASSERT_EQ(a[v].params.ks, b[v].params.ks) << "vertex " << v;
      ASSERT_EQ(a[v].params.shininess, b[v].params.shininess) << "vertex " << v;
      ASSERT_EQ(a[v].num_usable, b[v].num_usable) << "vertex " << v;
      EXPECT_LE(std::abs(a[v].num_specular - b[v].num_specular), 1) << "vertex " << v;
      EXPECT_LT((a[v].params.Albedo() - b[v].params.Albedo()).norm(), 1e-12) << "vertex " << v;
      for (int k = 0; k < 3; ++k) EXPECT_TRUE(near(a[v].albedo_sigma[k], b[v].albedo_sigma[k])) << "vertex " << v;
      EXPECT_TRUE(near(a[v].ks_sigma, b[v].ks_sigma)) << "vertex " << v << ": " << a[v].ks_sigma << " vs " << b[v].ks_sigma;
      EXPECT_TRUE(near(a[v].log_shininess_sigma, b[v].log_shininess_sigma))
          << "vertex " << v << ": " << a[v].log_shininess_sigma << " vs " << b[v].log_shininess_sigma;
      EXPECT_NEAR(a[v].rms, b[v].rms, 1e-4 * b[v].rms + 1e-9) << "vertex " << v;
      differ += a[v].determined != b[v].determined || a[v].coverage != b[v].coverage;
    }
    EXPECT_GT(fitted, 300);
    EXPECT_LE(differ, fitted / 100) << differ << " of " << fitted << " classes differ";
  }
}

INSTANTIATE_TEST_SUITE_P(Isa, SimdParity, ::testing::Values(SimdIsa::kSse2, SimdIsa::kAvx2, SimdIsa::kAvx512),
                         [](const auto& info) {
                           return info.param == SimdIsa::kSse2 ? "sse2" : info.param == SimdIsa::kAvx2 ? "avx2" : "avx512";
                         });

// The wider kernels against the SSE2 one on the same inputs (all three are also held
// to the double reference above): FMA contraction changes float rounding, so the
// final cost within 1e-4 relative on >= 99% of the vertices and the coverage class
// on >= 98%.
TEST(SimdIsas, WiderKernelsMatchTheSse2Kernel) {
  const SyntheticSamples syn = MakeSyntheticSamples(3000, 40, 11);
  std::vector<PhotoSamples> photos = syn.photos;
  for (auto& p : photos) QuantizeSamplesToHalf(&p);
  const FitOptions fo;
  SimdFitter base(SimdIsa::kSse2);
  base.SetGeometry(syn.geometry);
  base.AddPhotos(photos, 0);
  const std::vector<VertexModel> ref = base.Fit(syn.geometry, photos, fo, false, fo.max_cycles);
  int ran = 0;
  for (SimdIsa isa : {SimdIsa::kAvx2, SimdIsa::kAvx512}) {
    if ((isa == SimdIsa::kAvx2 && !SimdFitter::CpuHasAvx2()) || (isa == SimdIsa::kAvx512 && !SimdFitter::CpuHasAvx512()))
      continue;
    ++ran;
    SimdFitter f(isa);
    SCOPED_TRACE(f.IsaName());
    f.SetGeometry(syn.geometry);
    f.AddPhotos(photos, 0);
    const std::vector<VertexModel> got = f.Fit(syn.geometry, photos, fo, false, fo.max_cycles);
    int close = 0, same_class = 0;
    for (int v = 0; v < 3000; ++v) {
      close += std::abs(got[v].cost - ref[v].cost) <= 1e-4 * ref[v].cost + 1e-9;
      same_class += got[v].coverage == ref[v].coverage;
    }
    EXPECT_GE(close, 2970);
    EXPECT_GE(same_class, 2940);
  }
  if (ran == 0) GTEST_SKIP() << "this CPU runs only the SSE2 kernel";
}

// Through the Fitter's public API, as the CLI and the daemon use it.
TEST(SimdBackend, DrivesTheFitterAndNamesItself) {
  const SimulatedCapture cap = Simulate(glint::testing::ParityBaseScene());
  FitterOptions fo;
  Fitter ref(cap.mesh, cap.camera, fo), fast(cap.mesh, cap.camera, fo);
  auto backend = CreateCpuSimdBackend();
  fast.SetBackend(backend.get());
  EXPECT_NE(fast.BackendName().find("cpu-simd"), std::string::npos) << fast.BackendName();
  for (const auto& p : cap.photos) {
    const Photo photo = PhotoFromImage(p.image, {}, p.light.photo_path);
    ref.AddPhoto(photo, p.light);
    fast.AddPhoto(photo, p.light);
  }
  ref.Converge();
  fast.Converge();
  int both = 0, close = 0;
  for (int v = 0; v < cap.mesh.NumVertices(); ++v) {
    const VertexModel &a = ref.Model()[v], &b = fast.Model()[v];
    if (!(a.determined & b.determined & kAlbedoDetermined)) continue;
    ++both;
    close += (a.params.Albedo() - b.params.Albedo()).cwiseAbs().maxCoeff() < 3e-3;
  }
  ASSERT_GT(both, 300);
  EXPECT_GE(close, both * 97 / 100);
}


// Bitwise equality of the fields a fit writes.
void ExpectIdentical(const std::vector<VertexModel>& a, const std::vector<VertexModel>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t v = 0; v < a.size(); ++v) {
    ASSERT_EQ(a[v].params.kd, b[v].params.kd) << v;
    ASSERT_EQ(a[v].params.color, b[v].params.color) << v;
    ASSERT_EQ(a[v].params.ks, b[v].params.ks) << v;
    ASSERT_EQ(a[v].params.shininess, b[v].params.shininess) << v;
    ASSERT_EQ(a[v].cost, b[v].cost) << v;
    ASSERT_EQ(a[v].rms, b[v].rms) << v;
    ASSERT_EQ(a[v].ks_sigma, b[v].ks_sigma) << v;
    ASSERT_EQ(a[v].determined, b[v].determined) << v;
    ASSERT_EQ(a[v].coverage, b[v].coverage) << v;
    ASSERT_EQ(a[v].iterations, b[v].iterations) << v;
  }
}

// The spilled store (every photo in the file, read back in chunks of 4 blocks)
// gives the very same fit as the store in RAM, cold and warm.
TEST(SimdFitter, SpilledStoreFitsBitIdenticallyToTheStoreInRam) {
  const SyntheticSamples s = MakeSyntheticSamples(1000, 48, 3);
  SampleStoreOptions ram, spilled;
  ram.spill = SpillPolicy::kNever;
  spilled.spill = SpillPolicy::kAlways;
  spilled.chunk_bytes = 4 * 48 * 64;  // chunks are whole kMaxLanes groups (2 blocks)
  SimdFitter a(SimdIsa::kAuto, SimdCycle::kFused, ram), b(SimdIsa::kAuto, SimdCycle::kFused, spilled);
  FitOptions fo;
  std::vector<VertexModel> ma, mb;
  for (SimdFitter* f : {&a, &b}) {
    f->SetGeometry(s.geometry);
    f->AddPhotos(std::vector<PhotoSamples>(s.photos.begin(), s.photos.begin() + 40), 0);
  }
  EXPECT_EQ(a.Store().NumSpilled(), 0);
  EXPECT_EQ(b.Store().NumSpilled(), 40);
  ExpectIdentical(a.Fit(s.geometry, fo, false, fo.max_cycles), b.Fit(s.geometry, fo, false, fo.max_cycles));
  // 4 blocks per chunk: 32 chunks; a warm refinement after more photos.
  EXPECT_EQ(b.Store().ChunkBatches(), 4u);
  for (SimdFitter* f : {&a, &b}) f->AddPhotos(s.photos, 40);
  EXPECT_EQ(b.Store().NumSpilled(), 48);
  EXPECT_EQ(b.Store().ChunkBatches(), 4u);  // 4 * 48 blocks fit the chunk
  ExpectIdentical(a.Fit(s.geometry, fo, true, 4), b.Fit(s.geometry, fo, true, 4));
}


// The linearised update (SimdFitter::UpdateLinearised) on synthetic samples: 2000
// vertices, 40 photos with a spiral of lights. `fit` photos are fitted to convergence
// (which leaves each vertex's linearisation), then photo `fit` is added.
struct LinearisedCase {
  SyntheticSamples s = MakeSyntheticSamples(2000, 40, 5);
  FitOptions fo;
  LinearisedUpdateOptions lo;
  std::vector<uint8_t> Touched(int p) const {
    std::vector<uint8_t> t(s.photos[p].flags.size());
    for (std::size_t v = 0; v < t.size(); ++v) t[v] = (s.photos[p].flags[v] & kSampleUnusable) == 0 ? 1 : 0;
    return t;
  }
  std::vector<PhotoSamples> First(int n) const { return {s.photos.begin(), s.photos.begin() + n}; }
  std::vector<VertexModel> Start(SimdFitter* f, int photos) const {
    f->SetGeometry(s.geometry);
    f->KeepLinearisations();
    f->AddPhotos(First(photos), 0);
    return f->Fit(s.geometry, fo, false, fo.max_cycles);
  }
};

double LogShininess(const VertexModel& m) { return std::log(m.params.shininess); }

// After one more photo, the linearised step lands next to the new optimum (the
// converged verified fit over every photo): closer to it than the model before the
// photo on 90% of the vertices it moves, 80% within an eighth of a sigma (albedo and
// ks), its median distance under 0.3x the distance before, ks sigma within 10% on 90%.
// Vertices the photo does not touch keep model and state bit for bit.
TEST(SimdFitter, LinearisedUpdateLandsNextToTheNewOptimum) {
  const LinearisedCase c;
  const int fit = 24, n = c.s.geometry.NumVertices();
  SimdFitter lin, ref;
  std::vector<VertexModel> model = c.Start(&lin, fit);
  c.Start(&ref, fit);
  const std::vector<VertexModel> before = model;
  std::vector<float> theta_before(5 * n), cost_before(n);
  for (int v = 0; v < n; ++v) lin.State(v, &theta_before[5 * v], &cost_before[v]);
  for (SimdFitter* f : {&lin, &ref}) f->AddPhotos(c.First(fit + 1), fit);
  const std::vector<VertexModel> optimum = ref.Fit(c.s.geometry, c.fo, true, c.fo.max_cycles);
  const std::vector<uint8_t> touched = c.Touched(fit);
  std::vector<uint8_t> verify;
  lin.UpdateLinearised(c.s.geometry, c.fo, c.lo, touched, &verify, &model);
  int updated = 0, closer = 0, within = 0, sigma_ok = 0, untouched = 0;
  std::vector<double> d_lin[2], d_before[2];
  for (int v = 0; v < n; ++v) {
    if (!touched[v]) {
      ++untouched;
      ASSERT_EQ(verify[v], 0);
      float t[5], cost;
      lin.State(v, t, &cost);
      for (int k = 0; k < 5; ++k) ASSERT_EQ(t[k], theta_before[5 * v + k]) << v;
      ASSERT_EQ(cost, cost_before[v]) << v;
      ASSERT_EQ(model[v].params.kd, before[v].params.kd) << v;
      ASSERT_EQ(model[v].ks_sigma, before[v].ks_sigma) << v;
      continue;
    }
    if (verify[v]) continue;
    ++updated;
    const VertexModel &m = model[v], &o = optimum[v], &b = before[v];
    EXPECT_FALSE(m.converged) << "a linearised model waits for its verified refit: vertex " << v;
    auto dist = [&](const VertexModel& x) {
      double d = std::abs(x.params.ks - o.params.ks) / std::max(o.ks_sigma, 1e-6);
      for (int k = 0; k < 3; ++k)
        d = std::max(d, std::abs(x.params.Albedo()[k] - o.params.Albedo()[k]) / std::max(o.albedo_sigma[k], 1e-6));
      return d;
    };
    closer += dist(m) < dist(b) ? 1 : 0;
    within += dist(m) < 0.12 ? 1 : 0;  // an eighth of a sigma from the optimum
    const int group = m.params.ks > 0 ? 1 : 0;  // the Phong step / the diffuse step or a removed lobe
    d_lin[group].push_back(dist(m));
    d_before[group].push_back(dist(b));
    sigma_ok += std::abs(m.ks_sigma / o.ks_sigma - 1) < 0.1 ? 1 : 0;
    EXPECT_EQ(m.num_usable, o.num_usable) << v;
  }
  // Measured (this scene): 95% closer; distance to the optimum median 0.025 sigma on
  // the 300 vertices with a lobe (0.18 before the photo), 0.039 on the 950 without
  // (0.22); 90% within 0.10 sigma; ks sigma within 5% on 90%.
  EXPECT_GT(untouched, 50);
  EXPECT_GE(updated, static_cast<int>(std::count(touched.begin(), touched.end(), 1)) * 9 / 10)
      << "the linearised step takes nearly every touched vertex of a converged fit";
  EXPECT_GE(closer, updated * 9 / 10);
  EXPECT_GE(within, updated * 8 / 10);
  EXPECT_GE(sigma_ok, updated * 9 / 10);
  auto median = [](std::vector<double> x) {
    std::nth_element(x.begin(), x.begin() + x.size() / 2, x.end());
    return x[x.size() / 2];
  };
  for (int group : {0, 1}) {
    ASSERT_GT(d_lin[group].size(), 100u) << (group ? "ks > 0" : "ks = 0");
    // Measured 0.14x (ks > 0) and 0.18x (ks = 0); a half step gives 0.57x.
    EXPECT_LT(median(d_lin[group]), 0.3 * median(d_before[group]))
        << (group ? "ks > 0" : "ks = 0") << ": the step must take most of the way";
  }
}

// Linearised updates photo after photo (the vertices they send to the verified fit
// refitted as the Fitter does), then a verified refit: the same optimum as verified
// refits all along. A linearisation absorbs at most max_photos photos.
TEST(SimdFitter, LinearisedUpdatesThenARefitReachTheVerifiedOptimum) {
  LinearisedCase c;
  c.lo.max_photos = 3;
  const int fit = 24, n = c.s.geometry.NumVertices();
  SimdFitter lin, ref;
  std::vector<VertexModel> model = c.Start(&lin, fit), ref_model = c.Start(&ref, fit);
  std::vector<int> since_verified(n, 0);
  int over = 0;
  for (int p = fit; p < fit + 5; ++p) {
    for (SimdFitter* f : {&lin, &ref}) f->AddPhotos(c.First(p + 1), p);
    const std::vector<uint8_t> touched = c.Touched(p);
    std::vector<uint8_t> verify;
    lin.UpdateLinearised(c.s.geometry, c.fo, c.lo, touched, &verify, &model);
    const int sent = static_cast<int>(std::count(verify.begin(), verify.end(), 1));
    // Photos added since each vertex's last verified fit (its linearisation).
    for (int v = 0; v < n; ++v) {
      ++since_verified[v];
      if (!touched[v]) continue;
      if (since_verified[v] > c.lo.max_photos) {
        ++over;
        ASSERT_EQ(verify[v], 1) << "vertex " << v << " would absorb " << since_verified[v] << " photos";
      }
      if (verify[v]) since_verified[v] = 0;
    }
    if (sent > 0) lin.FitInto(c.s.geometry, c.fo, true, 4, &verify, &model);
    ref.FitInto(c.s.geometry, c.fo, true, 4, &touched, &ref_model);
  }
  EXPECT_GT(over, 100) << "the scene must reach the max_photos bound";
  model = lin.Fit(c.s.geometry, c.fo, true, c.fo.max_cycles);
  ref_model = ref.Fit(c.s.geometry, c.fo, true, c.fo.max_cycles);
  int compared = 0;
  for (int v = 0; v < n; ++v) {
    const VertexModel &a = model[v], &b = ref_model[v];
    if (!a.fitted || a.num_usable == 0) continue;
    ++compared;
    EXPECT_EQ(a.coverage, b.coverage) << v;
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(a.params.Albedo()[k], b.params.Albedo()[k], 2e-3) << v;
    // A lobe kept by the likelihood-ratio test whose ks and shininess the samples do not
    // separate lies in a valley of equal cost: there the optimum is the cost, not the point.
    EXPECT_EQ(a.determined, b.determined) << v;
    if (!(b.determined & kKsDetermined)) {
      EXPECT_NEAR(a.cost, b.cost, 1e-2 * std::max(1e-3, b.cost)) << v;
      continue;
    }
    EXPECT_NEAR(a.params.ks, b.params.ks, 5e-3) << v;
    if (a.params.ks > 0.05) EXPECT_NEAR(LogShininess(a), LogShininess(b), 0.05) << v;
  }
  EXPECT_GT(compared, n / 2);
}

// Nothing to linearise from (no finished fit yet, or the two-pass cycle): every
// touched vertex goes to the verified fit and nothing changes. A spilled store gives
// the very same update as the store in RAM.
TEST(SimdFitter, LinearisedUpdateNeedsALinearisationAndIgnoresWhereTheStoreIs) {
  const LinearisedCase c;
  const int fit = 24, n = c.s.geometry.NumVertices();
  const std::vector<uint8_t> touched = c.Touched(fit);
  const int num_touched = static_cast<int>(std::count(touched.begin(), touched.end(), 1));
  {
    SimdFitter fresh;
    fresh.SetGeometry(c.s.geometry);
    fresh.AddPhotos(c.First(fit + 1), 0);
    std::vector<VertexModel> model(n, UndeterminedVertex()), verify_model = model;
    std::vector<uint8_t> verify;
    fresh.UpdateLinearised(c.s.geometry, c.fo, c.lo, touched, &verify, &model);
    EXPECT_EQ(std::count(verify.begin(), verify.end(), 1), num_touched);
    for (int v = 0; v < n; ++v) ASSERT_EQ(model[v].fitted, false) << v;
  }
  {
    SimdFitter two_pass(SimdIsa::kAuto, SimdCycle::kTwoPass);
    std::vector<VertexModel> model = c.Start(&two_pass, fit);
    two_pass.AddPhotos(c.First(fit + 1), fit);
    std::vector<uint8_t> verify;
    two_pass.UpdateLinearised(c.s.geometry, c.fo, c.lo, touched, &verify, &model);
    EXPECT_EQ(std::count(verify.begin(), verify.end(), 1), num_touched);
  }
  SampleStoreOptions ram, spilled;
  ram.spill = SpillPolicy::kNever;
  spilled.spill = SpillPolicy::kAlways;
  spilled.chunk_bytes = 4 * 48 * 64;
  SimdFitter a(SimdIsa::kAuto, SimdCycle::kFused, ram), b(SimdIsa::kAuto, SimdCycle::kFused, spilled);
  std::vector<VertexModel> ma = c.Start(&a, fit), mb = c.Start(&b, fit);
  std::vector<uint8_t> va, vb;
  for (SimdFitter* f : {&a, &b}) f->AddPhotos(c.First(fit + 1), fit);
  EXPECT_EQ(b.Store().NumSpilled(), fit + 1);
  a.UpdateLinearised(c.s.geometry, c.fo, c.lo, touched, &va, &ma);
  b.UpdateLinearised(c.s.geometry, c.fo, c.lo, touched, &vb, &mb);
  EXPECT_EQ(va, vb);
  ExpectIdentical(ma, mb);
}

// Bounds: with PastBoundsStep::kVerify a step past max_step goes to the verified fit;
// bad options are refused.
TEST(SimdFitter, LinearisedStepsPastTheBoundsAreVerified) {
  LinearisedCase c;
  const int fit = 6;  // few photos: the new one moves the model a lot
  SimdFitter f;
  std::vector<VertexModel> model = c.Start(&f, fit);
  f.AddPhotos(c.First(fit + 1), fit);
  const std::vector<uint8_t> touched = c.Touched(fit);
  c.lo.max_step = 1e-6;
  c.lo.max_log_shininess_step = 1e-6;
  c.lo.past_bounds = PastBoundsStep::kVerify;
  std::vector<uint8_t> verify;
  f.UpdateLinearised(c.s.geometry, c.fo, c.lo, touched, &verify, &model);
  EXPECT_GE(std::count(verify.begin(), verify.end(), 1), std::count(touched.begin(), touched.end(), 1) * 95 / 100);
  LinearisedUpdateOptions bad;
  bad.max_photos = 0;
  EXPECT_THROW(bad.Check(), InputError);
  bad = {};
  bad.max_step = 0;
  EXPECT_THROW(bad.Check(), InputError);
  bad = {};
  bad.max_log_shininess_step = -1;
  EXPECT_THROW(bad.Check(), InputError);
}

// The default past the bounds (PastBoundsStep::kProvisional): a specular vertex whose
// step goes past them is not verified: its model is the step scaled back onto the
// bounds (or, where the lobe is then insignificant, the diffuse albedo re-solved on the
// linearisation: ks 0, the shininess at its bound), not converged; its state (the
// background refit's warm start) stays bit for bit; its linearisation now covers the
// photo, as for a step within the bounds.
TEST(SimdFitter, LinearisedStepsPastTheBoundsAreProvisional) {
  LinearisedCase c;
  const int fit = 6;
  const int n = c.s.geometry.NumVertices();
  SimdFitter prov, ver;
  std::vector<VertexModel> model = c.Start(&prov, fit), model_ver = c.Start(&ver, fit);
  std::vector<float> theta_before(5 * n), cost_before(n);
  for (int v = 0; v < n; ++v) prov.State(v, &theta_before[5 * v], &cost_before[v]);
  for (SimdFitter* f : {&prov, &ver}) f->AddPhotos(c.First(fit + 1), fit);
  const std::vector<uint8_t> touched = c.Touched(fit);
  c.lo.max_step = 0.005;  // most steps past the bounds
  c.lo.max_log_shininess_step = 0.02;
  LinearisedUpdateOptions vo = c.lo;
  vo.past_bounds = PastBoundsStep::kVerify;
  ASSERT_EQ(c.lo.past_bounds, PastBoundsStep::kProvisional) << "the default";
  std::vector<uint8_t> verify, verify_ver;
  prov.UpdateLinearised(c.s.geometry, c.fo, c.lo, touched, &verify, &model);
  ver.UpdateLinearised(c.s.geometry, c.fo, vo, touched, &verify_ver, &model_ver);
  int lobe = 0, diffuse = 0;
  for (int v = 0; v < n; ++v) {
    if (verify[v]) ASSERT_EQ(verify_ver[v], 1) << "vertex " << v;
    if (!touched[v] || verify[v] || !verify_ver[v]) continue;  // (within the bounds, or verified)
    float t[5], cost;
    prov.State(v, t, &cost);
    for (int k = 0; k < 5; ++k) ASSERT_EQ(t[k], theta_before[5 * v + k]) << "vertex " << v;
    EXPECT_FALSE(model[v].converged) << "vertex " << v;
    if (model[v].params.ks == 0) {
      EXPECT_EQ(model[v].params.shininess, kMinShininess) << "vertex " << v;
      ++diffuse;
      continue;
    }
    // On the bounds around theta_lin (the state before), one parameter at its bound.
    const RobustTheta r = RobustParamsFromPhong(model[v].params);
    double reach = 0;
    for (int k = 0; k < 5; ++k) {
      const double bound = k < 4 ? c.lo.max_step : c.lo.max_log_shininess_step;
      const double d = std::abs(r[k] - theta_before[5 * v + k]);
      EXPECT_LE(d, bound * (1 + 1e-4) + 1e-6) << "vertex " << v << " parameter " << k;
      reach = std::max(reach, d / bound);
    }
    EXPECT_GT(reach, 1 - 1e-3) << "vertex " << v;
    ++lobe;
  }
  EXPECT_GE(lobe, 20) << "the case must have provisional vertices with a significant lobe";
  EXPECT_GE(diffuse, 10) << "and with an insignificant one";
  // A second photo: the provisional vertices' linearisations took the first (covered
  // moved on), so they absorb one more photo each.
  for (SimdFitter* f : {&prov, &ver}) f->AddPhotos(c.First(fit + 2), fit + 1);
  c.lo.max_step = 1.0;
  c.lo.max_log_shininess_step = 5.0;
  std::vector<uint8_t> verify2;
  const std::vector<uint8_t> touched2 = c.Touched(fit + 1);
  prov.UpdateLinearised(c.s.geometry, c.fo, c.lo, touched2, &verify2, &model);
  int provisional = 0, still = 0;
  for (int v = 0; v < n; ++v) {
    if (!touched[v] || verify[v] || !verify_ver[v] || !touched2[v]) continue;
    ++provisional;
    still += verify2[v] ? 0 : 1;
  }
  EXPECT_GT(still, provisional / 2) << "provisional vertices keep their linearisation";
}

}  // namespace
}  // namespace glint
