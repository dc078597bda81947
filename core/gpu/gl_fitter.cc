#include "core/gpu/gl_fitter.h"

#include <epoxy/gl.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>

#include "core/fit/robust_fit.h"
#include "core/gpu/gl_program.h"
#include "core/gpu/shaders.h"
#include "core/util/parallel.h"

namespace glint::gpu {
namespace {

constexpr const char* kHeader = "#version 450 core\n";

unsigned Compile(const std::string& source, std::string* why) {
  return LinkProgram({{GL_COMPUTE_SHADER, source}}, "compute", why);
}

uint16_t Half(float v) { return Eigen::numext::bit_cast<uint16_t>(Eigen::half(v)); }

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

std::unique_ptr<GlFitter> GlFitter::Create(std::string* why) {
  std::string local;
  std::string& w = why ? *why : local;
  std::unique_ptr<GlFitter> f(new GlFitter());
  f->context_ = GlContext::Create(&w);
  if (!f->context_) return nullptr;
  const std::string phong = shaders::kShader_phong_glsl;
  f->fit_program_ = Compile(kHeader + phong + shaders::kShader_robust_fit_comp, &w);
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

void GlFitter::SetGeometry(const VertexGeometry& geom) {
  num_vertices_ = geom.NumVertices();
  num_photos_ = 0;
  std::vector<float> v(static_cast<std::size_t>(num_vertices_) * 8, 0.f);
  for (int i = 0; i < num_vertices_; ++i) {
    for (int k = 0; k < 3; ++k) {
      v[8 * i + k] = static_cast<float>(geom.normal_world[i][k]);
      v[8 * i + 4 + k] = static_cast<float>(geom.view_dir_world[i][k]);
    }
  }
  glNamedBufferData(vertex_buffer_, v.size() * sizeof(float), v.data(), GL_STATIC_DRAW);
  std::vector<State> st(num_vertices_);
  for (auto& s : st) {
    std::fill(s.theta, s.theta + 5, 0.f);
    s.cost = s.iterations = s.status = 0.f;
  }
  glNamedBufferData(state_buffer_, st.size() * sizeof(State), st.data(), GL_DYNAMIC_COPY);
  sample_capacity_ = 0;
}

void GlFitter::AddPhotos(const std::vector<PhotoSamples>& photos, std::size_t first) {
  const std::size_t n = static_cast<std::size_t>(num_vertices_);
  const std::size_t total = photos.size();
  // Photo table: all of them, small.
  std::vector<float> pt(total * 8, 0.f);
  for (std::size_t p = 0; p < total; ++p)
    for (int k = 0; k < 3; ++k) {
      pt[8 * p + k] = static_cast<float>(photos[p].light_dir_world[k]);
      pt[8 * p + 4 + k] = static_cast<float>(photos[p].light_rgb[k]);
    }
  glNamedBufferData(photo_buffer_, std::max<std::size_t>(pt.size(), 8) * sizeof(float), pt.data(), GL_DYNAMIC_DRAW);
  // Grow the sample store (capacity doubling, old content copied on the GPU).
  const std::size_t need = total * n;
  if (need > sample_capacity_) {
    const std::size_t cap = std::max(need, sample_capacity_ * 2);
    GLuint grown;
    glCreateBuffers(1, &grown);
    glNamedBufferData(grown, cap * kBytesPerSample, nullptr, GL_DYNAMIC_DRAW);
    const std::size_t keep = static_cast<std::size_t>(num_photos_) * n;
    if (keep > 0) glCopyNamedBufferSubData(sample_buffer_, grown, 0, 0, keep * kBytesPerSample);
    glDeleteBuffers(1, &sample_buffer_);
    sample_buffer_ = grown;
    sample_capacity_ = cap;
  }
  std::vector<uint32_t> packed(n * 2);
  for (std::size_t p = first; p < total; ++p) {
    const PhotoSamples& ps = photos[p];
    ParallelFor(n, [&](std::size_t b, std::size_t e) {
      for (std::size_t v = b; v < e; ++v) {
        const Eigen::Vector3f& c = ps.rgb[v];
        packed[2 * v] = Half(c.x()) | (static_cast<uint32_t>(Half(c.y())) << 16);
        packed[2 * v + 1] = Half(c.z()) | (static_cast<uint32_t>(ps.flags[v]) << 16);
      }
    });
    glNamedBufferSubData(sample_buffer_, p * n * kBytesPerSample, n * kBytesPerSample, packed.data());
  }
  num_photos_ = static_cast<int>(total);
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
  // Bounded dispatches, so no single one runs into a driver watchdog.
  const int chunk = 64 * 2048;
  const GLint offset_loc = u("vertex_offset");
  for (int first = 0; first < num_vertices_; first += chunk) {
    glUniform1ui(offset_loc, first);
    const int count = std::min(chunk, num_vertices_ - first);
    glDispatchCompute((count + 63) / 64, 1, 1);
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
  last_dispatch_s_ = Dispatch(o, warm, max_iterations);
  std::vector<State> st(num_vertices_);
  glGetNamedBufferSubData(state_buffer_, 0, st.size() * sizeof(State), st.data());
  std::vector<VertexModel> out(num_vertices_, UndeterminedVertex());
  ParallelFor(num_vertices_, [&](std::size_t b, std::size_t e) {
    std::vector<VertexSample> vs;
    for (std::size_t v = b; v < e; ++v) {
      if (!geom.visible[v]) {
        out[v].fitted = true;
        continue;
      }
      GatherVertexSamples(geom, samples, static_cast<int>(v), &vs);
      VertexModel& m = out[v];
      RobustTheta t;
      for (int k = 0; k < 5; ++k) t[k] = st[v].theta[k];
      m.params = PhongFromRobustParams(t);
      m.cost = st[v].cost;
      m.iterations = static_cast<int>(st[v].iterations);
      m.converged = (static_cast<int>(st[v].status) & 1) != 0;
      m.fitted = true;
      FinishVertexModel(vs, o, true, &m);
    }
  }, 64);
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
