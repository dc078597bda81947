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

SimdFitter::SimdFitter(SimdIsa isa) {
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

double SimdFitter::Run(const FitOptions& o, bool warm, int max_iterations, int fixed_cycles, bool minimize_only) {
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
  const std::size_t scratch = simd::ScratchFloats(a.num_photos);
  // Small chunks: batches differ in cost (LM lanes run until their last lane is done).
  ParallelFor(num_batches_, [&](std::size_t b, std::size_t e) {
    std::vector<float> buf(scratch);
    simd::KernelArgs local = a;
    local.scratch = buf.data();
    kernel_(local, b, e);
  }, 16);
  return Now() - t0;
}

double SimdFitter::RunKernel(const FitOptions& o, bool warm, int max_iterations) {
  return Run(o, warm, max_iterations, 0, false);
}

double SimdFitter::RunMinimizer(const FitOptions& o, int max_iterations) { return Run(o, true, max_iterations, 0, true); }

std::vector<VertexModel> SimdFitter::Fit(const VertexGeometry& geom, const std::vector<PhotoSamples>& samples,
                                         const FitOptions& o, bool warm, int max_iterations) {
  assert(samples.size() == static_cast<std::size_t>(NumPhotos()));
  Run(o, warm, max_iterations, 0, false);
  std::vector<VertexModel> out(num_vertices_, UndeterminedVertex());
  ParallelFor(num_vertices_, [&](std::size_t b, std::size_t e) {
    std::vector<VertexSample> vs;
    for (std::size_t v = b; v < e; ++v) {
      VertexModel& m = out[v];
      m.fitted = true;
      if (!geom.visible[v] || !fit_vertex_[v]) continue;
      GatherVertexSamples(geom, samples, static_cast<int>(v), &vs);
      RobustTheta t;
      for (int k = 0; k < 5; ++k) t[k] = theta_[k][v];
      m.params = PhongFromRobustParams(t);
      m.cost = cost_[v];
      m.iterations = iterations_[v];
      m.converged = (status_[v] & 1) != 0;
      FinishVertexModel(vs, o, (status_[v] & 2) != 0, &m);
    }
  }, 64);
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
  void PrepareSamples(PhotoSamples* s) const override { QuantizeSamplesToHalf(s); }
  void SetGeometry(const VertexGeometry& geom) override { f_.SetGeometry(geom); }
  void AddPhotos(const std::vector<PhotoSamples>& photos, std::size_t first) override { f_.AddPhotos(photos, first); }
  std::vector<VertexModel> Fit(const VertexGeometry& geom, const std::vector<PhotoSamples>& photos,
                               const FitOptions& options, bool warm, int max_steps) override {
    return f_.Fit(geom, photos, options, warm, max_steps);
  }

 private:
  SimdFitter f_;
};

}  // namespace

std::unique_ptr<FitBackend> CreateCpuSimdBackend(SimdIsa isa) { return std::make_unique<CpuSimdBackend>(isa); }

}  // namespace glint
