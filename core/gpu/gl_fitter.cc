#include "core/gpu/gl_fitter.h"

#include <epoxy/gl.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>

#include "core/fit/robust_fit.h"
#include "core/gpu/gl_program.h"
#include "core/gpu/shaders.h"
#include "core/util/error.h"
#include "core/util/parallel.h"

namespace glint::gpu {
namespace {

constexpr const char* kHeader = "#version 450 core\n";

unsigned Compile(const std::string& source, std::string* why) {
  return LinkProgram({{GL_COMPUTE_SHADER, source}}, "compute", why);
}

struct State {
  float theta[5];
  float cost, iterations, status;
};
static_assert(sizeof(State) == 32, "matches the shader's std430 State");

}  // namespace

void QuantizeToHalf(PhotoSamples* s) {
  for (auto& rgb : s->rgb)
    for (int c = 0; c < 3; ++c) rgb[c] = static_cast<float>(Eigen::half(rgb[c]));
}

void GlFitterOptions::Check() const { store.Check(); }

std::unique_ptr<GlFitter> GlFitter::Create(std::string* why, GlFitterOptions options) {
  options.Check();
  std::string local;
  std::string& w = why ? *why : local;
  std::unique_ptr<GlFitter> f(new GlFitter(options));
  f->context_ = GlContext::Create(&w);
  if (!f->context_) return nullptr;
  GLint64 max_block = 0;
  glGetInteger64v(GL_MAX_SHADER_STORAGE_BLOCK_SIZE, &max_block);
  f->max_block_bytes_ = max_block > 0 ? static_cast<std::size_t>(max_block) : 0;
  f->SetSampleBudgetBytes(options.gpu_sample_budget_bytes);

  const std::string phong = shaders::kShader_phong_glsl;
  f->fit_program_ = Compile(
      kHeader + phong + shaders::kShader_robust_loss_glsl + shaders::kShader_robust_fit_comp, &w);
  if (!f->fit_program_) return nullptr;
  f->phong_program_ = Compile(kHeader + phong + shaders::kShader_phong_eval_comp, &w);
  if (!f->phong_program_) return nullptr;
  GLuint bufs[4];
  glCreateBuffers(4, bufs);
  f->vertex_buffer_ = bufs[0];
  f->photo_buffer_ = bufs[1];
  f->sample_buffer_ = bufs[2];
  f->state_buffer_ = bufs[3];
  return f;
}

GlFitter::~GlFitter() {
  if (!context_) return;
  context_->MakeCurrent();
  const GLuint bufs[4] = {vertex_buffer_, photo_buffer_, sample_buffer_, state_buffer_};
  glDeleteBuffers(4, bufs);
  if (fit_program_) glDeleteProgram(fit_program_);
  if (phong_program_) glDeleteProgram(phong_program_);
}

void GlFitter::SetSampleBudgetBytes(std::size_t budget) {
  // The option, else half what the driver says is free, within the largest shader
  // storage block.
  if (budget == 0) {
    GLint free_kb[4] = {0, 0, 0, 0};
    if (epoxy_has_gl_extension("GL_NVX_gpu_memory_info"))
      glGetIntegerv(GL_GPU_MEMORY_INFO_CURRENT_AVAILABLE_VIDMEM_NVX, free_kb);
    else if (epoxy_has_gl_extension("GL_ATI_meminfo"))
      glGetIntegerv(GL_TEXTURE_FREE_MEMORY_ATI, free_kb);
    budget = free_kb[0] > 0 ? static_cast<std::size_t>(free_kb[0]) * 1024 / 2 : std::size_t{1} << 30;
  }
  if (max_block_bytes_ > 0) budget = std::min(budget, max_block_bytes_);
  budget_bytes_ = std::max<std::size_t>(budget, 64 * kBytesPerSample);
}

void GlFitter::SetGeometry(const VertexGeometry& geom) {
  num_vertices_ = geom.NumVertices();
  num_photos_ = 0;
  // Per vertex: normal, view and (for near lamps) position, each a vec4.
  has_positions_ = geom.position_world.size() == static_cast<std::size_t>(num_vertices_);
  std::vector<float> v(static_cast<std::size_t>(num_vertices_) * 12, 0.f);
  for (int i = 0; i < num_vertices_; ++i) {
    for (int k = 0; k < 3; ++k) {
      v[12 * i + k] = static_cast<float>(geom.normal_world[i][k]);
      v[12 * i + 4 + k] = static_cast<float>(geom.view_dir_world[i][k]);
      v[12 * i + 8 + k] = has_positions_ ? static_cast<float>(geom.position_world[i][k]) : 0.f;
    }
  }
  glNamedBufferData(vertex_buffer_, v.size() * sizeof(float), v.data(), GL_STATIC_DRAW);
  std::vector<State> st(num_vertices_);
  for (auto& s : st) {
    std::fill(s.theta, s.theta + 5, 0.f);
    s.cost = s.iterations = s.status = 0.f;
  }
  glNamedBufferData(state_buffer_, st.size() * sizeof(State), st.data(), GL_DYNAMIC_COPY);
  glNamedBufferData(sample_buffer_, kBytesPerSample, nullptr, GL_DYNAMIC_DRAW);
  sample_capacity_ = 0;
  resident_photos_ = 0;
  streamed_ = false;
  own_store_.Reset(num_vertices_);
  own_store_.SetVertexPositions(has_positions_ ? geom.position_world : std::vector<Eigen::Vector3d>{});
  store_ = &own_store_;
}

void GlFitter::AddPhotos(const std::vector<PhotoSamples>& photos, std::size_t first) {
  first = own_store_.AppendFrom(photos, first, store_ != &own_store_);  // back to the own store: it starts empty
  store_ = &own_store_;
  AddPhotos(own_store_, first);
}

int GlFitter::ChunkVertices() const {
  if (!streamed_) return num_vertices_;
  const std::size_t per_vertex = static_cast<std::size_t>(std::max(num_photos_, 1)) * kBytesPerSample;
  // A chunk is packed in host memory before its upload: at most 256 MiB of it.
  const std::size_t chunk_bytes = std::min(budget_bytes_, std::size_t{256} << 20);
  const std::size_t v = chunk_bytes / per_vertex / 64 * 64;  // whole workgroups (and store batches)
  return static_cast<int>(std::clamp<std::size_t>(v, 64, static_cast<std::size_t>(std::max(num_vertices_, 64))));
}

void GlFitter::Pack(int p, int v0, int v1, std::vector<simd::SampleBlock>* blocks, uint32_t* out) const {
  constexpr int W = simd::kSimdLanes;
  GLINT_CHECK(v0 % W == 0);
  const std::size_t b0 = v0 / W, b1 = (static_cast<std::size_t>(v1) + W - 1) / W;
  blocks->resize(b1 - b0);
  store_->ReadBlocks(p, b0, b1, blocks->data());
  ParallelFor(v1 - v0, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      const simd::SampleBlock& blk = (*blocks)[i / W];
      const int l = i % W;
      out[2 * i] = blk.r[l] | (static_cast<uint32_t>(blk.g[l]) << 16);
      out[2 * i + 1] = blk.b[l] | (static_cast<uint32_t>(blk.flags[l]) << 16);
    }
  }, 4096);
}

