#include "core/live/live_fit.h"

#include <atomic>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>

#include "core/util/error.h"

namespace glint {

void LiveFitOptions::Check() const {
  fitter.Check();
  planner.Check();
  GLINT_CHECK_INPUT(background_steps >= 1 && background_steps <= 1000, "live fit: background_steps must be in 1..1000");
}

namespace {

using Clock = std::chrono::steady_clock;

double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

// The model buffer of the last snapshot no one holds any more, for the next snapshot's
// copy of the model: a copy into memory already touched rather than into fresh pages
// (a model is about 170 bytes a vertex: 170 MB at 1M vertices). At most one is kept.
class ModelBuffers {
 public:
  void Give(std::vector<VertexModel> buffer) {
    std::lock_guard<std::mutex> lock(mu_);
    spare_ = std::move(buffer);
  }
  // The buffer (its elements are overwritten by the caller), or an empty vector.
  std::vector<VertexModel> Take() {
    std::vector<VertexModel> out;
    std::lock_guard<std::mutex> lock(mu_);
    out.swap(spare_);
    return out;
  }

 private:
  std::mutex mu_;
  std::vector<VertexModel> spare_;
};

struct Job {
  enum class Kind { kPhoto, kRemove };
  Kind kind = Kind::kPhoto;
  Photo photo;
  LightSpec light;
  int remove_index = -1;
  Clock::time_point queued_at = Clock::now();
  std::promise<int> added;     // kPhoto
  std::promise<void> removed;  // kRemove
};

}  // namespace

// RoundHolds held, and how a release wakes the worker (cleared when the fit stops).
struct LiveFit::HoldState {
  std::atomic<int> count{0};
  std::mutex mu;
  std::function<void()> wake;  // under mu
};

struct LiveFit::Impl {
  Impl(Mesh mesh, Camera camera, LiveFitOptions options, BackendFactory factory)
      : options(std::move(options)), make_backend(std::move(factory)) {
    this->options.Check();
    // The planner values light as the model the fitter keeps does.
    this->options.planner.shared_materials = this->options.fitter.model == ReflectanceModel::kShared;
    // With background convergence the full shared fit is the rounds' work: a photo takes the
    // live update however many photos came since the materials were chosen.
    if (this->options.background_converge) this->options.fitter.shared.full_fit_in_background = true;
    fitter = std::make_unique<Fitter>(std::move(mesh), std::move(camera), this->options.fitter);
    areas = VertexAreas(fitter->GetMesh());
    std::shared_ptr<FitSnapshot> first = NewSnapshot();
    first->version = 1;
    first->model = fitter->Model();
    first->coverage =
        SummarizeCoverage(fitter->GetMesh(), fitter->Geometry(), first->model, this->options.fitter.fit, &areas);
    snapshot = std::move(first);
    worker = std::thread([this] { Run(); });
  }

  ~Impl() {
    {
      std::lock_guard<std::mutex> lock(holds->mu);  // a hold released from now on wakes nothing
      holds->wake = nullptr;
    }
    {
      std::lock_guard<std::mutex> lock(mu);
      stop = true;
      stopping = true;  // a round in flight ends at its next safe point
    }
    work_cv.notify_all();
    worker.join();
    // Jobs never run: their futures report why.
    for (auto& j : queue) {
      auto e = std::make_exception_ptr(std::runtime_error("live fit: stopped before the job ran"));
      if (j->kind == Job::Kind::kPhoto) j->added.set_exception(e);
      else j->removed.set_exception(e);
    }
  }

  // A snapshot whose model buffer, once no one holds the snapshot (the last reader may
  // be any thread), goes to model_buffers for the next snapshot's copy.
  std::shared_ptr<FitSnapshot> NewSnapshot() const {
    return std::shared_ptr<FitSnapshot>(new FitSnapshot, [buffers = model_buffers](FitSnapshot* s) {
      buffers->Give(std::move(s->model));
      delete s;
    });
  }

