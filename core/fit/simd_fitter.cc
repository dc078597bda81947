#include "core/fit/simd_fitter.h"

#if defined(__x86_64__) || defined(__i386__)
#include <cpuid.h>
#endif

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <mutex>
#include <utility>

#include "core/fit/robust_fit.h"
#include "core/fit/samples.h"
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
  // F16C from CPUID leaf 1 (ECX bit 29): clang 14's __builtin_cpu_supports does not know "f16c".
  unsigned eax = 0, ebx = 0, ecx = 0, edx = 0;
  const bool f16c = __get_cpuid(1, &eax, &ebx, &ecx, &edx) && (ecx & bit_F16C);
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") && f16c;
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
// registers still take ~13% less CPU time per cycle than AVX2 (docs/performance.md, "Vectorised CPU path").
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
  update_kernel_ = isa == SimdIsa::kAvx512 ? &simd::avx512::UpdateBatches
                   : isa == SimdIsa::kAvx2 ? &simd::avx2::UpdateBatches
                                           : &simd::sse2::UpdateBatches;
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
  const bool positions = geom.position_world.size() == static_cast<std::size_t>(num_vertices_);
  for (int k = 0; k < 3; ++k) {
    position_[k].clear();
    if (positions) position_[k].assign(padded, 0.f);
  }
  for (int v = 0; positions && v < num_vertices_; ++v)
    for (int k = 0; k < 3; ++k) position_[k][v] = static_cast<float>(geom.position_world[v][k]);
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
  own_store_.SetVertexPositions(positions ? geom.position_world : std::vector<Eigen::Vector3d>{});
  store_ = &own_store_;
  light_dir_.clear();
  light_rgb_.clear();
  lamp_.clear();
  near_lamps_ = false;
  if (keep_lin_) KeepLinearisations();
}

void SimdFitter::AddPhotos(const std::vector<PhotoSamples>& photos, std::size_t first) {
  first = own_store_.AppendFrom(photos, first, store_ != &own_store_);  // back to the own store: it starts empty
  store_ = &own_store_;
  AddPhotos(own_store_, first);
}

void SimdFitter::AddPhotos(const SampleStore& store, std::size_t first) {
  GLINT_CHECK(store.NumVertices() == num_vertices_);
  if (&store != store_) {
    first = 0;
    for (auto& st : status_) st &= static_cast<uint8_t>(~4);  // linearisations over the other store's photos
  }
  store_ = &store;
  light_dir_.resize(3 * first);
  light_rgb_.resize(3 * first);
  lamp_.resize(4 * first);
  for (int p = static_cast<int>(first); p < store.NumPhotos(); ++p) {
    const StoredPhotoInfo& info = store.Info(p);
    for (int k = 0; k < 3; ++k) {
      light_dir_.push_back(static_cast<float>(info.light_dir_world[k]));
      light_rgb_.push_back(static_cast<float>(info.light_rgb[k]));
    }
    // A near lamp: evaluated per vertex at the geometry's positions.
    GLINT_CHECK_INPUT(!info.near_lamp || !position_[0].empty(),
                      "cpu-simd: photo '" << info.name << "' is lit by a near lamp, but the vertex geometry has no "
                                          << "positions to evaluate it at");
    for (int k = 0; k < 3; ++k)
      lamp_.push_back(info.near_lamp ? static_cast<float>(info.near_lamp->position_world[k]) : 0.f);
    lamp_.push_back(info.near_lamp ? static_cast<float>(info.near_lamp->reference_distance) : 0.f);
  }
  near_lamps_ = false;
  for (std::size_t p = 0; p < lamp_.size() / 4; ++p) near_lamps_ |= lamp_[4 * p + 3] > 0.f;
}

std::size_t SimdFitter::StoreBytes() const { return store_->NumPhotos() * store_->PhotoBytes(); }

