// The robust per-vertex fit of core/fit/robust_fit.cc, one invocation per vertex,
// in float: theta = (a_r, a_g, a_b, ks, ln alpha), linear initialisation at a ladder
// of alphas (or a warm start), then projected Levenberg-Marquardt with IRLS weights.
// Samples: 8 bytes each, [photo][vertex] (of the resident store, or of one streamed
// vertex chunk: sample_first, sample_stride): x = half(r) | half(g) << 16,
// y = half(b) | flags << 16; the angle terms are recomputed from N, L and E.
// (LossValue, LossWeight and their uniforms: robust_loss.glsl.)
layout(local_size_x = 64) in;

struct VertexIn { vec4 normal; vec4 view; vec4 position; };  // world frame: unit, unit, the vertex
// world frame, unit; S; a near lamp's position and reference distance (w = 0: distant)
struct PhotoIn { vec4 light_dir; vec4 light_rgb; vec4 lamp; };
struct State { float theta[5]; float cost; float iterations; float status; };  // status: bit0 converged, bit1 warm

layout(std430, binding = 0) readonly buffer Vertices { VertexIn vertices[]; };
layout(std430, binding = 1) readonly buffer Photos { PhotoIn photos[]; };
layout(std430, binding = 2) readonly buffer Samples { uvec2 samples[]; };
layout(std430, binding = 3) buffer States { State states[]; };

uniform uint num_vertices;
uniform uint vertex_offset;  // first vertex of this dispatch
uniform uint vertex_end;     // one past its last vertex
uniform uint sample_first;   // the first vertex the sample buffer holds (a streamed chunk's)
uniform uint sample_stride;  // vertices per photo in the sample buffer
uniform uint num_photos;
uniform int max_iterations;
uniform float tolerance;
uniform float cos_specular_cone;
uniform float init_shininess;
uniform int use_warm;       // 1: start from states[] when its status has bit1
uniform int fixed_cycles;   // > 0: benchmark mode, exactly this many LM cycles from states[]
                            // (one normal-equation pass and one cost pass each, no early exit)

const uint kUnusable = 1u | 2u | 4u | 16u | 32u;
const float kMaxLogShininess = 9.210340372;  // ln 10000
const float kMaxKs = 4.0;

void Project(inout float t[5]) {
  for (int k = 0; k < 3; ++k) t[k] = max(t[k], 0.0);
  t[3] = clamp(t[3], 0.0, kMaxKs);
  t[4] = clamp(t[4], 0.0, kMaxLogShininess);
}

// Sample p of vertex v: rgb, flags; angle terms.
bool Fetch(uint v, uint p, vec3 n, vec3 e, out vec3 rgb, out vec3 light, out float nl, out float re) {
  uvec2 s = samples[p * sample_stride + (v - sample_first)];
  uint flags = s.y >> 16;
  vec2 rg = unpackHalf2x16(s.x);
  rgb = vec3(rg.x, rg.y, unpackHalf2x16(s.y & 0xffffu).x);
  vec3 l = photos[p].light_dir.xyz;
  light = photos[p].light_rgb.xyz;
  vec4 lamp = photos[p].lamp;
  if (lamp.w > 0.0) {  // a near lamp: its direction and (reference / d)^2 falloff at the vertex
    vec3 to_lamp = lamp.xyz - vertices[v].position.xyz;
    float d2 = dot(to_lamp, to_lamp);
    if (d2 > 1e-30) {
      l = to_lamp * inversesqrt(d2);
      light *= lamp.w * lamp.w / d2;
    }
  }
  nl = dot(n, l);
  re = dot(ReflectAbout(l, n), e);
  return (flags & kUnusable) == 0u;
}

float Cost(uint v, vec3 n, vec3 e, float t[5]) {
  float alpha = exp(t[4]);
  float cost = 0.0;
  for (uint p = 0u; p < num_photos; ++p) {
    vec3 rgb, light; float nl, re;
    if (!Fetch(v, p, n, e, rgb, light, nl, re)) continue;
    for (int c = 0; c < 3; ++c) cost += LossValue(rgb[c] - PhongChannel(t[c], t[3], alpha, nl, re, light[c]));
  }
  return cost;
}

// Solves (A) x = b for symmetric positive definite 5x5 A (Cholesky); false when not SPD.
bool Solve5(float a[25], float b[5], out float x[5]) {
  float l[25];
  for (int i = 0; i < 25; ++i) l[i] = 0.0;
  for (int j = 0; j < 5; ++j) {
    float d = a[j * 5 + j];
    for (int k = 0; k < j; ++k) d -= l[j * 5 + k] * l[j * 5 + k];
    if (!(d > 0.0)) return false;
    l[j * 5 + j] = sqrt(d);
    for (int i = j + 1; i < 5; ++i) {
      float s = a[i * 5 + j];
      for (int k = 0; k < j; ++k) s -= l[i * 5 + k] * l[j * 5 + k];
      l[i * 5 + j] = s / l[j * 5 + j];
    }
  }
  float y[5];
  for (int i = 0; i < 5; ++i) {
    float s = b[i];
    for (int k = 0; k < i; ++k) s -= l[i * 5 + k] * y[k];
    y[i] = s / l[i * 5 + i];
  }
  for (int i = 4; i >= 0; --i) {
    float s = y[i];
    for (int k = i + 1; k < 5; ++k) s -= l[k * 5 + i] * x[k];
    x[i] = s / l[i * 5 + i];
  }
  return true;
}

