#pragma once
// The live fit of a capture session: one worker thread owns the Fitter (and the GL
// backend, whose context must stay on one thread). Each new photo is sampled and
// refined by a bounded number of steps warm-started from the current model, its
// coverage and next-light suggestion computed, and a new snapshot published; then
// the worker converges in the background, publishing a new version after every
// round. A job queued meanwhile (a photo, a removal) preempts the round in flight: it
// stops at its next safe point (before a vertex of the per-vertex refit or of the
// shared fit: Fitter::Refine's interruptible overload), keeping what it finished,
// publishes nothing, and the job runs; convergence resumes after it. Readers take
// immutable snapshots: they never wait for a fit and never see a half-updated model.
#include <chrono>
#include <cstdint>
#include <functional>
#include <future>
#include <memory>
#include <string>
#include <vector>

#include "core/camera/camera.h"
#include "core/fit/fit_backend.h"
#include "core/fit/fitter.h"
#include "core/lights/lights.h"
#include "core/mesh/mesh.h"
#include "core/photo/photo.h"
#include "core/plan/coverage.h"
#include "core/plan/next_light.h"
#include "core/util/enum_names.h"

namespace glint {

struct LiveFitOptions {
  FitterOptions fitter;           // fitter.incremental_steps: the bounded refinement per photo
  PlannerOptions planner;         // the suggestion computed with every photo
  bool plan = true;               // compute suggestions (off: snapshots carry none)
  bool background_converge = true;  // converge between photos (a queued job preempts a round)
  int background_steps = 4;       // LM steps per background round (a snapshot after each)
  void Check() const;
};

enum class SnapshotStage {
  kEmpty,       // no photo yet
  kIncremental, // just after a photo: bounded refinement only
  kConverging,  // a background round finished, more to come
  kConverged,   // every vertex converged (or max_cycles spent) for this photo set
};
inline constexpr EnumName<SnapshotStage> kSnapshotStageNames[] = {{SnapshotStage::kEmpty, "empty"},
                                                                  {SnapshotStage::kIncremental, "incremental"},
                                                                  {SnapshotStage::kConverging, "converging"},
                                                                  {SnapshotStage::kConverged, "converged"}};
inline const char* SnapshotStageName(SnapshotStage s) { return NameOf(kSnapshotStageNames, s); }

// Where the fit's time for the last photo (or photos taken together) went, in ms.
struct PhotoFitTiming {
  double queued = 0;    // from AddPhoto until the worker took the job (a background round ending, earlier photos)
  double sample = 0;    // projection reads, shadow test and flags (SamplePhotoOnly), and appending the samples
  double refine = 0;    // the bounded refinement of the vertices the photo touches
  double coverage = 0;  // the snapshot's model copy, coverage summary and residual
  double plan = 0;      // the next-light suggestion
};

// The background rounds so far (for tests, metrics and benchmarks).
struct LiveFitStats {
  uint64_t rounds_finished = 0;     // ran to their end (and published, unless a job was queued by then)
  uint64_t rounds_interrupted = 0;  // stopped at a safe point by a queued job (or the shutdown)
};

struct FitSnapshot {
  uint64_t version = 0;              // increases with every snapshot
  SnapshotStage stage = SnapshotStage::kEmpty;
  int num_photos = 0;
  std::vector<LightSpec> lights;     // of the photos in the fit, in photo order
  std::vector<VertexModel> model;    // per vertex (the Fitter's Model(): shared or per-vertex)
  // With the shared model: its materials and each vertex's (sums left out); else null.
  std::shared_ptr<const SharedLobeFit> shared;
  CoverageSummary coverage;
  PlanResult plan;                   // empty when options.plan is off
  uint64_t plan_version = 0;         // the snapshot version the plan was computed for
  double rms_residual = 0;           // area-weighted mean per-vertex residual RMS over visible vertices
  double last_photo_ms = 0;          // time from the last photo's job start to its snapshot
  PhotoFitTiming last_photo_timing;  // the same photo's time by stage (queued before the job start)
};

class LiveFit {
 public:
  // Called once on the worker thread; nullptr (or an empty factory): the CPU reference.
  using BackendFactory = std::function<std::unique_ptr<FitBackend>()>;
  // Called on the worker thread after every publish, with the snapshot just published
  // (keep it short: enqueue, notify, build what readers of it will want).
  using Listener = std::function<void(const std::shared_ptr<const FitSnapshot>&)>;

  LiveFit(Mesh mesh, Camera camera, LiveFitOptions options, BackendFactory backend = {});
  ~LiveFit();  // stops the worker (a background round in flight stops at its next safe point)
  LiveFit(const LiveFit&) = delete;
  LiveFit& operator=(const LiveFit&) = delete;

  // Queues a photo. The future yields its photo index once it is in the fit and its
  // snapshot published, or rethrows the InputError that rejected it (nothing added).
  std::future<int> AddPhoto(Photo photo, LightSpec light);
  // Removes a photo (marked bad) and refits from scratch without it; later photos'
  // indices shift down by one.
  std::future<void> RemovePhoto(int index);

  std::shared_ptr<const FitSnapshot> Snapshot() const;  // the latest; never blocks on a fit
  // Waits until a snapshot with version >= min_version exists (or the timeout passes).
  std::shared_ptr<const FitSnapshot> WaitForVersion(uint64_t min_version, std::chrono::milliseconds timeout) const;
  // Waits until every queued job is done and the background convergence finished.
  void WaitIdle() const;

  void SetListener(Listener listener);
  // Called on the worker thread with each new snapshot just before it is published
  // (Snapshot() still returns the previous one): to build what its readers will want,
  // so that none of them waits for it. Its time counts in the photo's fit.
  void SetPreparer(Listener preparer);
  int QueueDepth() const;          // jobs waiting (not counting the one running)
  LiveFitStats Stats() const;
  // Called at every interruption check of a background round, before the check, on the
  // round's threads (several at once): for tests that hold a round in flight or queue
  // a job from inside it (AddPhoto may be called from it). Set before the rounds it is for.
  void SetRoundProbe(std::function<void()> probe);
  std::string BackendName() const; // "cpu", or the GL backend's name once the worker made it

  struct HoldState;
  // While a RoundHold lives, a background round in flight stops at its next safe point
  // (as for a queued job) and none starts; jobs run as always. For a photo on its way to
  // AddPhoto (its body being received and decoded), which then has the cores to itself.
  // Release (or the destructor) lets the rounds go on; it may outlive the LiveFit.
  class RoundHold {
   public:
    RoundHold() = default;
    RoundHold(RoundHold&& o) noexcept : state_(std::move(o.state_)) {}
    RoundHold& operator=(RoundHold&& o) noexcept;
    RoundHold(const RoundHold&) = delete;
    RoundHold& operator=(const RoundHold&) = delete;
    ~RoundHold() { Release(); }
    void Release();

   private:
    friend class LiveFit;
    std::shared_ptr<HoldState> state_;
  };
  RoundHold HoldRounds();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace glint