void GlFitter::AddPhotos(const SampleStore& store, std::size_t first) {
  GLINT_CHECK(store.NumVertices() == num_vertices_);
  if (&store != store_) first = 0;
  store_ = &store;
  const std::size_t n = static_cast<std::size_t>(num_vertices_);
  const std::size_t total = static_cast<std::size_t>(store.NumPhotos());
  // Photo table: all of them, small. Per photo: the light direction, S, and a near
  // lamp's position and reference distance (w = 0: a distant light).
  std::vector<float> pt(total * 12, 0.f);
  for (std::size_t p = 0; p < total; ++p) {
    const StoredPhotoInfo& info = store.Info(static_cast<int>(p));
    GLINT_CHECK_INPUT(!info.near_lamp || has_positions_,
                      "gl: photo '" << info.name << "' is lit by a near lamp, but the vertex geometry has no "
                                    << "positions to evaluate it at");
    for (int k = 0; k < 3; ++k) {
      pt[12 * p + k] = static_cast<float>(info.light_dir_world[k]);
      pt[12 * p + 4 + k] = static_cast<float>(info.light_rgb[k]);
      if (info.near_lamp) pt[12 * p + 8 + k] = static_cast<float>(info.near_lamp->position_world[k]);
    }
    if (info.near_lamp) pt[12 * p + 11] = static_cast<float>(info.near_lamp->reference_distance);
  }
  glNamedBufferData(photo_buffer_, std::max<std::size_t>(pt.size(), 12) * sizeof(float), pt.data(), GL_DYNAMIC_DRAW);
  num_photos_ = static_cast<int>(total);
  resident_photos_ = std::min(resident_photos_, static_cast<int>(first));
  const std::size_t need = total * n;
  if (need * kBytesPerSample > budget_bytes_) {
    // Streamed: every dispatch uploads its vertex chunks; no resident copy.
    if (!streamed_) glNamedBufferData(sample_buffer_, kBytesPerSample, nullptr, GL_DYNAMIC_DRAW);
    streamed_ = true;
    sample_capacity_ = 0;
    resident_photos_ = 0;
    return;
  }
  streamed_ = false;
  // Grow the resident store (capacity doubling within the budget, old content
  // copied on the GPU).
  if (need > sample_capacity_) {
    const std::size_t cap = std::max(need, std::min(sample_capacity_ * 2, budget_bytes_ / kBytesPerSample));
    GLuint grown;
    glCreateBuffers(1, &grown);
    glNamedBufferData(grown, cap * kBytesPerSample, nullptr, GL_DYNAMIC_DRAW);
    const std::size_t keep = static_cast<std::size_t>(resident_photos_) * n;
    if (keep > 0) glCopyNamedBufferSubData(sample_buffer_, grown, 0, 0, keep * kBytesPerSample);
    glDeleteBuffers(1, &sample_buffer_);
    sample_buffer_ = grown;
    sample_capacity_ = cap;
  }
  std::vector<uint32_t> packed(n * 2);
  std::vector<simd::SampleBlock> blocks;
  for (std::size_t p = static_cast<std::size_t>(resident_photos_); p < total; ++p) {
    Pack(static_cast<int>(p), 0, num_vertices_, &blocks, packed.data());
    glNamedBufferSubData(sample_buffer_, p * n * kBytesPerSample, n * kBytesPerSample, packed.data());
  }
  resident_photos_ = static_cast<int>(total);
}