simd::KernelArgs SimdFitter::BaseArgs(const FitOptions& o) {
  simd::KernelArgs a;
  a.num_photos = NumPhotos();
  a.light_dir = light_dir_.data();
  a.light_rgb = light_rgb_.data();
  a.lamp = near_lamps_ ? lamp_.data() : nullptr;
  for (int k = 0; k < 3; ++k) {
    a.normal[k] = normal_[k].data();
    a.view[k] = view_[k].data();
    a.position[k] = near_lamps_ ? position_[k].data() : nullptr;
  }
  a.fit_vertex = fit_vertex_.data();
  for (int k = 0; k < 5; ++k) a.state.theta[k] = theta_[k].data();
  a.state.cost = cost_.data();
  a.state.iterations = iterations_.data();
  a.state.status = status_.data();
  a.loss = o.loss == RobustLoss::kNone ? 0 : o.loss == RobustLoss::kHuber ? 1 : 2;
  a.loss_scale = static_cast<float>(o.loss_scale);
  a.cos_specular_cone = static_cast<float>(std::cos(o.specular_cone_deg * M_PI / 180.0));
  return a;
}

double SimdFitter::Run(const FitOptions& o, bool warm, int max_iterations, int fixed_cycles, bool minimize_only,
                       const uint8_t* refine, const simd::FinishArrays* finish,
                       const std::function<void(const StoreChunk&)>& per_chunk) {
  const double t0 = Now();
  if (num_batches_ == 0) return 0;
  GLINT_CHECK(store_->NumPhotos() == NumPhotos() && store_->NumBatches() == num_batches_);
  simd::KernelArgs a = BaseArgs(o);
  a.tolerance = static_cast<float>(std::max(o.tolerance, 1e-6));  // float cannot resolve less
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
    GLINT_CHECK(chunk.batch_begin % blocks_per_batch == 0 && (chunk.batch_end - chunk.batch_begin) % blocks_per_batch == 0);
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
    simd::LinearisedArrays lin;
    if (finish && !lin_ne_[0].empty()) {  // finished fits keep their linearisation
      lin = lin_;
      for (int k = 0; k < 17; ++k) lin.ne[k] += v0;
      for (int k = 0; k < 5; ++k) lin.theta[k] += v0;
      lin.cost += v0;
      lin.covered += v0;
      lin.absorbed += v0;
      c.lin = &lin;
    }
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
  GLINT_CHECK(samples.size() == static_cast<std::size_t>(NumPhotos()));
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
  GLINT_CHECK(samples.size() == static_cast<std::size_t>(NumPhotos()));
  (void)samples;  // the store holds the same photos, quantised
  FitInto(geom, o, warm, max_iterations, refine, model);
}