  // --- worker thread only -------------------------------------------------
  void MakeBackend() {
    if (!make_backend) return;
    try {
      backend = make_backend();
    } catch (const std::exception& e) {
      backend_note = std::string("cpu (backend failed: ") + e.what() + ")";
    }
    if (backend) fitter->SetBackend(backend.get());
    std::lock_guard<std::mutex> lock(mu);
    backend_name = backend ? backend->Name() : (backend_note.empty() ? "cpu" : backend_note);
  }

  bool AllConverged() const {
    const auto& geom = fitter->Geometry();
    const auto& model = fitter->Model();
    const auto& valid = fitter->GetMesh().valid;
    for (std::size_t v = 0; v < model.size(); ++v) {
      if (!valid[v] || !geom.visible[v] || model[v].num_usable == 0) continue;
      if (!model[v].converged) return false;
    }
    return true;
  }

  // Publishes the fitter's current state. `with_plan`: recompute the suggestion,
  // else carry the last one over. `interrupt` (a background round's): asked before the
  // model's copy and before the plan; false, with nothing published, when it asks to stop.
  bool Publish(SnapshotStage stage, bool with_plan, double last_photo_ms, PhotoFitTiming* timing = nullptr,
               const InterruptCheck& interrupt = {}) {
    if (interrupt && interrupt()) return false;
    const auto t_start = Clock::now();
    std::shared_ptr<FitSnapshot> s = NewSnapshot();
    s->stage = stage;
    s->num_photos = static_cast<int>(fitter->Photos().size());
    s->lights = lights;
    // Into a released snapshot's buffer where there is one (ModelBuffers).
    s->model = model_buffers->Take();
    s->model.assign(fitter->Model().begin(), fitter->Model().end());
    if (options.fitter.model == ReflectanceModel::kShared) {
      auto shared = std::make_shared<SharedLobeFit>();
      const SharedLobeFit& f = fitter->SharedFit();
      shared->materials = f.materials;
      shared->material = f.material;
      shared->heldout_cost = f.heldout_cost;
      shared->noise_sigma = f.noise_sigma;
      shared->num_evidence_vertices = f.num_evidence_vertices;
      shared->num_photos = f.num_photos;
      shared->materials_photos = f.materials_photos;
      s->shared = std::move(shared);
    }
    const Mesh& mesh = fitter->GetMesh();
    const VertexGeometry& geom = fitter->Geometry();
    s->coverage = SummarizeCoverage(mesh, geom, s->model, options.fitter.fit, &areas);
    double area = 0, weighted = 0;
    for (std::size_t v = 0; v < s->model.size(); ++v) {
      if (!mesh.valid[v] || !geom.visible[v] || s->model[v].num_usable == 0) continue;
      area += areas[v];
      weighted += areas[v] * s->model[v].rms;
    }
    s->rms_residual = area > 0 ? weighted / area : 0;
    s->last_photo_ms = last_photo_ms;
    std::shared_ptr<const FitSnapshot> prev;
    {
      std::lock_guard<std::mutex> lock(mu);
      prev = snapshot;
    }
    s->version = prev->version + 1;
    if (interrupt && interrupt()) return false;
    const auto t_plan = Clock::now();
    if (with_plan && options.plan) {
      s->plan = SuggestLights(mesh, fitter->GetCamera(), geom, fitter->Photos(), s->model, options.fitter.fit,
                              options.fitter.sampler, options.planner, &plan_cache);
      s->plan_version = s->version;
    } else {
      s->plan = prev->plan;
      s->plan_version = prev->plan_version;
    }
    if (s->last_photo_ms == 0) s->last_photo_ms = prev->last_photo_ms;
    if (timing) {
      timing->coverage = Ms(t_start, t_plan);
      timing->plan = Ms(t_plan, Clock::now());
      s->last_photo_timing = *timing;
    } else {
      s->last_photo_timing = prev->last_photo_timing;
    }
    Listener prepare;
    {
      std::lock_guard<std::mutex> lock(mu);
      prepare = preparer;
    }
    if (prepare) prepare(s);
    Listener l;
    {
      std::lock_guard<std::mutex> lock(mu);
      snapshot = s;
      l = listener;
    }
    snap_cv.notify_all();
    if (l) l(s);
    return true;
  }