double GlFitter::Dispatch(const FitOptions& o, bool warm, int max_iterations, int fixed_cycles) {
  glUseProgram(fit_program_);
  auto u = [&](const char* name) { return glGetUniformLocation(fit_program_, name); };
  glUniform1ui(u("num_vertices"), num_vertices_);
  glUniform1ui(u("num_photos"), num_photos_);
  glUniform1i(u("max_iterations"), max_iterations);
  glUniform1i(u("loss"), o.loss == RobustLoss::kNone ? 0 : o.loss == RobustLoss::kHuber ? 1 : 2);
  glUniform1f(u("loss_scale"), static_cast<float>(o.loss_scale));
  // Float cannot resolve relative cost changes below ~1e-6.
  glUniform1f(u("tolerance"), static_cast<float>(std::max(o.tolerance, 1e-6)));
  glUniform1f(u("cos_specular_cone"), static_cast<float>(std::cos(o.specular_cone_deg * M_PI / 180.0)));
  glUniform1f(u("init_shininess"), static_cast<float>(o.seed_initial_shininess));
  glUniform1i(u("use_warm"), warm ? 1 : 0);
  glUniform1i(u("fixed_cycles"), fixed_cycles);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, vertex_buffer_);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, photo_buffer_);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, sample_buffer_);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 3, state_buffer_);
  GLuint query;
  glGenQueries(1, &query);
  glBeginQuery(GL_TIME_ELAPSED, query);
  const GLint offset_loc = u("vertex_offset"), end_loc = u("vertex_end");
  const GLint first_loc = u("sample_first"), stride_loc = u("sample_stride");
  // Bounded dispatches, so no single one runs into a driver watchdog.
  auto dispatch = [&](int v0, int v1) {
    const int chunk = 64 * 2048;
    for (int first = v0; first < v1; first += chunk) {
      glUniform1ui(offset_loc, first);
      const int count = std::min(chunk, v1 - first);
      glUniform1ui(end_loc, first + count);
      glDispatchCompute((count + 63) / 64, 1, 1);
    }
  };
  if (!streamed_) {
    glUniform1ui(first_loc, 0);
    glUniform1ui(stride_loc, num_vertices_);
    dispatch(0, num_vertices_);
  } else {
    // Streamed: each vertex chunk's samples of every photo, uploaded then fitted.
    const int cv = ChunkVertices();
    const std::size_t chunk_samples = static_cast<std::size_t>(cv) * num_photos_;
    if (sample_capacity_ < chunk_samples) {
      glNamedBufferData(sample_buffer_, chunk_samples * kBytesPerSample, nullptr, GL_STREAM_DRAW);
      sample_capacity_ = chunk_samples;
    }
    std::vector<uint32_t> packed(chunk_samples * 2);
    std::vector<simd::SampleBlock> blocks;
    for (int v0 = 0; v0 < num_vertices_; v0 += cv) {
      const int v1 = std::min(v0 + cv, num_vertices_), count = v1 - v0;
      for (int p = 0; p < num_photos_; ++p) Pack(p, v0, v1, &blocks, packed.data() + 2 * static_cast<std::size_t>(p) * count);
      // Reusing the buffer: GL orders this upload after the previous chunk's reads.
      glNamedBufferSubData(sample_buffer_, 0, static_cast<std::size_t>(count) * num_photos_ * kBytesPerSample,
                           packed.data());
      glUniform1ui(first_loc, v0);
      glUniform1ui(stride_loc, count);
      dispatch(v0, v1);
    }
  }
  glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT | GL_BUFFER_UPDATE_BARRIER_BIT);
  glEndQuery(GL_TIME_ELAPSED);
  GLuint64 ns = 0;
  glGetQueryObjectui64v(query, GL_QUERY_RESULT, &ns);
  glDeleteQueries(1, &query);
  return ns * 1e-9;
}