void SimdFitter::FitInto(const VertexGeometry& geom, const FitOptions& o, bool warm, int max_iterations,
                         const std::vector<uint8_t>* refine, std::vector<VertexModel>* model) {
  GLINT_CHECK(static_cast<int>(model->size()) == num_vertices_);
  std::vector<uint8_t> padded;
  if (refine) {
    GLINT_CHECK(static_cast<int>(refine->size()) == num_vertices_);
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
  last_compacted_ = 0;
  if (refine && sums && RunCompacted(o, warm, max_iterations, *refine)) {
    // The finishing as below, the samples (where needed) read from the store in RAM.
    std::mutex mu;
    std::vector<int> from_samples;
    ParallelFor(num_vertices_, [&](std::size_t b, std::size_t e) {
      std::vector<int> mine;
      FinishRange(geom, o, sums, false, nullptr, b, e, refine->data(), nullptr, model, &mine);
      std::lock_guard<std::mutex> lock(mu);
      from_samples.insert(from_samples.end(), mine.begin(), mine.end());
    }, 4096);
    std::sort(from_samples.begin(), from_samples.end());
    FinishFromSamples(geom, o, from_samples, model);
    return;
  }
  // The finishing runs per store chunk, while the chunk's samples are read.
  Run(o, warm, max_iterations, 0, false, refine ? padded.data() : nullptr, sums ? &finish_ : nullptr,
      [&](const StoreChunk& chunk) {
    const std::size_t v0 = chunk.batch_begin * simd::kSimdLanes;
    const std::size_t v1 = std::min<std::size_t>(chunk.batch_end * simd::kSimdLanes, num_vertices_);
    if (v1 <= v0) return;
    ParallelFor(v1 - v0, [&](std::size_t b, std::size_t e) {
      std::vector<int> from_samples;
      FinishRange(geom, o, sums, false, nullptr, v0 + b, v0 + e, refine ? refine->data() : nullptr, nullptr, model,
                  &from_samples);
      std::vector<VertexSample> vs;
      for (const int v : from_samples) {
        store_->GatherVertex(geom, chunk, v, &vs);
        FinishVertexModel(vs, o, (status_[v] & 2) != 0, &(*model)[v]);
      }
    }, 64);
  });
}

bool SimdFitter::RunCompacted(const FitOptions& o, bool warm, int max_iterations, const std::vector<uint8_t>& refine) {
  constexpr int W = simd::kSimdLanes;
  if (num_batches_ == 0) return false;
  std::vector<int> idx;
  std::size_t batches_touched = 0;
  for (std::size_t b = 0; b * lanes_ < static_cast<std::size_t>(num_vertices_); ++b) {
    bool any = false;
    for (std::size_t v = b * lanes_; v < std::min<std::size_t>((b + 1) * lanes_, num_vertices_); ++v)
      if (refine[v]) {
        idx.push_back(static_cast<int>(v));
        any = true;
      }
    batches_touched += any;
  }
  constexpr std::size_t kPad = simd::kMaxLanes;
  const std::size_t nc = idx.size(), padded = (nc + kPad - 1) / kPad * kPad;
  if (nc == 0 || 3 * padded > 2 * batches_touched * lanes_) return false;
  const int np = NumPhotos();
  std::vector<const simd::SampleBlock*> ram(np);
  for (int p = 0; p < np; ++p)
    if (!(ram[p] = store_->RamBlocks(p))) return false;
  // The compact copies: every array the kernel reads or writes, lane i = vertex idx[i]
  // (the padding lanes are not fitted and not refined).
  std::deque<std::vector<float>> fl;  // (a deque: the pointers below stay valid)
  std::deque<std::vector<int32_t>> in;
  std::deque<std::vector<uint8_t>> by;
  std::vector<std::pair<float*, std::vector<float>*>> fl_back;
  std::vector<std::pair<int32_t*, std::vector<int32_t>*>> in_back;
  std::vector<std::pair<uint8_t*, std::vector<uint8_t>*>> by_back;
  auto gather = [&](auto& pool, auto& back, auto* src, bool written) {
    auto& dst = pool.emplace_back(padded, 0);
    for (std::size_t i = 0; i < nc; ++i) dst[i] = src[idx[i]];
    if (written) back.emplace_back(src, &dst);
    return dst.data();
  };
  simd::KernelArgs a = BaseArgs(o);
  a.tolerance = static_cast<float>(std::max(o.tolerance, 1e-6));  // as Run
  a.init_shininess = static_cast<float>(o.seed_initial_shininess);
  a.max_iterations = max_iterations;
  a.warm = warm;
  a.two_pass = cycle_ == SimdCycle::kTwoPass;
  for (int k = 0; k < 3; ++k) {
    a.normal[k] = gather(fl, fl_back, normal_[k].data(), false);
    a.view[k] = gather(fl, fl_back, view_[k].data(), false);
    if (near_lamps_) a.position[k] = gather(fl, fl_back, position_[k].data(), false);
  }
  a.fit_vertex = gather(by, by_back, fit_vertex_.data(), false);
  for (int k = 0; k < 5; ++k) a.state.theta[k] = gather(fl, fl_back, theta_[k].data(), true);
  a.state.cost = gather(fl, fl_back, cost_.data(), true);
  a.state.iterations = gather(in, in_back, iterations_.data(), true);
  a.state.status = gather(by, by_back, status_.data(), true);
  std::vector<uint8_t>& run = by.emplace_back(padded, 0);
  std::fill(run.begin(), run.begin() + nc, 1);
  a.refine = run.data();
  simd::FinishArrays fin;
  for (int k = 0; k < 12; ++k) fin.h[k] = gather(fl, fl_back, finish_.h[k], true);
  fin.sum_psi2 = gather(fl, fl_back, finish_.sum_psi2, true);
  fin.sum_dpsi = gather(fl, fl_back, finish_.sum_dpsi, true);
  fin.sse = gather(fl, fl_back, finish_.sse, true);
  fin.median_abs_r = gather(fl, fl_back, finish_.median_abs_r, true);
  fin.num_usable = gather(in, in_back, finish_.num_usable, true);
  fin.num_specular = gather(in, in_back, finish_.num_specular, true);
  a.finish = &fin;
  simd::LinearisedArrays lin;
  if (!lin_ne_[0].empty()) {  // finished fits keep their linearisation (as Run)
    for (int k = 0; k < 17; ++k) lin.ne[k] = gather(fl, fl_back, lin_.ne[k], true);
    for (int k = 0; k < 5; ++k) lin.theta[k] = gather(fl, fl_back, lin_.theta[k], true);
    lin.cost = gather(fl, fl_back, lin_.cost, true);
    lin.covered = gather(in, in_back, lin_.covered, true);
    lin.absorbed = gather(by, by_back, lin_.absorbed, true);
    a.lin = &lin;
  }
  // The photos' samples of those vertices, lane by lane.
  std::vector<std::vector<simd::SampleBlock>> blocks(np);
  std::vector<const simd::SampleBlock*> photos(np);
  ParallelFor(np, [&](std::size_t p0, std::size_t p1) {
    for (std::size_t p = p0; p < p1; ++p) {
      blocks[p].assign(padded / W, simd::SampleBlock{});
      for (std::size_t i = 0; i < nc; ++i) {
        const simd::SampleBlock& from = ram[p][idx[i] / W];
        simd::SampleBlock& to = blocks[p][i / W];
        const int l = idx[i] % W, m = static_cast<int>(i % W);
        to.r[m] = from.r[l];
        to.g[m] = from.g[l];
        to.b[m] = from.b[l];
        to.flags[m] = from.flags[l];
      }
      photos[p] = blocks[p].data();
    }
  }, 1);
  a.photos = photos.data();
  const std::size_t scratch = simd::ScratchFloats(np);
  ParallelFor(padded / lanes_, [&](std::size_t b, std::size_t e) {
    std::vector<float> buf(scratch);
    simd::KernelArgs local = a;
    local.scratch = buf.data();
    kernel_(local, b, e);
  }, 128 / lanes_);
  auto scatter = [&](auto& back) {
    for (auto& [dst, src] : back)
      for (std::size_t i = 0; i < nc; ++i) dst[idx[i]] = (*src)[i];
  };
  scatter(fl_back);
  scatter(in_back);
  scatter(by_back);
  last_compacted_ = nc;
  return true;
}

SimdFitter::FinishStep SimdFitter::FinishStart(const VertexGeometry& geom, const FitOptions& o, int v, bool sums,
                                               bool provisional, VertexModel* out, Eigen::Matrix<double, 5, 5>* h,
                                               double* sigma2) const {
  VertexModel& m = *out;
  m = UndeterminedVertex();
  m.fitted = true;
  if (!geom.visible[v] || !fit_vertex_[v]) return FinishStep::kDone;
  RobustTheta t;
  for (int k = 0; k < 5; ++k) t[k] = provisional ? prov_theta_[k][v] : theta_[k][v];
  m.params = PhongFromRobustParams(t);
  m.cost = cost_[v];
  m.iterations = iterations_[v];
  m.converged = (status_[v] & 1) != 0;
  const int nres = 3 * (sums ? fin_usable_[v] : 0);
  // Too few residuals for the noise estimate: FinishVertexModel takes the prior noise
  // and J^T W J at theta, which the held linearisation is (at theta_lin, where v was
  // just moved by the linearised update).
  const bool few = nres - 5 < 3;
  const bool ne_at_theta = !lin_ne_[0].empty() && (status_[v] & 4) != 0;
  if (!sums || (few && !ne_at_theta)) return FinishStep::kSamples;
  // FinishVertexModel's steps on the kernel's sums (vertex_model.h).
  m.num_usable = fin_usable_[v];
  m.num_specular = fin_specular_[v];
  const std::vector<float>* packed = few ? lin_ne_ : fin_h_;
  h->setZero();
  for (int c = 0; c < 3; ++c) {
    (*h)(c, c) = packed[c][v];
    (*h)(c, 3) = (*h)(3, c) = packed[3 + c][v];
    (*h)(c, 4) = (*h)(4, c) = packed[6 + c][v];
  }
  (*h)(3, 3) = packed[9][v];
  (*h)(3, 4) = (*h)(4, 3) = packed[10][v];
  (*h)(4, 4) = packed[11][v];
  *sigma2 = few ? o.noise_sigma_prior * o.noise_sigma_prior
                : RobustNoiseVariance(o, nres, fin_psi2_[v], fin_dpsi_[v], fin_median_[v]);
  return FinishStep::kSigmas;
}

SimdFitter::FinishStep SimdFitter::FinishEnd(const FitOptions& o, int v, bool linearised, bool provisional,
                                             const Eigen::Matrix<double, 5, 1>& var, double sigma2,
                                             VertexModel* out) const {
  VertexModel& m = *out;
  SetParameterSigmasFromVariances(var, sigma2, &m);
  const bool zero_insignificant_ks = (status_[v] & 2) != 0;
  const bool ks_present = m.params.ks > o.ks_significance * m.ks_sigma;
  GLINT_CHECK(!provisional || (linearised && zero_insignificant_ks));
  // The lobe goes: the albedo is re-solved from the samples; after a linearised update
  // by one IRLS step on its linearisation instead (the model is linear in the albedo
  // and ks: with ks = 0, a_c = sum w j_a r / sum w j_a^2 = a_lin + (g_c + ks_lin h_c3) / h_cc
  // in the normal equations at theta_lin), as the verified refit will. (A provisional
  // step's albedo is re-solved even where its ks is 0: the bounds held it back.)
  if (!ks_present && zero_insignificant_ks && (m.params.ks != 0 || provisional)) {
    if (!linearised) return FinishStep::kSamples;
    Eigen::Vector3d albedo;
    for (int c = 0; c < 3; ++c) {
      const double hcc = lin_ne_[c][v], g = lin_ne_[12 + c][v] + lin_theta_[3][v] * lin_ne_[3 + c][v];
      albedo[c] = hcc > 0 ? std::max(0.0, lin_theta_[c][v] + g / hcc) : 0.0;
    }
    m.params = PhongParams::FromAlbedo(albedo, 0.0, kMinShininess);
  }
  if (!ks_present && (m.params.ks == 0 || zero_insignificant_ks)) {
    m.params.shininess = kMinShininess;
    m.log_shininess_sigma = VertexModel{}.log_shininess_sigma;  // the cap
  }
  const int nres = 3 * m.num_usable;
  m.rms = nres > 0 ? std::sqrt(static_cast<double>(fin_sse_[v]) / nres) : 0.0;
  ClassifyVertexModel(o, ks_present, &m);
  return FinishStep::kDone;
}

void SimdFitter::FinishRange(const VertexGeometry& geom, const FitOptions& o, bool sums, bool linearised,
                             const uint8_t* provisional, std::size_t begin, std::size_t end, const uint8_t* refine,
                             const uint8_t* skip, std::vector<VertexModel>* model,
                             std::vector<int>* from_samples) const {
  // In groups, so that the variances of a group are computed together.
  constexpr int kGroup = 32;
  int group[kGroup], n = 0;
  Eigen::Matrix<double, 5, 5> h[kGroup];
  Eigen::Matrix<double, 5, 1> var[kGroup];
  double sigma2[kGroup];
  auto flush = [&] {
    ParameterVariancesBatch(h, n, var);
    for (int i = 0; i < n; ++i) {
      const int v = group[i];
      if (FinishEnd(o, v, linearised, provisional && provisional[v], var[i], sigma2[i], &(*model)[v]) ==
          FinishStep::kSamples)
        from_samples->push_back(v);
    }
    n = 0;
  };
  for (std::size_t v = begin; v < end; ++v) {
    if ((refine && !refine[v]) || (skip && skip[v])) continue;
    const FinishStep step = FinishStart(geom, o, static_cast<int>(v), sums, provisional && provisional[v],
                                        &(*model)[v], &h[n], &sigma2[n]);
    if (step == FinishStep::kSamples) from_samples->push_back(static_cast<int>(v));
    if (step != FinishStep::kSigmas) continue;
    group[n++] = static_cast<int>(v);
    if (n == kGroup) flush();
  }
  if (n > 0) flush();
}

void SimdFitter::FinishFromSamples(const VertexGeometry& geom, const FitOptions& o, const std::vector<int>& vertices,
                                   std::vector<VertexModel>* model) const {
  if (vertices.empty()) return;
  SampleSet(*store_).ForEachVertex(geom, &vertices, [&](std::size_t i, const std::vector<VertexSample>& vs) {
    const int v = vertices[i];
    FinishVertexModel(vs, o, (status_[v] & 2) != 0, &(*model)[v]);
  });
}

void SimdFitter::KeepLinearisations() {
  keep_lin_ = true;
  const std::size_t padded_n = theta_[0].size();
  for (int k = 0; k < 17; ++k) {
    lin_ne_[k].assign(padded_n, 0.f);
    lin_.ne[k] = lin_ne_[k].data();
  }
  for (int k = 0; k < 5; ++k) {
    lin_theta_[k].assign(padded_n, 0.f);
    lin_.theta[k] = lin_theta_[k].data();
  }
  lin_cost_.assign(padded_n, 0.f);
  lin_covered_.assign(padded_n, 0);
  lin_absorbed_.assign(padded_n, 0);
  lin_.cost = lin_cost_.data();
  lin_.covered = lin_covered_.data();
  lin_.absorbed = lin_absorbed_.data();
  for (auto& st : status_) st &= static_cast<uint8_t>(~4);
}

void SimdFitter::UpdateLinearised(const VertexGeometry& geom, const FitOptions& o, const LinearisedUpdateOptions& lin,
                                  const std::vector<uint8_t>& refine, std::vector<uint8_t>* verify,
                                  std::vector<VertexModel>* model) {
  GLINT_CHECK(static_cast<int>(refine.size()) == num_vertices_ && static_cast<int>(model->size()) == num_vertices_);
  lin.Check();
  verify->assign(num_vertices_, 0);
  const bool supported = cycle_ == SimdCycle::kFused && finish_mode_ == SimdFinish::kFloatSums &&
                         fin_psi2_.size() == theta_[0].size() && num_batches_ > 0;
  const std::size_t padded_n = theta_[0].size();
  if (lin_ne_[0].size() != padded_n) KeepLinearisations();  // first use: no vertex has one yet
  if (!supported) {
    *verify = refine;
    return;
  }
  // The photos the update reads: from the oldest linearisation among the vertices it
  // may update (at most lin.max_photos back); spilled ones are read once, whole.
  const int np = NumPhotos();
  int p_begin = np;
  for (int v = 0; v < num_vertices_; ++v)
    if (refine[v] && (status_[v] & 4) && np - lin_covered_[v] + lin_absorbed_[v] <= lin.max_photos)
      p_begin = std::min(p_begin, lin_covered_[v]);
  std::vector<const simd::SampleBlock*> photos(np, nullptr);
  std::vector<std::vector<simd::SampleBlock>> read;
  for (int p = p_begin; p < np; ++p) {
    photos[p] = store_->RamBlocks(p);
    if (photos[p]) continue;
    read.emplace_back(num_batches_);
    store_->ReadBlocks(p, 0, num_batches_, read.back().data());  // throws before any state changes
    photos[p] = read.back().data();
  }
  std::vector<uint8_t> padded_refine(padded_n, 0), padded_verify(padded_n, 0);
  std::copy(refine.begin(), refine.end(), padded_refine.begin());
  simd::KernelArgs a = BaseArgs(o);
  a.photos = photos.data();
  a.refine = padded_refine.data();
  a.finish = &finish_;
  a.lin = &lin_;
  a.lin_max_photos = lin.max_photos;
  a.lin_max_step = static_cast<float>(lin.max_step);
  a.lin_max_log_shininess_step = static_cast<float>(lin.max_log_shininess_step);
  a.verify = padded_verify.data();
  std::vector<uint8_t> provisional;
  if (lin.past_bounds == PastBoundsStep::kProvisional) {
    provisional.assign(padded_n, 0);
    a.provisional = provisional.data();
    for (int k = 0; k < 5; ++k) {
      if (prov_theta_[k].size() != padded_n) prov_theta_[k].assign(padded_n, 0.f);
      a.provisional_theta[k] = prov_theta_[k].data();
    }
  }
  const std::size_t scratch = simd::ScratchFloats(np);
  const std::size_t blocks_per_batch = static_cast<std::size_t>(lanes_ / simd::kSimdLanes);
  // Each thread finishes the vertices of the batches it just updated, 256 vertices at a
  // time (their sums and state are still in cache): from the sums, or marked for their
  // samples (too few residuals).
  std::vector<uint8_t> needs(num_vertices_, 0);
  const std::size_t finish_batches = std::max<std::size_t>(1, 256 / lanes_);
  ParallelFor(num_batches_ / blocks_per_batch, [&](std::size_t b, std::size_t e) {
    std::vector<float> buf(scratch);
    simd::KernelArgs local = a;
    local.scratch = buf.data();
    std::vector<int> mine;
    for (std::size_t s = b; s < e; s += finish_batches) {
      const std::size_t s_end = std::min(e, s + finish_batches);
      update_kernel_(local, s, s_end);
      FinishRange(geom, o, true, true, a.provisional, s * lanes_, std::min<std::size_t>(s_end * lanes_, num_vertices_),
                  refine.data(), padded_verify.data(), model, &mine);
    }
    for (const int v : mine) needs[v] = 1;
  }, 256 / lanes_);
  std::copy(padded_verify.begin(), padded_verify.begin() + num_vertices_, verify->begin());
  std::vector<int> from_samples;
  for (int v = 0; v < num_vertices_; ++v)
    if (needs[v]) from_samples.push_back(v);
  FinishFromSamples(geom, o, from_samples, model);
}

void SimdFitter::SetStates(const std::vector<VertexModel>& models) {
  GLINT_CHECK(static_cast<int>(models.size()) == num_vertices_);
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
  bool FitsSubsets() const override { return true; }
  void KeepLinearisations() override { f_.KeepLinearisations(); }
  bool UpdateLinearised(const VertexGeometry& geom, const SampleStore& store, const FitOptions& options,
                        const LinearisedUpdateOptions& lin, const std::vector<uint8_t>& refine,
                        std::vector<uint8_t>* verify, std::vector<VertexModel>* model) override {
    if (&store != &f_.Store()) f_.AddPhotos(store, 0);
    f_.UpdateLinearised(geom, options, lin, refine, verify, model);
    return true;
  }

 private:
  SimdFitter f_;
};

}  // namespace

std::unique_ptr<FitBackend> CreateCpuSimdBackend(SimdIsa isa) { return std::make_unique<CpuSimdBackend>(isa); }

}  // namespace glint