  // Photos queued together are sampled, appended and refined once. Returns whether
  // background convergence is to follow (`pending`: whether it was before).
  bool RunPhotos(std::vector<std::unique_ptr<Job>> jobs, bool pending) {
    const auto t0 = Clock::now();
    PhotoFitTiming timing;
    timing.queued = jobs.empty() ? 0 : Ms(jobs.back()->queued_at, t0);
    std::vector<std::pair<Job*, int>> added;
    for (auto& j : jobs) {
      try {
        PhotoSamples samples = fitter->SamplePhotoOnly(j->photo, j->light);
        const int index = fitter->AddSamples(std::move(samples));
        lights.push_back(j->light);
        added.emplace_back(j.get(), index);
        j->photo = Photo();  // the samples are all the fit keeps
      } catch (...) {
        j->added.set_exception(std::current_exception());
      }
    }
    if (added.empty()) return pending;
    try {
      const auto t1 = Clock::now();
      timing.sample = Ms(t0, t1);
      // Only the vertices the new photos touch: every other vertex's data is unchanged.
      fitter->Refine(options.fitter.incremental_steps, RefineScope::kTouched);
      steps_since_photo = options.fitter.incremental_steps;
      const auto t2 = Clock::now();
      timing.refine = Ms(t1, t2);
      Publish(SnapshotStage::kIncremental, true, Ms(t0, t2), &timing);
    } catch (...) {
      for (auto& [j, index] : added) j->added.set_exception(std::current_exception());
      return pending;
    }
    for (auto& [j, index] : added) j->added.set_value(index);
    return options.background_converge;
  }

  bool RunRemove(Job* j, bool pending) {
    const int n = static_cast<int>(fitter->Photos().size());
    if (j->remove_index < 0 || j->remove_index >= n) {
      j->removed.set_exception(std::make_exception_ptr(InputError(
          "live fit: no photo " + std::to_string(j->remove_index) + " (the fit has " + std::to_string(n) + ")")));
      return pending;
    }
    try {
      const auto t0 = Clock::now();
      // The samples stay where they are (in RAM or the spilled store); the backend
      // starts again from the remaining photos.
      fitter->RemovePhoto(j->remove_index);
      lights.erase(lights.begin() + j->remove_index);
      if (!fitter->Photos().empty()) fitter->Refine(options.fitter.incremental_steps);
      steps_since_photo = options.fitter.incremental_steps;
      Publish(fitter->Photos().empty() ? SnapshotStage::kEmpty : SnapshotStage::kIncremental, true,
              Ms(t0, Clock::now()));
      j->removed.set_value();
      return options.background_converge && !fitter->Photos().empty();
    } catch (...) {
      j->removed.set_exception(std::current_exception());
      return pending;
    }
  }

  // A job (or the shutdown, or a RoundHold) waits for the worker: a background round is to stop.
  bool JobWaiting() const {
    return jobs_waiting.load(std::memory_order_acquire) > 0 || stopping.load(std::memory_order_acquire) ||
           holds->count.load(std::memory_order_acquire) > 0;
  }