double GlFitter::DispatchOnly(const FitOptions& o, bool warm, int max_iterations) {
  return Dispatch(o, warm, max_iterations);
}

std::vector<VertexModel> GlFitter::Fit(const VertexGeometry& geom, const std::vector<PhotoSamples>& samples,
                                       const FitOptions& o, bool warm, int max_iterations) {
  GLINT_CHECK(samples.size() == static_cast<std::size_t>(num_photos_));
  (void)samples;  // the store holds the same photos, quantised
  return Fit(geom, o, warm, max_iterations);
}

std::vector<VertexModel> GlFitter::Fit(const VertexGeometry& geom, const FitOptions& o, bool warm,
                                       int max_iterations) {
  last_dispatch_s_ = Dispatch(o, warm, max_iterations);
  std::vector<State> st(num_vertices_);
  glGetNamedBufferSubData(state_buffer_, 0, st.size() * sizeof(State), st.data());
  std::vector<VertexModel> out(num_vertices_, UndeterminedVertex());
  SampleSet(*store_).ForEachVertex(geom, nullptr, [&](std::size_t v, const std::vector<VertexSample>& vs) {
    VertexModel& m = out[v];
    m.fitted = true;
    if (!geom.visible[v]) return;
    RobustTheta t;
    for (int k = 0; k < 5; ++k) t[k] = st[v].theta[k];
    m.params = PhongFromRobustParams(t);
    m.cost = st[v].cost;
    m.iterations = static_cast<int>(st[v].iterations);
    m.converged = (static_cast<int>(st[v].status) & 1) != 0;
    FinishVertexModel(vs, o, true, &m);
  });
  return out;
}

void GlFitter::SetStates(const std::vector<VertexModel>& models) {
  std::vector<State> st(num_vertices_);
  for (int v = 0; v < num_vertices_; ++v) {
    const RobustTheta t = RobustParamsFromPhong(models[v].params);
    for (int k = 0; k < 5; ++k) st[v].theta[k] = static_cast<float>(t[k]);
    st[v].cost = 0;
    st[v].iterations = 0;
    st[v].status = 2;
  }
  glNamedBufferSubData(state_buffer_, 0, st.size() * sizeof(State), st.data());
}

double GlFitter::RunFixedCycles(const FitOptions& options, int cycles) {
  glFinish();
  const auto t0 = std::chrono::steady_clock::now();
  Dispatch(options, true, 0, cycles);
  glFinish();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::vector<float> GlFitter::EvalPhong(const std::vector<float>& inputs) {
  const std::size_t cases = inputs.size() / 6;
  GLuint bufs[2];
  glCreateBuffers(2, bufs);
  glNamedBufferData(bufs[0], std::max<std::size_t>(inputs.size(), 6) * sizeof(float), inputs.data(), GL_STATIC_DRAW);
  glNamedBufferData(bufs[1], std::max<std::size_t>(cases, 1) * sizeof(float), nullptr, GL_DYNAMIC_READ);
  glUseProgram(phong_program_);
  glUniform1ui(glGetUniformLocation(phong_program_, "num_cases"), static_cast<GLuint>(cases));
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, bufs[0]);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, bufs[1]);
  glDispatchCompute(static_cast<GLuint>((cases + 63) / 64), 1, 1);
  glMemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
  std::vector<float> out(cases);
  glGetNamedBufferSubData(bufs[1], 0, cases * sizeof(float), out.data());
  glDeleteBuffers(2, bufs);
  return out;
}

}  // namespace glint::gpu
