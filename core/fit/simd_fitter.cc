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

bool SimdFitter::CpuHasAvx512() {
#if defined(__x86_64__) || defined(__i386__)
  return CpuHasAvx2() && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
         __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl");
#else
  return false;
#endif
}

// AVX-512 where the CPU has it: on Zen 4 (512-bit ops double-pumped) its 16 lanes and 32
// registers still take ~13% less CPU time per cycle than AVX2 (README "Throughput").
SimdIsa SimdFitter::AutoIsa() {
  return CpuHasAvx512() ? SimdIsa::kAvx512 : CpuHasAvx2() ? SimdIsa::kAvx2 : SimdIsa::kSse2;
}

const char* SimdFitter::IsaName() const {
  return isa_ == SimdIsa::kAvx512 ? "avx512" : isa_ == SimdIsa::kAvx2 ? "avx2+fma" : "sse2";
}

SimdFitter::SimdFitter(SimdIsa isa, SimdCycle cycle, SampleStoreOptions store)
    : cycle_(cycle), own_store_(std::move(store)) {
  if (isa == SimdIsa::kAuto) isa = AutoIsa();
  GLINT_CHECK_INPUT(isa != SimdIsa::kAvx2 || CpuHasAvx2(), "cpu-simd: this CPU has no AVX2+FMA+F16C");
  GLINT_CHECK_INPUT(isa != SimdIsa::kAvx512 || CpuHasAvx512(), "cpu-simd: this CPU has no AVX-512 F/BW/DQ/VL");
  isa_ = isa;
  kernel_ = isa == SimdIsa::kAvx512 ? &simd::avx512::FitBatches
            : isa == SimdIsa::kAvx2 ? &simd::avx2::FitBatches
                                    : &simd::sse2::FitBatches;
  lanes_ = isa == SimdIsa::kAvx512 ? simd::kAvx512Lanes : isa == SimdIsa::kAvx2 ? simd::kAvx2Lanes : simd::kSse2Lanes;
}