// Diffuse-only albedo by IRLS (as SolveDiffuseAlbedo).
vec3 DiffuseAlbedo(uint v, vec3 n, vec3 e) {
  vec3 a = vec3(0.0);
  for (int iter = 0; iter < 6; ++iter) {
    vec3 num = vec3(0.0), den = vec3(0.0);
    for (uint p = 0u; p < num_photos; ++p) {
      vec3 rgb, light; float nl, re;
      if (!Fetch(v, p, n, e, rgb, light, nl, re) || !(nl > 0.0)) continue;
      for (int c = 0; c < 3; ++c) {
        float j = light[c] * nl;
        float w = iter == 0 ? 1.0 : LossWeight(rgb[c] - a[c] * j);
        num[c] += w * j * rgb[c];
        den[c] += w * j * j;
      }
    }
    for (int c = 0; c < 3; ++c) a[c] = den[c] > 0.0 ? max(0.0, num[c] / den[c]) : 0.0;
  }
  return a;
}

void LinearInit(uint v, vec3 n, vec3 e, out float best[5]) {
  vec3 a0 = DiffuseAlbedo(v, n, e);
  best[0] = a0.x; best[1] = a0.y; best[2] = a0.z; best[3] = 0.0; best[4] = log(init_shininess);
  float best_cost = Cost(v, n, e, best);
  const float ladder[7] = float[7](2.0, 8.0, 32.0, 128.0, 512.0, 2048.0, 8192.0);
  for (int li = 0; li < 7; ++li) {
    float alpha = ladder[li];
    float h[16];
    float g[4];
    for (int i = 0; i < 16; ++i) h[i] = 0.0;
    for (int i = 0; i < 4; ++i) g[i] = 0.0;
    for (uint p = 0u; p < num_photos; ++p) {
      vec3 rgb, light; float nl, re;
      if (!Fetch(v, p, n, e, rgb, light, nl, re) || !(nl > 0.0)) continue;
      float lobe = SpecularLobe(re, alpha);
      for (int c = 0; c < 3; ++c) {
        float ja = light[c] * nl, jk = light[c] * lobe;
        h[c * 4 + c] += ja * ja;
        h[c * 4 + 3] += ja * jk;
        h[15] += jk * jk;
        g[c] += ja * rgb[c];
        g[3] += jk * rgb[c];
      }
    }
    if (!(h[15] > 1e-12)) continue;
    // Block solve: a_c = (g_c - h_c3 ks) / h_cc, then ks from the Schur complement.
    float ridge = 1e-9 * (h[0] + h[5] + h[10] + h[15]);
    float schur = h[15] + ridge, rhs = g[3];
    for (int c = 0; c < 3; ++c) {
      float hcc = h[c * 4 + c] + ridge;
      schur -= h[c * 4 + 3] * h[c * 4 + 3] / hcc;
      rhs -= h[c * 4 + 3] * g[c] / hcc;
    }
    float ks = schur > 0.0 ? rhs / schur : 0.0;
    float t[5];
    for (int c = 0; c < 3; ++c) t[c] = (g[c] - h[c * 4 + 3] * ks) / (h[c * 4 + c] + ridge);
    t[3] = max(ks, 0.0);
    t[4] = log(alpha);
    Project(t);
    float cost = Cost(v, n, e, t);
    if (cost < best_cost) { best_cost = cost; best = t; }
  }
}

// J^T W J (h, row-major 5x5, full) and J^T W r (g) at t; h and g must be zero.
void NormalEquations(uint v, vec3 n, vec3 e, float t[5], inout float h[25], inout float g[5]) {
  float alpha = exp(t[4]);
  for (uint p = 0u; p < num_photos; ++p) {
    vec3 rgb, light; float nl, re;
    if (!Fetch(v, p, n, e, rgb, light, nl, re)) continue;
    float nlp = nl > 0.0 ? nl : 0.0;
    float lobe = nlp > 0.0 ? SpecularLobe(re, alpha) : 0.0;
    float log_re = (lobe > 0.0 && re < 1.0) ? log(re) : 0.0;
    for (int c = 0; c < 3; ++c) {
      float sc = light[c];
      float m = sc * (t[c] * nlp + t[3] * lobe);
      float r = rgb[c] - m;
      float w = LossWeight(r);
      float ja = sc * nlp, jk = sc * lobe, jt = sc * t[3] * lobe * log_re * alpha;
      h[c * 5 + c] += w * ja * ja;
      h[c * 5 + 3] += w * ja * jk;
      h[c * 5 + 4] += w * ja * jt;
      h[18] += w * jk * jk;
      h[19] += w * jk * jt;
      h[24] += w * jt * jt;
      g[c] += w * ja * r;
      g[3] += w * jk * r;
      g[4] += w * jt * r;
    }
  }
  for (int c = 0; c < 3; ++c) { h[15 + c] = h[c * 5 + 3]; h[20 + c] = h[c * 5 + 4]; }
  h[23] = h[19];
}