  // One background round; false when convergence is finished. A job queued meanwhile
  // stops it at a safe point: nothing is published then (the job publishes next) and
  // convergence stays pending.
  bool RunBackgroundRound() {
    // A job queued meanwhile stops the publish too (its own snapshot follows at once).
    const InterruptCheck job_waiting = [this] { return JobWaiting(); };
    // A shared model without its first full fit is due a round however converged the
    // per-vertex fit is (the first photo's update leaves it to the rounds).
    if ((AllConverged() && !fitter->SharedFitDue()) || steps_since_photo >= options.fitter.fit.max_cycles) {
      // Not published: convergence stays pending, checked again after the job.
      return !Publish(SnapshotStage::kConverged, true, 0, nullptr, job_waiting);
    }
    std::function<void()> probe;
    {
      std::lock_guard<std::mutex> lock(mu);
      probe = round_probe;
    }
    const InterruptCheck interrupt = [this, probe] {
      if (probe) probe();
      return JobWaiting();
    };
    // Converged vertices are left as they are (their data did not change since).
    if (!fitter->Refine(options.background_steps, RefineScope::kUnconverged, interrupt)) {
      rounds_interrupted.fetch_add(1);
      return true;
    }
    rounds_finished.fetch_add(1);
    steps_since_photo += options.background_steps;
    // A job queued meanwhile publishes this round's work with its own snapshot: this
    // round's (the model's copy, the coverage, at the end the suggestion) would only
    // hold it back. Convergence stays pending; the round after the job checks it.
    if (JobWaiting()) return true;
    const bool done =
        (AllConverged() && !fitter->SharedFitDue()) || steps_since_photo >= options.fitter.fit.max_cycles;
    // The suggestion is recomputed once convergence ends (it is the costly part).
    if (!Publish(done ? SnapshotStage::kConverged : SnapshotStage::kConverging, done, 0, nullptr, job_waiting))
      return true;
    return !done;
  }

  void Run() {
    MakeBackend();
    if (options.plan) Publish(SnapshotStage::kEmpty, true, 0);
    {
      std::lock_guard<std::mutex> lock(mu);
      busy = false;
    }
    idle_cv.notify_all();
    bool pending = false;
    for (;;) {
      std::vector<std::unique_ptr<Job>> photos;
      std::unique_ptr<Job> remove;
      {
        std::unique_lock<std::mutex> lock(mu);
        work_cv.wait(lock, [&] {
          return stop || !queue.empty() || (background_pending && holds->count.load(std::memory_order_acquire) == 0);
        });
        if (stop) return;
        if (!queue.empty()) {
          if (queue.front()->kind == Job::Kind::kRemove) {
            remove = std::move(queue.front());
            queue.pop_front();
          } else {
            while (!queue.empty() && queue.front()->kind == Job::Kind::kPhoto) {
              photos.push_back(std::move(queue.front()));
              queue.pop_front();
            }
          }
          jobs_waiting.store(static_cast<int>(queue.size()), std::memory_order_release);
        }
        busy = true;
        pending = background_pending;
      }
      std::string error;
      if (remove) {
        pending = RunRemove(remove.get(), pending);
      } else if (!photos.empty()) {
        pending = RunPhotos(std::move(photos), pending);
      } else {
        try {
          pending = RunBackgroundRound();
        } catch (const std::exception& e) {
          pending = false;  // the last good snapshot stays published
          error = e.what();
        }
      }
      {
        std::lock_guard<std::mutex> lock(mu);
        busy = false;
        background_pending = pending;
        if (!error.empty()) last_error = error;
      }
      idle_cv.notify_all();
    }
  }

  // --- shared --------------------------------------------------------------
  LiveFitOptions options;
  BackendFactory make_backend;
  std::unique_ptr<Fitter> fitter;         // worker thread only (after construction)
  std::unique_ptr<FitBackend> backend;    // worker thread only
  std::string backend_note;               // worker thread only
  std::vector<LightSpec> lights;          // worker thread only
  std::vector<double> areas;              // constant
  int steps_since_photo = 0;              // worker thread only
  std::shared_ptr<ModelBuffers> model_buffers = std::make_shared<ModelBuffers>();  // NewSnapshot's
  PlannerCache plan_cache;                // worker thread only: shadow tests (made by the first, photo-less
                                          // plan at start-up) and per-vertex gains kept between plans

