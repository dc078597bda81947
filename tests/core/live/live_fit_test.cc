// Tests of core/live/live_fit.h: the worker thread's results against a plain Fitter
// run the same way, background convergence and its preemption by new photos (and
// Fitter::Refine's interruptible rounds under it), rejected photos, removal, snapshot
// consistency under concurrent readers, listeners and a failing backend.
#include "core/live/live_fit.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <set>
#include <thread>

#include "core/fit/simd_fitter.h"
#include "core/render/renderer.h"
#include "core/util/error.h"
#include "tests/core/fit/rendered_capture.h"
#include "tests/core/test_helpers.h"

namespace glint {
namespace {

using namespace std::chrono_literals;

const PhongParams kTruth = PhongParams::FromAlbedo({0.6, 0.4, 0.2}, 0.4, 40.0);

using Capture = glint::testing::RenderedCapture;
using glint::testing::PhotoOf;

// A sphere (642 vertices) under 16 lights over a 60 degree cone.
const Capture& SphereCapture() {
  static const Capture capture = glint::testing::RenderSphereCapture(kTruth, 16, 60.0);
  return capture;
}

LiveFitOptions Options(bool background, bool plan) {
  LiveFitOptions o;
  o.fitter.sampler.shadow.resolution = 128;
  o.planner.num_candidates = 24;
  o.planner.shadow_resolution = 64;
  o.background_converge = background;
  o.plan = plan;
  return o;
}

TEST(LiveFit, PhotoByPhotoEqualsAPlainFitter) {
  const Capture& c = SphereCapture();
  const LiveFitOptions options = Options(/*background=*/false, /*plan=*/false);
  LiveFit live(c.mesh, c.camera, options);
  Fitter plain(c.mesh, c.camera, options.fitter);
  uint64_t version = live.Snapshot()->version;
  EXPECT_EQ(live.Snapshot()->stage, SnapshotStage::kEmpty);
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(live.AddPhoto(c.photos[i], c.lights[i]).get(), i);
    plain.AddPhoto(c.photos[i], c.lights[i]);
    const auto snap = live.Snapshot();
    EXPECT_GT(snap->version, version);
    version = snap->version;
    EXPECT_EQ(snap->stage, SnapshotStage::kIncremental);
    EXPECT_EQ(snap->num_photos, i + 1);
    ASSERT_EQ(snap->lights.size(), static_cast<std::size_t>(i + 1));
    EXPECT_EQ(snap->lights.back().photo_path, c.lights[i].photo_path);
    EXPECT_GT(snap->last_photo_ms, 0);
  }
  live.WaitIdle();
  const auto snap = live.Snapshot();
  ASSERT_EQ(snap->model.size(), plain.Model().size());
  int compared = 0;
  for (std::size_t v = 0; v < snap->model.size(); ++v) {
    if (!plain.Model()[v].fitted || plain.Model()[v].num_usable == 0) continue;
    EXPECT_EQ(snap->model[v].params.kd, plain.Model()[v].params.kd) << "vertex " << v;
    EXPECT_EQ(snap->model[v].params.ks, plain.Model()[v].params.ks) << "vertex " << v;
    EXPECT_EQ(snap->model[v].coverage, plain.Model()[v].coverage) << "vertex " << v;
    ++compared;
  }
  EXPECT_GT(compared, 100);
  EXPECT_GT(snap->coverage.visible_area, 0);
  EXPECT_GT(snap->rms_residual, 0);
  EXPECT_LT(snap->rms_residual, 0.05);
}

TEST(LiveFit, BackgroundConvergenceLowersTheCostAndEnds) {
  const Capture& c = SphereCapture();
  LiveFitOptions options = Options(/*background=*/true, /*plan=*/true);
  options.fitter.incremental_steps = 1;  // leave work for the background
  LiveFit live(c.mesh, c.camera, options);
  std::vector<std::future<int>> added;
  const int n = static_cast<int>(c.photos.size());
  for (int i = 0; i < n; ++i) added.push_back(live.AddPhoto(c.photos[i], c.lights[i]));
  for (int i = 0; i < n; ++i) EXPECT_EQ(added[i].get(), i) << "photos keep their order";
  live.WaitIdle();
  const auto done = live.Snapshot();
  EXPECT_EQ(done->stage, SnapshotStage::kConverged);
  EXPECT_EQ(done->num_photos, n);
  EXPECT_EQ(done->plan_version, done->version) << "the suggestion is recomputed when convergence ends";
  EXPECT_FALSE(done->plan.suggestions.empty());

  // The converged model against a batch fit: the same minimum.
  Fitter batch(c.mesh, c.camera, options.fitter);
  for (int i = 0; i < n; ++i) batch.AddSamples(batch.SamplePhotoOnly(c.photos[i], c.lights[i]));
  batch.FitAll();
  double live_cost = 0, batch_cost = 0;
  int determined = 0;
  for (std::size_t v = 0; v < done->model.size(); ++v) {
    live_cost += done->model[v].cost;
    batch_cost += batch.Model()[v].cost;
    const VertexModel& b = batch.Model()[v];
    if (b.determined & kAlbedoDetermined) {
      ++determined;
      EXPECT_NEAR(done->model[v].params.kd, b.params.kd, 1e-3) << "vertex " << v;
    }
    if (b.determined & kKsDetermined) {
      EXPECT_NEAR(done->model[v].params.ks, b.params.ks, 1e-3) << "vertex " << v;
    }
  }
  EXPECT_GT(determined, 100);
  EXPECT_LE(live_cost, batch_cost * 1.01 + 1e-12);
}

// Every vertex with usable samples converged (what LiveFit's background rounds run for).
bool AllConverged(const Fitter& f) {
  const auto& model = f.Model();
  for (std::size_t v = 0; v < model.size(); ++v)
    if (f.GetMesh().valid[v] && f.Geometry().visible[v] && model[v].num_usable > 0 && !model[v].converged) return false;
  return true;
}

// The shared model (glintd's), one bounded step per photo: rounds left to converge.
FitterOptions SharedFitterOptions() {
  FitterOptions o = Options(true, false).fitter;
  o.model = ReflectanceModel::kShared;
  o.incremental_steps = 1;
  return o;
}

// Background rounds as LiveFit runs them, on a Fitter that took every photo one by one;
// `interrupt` (may be empty) stops rounds, which are then run again. Returns the rounds
// that finished.
int ConvergeInRounds(Fitter* f, int steps, const InterruptCheck& interrupt, int* interrupted) {
  int finished = 0, spent = f->Options().incremental_steps;
  while (!AllConverged(*f) && spent < f->Options().fit.max_cycles) {
    if (f->Refine(steps, RefineScope::kUnconverged, interrupt)) {
      ++finished;
      spent += steps;
    } else {
      ++*interrupted;
    }
  }
  return finished;
}

TEST(LiveFit, InterruptedRoundsKeepWhatFinishedAndConvergeAsUninterruptedOnes) {
  const Capture& c = SphereCapture();
  const FitterOptions options = SharedFitterOptions();
  Fitter plain(c.mesh, c.camera, options), stopped(c.mesh, c.camera, options);
  const int n = 8;
  for (int i = 0; i < n; ++i) {
    plain.AddPhoto(c.photos[i], c.lights[i]);
    stopped.AddPhoto(c.photos[i], c.lights[i]);
  }
  ASSERT_FALSE(AllConverged(stopped)) << "the test needs rounds to run";

  // One stop at the very first check: nothing changes at all.
  {
    const std::vector<VertexModel> before = stopped.PerVertexModel();
    const std::vector<VertexModel> shared_before = stopped.Model();
    EXPECT_FALSE(stopped.Refine(4, RefineScope::kUnconverged, [] { return true; }));
    for (std::size_t v = 0; v < before.size(); ++v) {
      EXPECT_EQ(stopped.PerVertexModel()[v].params.kd, before[v].params.kd) << "vertex " << v;
      EXPECT_EQ(stopped.Model()[v].params.kd, shared_before[v].params.kd) << "vertex " << v;
    }
  }

  // Stops at ever later checks (counted over every round; the checks come from both
  // the per-vertex refit and the shared fit), until a round runs to its end.
  std::mutex mu;
  long checks = 0, next_stop = 1;
  int stops_in_per_vertex = 0, stops_in_shared = 0;
  int k = 0;
  const InterruptCheck interrupt = [&] {
    std::lock_guard<std::mutex> lock(mu);
    if (++checks < next_stop) return false;
    ++k;
    next_stop = checks + 40L * k * k;
    return true;
  };
  // Round by round, what an interrupted one leaves: the vertices it refitted keep their
  // new model, the others are bit for bit as they were and stay unconverged when they
  // were; the shared model changes only with a finished round.
  int finished_stopped = 0, spent = options.incremental_steps;
  int interrupted = 0;
  while (!AllConverged(stopped) && spent < options.fit.max_cycles) {
    const std::vector<VertexModel> before = stopped.PerVertexModel();
    const std::vector<VertexModel> shared_before = stopped.Model();
    const int materials_before = static_cast<int>(stopped.SharedFit().materials.size());
    const long checks_before = checks;
    if (stopped.Refine(4, RefineScope::kUnconverged, interrupt)) {
      ++finished_stopped;
      spent += 4;
      continue;
    }
    ++interrupted;
    const auto& refitted = stopped.LastRefined();
    int reached = 0;
    for (std::size_t v = 0; v < before.size(); ++v) {
      EXPECT_EQ(stopped.Model()[v].params.kd, shared_before[v].params.kd) << "vertex " << v;
      EXPECT_EQ(stopped.Model()[v].converged, shared_before[v].converged) << "vertex " << v;
      if (refitted[v]) {
        ++reached;
        continue;
      }
      EXPECT_EQ(stopped.PerVertexModel()[v].params.kd, before[v].params.kd) << "vertex " << v;
      EXPECT_EQ(stopped.PerVertexModel()[v].params.ks, before[v].params.ks) << "vertex " << v;
      EXPECT_EQ(stopped.PerVertexModel()[v].converged, before[v].converged) << "vertex " << v;
    }
    EXPECT_EQ(static_cast<int>(stopped.SharedFit().materials.size()), materials_before);
    // One check before the round, one before each vertex of the per-vertex refit (the
    // one stopped included), then the shared fit's.
    (checks - checks_before > reached + 2 ? stops_in_shared : stops_in_per_vertex)++;
  }
  int none = 0;
  const int finished_plain = ConvergeInRounds(&plain, 4, {}, &none);
  EXPECT_EQ(none, 0);
  EXPECT_GE(interrupted, 5) << "rounds stopped many times";
  EXPECT_GE(stops_in_per_vertex, 1);
  EXPECT_GE(stops_in_shared, 1) << "the shared fit is stopped too";
  EXPECT_GE(finished_stopped, 1);
  EXPECT_GE(finished_plain, 1);

  // The same model (tolerance: 1e-3 in albedo and ks, 1e-3 relative in a material's
  // shininess; an interrupted round's refitted vertices are a round ahead).
  const auto& a = plain.Model();
  const auto& b = stopped.Model();
  int compared = 0;
  for (std::size_t v = 0; v < a.size(); ++v) {
    if (!(a[v].determined & kAlbedoDetermined)) continue;
    ++compared;
    EXPECT_NEAR(a[v].params.kd, b[v].params.kd, 1e-3) << "vertex " << v;
    EXPECT_NEAR(a[v].params.ks, b[v].params.ks, 1e-3) << "vertex " << v;
  }
  EXPECT_GT(compared, 100);
  ASSERT_EQ(plain.SharedFit().materials.size(), stopped.SharedFit().materials.size());
  for (std::size_t m = 0; m < plain.SharedFit().materials.size(); ++m)
    EXPECT_NEAR(plain.SharedFit().materials[m].shininess, stopped.SharedFit().materials[m].shininess,
                1e-3 * plain.SharedFit().materials[m].shininess);
}

// cpu-simd, counting the refits of subsets handed to it (the last one's vertices kept).
class CountingSimdBackend : public FitBackend {
 public:
  std::string Name() const override { return inner_->Name(); }
  void SetGeometry(const VertexGeometry& geom) override { inner_->SetGeometry(geom); }
  void AddPhotos(const SampleStore& store, std::size_t first) override { inner_->AddPhotos(store, first); }
  std::vector<VertexModel> Fit(const VertexGeometry& geom, const SampleStore& store, const FitOptions& options,
                               bool warm, int max_steps) override {
    return inner_->Fit(geom, store, options, warm, max_steps);
  }
  void FitSubset(const VertexGeometry& geom, const SampleStore& store, const FitOptions& options, bool warm,
                 int max_steps, const std::vector<uint8_t>& refine, std::vector<VertexModel>* model) override {
    ++subsets;
    last_refine = refine;
    inner_->FitSubset(geom, store, options, warm, max_steps, refine, model);
  }
  bool FitsSubsets() const override { return inner_->FitsSubsets(); }
  void KeepLinearisations() override { inner_->KeepLinearisations(); }
  bool UpdateLinearised(const VertexGeometry& geom, const SampleStore& store, const FitOptions& options,
                        const LinearisedUpdateOptions& lin, const std::vector<uint8_t>& refine,
                        std::vector<uint8_t>* verify, std::vector<VertexModel>* model) override {
    return inner_->UpdateLinearised(geom, store, options, lin, refine, verify, model);
  }