void main() {
  uint v = gl_GlobalInvocationID.x + vertex_offset;
  if (v >= vertex_end) return;
  vec3 n = vertices[v].normal.xyz;
  vec3 e = vertices[v].view.xyz;
  int usable = 0, specular = 0;
  for (uint p = 0u; p < num_photos; ++p) {
    vec3 rgb, light; float nl, re;
    if (!Fetch(v, p, n, e, rgb, light, nl, re)) continue;
    if (nl > 0.0) ++usable;
    if (re > cos_specular_cone) ++specular;
  }
  State st = states[v];
  if (fixed_cycles > 0) {
    float t[5] = st.theta;
    float lambda = 1e-3;
    float cost = Cost(v, n, e, t);
    for (int it = 0; it < fixed_cycles; ++it) {
      float h[25];
      float g[5];
      for (int i = 0; i < 25; ++i) h[i] = 0.0;
      for (int i = 0; i < 5; ++i) g[i] = 0.0;
      NormalEquations(v, n, e, t, h, g);
      float trace = h[0] + h[6] + h[12] + h[18] + h[24];
      float a[25] = h;
      for (int k = 0; k < 5; ++k) a[k * 5 + k] += lambda * h[k * 5 + k] + 1e-7 * max(trace, 1e-20);
      float step[5];
      if (!Solve5(a, g, step)) { lambda *= 10.0; continue; }
      float cand[5];
      for (int k = 0; k < 5; ++k) cand[k] = t[k] + step[k];
      Project(cand);
      float cost_new = Cost(v, n, e, cand);
      if (cost_new < cost) { t = cand; cost = cost_new; lambda = max(lambda * 0.3, 1e-9); }
      else lambda = min(lambda * 10.0, 1e10);
    }
    st.theta = t;
    st.cost = cost;
    states[v] = st;
    return;
  }
  if (usable == 0) {
    for (int k = 0; k < 5; ++k) st.theta[k] = 0.0;
    st.cost = 0.0; st.iterations = 0.0; st.status = 1.0;
    states[v] = st;
    return;
  }
  float theta[5];
  if (specular == 0) {
    vec3 a = DiffuseAlbedo(v, n, e);
    theta[0] = a.x; theta[1] = a.y; theta[2] = a.z; theta[3] = 0.0; theta[4] = 0.0;
    st.theta = theta; st.cost = Cost(v, n, e, theta); st.iterations = 0.0; st.status = 1.0;
    states[v] = st;
    return;
  }
  bool warm = use_warm == 1 && (int(st.status) & 2) != 0;
  if (warm) {
    theta = st.theta;
    Project(theta);
    if (theta[3] == 0.0) {
      float init[5];
      LinearInit(v, n, e, init);
      if (Cost(v, n, e, init) < Cost(v, n, e, theta)) theta = init;
    }
  } else {
    LinearInit(v, n, e, theta);
  }
  float lambda = 1e-3;
  float cost = Cost(v, n, e, theta);
  bool converged = false;
  int it = 0;
  for (; it < max_iterations; ++it) {
    float h[25];
    float g[5];
    for (int i = 0; i < 25; ++i) h[i] = 0.0;
    for (int i = 0; i < 5; ++i) g[i] = 0.0;
    NormalEquations(v, n, e, theta, h, g);
    float gn = 0.0;
    for (int k = 0; k < 5; ++k) gn += g[k] * g[k];
    if (!(gn > 1e-30)) { converged = true; break; }
    float trace = h[0] + h[6] + h[12] + h[18] + h[24];
    bool accepted = false;
    while (!accepted) {
      float a[25] = h;
      for (int k = 0; k < 5; ++k) a[k * 5 + k] += lambda * h[k * 5 + k] + 1e-7 * max(trace, 1e-20);
      float step[5];
      if (!Solve5(a, g, step)) { lambda *= 10.0; if (lambda > 1e10) break; continue; }
      float cand[5];
      for (int k = 0; k < 5; ++k) cand[k] = theta[k] + step[k];
      Project(cand);
      float cost_new = Cost(v, n, e, cand);
      if (cost_new < cost) {
        float drop = cost - cost_new;
        theta = cand;
        accepted = true;
        lambda = max(lambda * 0.3, 1e-9);
        if (drop <= tolerance * cost) converged = true;
        cost = cost_new;
      } else {
        lambda *= 10.0;
        if (lambda > 1e10) break;
      }
    }
    if (!accepted) { converged = true; ++it; break; }
    if (converged) { ++it; break; }
  }
  st.theta = theta;
  st.cost = cost;
  st.iterations = float(it);
  st.status = (converged ? 1.0 : 0.0) + 2.0;
  states[v] = st;
}