  mutable std::mutex mu;
  mutable std::condition_variable work_cv, snap_cv, idle_cv;
  std::deque<std::unique_ptr<Job>> queue;
  bool stop = false;
  std::atomic<bool> stopping{false};      // stop, for the rounds' interruption checks
  std::atomic<int> jobs_waiting{0};       // queue.size(), for the rounds' interruption checks
  std::atomic<uint64_t> rounds_finished{0}, rounds_interrupted{0};
  std::function<void()> round_probe;
  std::shared_ptr<HoldState> holds = std::make_shared<HoldState>();
  bool busy = true;                       // a job (or the start-up) is running
  bool background_pending = false;        // background convergence still to run
  std::shared_ptr<const FitSnapshot> snapshot;
  Listener listener;
  Listener preparer;
  std::string backend_name = "cpu";
  std::string last_error;
  std::thread worker;
};

LiveFit::LiveFit(Mesh mesh, Camera camera, LiveFitOptions options, BackendFactory backend)
    : impl_(std::make_unique<Impl>(std::move(mesh), std::move(camera), std::move(options), std::move(backend))) {
  impl_->holds->wake = [impl = impl_.get()] {
    { std::lock_guard<std::mutex> lock(impl->mu); }  // the worker is waiting or sees the count
    impl->work_cv.notify_all();
  };
}

LiveFit::RoundHold LiveFit::HoldRounds() {
  RoundHold h;
  h.state_ = impl_->holds;
  h.state_->count.fetch_add(1, std::memory_order_acq_rel);
  return h;
}

LiveFit::RoundHold& LiveFit::RoundHold::operator=(RoundHold&& o) noexcept {
  if (this != &o) {
    Release();
    state_ = std::move(o.state_);
  }
  return *this;
}

void LiveFit::RoundHold::Release() {
  if (!state_) return;
  state_->count.fetch_sub(1, std::memory_order_acq_rel);
  {
    std::lock_guard<std::mutex> lock(state_->mu);
    if (state_->wake) state_->wake();
  }
  state_.reset();
}

LiveFit::~LiveFit() = default;

std::future<int> LiveFit::AddPhoto(Photo photo, LightSpec light) {
  auto job = std::make_unique<Job>();
  job->kind = Job::Kind::kPhoto;
  job->photo = std::move(photo);
  job->light = std::move(light);
  std::future<int> f = job->added.get_future();
  {
    std::lock_guard<std::mutex> lock(impl_->mu);
    impl_->queue.push_back(std::move(job));
    impl_->jobs_waiting.store(static_cast<int>(impl_->queue.size()), std::memory_order_release);
  }
  impl_->work_cv.notify_all();
  return f;
}

std::future<void> LiveFit::RemovePhoto(int index) {
  auto job = std::make_unique<Job>();
  job->kind = Job::Kind::kRemove;
  job->remove_index = index;
  std::future<void> f = job->removed.get_future();
  {
    std::lock_guard<std::mutex> lock(impl_->mu);
    impl_->queue.push_back(std::move(job));
    impl_->jobs_waiting.store(static_cast<int>(impl_->queue.size()), std::memory_order_release);
  }
  impl_->work_cv.notify_all();
  return f;
}

std::shared_ptr<const FitSnapshot> LiveFit::Snapshot() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->snapshot;
}

std::shared_ptr<const FitSnapshot> LiveFit::WaitForVersion(uint64_t min_version,
                                                           std::chrono::milliseconds timeout) const {
  std::unique_lock<std::mutex> lock(impl_->mu);
  impl_->snap_cv.wait_for(lock, timeout, [&] { return impl_->snapshot->version >= min_version; });
  return impl_->snapshot;
}

void LiveFit::WaitIdle() const {
  std::unique_lock<std::mutex> lock(impl_->mu);
  impl_->idle_cv.wait(lock, [&] { return impl_->queue.empty() && !impl_->busy && !impl_->background_pending; });
}

void LiveFit::SetListener(Listener listener) {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->listener = std::move(listener);
}

void LiveFit::SetPreparer(Listener preparer) {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->preparer = std::move(preparer);
}

int LiveFit::QueueDepth() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return static_cast<int>(impl_->queue.size());
}

LiveFitStats LiveFit::Stats() const {
  LiveFitStats s;
  s.rounds_finished = impl_->rounds_finished.load();
  s.rounds_interrupted = impl_->rounds_interrupted.load();
  return s;
}

void LiveFit::SetRoundProbe(std::function<void()> probe) {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->round_probe = std::move(probe);
}

std::string LiveFit::BackendName() const {
  std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->backend_name;
}

}  // namespace glint