  int subsets = 0;
  std::vector<uint8_t> last_refine;

 private:
  std::unique_ptr<FitBackend> inner_ = CreateCpuSimdBackend();
};

// The cpu-simd backend's refit in an interruptible round runs in slices (64 vertices
// here: a few on the sphere) with the round's check between them: without a stop the
// round is the one call's bit for bit; a stop after the first slice keeps that slice's
// models and leaves every other vertex and the shared model as they were; and rounds
// stopped again and again converge as uninterrupted ones do.
TEST(LiveFit, InterruptedCpuSimdRoundsStopBetweenSlicesAndConvergeAsUninterruptedOnes) {
  const Capture& c = SphereCapture();
  FitterOptions options = SharedFitterOptions();
  options.interruptible_slice_vertices = 64;
  // plain: rounds with no check; once: one such round; sliced: one round with a check
  // that never stops; stopped: rounds stopped again and again.
  std::vector<std::unique_ptr<CountingSimdBackend>> backends;
  std::vector<std::unique_ptr<Fitter>> fitters;
  for (int f = 0; f < 4; ++f) {
    backends.push_back(std::make_unique<CountingSimdBackend>());
    fitters.push_back(std::make_unique<Fitter>(c.mesh, c.camera, options));
    fitters.back()->SetBackend(backends.back().get());
    for (int i = 0; i < 8; ++i) fitters.back()->AddPhoto(c.photos[i], c.lights[i]);
  }
  Fitter &plain = *fitters[0], &once = *fitters[1], &sliced = *fitters[2], &stopped = *fitters[3];
  ASSERT_FALSE(AllConverged(stopped)) << "the test needs rounds to run";

  for (auto& b : backends) b->subsets = 0;
  once.Refine(4, RefineScope::kUnconverged);
  ASSERT_TRUE(sliced.Refine(4, RefineScope::kUnconverged, [] { return false; }));
  EXPECT_EQ(backends[1]->subsets, 1);
  EXPECT_GE(backends[2]->subsets, 3) << "the refit ran in slices";
  for (std::size_t v = 0; v < once.PerVertexModel().size(); ++v) {
    const VertexModel &a = once.PerVertexModel()[v], &b = sliced.PerVertexModel()[v];
    EXPECT_EQ(a.params.kd, b.params.kd) << "vertex " << v;
    EXPECT_EQ(a.params.ks, b.params.ks) << "vertex " << v;
    EXPECT_EQ(a.params.shininess, b.params.shininess) << "vertex " << v;
    EXPECT_EQ(a.converged, b.converged) << "vertex " << v;
    EXPECT_EQ(once.Model()[v].params.kd, sliced.Model()[v].params.kd) << "vertex " << v;
    EXPECT_EQ(once.Model()[v].params.ks, sliced.Model()[v].params.ks) << "vertex " << v;
  }

  // Checks: the round's first, then one before each slice: the third stops after one slice.
  {
    const std::vector<VertexModel> before = stopped.PerVertexModel();
    const std::vector<VertexModel> shared_before = stopped.Model();
    int asked = 0;
    EXPECT_FALSE(stopped.Refine(4, RefineScope::kUnconverged, [&] { return ++asked == 3; }));
    EXPECT_EQ(asked, 3);
    ASSERT_EQ(backends[3]->subsets, 1);
    const std::vector<uint8_t>& slice = backends[3]->last_refine;
    int reached = 0;
    for (std::size_t v = 0; v < before.size(); ++v) {
      EXPECT_EQ(stopped.LastRefined()[v], slice[v]) << "vertex " << v;
      EXPECT_EQ(stopped.Model()[v].params.kd, shared_before[v].params.kd) << "vertex " << v;
      if (slice[v]) {
        ++reached;
        continue;
      }
      EXPECT_EQ(stopped.PerVertexModel()[v].params.kd, before[v].params.kd) << "vertex " << v;
      EXPECT_EQ(stopped.PerVertexModel()[v].params.ks, before[v].params.ks) << "vertex " << v;
      EXPECT_EQ(stopped.PerVertexModel()[v].converged, before[v].converged) << "vertex " << v;
    }
    EXPECT_GE(reached, 64);
    EXPECT_LT(reached, 64 + 64);
  }

  // Stops at ever later checks, as in the CPU reference's test above (the shared fit asks
  // from its worker threads too, hence the lock).
  long checks = 0, next_stop = 1;
  int k = 0;
  std::mutex checks_mu;
  const InterruptCheck interrupt = [&] {
    std::lock_guard<std::mutex> lock(checks_mu);
    if (++checks < next_stop) return false;
    ++k;
    next_stop = checks + 2L + k * k;
    return true;
  };
  int finished = 0, interrupted = 0, spent = options.incremental_steps;
  while (!AllConverged(stopped) && spent < options.fit.max_cycles) {
    const std::vector<VertexModel> before = stopped.PerVertexModel();
    const std::vector<VertexModel> shared_before = stopped.Model();
    if (stopped.Refine(4, RefineScope::kUnconverged, interrupt)) {
      ++finished;
      spent += 4;
      continue;
    }
    ++interrupted;
    for (std::size_t v = 0; v < before.size(); ++v) {
      EXPECT_EQ(stopped.Model()[v].params.kd, shared_before[v].params.kd) << "vertex " << v;
      EXPECT_EQ(stopped.Model()[v].converged, shared_before[v].converged) << "vertex " << v;
      if (stopped.LastRefined()[v]) continue;
      EXPECT_EQ(stopped.PerVertexModel()[v].params.kd, before[v].params.kd) << "vertex " << v;
      EXPECT_EQ(stopped.PerVertexModel()[v].converged, before[v].converged) << "vertex " << v;
    }
  }
  int none = 0;
  EXPECT_GE(ConvergeInRounds(&plain, 4, {}, &none), 1);
  EXPECT_EQ(none, 0);
  EXPECT_GE(interrupted, 5) << "rounds stopped many times";
  EXPECT_GE(finished, 1);
  const auto& a = plain.Model();
  const auto& b = stopped.Model();
  int compared = 0;
  for (std::size_t v = 0; v < a.size(); ++v) {
    if (!(a[v].determined & kAlbedoDetermined)) continue;
    ++compared;
    EXPECT_NEAR(a[v].params.kd, b[v].params.kd, 1e-3) << "vertex " << v;
    EXPECT_NEAR(a[v].params.ks, b[v].params.ks, 1e-3) << "vertex " << v;
  }
  EXPECT_GT(compared, 100);
  ASSERT_EQ(plain.SharedFit().materials.size(), stopped.SharedFit().materials.size());
  for (std::size_t m = 0; m < plain.SharedFit().materials.size(); ++m)
    EXPECT_NEAR(plain.SharedFit().materials[m].shininess, stopped.SharedFit().materials[m].shininess,
                1e-3 * plain.SharedFit().materials[m].shininess);
}

// Records every snapshot a LiveFit publishes.
struct Heard {
  struct Entry {
    uint64_t version;
    SnapshotStage stage;
    int num_photos;
  };
  std::mutex mu;
  std::vector<Entry> entries;
  void Listen(LiveFit* live) {
    live->SetListener([this](const std::shared_ptr<const FitSnapshot>& snapshot) {
      const FitSnapshot& s = *snapshot;
      std::lock_guard<std::mutex> lock(mu);
      entries.push_back({s.version, s.stage, s.num_photos});
    });
  }
};

TEST(LiveFit, APhotoQueuedDuringABackgroundRoundIsFittedBeforeTheRoundEnds) {
  const Capture& c = SphereCapture();
  LiveFitOptions options = Options(/*background=*/true, /*plan=*/false);
  options.fitter = SharedFitterOptions();
  LiveFit live(c.mesh, c.camera, options);
  Heard heard;
  heard.Listen(&live);
  // Holds the first round at its first check until the second photo is queued.
  std::mutex mu;
  std::condition_variable cv;
  bool in_round = false, released = false;
  live.SetRoundProbe([&] {
    std::unique_lock<std::mutex> lock(mu);
    if (!in_round) {
      in_round = true;
      cv.notify_all();
    }
    cv.wait(lock, [&] { return released; });
  });
  ASSERT_EQ(live.AddPhoto(c.photos[0], c.lights[0]).get(), 0);
  {
    std::unique_lock<std::mutex> lock(mu);
    ASSERT_TRUE(cv.wait_for(lock, 60s, [&] { return in_round; })) << "no background round started";
  }
  std::future<int> second = live.AddPhoto(c.photos[1], c.lights[1]);
  {
    std::lock_guard<std::mutex> lock(mu);
    released = true;
  }
  cv.notify_all();
  EXPECT_EQ(second.get(), 1);
  live.WaitIdle();
  EXPECT_GE(live.Stats().rounds_interrupted, 1u);
  EXPECT_GE(live.Stats().rounds_finished, 1u);
  std::lock_guard<std::mutex> lock(heard.mu);
  // After the first photo's snapshot, the next one published is the second photo's:
  // the round in flight published nothing.
  std::size_t first = heard.entries.size();
  for (std::size_t i = 0; i < heard.entries.size(); ++i)
    if (heard.entries[i].stage == SnapshotStage::kIncremental && heard.entries[i].num_photos == 1) first = i;
  ASSERT_LT(first + 1, heard.entries.size());
  EXPECT_EQ(heard.entries[first + 1].stage, SnapshotStage::kIncremental);
  EXPECT_EQ(heard.entries[first + 1].num_photos, 2);
  EXPECT_EQ(heard.entries.back().stage, SnapshotStage::kConverged);
  EXPECT_EQ(heard.entries.back().num_photos, 2);
}

// A RoundHold (a photo on its way) stops the round in flight at its next check as a
// queued job does, and no round starts while it is held; jobs still run, and the rounds
// go on once it is released.
TEST(LiveFit, AHoldStopsTheRoundInFlightAndStartsNoneUntilReleased) {
  const Capture& c = SphereCapture();
  LiveFitOptions options = Options(/*background=*/true, /*plan=*/false);
  options.fitter = SharedFitterOptions();
  LiveFit live(c.mesh, c.camera, options);
  std::mutex mu;
  std::condition_variable cv;
  bool in_round = false, held = false;
  int checks = 0;  // interruption checks of background rounds
  live.SetRoundProbe([&] {
    std::unique_lock<std::mutex> lock(mu);
    ++checks;
    if (!in_round) {
      in_round = true;
      cv.notify_all();
    }
    cv.wait(lock, [&] { return held; });  // the first round waits for the hold
  });
  ASSERT_EQ(live.AddPhoto(c.photos[0], c.lights[0]).get(), 0);
  {
    std::unique_lock<std::mutex> lock(mu);
    ASSERT_TRUE(cv.wait_for(lock, 60s, [&] { return in_round; })) << "no background round started";
  }
  LiveFit::RoundHold hold = live.HoldRounds();
  {
    std::lock_guard<std::mutex> lock(mu);
    held = true;
  }
  cv.notify_all();
  for (int i = 0; i < 6000 && live.Stats().rounds_interrupted == 0; ++i) std::this_thread::sleep_for(10ms);
  ASSERT_EQ(live.Stats().rounds_interrupted, 1u) << "the hold stopped the round in flight";
  const uint64_t finished = live.Stats().rounds_finished;
  int checks_when_stopped = 0;
  {
    std::lock_guard<std::mutex> lock(mu);
    checks_when_stopped = checks;
  }
  // A job runs while held; no round starts after it (nor before: a round would check at
  // once), however long the hold lasts.
  EXPECT_EQ(live.AddPhoto(c.photos[1], c.lights[1]).get(), 1);
  EXPECT_EQ(live.Snapshot()->stage, SnapshotStage::kIncremental);
  std::this_thread::sleep_for(300ms);
  {
    std::lock_guard<std::mutex> lock(mu);
    EXPECT_EQ(checks, checks_when_stopped) << "a round ran while held";
  }
  EXPECT_EQ(live.Stats().rounds_finished, finished);
  EXPECT_EQ(live.Snapshot()->stage, SnapshotStage::kIncremental) << "nothing published after the photo while held";
  hold.Release();
  live.WaitIdle();
  EXPECT_GT(live.Stats().rounds_finished, finished) << "the rounds went on once released";
  EXPECT_EQ(live.Snapshot()->stage, SnapshotStage::kConverged);
  EXPECT_EQ(live.Snapshot()->num_photos, 2);
}

TEST(LiveFit, AHoldMayOutliveItsFit) {
  const Capture& c = SphereCapture();
  LiveFit::RoundHold hold;
  {
    LiveFit live(c.mesh, c.camera, Options(/*background=*/true, /*plan=*/false));
    hold = live.HoldRounds();
    EXPECT_EQ(live.AddPhoto(c.photos[0], c.lights[0]).get(), 0) << "jobs run while held";
  }
  hold.Release();  // after the fit stopped: nothing to wake
  hold.Release();  // once is enough
}

// With background convergence the photo path never runs the shared model's full fit,
// the first photo's included: its snapshot carries the per-vertex fit (a plain Fitter's
// after that photo), and the round after it fits the shared model as the Fitter's own
// first photo does.
TEST(LiveFit, TheFirstPhotoLeavesTheSharedFullFitToTheRoundAfterIt) {
  const Capture& c = SphereCapture();
  LiveFitOptions options = Options(/*background=*/true, /*plan=*/false);
  options.fitter = SharedFitterOptions();
  LiveFit live(c.mesh, c.camera, options);
  std::mutex mu;
  std::shared_ptr<const FitSnapshot> first;
  live.SetListener([&](const std::shared_ptr<const FitSnapshot>& snapshot) {
    std::lock_guard<std::mutex> lock(mu);
    if (snapshot->stage == SnapshotStage::kIncremental && snapshot->num_photos == 1) first = snapshot;
  });
  ASSERT_EQ(live.AddPhoto(c.photos[0], c.lights[0]).get(), 0);
  live.WaitIdle();
  Fitter plain(c.mesh, c.camera, options.fitter);  // full_fit_in_background off: the full fit on the photo
  plain.AddPhoto(c.photos[0], c.lights[0]);
  std::lock_guard<std::mutex> lock(mu);
  ASSERT_TRUE(first) << "no snapshot for the first photo";
  ASSERT_TRUE(first->shared);
  EXPECT_EQ(first->shared->num_photos, 0) << "the photo's update ran the shared full fit";
  ASSERT_EQ(first->model.size(), plain.PerVertexModel().size());
  int compared = 0;
  for (std::size_t v = 0; v < first->model.size(); ++v) {
    if (!plain.PerVertexModel()[v].fitted || plain.PerVertexModel()[v].num_usable == 0) continue;
    EXPECT_EQ(first->model[v].params.kd, plain.PerVertexModel()[v].params.kd) << "vertex " << v;
    EXPECT_EQ(first->model[v].coverage, plain.PerVertexModel()[v].coverage) << "vertex " << v;
    ++compared;
  }
  EXPECT_GT(compared, 100);
  const auto done = live.Snapshot();
  ASSERT_TRUE(done->shared);
  EXPECT_EQ(done->shared->num_photos, plain.SharedFit().num_photos) << "the rounds fitted the shared model";
}

TEST(LiveFit, PhotosThatPreemptRoundsAreEachFittedOnceAndConvergeLikeABatchFit) {
  const Capture& c = SphereCapture();
  LiveFitOptions options = Options(/*background=*/true, /*plan=*/false);
  options.fitter = SharedFitterOptions();
  LiveFit live(c.mesh, c.camera, options);
  const int n = static_cast<int>(c.photos.size());
  // Photo k+1 is queued from inside a round, at its (40 + 331 k mod 1500)-th check after
  // photo k was queued (so in the per-vertex refit or the shared fit), or, should the
  // rounds end first, when a round's snapshot is heard.
  std::mutex mu;
  std::vector<std::future<int>> added;
  int checks = 0;
  auto queue_next = [&] {  // mu held
    const int k = static_cast<int>(added.size());
    if (k >= n) return;
    added.push_back(live.AddPhoto(c.photos[k], c.lights[k]));
    checks = 0;
  };
  live.SetRoundProbe([&] {
    std::lock_guard<std::mutex> lock(mu);
    const int k = static_cast<int>(added.size());
    if (++checks >= 40 + (331 * k) % 1500) queue_next();
  });
  live.SetListener([&](const std::shared_ptr<const FitSnapshot>& snapshot) {
    const FitSnapshot& s = *snapshot;
    if (s.stage == SnapshotStage::kIncremental) return;
    std::lock_guard<std::mutex> lock(mu);
    if (static_cast<int>(added.size()) == s.num_photos) queue_next();
  });
  {
    std::lock_guard<std::mutex> lock(mu);
    queue_next();
  }
  // Every photo is queued before the fit can go idle for good.
  for (;;) {
    live.WaitIdle();
    std::lock_guard<std::mutex> lock(mu);
    if (static_cast<int>(added.size()) == n) break;
  }
  live.WaitIdle();
  std::vector<int> index;
  for (auto& f : added) index.push_back(f.get());
  EXPECT_EQ(std::set<int>(index.begin(), index.end()).size(), static_cast<std::size_t>(n)) << "no photo counted twice";
  for (int k = 0; k < n; ++k) EXPECT_EQ(index[k], k) << "in the order queued";
  const auto done = live.Snapshot();
  EXPECT_EQ(done->stage, SnapshotStage::kConverged);
  EXPECT_EQ(done->num_photos, n) << "no photo lost";
  ASSERT_EQ(done->lights.size(), static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) EXPECT_EQ(done->lights[k].photo_path, c.lights[k].photo_path);
  EXPECT_GE(live.Stats().rounds_interrupted, static_cast<uint64_t>(n / 2)) << "most photos preempted a round";

  // The converged model against a batch fit of the same photos (tolerance 1e-3 in
  // albedo and ks where the batch fit determines them).
  Fitter batch(c.mesh, c.camera, options.fitter);
  for (int i = 0; i < n; ++i) batch.AddSamples(batch.SamplePhotoOnly(c.photos[i], c.lights[i]));
  batch.FitAll();
  int determined = 0;
  for (std::size_t v = 0; v < done->model.size(); ++v) {
    const VertexModel& b = batch.Model()[v];
    if (b.determined & kAlbedoDetermined) {
      ++determined;
      EXPECT_NEAR(done->model[v].params.kd, b.params.kd, 1e-3) << "vertex " << v;
    }
    if (b.determined & kKsDetermined) EXPECT_NEAR(done->model[v].params.ks, b.params.ks, 1e-3) << "vertex " << v;
  }
  EXPECT_GT(determined, 100);
}

TEST(LiveFit, RejectedPhotoAddsNothing) {
  const Capture& c = SphereCapture();
  LiveFit live(c.mesh, c.camera, Options(false, false));
  EXPECT_EQ(live.AddPhoto(c.photos[0], c.lights[0]).get(), 0);
  const auto before = live.Snapshot();

  Photo wrong = PhotoOf(cv::Mat(32, 32, CV_32FC3, cv::Scalar(0.5, 0.5, 0.5)));
  auto f = live.AddPhoto(wrong, c.lights[1]);
  try {
    f.get();
    ADD_FAILURE() << "a photo of the wrong size was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("64"), std::string::npos) << e.what();
  }
  LightSpec below = c.lights[1];
  below.dir_rti = Eigen::Vector3d(0, 0, -1);
  EXPECT_THROW(live.AddPhoto(c.photos[1], below).get(), InputError);
  live.WaitIdle();
  EXPECT_EQ(live.Snapshot()->num_photos, 1);
  EXPECT_EQ(live.Snapshot()->version, before->version) << "a rejected photo publishes nothing";
  EXPECT_EQ(live.AddPhoto(c.photos[1], c.lights[1]).get(), 1) << "the next good photo gets the next index";
}

TEST(LiveFit, RemovePhotoRefitsWithoutIt) {
  const Capture& c = SphereCapture();
  const LiveFitOptions options = Options(false, false);
  LiveFit live(c.mesh, c.camera, options);
  for (int i = 0; i < 5; ++i) live.AddPhoto(c.photos[i], c.lights[i]).get();
  live.RemovePhoto(2).get();
  auto snap = live.Snapshot();
  EXPECT_EQ(snap->num_photos, 4);
  ASSERT_EQ(snap->lights.size(), 4u);
  EXPECT_EQ(snap->lights[2].photo_path, c.lights[3].photo_path);

  // The same as a fresh fit over the four photos left.
  Fitter plain(c.mesh, c.camera, options.fitter);
  for (int i : {0, 1, 3, 4}) plain.AddSamples(plain.SamplePhotoOnly(c.photos[i], c.lights[i]));
  plain.Refine(options.fitter.incremental_steps);
  for (std::size_t v = 0; v < snap->model.size(); ++v) {
    EXPECT_EQ(snap->model[v].params.kd, plain.Model()[v].params.kd) << "vertex " << v;
  }
  EXPECT_THROW(live.RemovePhoto(4).get(), InputError);
  EXPECT_THROW(live.RemovePhoto(-1).get(), InputError);
  for (int i = 0; i < 4; ++i) live.RemovePhoto(0).get();
  snap = live.Snapshot();
  EXPECT_EQ(snap->num_photos, 0);
  EXPECT_EQ(snap->stage, SnapshotStage::kEmpty);
}

TEST(LiveFit, ReadersSeeConsistentIncreasingSnapshots) {
  const Capture& c = SphereCapture();
  LiveFitOptions options = Options(true, false);
  options.fitter.incremental_steps = 1;
  options.background_steps = 1;
  LiveFit live(c.mesh, c.camera, options);
  std::atomic<bool> stop{false};
  std::atomic<int> reads{0}, bad{0};
  std::thread reader([&] {
    uint64_t last = 0;
    while (!stop) {
      const auto s = live.Snapshot();
      if (s->version < last) ++bad;
      if (s->model.size() != c.mesh.positions.size()) ++bad;
      if (s->lights.size() != static_cast<std::size_t>(s->num_photos)) ++bad;
      last = s->version;
      ++reads;
    }
  });
  std::vector<uint64_t> heard;
  std::mutex heard_mu;
  live.SetListener([&](const std::shared_ptr<const FitSnapshot>& s) {
    std::lock_guard<std::mutex> lock(heard_mu);
    heard.push_back(s->version);
  });
  for (int i = 0; i < 8; ++i) live.AddPhoto(c.photos[i], c.lights[i]);
  live.WaitIdle();
  stop = true;
  reader.join();
  EXPECT_EQ(bad.load(), 0);
  EXPECT_GT(reads.load(), 0);
  std::lock_guard<std::mutex> lock(heard_mu);
  ASSERT_FALSE(heard.empty());
  for (std::size_t i = 1; i < heard.size(); ++i) EXPECT_EQ(heard[i], heard[i - 1] + 1) << "every version is heard once";
  EXPECT_EQ(heard.back(), live.Snapshot()->version);
  // WaitForVersion returns at once for a version that exists, and times out otherwise.
  EXPECT_EQ(live.WaitForVersion(heard.back(), 1ms)->version, heard.back());
  EXPECT_EQ(live.WaitForVersion(heard.back() + 1, 20ms)->version, heard.back());
}

// The preparer sees each snapshot before readers do: Snapshot() still returns the one
// before, and the listener hears the same snapshot after.
TEST(LiveFit, ThePreparerRunsBeforeEachPublish) {
  const Capture& c = SphereCapture();
  LiveFit live(c.mesh, c.camera, Options(false, false));
  std::mutex mu;
  std::vector<const FitSnapshot*> prepared, heard;
  int visible_early = 0;
  live.SetPreparer([&](const std::shared_ptr<const FitSnapshot>& s) {
    std::lock_guard<std::mutex> lock(mu);
    prepared.push_back(s.get());
    if (live.Snapshot() == s) ++visible_early;
  });
  live.SetListener([&](const std::shared_ptr<const FitSnapshot>& s) {
    std::lock_guard<std::mutex> lock(mu);
    heard.push_back(s.get());
  });
  for (int i = 0; i < 3; ++i) live.AddPhoto(c.photos[i], c.lights[i]).get();
  live.WaitIdle();
  std::lock_guard<std::mutex> lock(mu);
  EXPECT_EQ(visible_early, 0);
  ASSERT_GE(prepared.size(), 3u);
  EXPECT_EQ(prepared, heard);  // the same snapshots, in the same order
  EXPECT_EQ(prepared.back(), live.Snapshot().get());
}

TEST(LiveFit, FailingBackendFallsBackToTheCpu) {
  const Capture& c = SphereCapture();
  LiveFit live(c.mesh, c.camera, Options(false, false),
               []() -> std::unique_ptr<FitBackend> { throw std::runtime_error("no GPU here"); });
  EXPECT_EQ(live.AddPhoto(c.photos[0], c.lights[0]).get(), 0);
  EXPECT_NE(live.BackendName().find("no GPU here"), std::string::npos) << live.BackendName();
  EXPECT_EQ(live.QueueDepth(), 0);
}

TEST(LiveFit, RejectsBadOptions) {
  const Capture& c = SphereCapture();
  LiveFitOptions o = Options(true, false);
  o.background_steps = 0;
  EXPECT_THROW(LiveFit(c.mesh, c.camera, o), InputError);
  Mesh empty;
  EXPECT_THROW(LiveFit(empty, c.camera, Options(true, false)), InputError);
}

}  // namespace
}  // namespace glint
