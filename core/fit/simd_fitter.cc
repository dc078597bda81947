#include "core/fit/simd_fitter.h"

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>

#include "core/fit/robust_fit.h"
#include "core/util/error.h"
#include "core/util/parallel.h"

namespace glint {
namespace {

double Now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

}  // namespace

void QuantizeSamplesToHalf(PhotoSamples* s) {
  for (auto& rgb : s->rgb)
    for (int c = 0; c < 3; ++c) rgb[c] = static_cast<float>(Eigen::half(rgb[c]));
}

bool SimdFitter::CpuHasAvx2() {
#if defined(__x86_64__) || defined(__i386__)
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") && __builtin_cpu_supports("f16c");
#else
  return false;
#endif
}

SimdFitter::SimdFitter(SimdIsa isa, SampleStoreOptions store) : own_store_(std::move(store)) {
  if (isa == SimdIsa::kAuto) isa = CpuHasAvx2() ? SimdIsa::kAvx2 : SimdIsa::kSse2;
  GLINT_CHECK_INPUT(isa != SimdIsa::kAvx2 || CpuHasAvx2(), "cpu-simd: this CPU has no AVX2+FMA+F16C");
  isa_ = isa;
  kernel_ = isa == SimdIsa::kAvx2 ? &simd::avx2::FitBatches : &simd::sse2::FitBatches;
}

void SimdFitter::SetGeometry(const VertexGeometry& geom) {
  constexpr int W = simd::kSimdLanes;
  num_vertices_ = geom.NumVertices();
  num_batches_ = (static_cast<std::size_t>(num_vertices_) + W - 1) / W;
  const std::size_t padded = num_batches_ * W;
  for (int k = 0; k < 3; ++k) {
    normal_[k].assign(padded, 0.f);
    view_[k].assign(padded, 0.f);
  }
  fit_vertex_.assign(padded, 0);
  for (int v = 0; v < num_vertices_; ++v) {
    const Eigen::Vector3d& n = geom.normal_world[v];
    const Eigen::Vector3d& e = geom.view_dir_world[v];
    if (!n.allFinite() || !e.allFinite()) continue;  // never fitted (no usable sample)
    for (int k = 0; k < 3; ++k) {
      normal_[k][v] = static_cast<float>(n[k]);
      view_[k][v] = static_cast<float>(e[k]);
    }
    fit_vertex_[v] = 1;
  }
  for (int k = 0; k < 5; ++k) theta_[k].assign(padded, 0.f);
  cost_.assign(padded, 0.f);
  iterations_.assign(padded, 0);
  status_.assign(padded, 0);
  own_store_.Reset(num_vertices_);
  store_ = &own_store_;
  light_dir_.clear();
  light_rgb_.clear();
}

void SimdFitter::AddPhotos(const std::vector<PhotoSamples>& photos, std::size_t first) {
  assert(first == static_cast<std::size_t>(own_store_.NumPhotos()) || store_ != &own_store_);
  if (store_ != &own_store_) {  // back to the own store: it starts empty
    own_store_.Reset(num_vertices_);
    store_ = &own_store_;
    first = 0;
  }
  for (std::size_t p = first; p < photos.size(); ++p) own_store_.Append(photos[p]);
  AddPhotos(own_store_, first);
}

void SimdFitter::AddPhotos(const SampleStore& store, std::size_t first) {
  assert(store.NumVertices() == num_vertices_);
  if (&store != store_) first = 0;
  store_ = &store;
  light_dir_.resize(3 * first);
  light_rgb_.resize(3 * first);
  for (int p = static_cast<int>(first); p < store.NumPhotos(); ++p) {
    const StoredPhotoInfo& info = store.Info(p);
    for (int k = 0; k < 3; ++k) {
      light_dir_.push_back(static_cast<float>(info.light_dir_world[k]));
      light_rgb_.push_back(static_cast<float>(info.light_rgb[k]));
    }
  }
}

std::size_t SimdFitter::StoreBytes() const { return store_->NumPhotos() * store_->PhotoBytes(); }

double SimdFitter::Run(const FitOptions& o, bool warm, int max_iterations, int fixed_cycles, bool minimize_only,
                       const std::function<void(const StoreChunk&)>& finish) {
  const double t0 = Now();
  if (num_batches_ == 0) return 0;
  assert(store_->NumPhotos() == NumPhotos() && store_->NumBatches() == num_batches_);
  simd::KernelArgs a;
  a.num_photos = NumPhotos();
  a.light_dir = light_dir_.data();
  a.light_rgb = light_rgb_.data();
  for (int k = 0; k < 3; ++k) {
    a.normal[k] = normal_[k].data();
    a.view[k] = view_[k].data();
  }
  a.fit_vertex = fit_vertex_.data();
  for (int k = 0; k < 5; ++k) a.state.theta[k] = theta_[k].data();
  a.state.cost = cost_.data();
  a.state.iterations = iterations_.data();
  a.state.status = status_.data();
  a.loss = o.loss == RobustLoss::kNone ? 0 : o.loss == RobustLoss::kHuber ? 1 : 2;
  a.loss_scale = static_cast<float>(o.loss_scale);
  a.tolerance = static_cast<float>(std::max(o.tolerance, 1e-6));  // float cannot resolve less
  a.cos_specular_cone = static_cast<float>(std::cos(o.specular_cone_deg * M_PI / 180.0));
  a.init_shininess = static_cast<float>(o.seed_initial_shininess);
  a.max_iterations = max_iterations;
  a.warm = warm;
  a.fixed_cycles = fixed_cycles;
  a.minimize_only = minimize_only;
  const std::size_t scratch = simd::ScratchFloats(a.num_photos);
  // The store in chunks of batches (one chunk when nothing is spilled); the kernel
  // sees a chunk as batches 0.. of arrays offset to its first vertex.
  store_->ForEachChunk(0, num_batches_, [&](const StoreChunk& chunk) {
    const std::size_t v0 = chunk.batch_begin * simd::kSimdLanes;
    simd::KernelArgs c = a;
    c.photos = chunk.photos.data();
    for (int k = 0; k < 3; ++k) {
      c.normal[k] += v0;
      c.view[k] += v0;
    }
    c.fit_vertex += v0;
    for (int k = 0; k < 5; ++k) c.state.theta[k] += v0;
    c.state.cost += v0;
    c.state.iterations += v0;
    c.state.status += v0;
    // Small chunks: batches differ in cost (LM lanes run until their last lane is done).
    ParallelFor(chunk.batch_end - chunk.batch_begin, [&](std::size_t b, std::size_t e) {
      std::vector<float> buf(scratch);
      simd::KernelArgs local = c;
      local.scratch = buf.data();
      kernel_(local, b, e);
    }, 16);
    if (finish) finish(chunk);
  });
  return Now() - t0;
}

double SimdFitter::RunKernel(const FitOptions& o, bool warm, int max_iterations) {
  return Run(o, warm, max_iterations, 0, false);
}

double SimdFitter::RunMinimizer(const FitOptions& o, int max_iterations) { return Run(o, true, max_iterations, 0, true); }

std::vector<VertexModel> SimdFitter::Fit(const VertexGeometry& geom, const std::vector<PhotoSamples>& samples,
                                         const FitOptions& o, bool warm, int max_iterations) {
  assert(samples.size() == static_cast<std::size_t>(NumPhotos()));
  (void)samples;  // the store holds the same photos, quantised
  return Fit(geom, o, warm, max_iterations);
}

std::vector<VertexModel> SimdFitter::Fit(const VertexGeometry& geom, const FitOptions& o, bool warm,
                                         int max_iterations) {
  std::vector<VertexModel> out(num_vertices_, UndeterminedVertex());
  Run(o, warm, max_iterations, 0, false, [&](const StoreChunk& chunk) {
    const std::size_t v0 = chunk.batch_begin * simd::kSimdLanes;
    const std::size_t v1 = std::min<std::size_t>(chunk.batch_end * simd::kSimdLanes, num_vertices_);
    ParallelFor(v1 - v0, [&](std::size_t b, std::size_t e) {
      std::vector<VertexSample> vs;
      for (std::size_t v = v0 + b; v < v0 + e; ++v) {
        VertexModel& m = out[v];
        m.fitted = true;
        if (!geom.visible[v] || !fit_vertex_[v]) continue;
        store_->GatherVertex(geom, chunk, static_cast<int>(v), &vs);
        RobustTheta t;
        for (int k = 0; k < 5; ++k) t[k] = theta_[k][v];
        m.params = PhongFromRobustParams(t);
        m.cost = cost_[v];
        m.iterations = iterations_[v];
        m.converged = (status_[v] & 1) != 0;
        FinishVertexModel(vs, o, (status_[v] & 2) != 0, &m);
      }
    }, 64);
  });
  return out;
}

void SimdFitter::SetStates(const std::vector<VertexModel>& models) {
  assert(static_cast<int>(models.size()) == num_vertices_);
  for (int v = 0; v < num_vertices_; ++v) {
    const RobustTheta t = RobustParamsFromPhong(models[v].params);
    for (int k = 0; k < 5; ++k) theta_[k][v] = static_cast<float>(t[k]);
    cost_[v] = 0;
    iterations_[v] = 0;
    status_[v] = 2;
  }
}

double SimdFitter::RunFixedCycles(const FitOptions& o, int cycles) { return Run(o, true, 0, cycles, false); }

void SimdFitter::State(int v, float theta[5], float* cost) const {
  for (int k = 0; k < 5; ++k) theta[k] = theta_[k][v];
  *cost = cost_[v];
}

namespace {

class CpuSimdBackend : public FitBackend {
 public:
  explicit CpuSimdBackend(SimdIsa isa) : f_(isa) {}
  std::string Name() const override {
    return std::string("cpu-simd (float, ") + f_.IsaName() + ", " + std::to_string(NumThreads()) + " threads)";
  }
  void SetGeometry(const VertexGeometry& geom) override { f_.SetGeometry(geom); }
  void AddPhotos(const SampleStore& store, std::size_t first) override { f_.AddPhotos(store, first); }
  std::vector<VertexModel> Fit(const VertexGeometry& geom, const SampleStore& store, const FitOptions& options,
                               bool warm, int max_steps) override {
    if (&store != &f_.Store()) f_.AddPhotos(store, 0);
    return f_.Fit(geom, options, warm, max_steps);
  }

 private:
  SimdFitter f_;
};

}  // namespace

std::unique_ptr<FitBackend> CreateCpuSimdBackend(SimdIsa isa) { return std::make_unique<CpuSimdBackend>(isa); }

}  // namespace glint