void SimdFitter::SetGeometry(const VertexGeometry& geom) {
  constexpr int W = simd::kSimdLanes;
  num_vertices_ = geom.NumVertices();
  // Store blocks of W vertices; padded to kMaxLanes so that every kernel's batches tile it.
  constexpr std::size_t kPad = simd::kMaxLanes;
  num_batches_ = (static_cast<std::size_t>(num_vertices_) + kPad - 1) / kPad * (kPad / W);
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
                       const uint8_t* refine, const simd::FinishArrays* finish,
                       const std::function<void(const StoreChunk&)>& per_chunk) {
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
  a.two_pass = cycle_ == SimdCycle::kTwoPass;
  const std::size_t scratch = simd::ScratchFloats(a.num_photos);
  const std::size_t blocks_per_batch = static_cast<std::size_t>(lanes_ / simd::kSimdLanes);
  // The store in chunks of blocks (one chunk when nothing is spilled; chunks start on
  // a kMaxLanes boundary, so every kernel's batches tile them); the kernel sees a
  // chunk as batches 0.. of arrays offset to its first vertex.
  store_->ForEachChunk(0, num_batches_, [&](const StoreChunk& chunk) {
    const std::size_t v0 = chunk.batch_begin * simd::kSimdLanes;
    assert(chunk.batch_begin % blocks_per_batch == 0 && (chunk.batch_end - chunk.batch_begin) % blocks_per_batch == 0);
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
    c.refine = refine ? refine + v0 : nullptr;
    simd::FinishArrays fin;
    if (finish) {
      fin = *finish;
      for (int k = 0; k < 12; ++k) fin.h[k] += v0;
      fin.sum_psi2 += v0;
      fin.sum_dpsi += v0;
      fin.sse += v0;
      fin.median_abs_r += v0;
      fin.num_usable += v0;
      fin.num_specular += v0;
      c.finish = &fin;
    }
    const std::size_t kernel_batches = (chunk.batch_end - chunk.batch_begin) / blocks_per_batch;
    // Small chunks: batches differ in cost (LM lanes run until their last lane is done).
    ParallelFor(kernel_batches, [&](std::size_t b, std::size_t e) {
      std::vector<float> buf(scratch);
      simd::KernelArgs local = c;
      local.scratch = buf.data();
      kernel_(local, b, e);
    }, 128 / lanes_);
    if (per_chunk) per_chunk(chunk);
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
  FitInto(geom, o, warm, max_iterations, nullptr, &out);
  return out;
}

void SimdFitter::FitInto(const VertexGeometry& geom, const std::vector<PhotoSamples>& samples, const FitOptions& o,
                         bool warm, int max_iterations, const std::vector<uint8_t>* refine,
                         std::vector<VertexModel>* model) {
  assert(samples.size() == static_cast<std::size_t>(NumPhotos()));
  (void)samples;  // the store holds the same photos, quantised
  FitInto(geom, o, warm, max_iterations, refine, model);
}

void SimdFitter::FitInto(const VertexGeometry& geom, const FitOptions& o, bool warm, int max_iterations,
                         const std::vector<uint8_t>* refine, std::vector<VertexModel>* model) {
  assert(static_cast<int>(model->size()) == num_vertices_);
  std::vector<uint8_t> padded;
  if (refine) {
    assert(static_cast<int>(refine->size()) == num_vertices_);
    padded.assign(theta_[0].size(), 0);
    std::copy(refine->begin(), refine->end(), padded.begin());
  }
  const bool sums = finish_mode_ == SimdFinish::kFloatSums;
  if (sums && fin_psi2_.size() != theta_[0].size()) {
    const std::size_t n = theta_[0].size();
    for (int k = 0; k < 12; ++k) {
      fin_h_[k].assign(n, 0.f);
      finish_.h[k] = fin_h_[k].data();
    }
    for (auto* v : {&fin_psi2_, &fin_dpsi_, &fin_sse_, &fin_median_}) v->assign(n, 0.f);
    fin_usable_.assign(n, 0);
    fin_specular_.assign(n, 0);
    finish_.sum_psi2 = fin_psi2_.data();
    finish_.sum_dpsi = fin_dpsi_.data();
    finish_.sse = fin_sse_.data();
    finish_.median_abs_r = fin_median_.data();
    finish_.num_usable = fin_usable_.data();
    finish_.num_specular = fin_specular_.data();
  }
  // The finishing runs per store chunk, while the chunk's samples are read.
  Run(o, warm, max_iterations, 0, false, refine ? padded.data() : nullptr, sums ? &finish_ : nullptr,
      [&](const StoreChunk& chunk) {
    const std::size_t v0 = chunk.batch_begin * simd::kSimdLanes;
    const std::size_t v1 = std::min<std::size_t>(chunk.batch_end * simd::kSimdLanes, num_vertices_);
    if (v1 <= v0) return;
    ParallelFor(v1 - v0, [&](std::size_t b, std::size_t e) {
      std::vector<VertexSample> vs;
      for (std::size_t v = v0 + b; v < v0 + e; ++v) {
        if (refine && !(*refine)[v]) continue;
        VertexModel& m = (*model)[v];
        m = UndeterminedVertex();
        m.fitted = true;
        if (!geom.visible[v] || !fit_vertex_[v]) continue;
        RobustTheta t;
        for (int k = 0; k < 5; ++k) t[k] = theta_[k][v];
        m.params = PhongFromRobustParams(t);
        m.cost = cost_[v];
        m.iterations = iterations_[v];
        m.converged = (status_[v] & 1) != 0;
        const bool zero_insignificant_ks = (status_[v] & 2) != 0;
        const int nres = 3 * (sums ? fin_usable_[v] : 0);
        if (sums && nres - 5 >= 3) {
          // FinishVertexModel's steps on the kernel's sums (vertex_model.h).
          m.num_usable = fin_usable_[v];
          m.num_specular = fin_specular_[v];
          Eigen::Matrix<double, 5, 5> h = Eigen::Matrix<double, 5, 5>::Zero();
          for (int c = 0; c < 3; ++c) {
            h(c, c) = fin_h_[c][v];
            h(c, 3) = h(3, c) = fin_h_[3 + c][v];
            h(c, 4) = h(4, c) = fin_h_[6 + c][v];
          }
          h(3, 3) = fin_h_[9][v];
          h(3, 4) = h(4, 3) = fin_h_[10][v];
          h(4, 4) = fin_h_[11][v];
          const double sigma2 = RobustNoiseVariance(o, nres, fin_psi2_[v], fin_dpsi_[v], fin_median_[v]);
          SetParameterSigmas(h, sigma2, true, &m);
          const bool ks_present = m.params.ks > o.ks_significance * m.ks_sigma;
          if (!(ks_present || !zero_insignificant_ks || m.params.ks == 0)) {
            // The lobe goes: the albedo is re-solved from the samples.
            store_->GatherVertex(geom, chunk, static_cast<int>(v), &vs);
            FinishVertexModel(vs, o, zero_insignificant_ks, &m);
            continue;
          }
          if (!ks_present && (m.params.ks == 0 || zero_insignificant_ks)) {
            m.params.shininess = kMinShininess;
            m.log_shininess_sigma = VertexModel{}.log_shininess_sigma;  // the cap
          }
          m.rms = std::sqrt(static_cast<double>(fin_sse_[v]) / nres);
          ClassifyVertexModel(o, ks_present, &m);
          continue;
        }
        store_->GatherVertex(geom, chunk, static_cast<int>(v), &vs);
        FinishVertexModel(vs, o, zero_insignificant_ks, &m);
      }
    }, 64);
  });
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
  void FitSubset(const VertexGeometry& geom, const SampleStore& store, const FitOptions& options, bool warm,
                 int max_steps, const std::vector<uint8_t>& refine, std::vector<VertexModel>* model) override {
    if (&store != &f_.Store()) f_.AddPhotos(store, 0);
    f_.FitInto(geom, options, warm, max_steps, &refine, model);
  }

 private:
  SimdFitter f_;
};

}  // namespace

std::unique_ptr<FitBackend> CreateCpuSimdBackend(SimdIsa isa) { return std::make_unique<CpuSimdBackend>(isa); }

}  // namespace glint
