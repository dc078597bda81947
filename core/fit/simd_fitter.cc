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

uint16_t HalfBits(float v) { return Eigen::numext::bit_cast<uint16_t>(Eigen::half(v)); }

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

SimdFitter::SimdFitter(SimdIsa isa, SimdCycle cycle) : cycle_(cycle) {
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
  store_.clear();
  light_dir_.clear();
  light_rgb_.clear();
}

void SimdFitter::AddPhotos(const std::vector<PhotoSamples>& photos, std::size_t first) {
  constexpr int W = simd::kSimdLanes;
  assert(first == static_cast<std::size_t>(NumPhotos()));
  for (std::size_t p = first; p < photos.size(); ++p) {
    const PhotoSamples& ps = photos[p];
    assert(static_cast<int>(ps.rgb.size()) == num_vertices_ && ps.flags.size() == ps.rgb.size());
    for (int k = 0; k < 3; ++k) {
      light_dir_.push_back(static_cast<float>(ps.light_dir_world[k]));
      light_rgb_.push_back(static_cast<float>(ps.light_rgb[k]));
    }
    std::vector<simd::SampleBlock> blocks(num_batches_);
    ParallelFor(num_batches_, [&](std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) {
        simd::SampleBlock& blk = blocks[i];
        for (int l = 0; l < W; ++l) {
          const std::size_t v = i * W + l;
          if (v < static_cast<std::size_t>(num_vertices_)) {
            const Eigen::Vector3f& c = ps.rgb[v];
            const bool finite = c.allFinite();
            blk.r[l] = HalfBits(finite ? c.x() : 0.f);
            blk.g[l] = HalfBits(finite ? c.y() : 0.f);
            blk.b[l] = HalfBits(finite ? c.z() : 0.f);
            blk.flags[l] = static_cast<uint16_t>(ps.flags[v] | (finite ? 0 : kSampleBadPixel));
          } else {
            blk.r[l] = blk.g[l] = blk.b[l] = 0;
            blk.flags[l] = kSampleHidden;
          }
        }
      }
    }, 64);
    store_.push_back(std::move(blocks));
  }
}

std::size_t SimdFitter::StoreBytes() const { return store_.size() * num_batches_ * sizeof(simd::SampleBlock); }

double SimdFitter::Run(const FitOptions& o, bool warm, int max_iterations, int fixed_cycles, bool minimize_only,
                       const uint8_t* refine, const simd::FinishArrays* finish) {
  const double t0 = Now();
  if (num_batches_ == 0) return 0;
  std::vector<const simd::SampleBlock*> photo_ptrs(store_.size());
  for (std::size_t p = 0; p < store_.size(); ++p) photo_ptrs[p] = store_[p].data();
  simd::KernelArgs a;
  a.num_photos = NumPhotos();
  a.light_dir = light_dir_.data();
  a.light_rgb = light_rgb_.data();
  a.photos = photo_ptrs.data();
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
  a.refine = refine;
  a.finish = finish;
  const std::size_t scratch = simd::ScratchFloats(a.num_photos);
  const std::size_t kernel_batches = num_batches_ * simd::kSimdLanes / lanes_;
  // Small chunks: batches differ in cost (LM lanes run until their last lane is done).
  ParallelFor(kernel_batches, [&](std::size_t b, std::size_t e) {
    std::vector<float> buf(scratch);
    simd::KernelArgs local = a;
    local.scratch = buf.data();
    kernel_(local, b, e);
  }, 128 / lanes_);
  return Now() - t0;
}

double SimdFitter::RunKernel(const FitOptions& o, bool warm, int max_iterations) {
  return Run(o, warm, max_iterations, 0, false);
}

double SimdFitter::RunMinimizer(const FitOptions& o, int max_iterations) { return Run(o, true, max_iterations, 0, true); }

std::vector<VertexModel> SimdFitter::Fit(const VertexGeometry& geom, const std::vector<PhotoSamples>& samples,
                                         const FitOptions& o, bool warm, int max_iterations) {
  std::vector<VertexModel> out(num_vertices_, UndeterminedVertex());
  FitInto(geom, samples, o, warm, max_iterations, nullptr, &out);
  return out;
}

void SimdFitter::FitInto(const VertexGeometry& geom, const std::vector<PhotoSamples>& samples, const FitOptions& o,
                         bool warm, int max_iterations, const std::vector<uint8_t>* refine,
                         std::vector<VertexModel>* model) {
  assert(samples.size() == static_cast<std::size_t>(NumPhotos()));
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
  Run(o, warm, max_iterations, 0, false, refine ? padded.data() : nullptr, sums ? &finish_ : nullptr);
  ParallelFor(num_vertices_, [&](std::size_t b, std::size_t e) {
    std::vector<VertexSample> vs;
    for (std::size_t v = b; v < e; ++v) {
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
          GatherVertexSamples(geom, samples, static_cast<int>(v), &vs);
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
      GatherVertexSamples(geom, samples, static_cast<int>(v), &vs);
      FinishVertexModel(vs, o, zero_insignificant_ks, &m);
    }
  }, 64);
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
  void PrepareSamples(PhotoSamples* s) const override { QuantizeSamplesToHalf(s); }
  void SetGeometry(const VertexGeometry& geom) override { f_.SetGeometry(geom); }
  void AddPhotos(const std::vector<PhotoSamples>& photos, std::size_t first) override { f_.AddPhotos(photos, first); }
  std::vector<VertexModel> Fit(const VertexGeometry& geom, const std::vector<PhotoSamples>& photos,
                               const FitOptions& options, bool warm, int max_steps) override {
    return f_.Fit(geom, photos, options, warm, max_steps);
  }
  void FitSubset(const VertexGeometry& geom, const std::vector<PhotoSamples>& photos, const FitOptions& options,
                 bool warm, int max_steps, const std::vector<uint8_t>& refine,
                 std::vector<VertexModel>* model) override {
    f_.FitInto(geom, photos, options, warm, max_steps, &refine, model);
  }

 private:
  SimdFitter f_;
};

}  // namespace

std::unique_ptr<FitBackend> CreateCpuSimdBackend(SimdIsa isa) { return std::make_unique<CpuSimdBackend>(isa); }

}  // namespace glint
