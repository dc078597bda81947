// The body of the vectorised robust fit (see simd_kernel.h). Included once per
// instruction set, inside namespace glint::simd::<isa>, by simd_kernel_<isa>.cc.
//
// The method is core/fit/robust_fit.cc's, step for step (and the GL shader's, whose
// float constants it shares): per vertex theta = (a_r, a_g, a_b, ks, ln alpha);
// no usable lit sample: nothing; no specular sample: the diffuse albedo by IRLS; else
// the warm start or the linear initialisation at a ladder of alphas, then projected
// Levenberg-Marquardt with IRLS weights. Each lane (vertex) runs its own decisions
// through masks: a batch's loop ends when its last lane is done.
//
// Every `for (int l = 0; l < W; ++l)` loop below is meant to vectorise: no calls
// (exp and log are the polynomial ones here), no branches (values are computed, then
// selected), 32-bit types only.

namespace {

constexpr int W = kSimdLanes;
constexpr uint32_t kUnusableBits = 1u | 2u | 4u | 16u | 32u;  // kSampleUnusable
constexpr float kMaxLogShininessF = 9.210340372f;             // ln 10000
constexpr float kMaxKsF = 4.0f;
constexpr float kNoLobe = -1e30f;  // ln(R.E) where there is no lobe: exp(alpha * it) = 0

// Own Min/Max/Abs (internal linkage): an out-of-line std:: template instance built
// for AVX2 here must never be picked by the linker for the baseline copy.
inline float Min(float a, float b) { return b < a ? b : a; }
inline float Max(float a, float b) { return a < b ? b : a; }
inline float Abs(float a) { return __builtin_fabsf(a); }

inline float BitsToFloat(uint32_t u) {
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}
inline uint32_t FloatToBits(float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  return u;
}

// IEEE half (in the low 16 bits) to float; exact for zero, subnormal and normal halves
// (the store never holds Inf or NaN: such pixels are flagged and stored as 0).
inline float HalfToFloat(uint32_t h) {
  const uint32_t sign = (h & 0x8000u) << 16;
  const float mag = BitsToFloat((h & 0x7fffu) << 13) * 0x1p112f;
  return BitsToFloat(FloatToBits(mag) | sign);
}

// exp(x) (Cephes' expf polynomial, ~1 ulp); 0 below -87 as the GLSL SpecularLobe.
inline float Exp(float x) {
  const float xc = Min(Max(x, -87.0f), 88.0f);
  const float t = xc * 1.44269504088896341f + 12582912.0f;  // round(x / ln 2) in the mantissa
  const int32_t n = static_cast<int32_t>(FloatToBits(t)) - 0x4B400000;
  const float fn = t - 12582912.0f;
  float r = xc - fn * 0.693359375f;
  r = r - fn * -2.12194440e-4f;
  float p = 1.9875691500e-4f;
  p = p * r + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  const float y = p * r * r + r + 1.0f;
  const float scale = BitsToFloat(static_cast<uint32_t>(n + 127) << 23);
  const float out = y * scale;
  return x < -87.0f ? 0.0f : out;
}

// ln(x) for finite normal x > 0 (Cephes' logf polynomial, ~1 ulp).
inline float Log(float x) {
  const uint32_t bits = FloatToBits(x);
  const int32_t e0 = static_cast<int32_t>(bits >> 23) - 127;
  const float m0 = BitsToFloat((bits & 0x007FFFFFu) | 0x3F800000u);  // [1, 2)
  const bool big = m0 > 1.41421356f;
  const float m = big ? m0 * 0.5f : m0;
  const float fe = static_cast<float>(big ? e0 + 1 : e0);
  const float f = m - 1.0f;
  const float z = f * f;
  float y = 7.0376836292e-2f;
  y = y * f - 1.1514610310e-1f;
  y = y * f + 1.1676998740e-1f;
  y = y * f - 1.2420140846e-1f;
  y = y * f + 1.4249322787e-1f;
  y = y * f - 1.6668057665e-1f;
  y = y * f + 2.0000714765e-1f;
  y = y * f - 2.4999993993e-1f;
  y = y * f + 3.3333331174e-1f;
  y = y * f * z;
  y += fe * -2.12194440e-4f;
  y += -0.5f * z;
  return f + y + fe * 0.693359375f;
}

// ln(1 + d) for d >= 0, accurate for small d.
inline float Log1p(float d) {
  const float u = 1.0f + d;
  const float du = u - 1.0f;
  const float ratio = d / (du == 0.0f ? 1.0f : du);
  const float lu = Log(u);
  return du == 0.0f ? d : lu * ratio;
}

// IRLS weight w(r) of the loss (kLoss: 0 none, 1 Huber, 2 Cauchy).
template <int kLoss>
inline float Weight(float r, float s, float inv_s) {
  if (kLoss == 2) {
    const float z = r * inv_s;
    return 1.0f / (1.0f + z * z);
  } else if (kLoss == 1) {
    const float a = Abs(r);
    const float q = s / (a > s ? a : s);
    return a <= s ? 1.0f : q;
  }
  return 1.0f;
}

// Sum of the loss over one sample's three channel residuals.
template <int kLoss>
inline float Loss3(float r0, float r1, float r2, float s, float inv_s) {
  if (kLoss == 2) {
    // 0.5 s^2 sum_c ln(1 + z_c^2) = 0.5 s^2 ln(prod_c (1 + z_c^2)): one log a sample.
    const float a = Min(r0 * inv_s * r0 * inv_s, 1e12f);
    const float b = Min(r1 * inv_s * r1 * inv_s, 1e12f);
    const float c = Min(r2 * inv_s * r2 * inv_s, 1e12f);
    const float d = a + b + c + (a * b + a * c + b * c) + a * b * c;
    return 0.5f * s * s * Log1p(d);
  } else if (kLoss == 1) {
    float out = 0.f;
    const float rr[3] = {r0, r1, r2};
    for (int k = 0; k < 3; ++k) {
      const float x = Abs(rr[k]);
      const float quad = 0.5f * x * x, lin = s * x - 0.5f * s * s;
      out += x <= s ? quad : lin;
    }
    return out;
  }
  return 0.5f * (r0 * r0 + r1 * r1 + r2 * r2);
}

// One batch's samples, decoded from the 8-byte store into the scratch: per photo,
// W lanes of r, g, b (0 where unusable), n_dot_l (0 where unusable or unlit),
// ln(R.E) (kNoLobe where there is no lobe) and the usable mask (1 or 0).
struct Batch {
  int num_photos;
  float *r, *g, *b, *nl, *log_re, *usable;
  const float* light_rgb;  // [photo][3]
};

template <typename T>
bool Any(const T* x) {
  T acc = 0;
  for (int l = 0; l < W; ++l) acc |= x[l];
  return acc != 0;
}

struct Theta {
  float t[5][W];
};

inline void Project(Theta* th) {
  for (int l = 0; l < W; ++l) {
    for (int k = 0; k < 3; ++k) th->t[k][l] = Max(th->t[k][l], 0.0f);
    th->t[3][l] = Min(Max(th->t[3][l], 0.0f), kMaxKsF);
    th->t[4][l] = Min(Max(th->t[4][l], 0.0f), kMaxLogShininessF);
  }
}

// Robust cost of every lane at its theta.
template <int kLoss>
void CostPass(const Batch& bt, const Theta& th, float s, float* cost) {
  const float inv_s = 1.0f / s;
  float alpha[W];
  for (int l = 0; l < W; ++l) alpha[l] = Exp(th.t[4][l]);
  float acc[W] = {};
  for (int p = 0; p < bt.num_photos; ++p) {
    const float s0 = bt.light_rgb[3 * p], s1 = bt.light_rgb[3 * p + 1], s2 = bt.light_rgb[3 * p + 2];
    const float *r = bt.r + p * W, *g = bt.g + p * W, *b = bt.b + p * W;
    const float *nl = bt.nl + p * W, *lg = bt.log_re + p * W, *u = bt.usable + p * W;
    for (int l = 0; l < W; ++l) {
      const float lobe = Exp(alpha[l] * lg[l]);
      const float spec = th.t[3][l] * lobe;
      const float r0 = r[l] - s0 * (th.t[0][l] * nl[l] + spec);
      const float r1 = g[l] - s1 * (th.t[1][l] * nl[l] + spec);
      const float r2 = b[l] - s2 * (th.t[2][l] * nl[l] + spec);
      acc[l] += u[l] * Loss3<kLoss>(r0, r1, r2, s, inv_s);
    }
  }
  for (int l = 0; l < W; ++l) cost[l] = acc[l];
}

// Gauss-Newton normal equations J^T W J and J^T W r of every lane at its theta.
// Layout of `out`: 0-2 h_cc, 3-5 h_c3, 6-8 h_c4, 9 h_33, 10 h_34, 11 h_44, 12-16 g.
constexpr int kNe = 17;
template <int kLoss>
void NormalPass(const Batch& bt, const Theta& th, float s, float (*out)[W]) {
  const float inv_s = 1.0f / s;
  float alpha[W], ksal[W];
  for (int l = 0; l < W; ++l) {
    alpha[l] = Exp(th.t[4][l]);
    ksal[l] = th.t[3][l] * alpha[l];
  }
  float acc[kNe][W];
  for (int k = 0; k < kNe; ++k)
    for (int l = 0; l < W; ++l) acc[k][l] = 0.f;
  for (int p = 0; p < bt.num_photos; ++p) {
    const float sc[3] = {bt.light_rgb[3 * p], bt.light_rgb[3 * p + 1], bt.light_rgb[3 * p + 2]};
    const float* rgb[3] = {bt.r + p * W, bt.g + p * W, bt.b + p * W};
    const float *nl = bt.nl + p * W, *lg = bt.log_re + p * W, *u = bt.usable + p * W;
    for (int l = 0; l < W; ++l) {
      const float lobe = Exp(alpha[l] * lg[l]);
      const float lgj = lobe > 0.0f ? lg[l] : 0.0f;
      const float q = ksal[l] * lgj;  // d lobe-term / d ln alpha = jk * q
      float t33 = 0.f, tg3 = 0.f;
      for (int c = 0; c < 3; ++c) {
        const float ja = sc[c] * nl[l], jk = sc[c] * lobe;
        const float res = rgb[c][l] - (th.t[c][l] * ja + th.t[3][l] * jk);
        const float w = u[l] * Weight<kLoss>(res, s, inv_s);
        const float a = w * ja, bb = w * jk;
        acc[c][l] += a * ja;
        acc[3 + c][l] += a * jk;
        acc[6 + c][l] += a * jk * q;
        acc[12 + c][l] += a * res;
        t33 += bb * jk;
        tg3 += bb * res;
      }
      acc[9][l] += t33;
      acc[10][l] += t33 * q;
      acc[11][l] += t33 * q * q;
      acc[15][l] += tg3;
      acc[16][l] += tg3 * q;
    }
  }
  for (int k = 0; k < kNe; ++k)
    for (int l = 0; l < W; ++l) out[k][l] = acc[k][l];
}

// Full symmetric 5x5 from the packed normal equations.
inline float HEntry(const float (*ne)[W], int i, int j, int l) {
  if (i > j) {
    const int t = i;
    i = j;
    j = t;
  }
  if (i == j) return i < 3 ? ne[i][l] : i == 3 ? ne[9][l] : ne[11][l];
  if (j < 3) return 0.f;              // colour channels do not couple
  if (j == 3) return ne[3 + i][l];    // i < 3
  return i < 3 ? ne[6 + i][l] : ne[10][l];  // j == 4
}

// Solves (H + diag(lambda H_kk + eps)) x = g per lane by Cholesky; ok[l] = 0 where
// the matrix is not positive definite (as the GLSL Solve5).
void DampedSolve(const float (*ne)[W], const float* lambda, float (*x)[W], int32_t* ok) {
  float a[5][5][W];
  float trace[W];
  for (int l = 0; l < W; ++l) trace[l] = ne[0][l] + ne[1][l] + ne[2][l] + ne[9][l] + ne[11][l];
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j)
      for (int l = 0; l < W; ++l) {
        const float h = HEntry(ne, i, j, l);
        a[i][j][l] = i == j ? h + lambda[l] * h + 1e-7f * Max(trace[l], 1e-20f) : h;
      }
  // Lanes innermost everywhere: each loop over l is straight-line code.
  float lo[5][5][W];
  float acc[W];
  for (int l = 0; l < W; ++l) ok[l] = 1;
  for (int j = 0; j < 5; ++j) {
    for (int l = 0; l < W; ++l) acc[l] = a[j][j][l];
    for (int k = 0; k < j; ++k)
      for (int l = 0; l < W; ++l) acc[l] -= lo[j][k][l] * lo[j][k][l];
    for (int l = 0; l < W; ++l) {
      const float d = acc[l];
      ok[l] &= d > 0.0f ? 1 : 0;
      lo[j][j][l] = __builtin_sqrtf(d > 0.0f ? d : 1.0f);
    }
    for (int i = j + 1; i < 5; ++i) {
      for (int l = 0; l < W; ++l) acc[l] = a[i][j][l];
      for (int k = 0; k < j; ++k)
        for (int l = 0; l < W; ++l) acc[l] -= lo[i][k][l] * lo[j][k][l];
      for (int l = 0; l < W; ++l) lo[i][j][l] = acc[l] / lo[j][j][l];
    }
  }
  float y[5][W];
  for (int i = 0; i < 5; ++i) {
    for (int l = 0; l < W; ++l) acc[l] = ne[12 + i][l];
    for (int k = 0; k < i; ++k)
      for (int l = 0; l < W; ++l) acc[l] -= lo[i][k][l] * y[k][l];
    for (int l = 0; l < W; ++l) y[i][l] = acc[l] / lo[i][i][l];
  }
  for (int i = 4; i >= 0; --i) {
    for (int l = 0; l < W; ++l) acc[l] = y[i][l];
    for (int k = i + 1; k < 5; ++k)
      for (int l = 0; l < W; ++l) acc[l] -= lo[k][i][l] * x[k][l];
    for (int l = 0; l < W; ++l) x[i][l] = acc[l] / lo[i][i][l];
  }
  for (int k = 0; k < 5; ++k)
    for (int l = 0; l < W; ++l) ok[l] &= Abs(x[k][l]) <= 3.0e38f ? 1 : 0;
}

// Diffuse-only albedo by IRLS, every lane (SolveDiffuseAlbedo).
template <int kLoss>
void DiffuseAlbedo(const Batch& bt, float s, float (*a)[W]) {
  const float inv_s = 1.0f / s;
  for (int c = 0; c < 3; ++c)
    for (int l = 0; l < W; ++l) a[c][l] = 0.f;
  for (int iter = 0; iter < 6; ++iter) {
    float num[3][W] = {}, den[3][W] = {};
    for (int p = 0; p < bt.num_photos; ++p) {
      const float sc[3] = {bt.light_rgb[3 * p], bt.light_rgb[3 * p + 1], bt.light_rgb[3 * p + 2]};
      const float* rgb[3] = {bt.r + p * W, bt.g + p * W, bt.b + p * W};
      const float* nl = bt.nl + p * W;
      for (int c = 0; c < 3; ++c)
        for (int l = 0; l < W; ++l) {
          const float j = sc[c] * nl[l];  // 0 where unusable or unlit
          const float wr = Weight<kLoss>(rgb[c][l] - a[c][l] * j, s, inv_s);
          const float w = iter == 0 ? 1.0f : wr;
          num[c][l] += w * j * rgb[c][l];
          den[c][l] += w * j * j;
        }
    }
    for (int c = 0; c < 3; ++c)
      for (int l = 0; l < W; ++l) {
        const float q = num[c][l] / (den[c][l] > 0.f ? den[c][l] : 1.f);
        a[c][l] = den[c][l] > 0.f ? Max(0.f, q) : 0.f;
      }
  }
}

// The linear least-squares start (LinearInitialisation): the diffuse albedo with
// ln alpha = ln init_shininess, then (a, ks) at each alpha of the ladder, keeping the
// lowest robust cost. `diffuse` is DiffuseAlbedo's result.
template <int kLoss>
void LinearInit(const Batch& bt, float s, float init_shininess, const float (*diffuse)[W], Theta* best,
                float* best_cost) {
  static const float kLadder[] = {2, 8, 32, 128, 512, 2048, 8192};
  for (int l = 0; l < W; ++l) {
    for (int c = 0; c < 3; ++c) best->t[c][l] = diffuse[c][l];
    best->t[3][l] = 0.f;
    best->t[4][l] = __builtin_logf(init_shininess);
  }
  CostPass<kLoss>(bt, *best, s, best_cost);
  for (float alpha : kLadder) {
    float hcc[3][W] = {}, hc3[3][W] = {}, h33[W] = {}, g[3][W] = {}, g3[W] = {};
    for (int p = 0; p < bt.num_photos; ++p) {
      const float sc[3] = {bt.light_rgb[3 * p], bt.light_rgb[3 * p + 1], bt.light_rgb[3 * p + 2]};
      const float* rgb[3] = {bt.r + p * W, bt.g + p * W, bt.b + p * W};
      const float *nl = bt.nl + p * W, *lg = bt.log_re + p * W;
      for (int l = 0; l < W; ++l) {
        const float lobe = Exp(alpha * lg[l]);
        for (int c = 0; c < 3; ++c) {
          const float ja = sc[c] * nl[l], jk = sc[c] * lobe;
          hcc[c][l] += ja * ja;
          hc3[c][l] += ja * jk;
          h33[l] += jk * jk;
          g[c][l] += ja * rgb[c][l];
          g3[l] += jk * rgb[c][l];
        }
      }
    }
    Theta cand;
    int32_t seen[W];
    for (int l = 0; l < W; ++l) {
      seen[l] = h33[l] > 1e-12f ? 1 : 0;
      // Block solve of the arrow-shaped 4x4 system: the Schur complement gives ks.
      const float ridge = 1e-9f * (hcc[0][l] + hcc[1][l] + hcc[2][l] + h33[l]);
      float schur = h33[l] + ridge, rhs = g3[l];
      for (int c = 0; c < 3; ++c) {
        const float d = hcc[c][l] + ridge;
        const float dd = d > 0.f ? d : 1.f;
        schur -= hc3[c][l] * hc3[c][l] / dd;
        rhs -= hc3[c][l] * g[c][l] / dd;
      }
      const float ksq = rhs / (schur > 0.f ? schur : 1.f);
      const float ks = schur > 0.f ? ksq : 0.f;
      for (int c = 0; c < 3; ++c) {
        const float d = hcc[c][l] + ridge;
        const float q = (g[c][l] - hc3[c][l] * ks) / (d > 0.f ? d : 1.f);
        cand.t[c][l] = d > 0.f ? q : 0.f;
      }
      cand.t[3][l] = Max(ks, 0.f);
      cand.t[4][l] = __builtin_logf(alpha);
    }
    if (!Any(seen)) continue;
    Project(&cand);
    float cost[W];
    CostPass<kLoss>(bt, cand, s, cost);
    for (int l = 0; l < W; ++l) {
      const bool better = seen[l] && cost[l] < best_cost[l];
      for (int k = 0; k < 5; ++k) best->t[k][l] = better ? cand.t[k][l] : best->t[k][l];
      best_cost[l] = better ? cost[l] : best_cost[l];
    }
  }
}

// One LM trial per active lane from the held normal equations; accepted candidates
// replace theta. Returns through the lane arrays.
template <int kLoss>
void Trial(const Batch& bt, float s, const float (*ne)[W], float* lambda, Theta* th, float* cost, int32_t* accepted,
           int32_t* solved, float* drop) {
  float step[5][W];
  DampedSolve(ne, lambda, step, solved);
  Theta cand;
  for (int k = 0; k < 5; ++k)
    for (int l = 0; l < W; ++l) cand.t[k][l] = th->t[k][l] + (solved[l] ? step[k][l] : 0.f);
  Project(&cand);
  float cnew[W];
  CostPass<kLoss>(bt, cand, s, cnew);
  for (int l = 0; l < W; ++l) {
    const bool acc = solved[l] && cnew[l] < cost[l];
    accepted[l] = acc ? 1 : 0;
    drop[l] = acc ? cost[l] - cnew[l] : 0.f;
    for (int k = 0; k < 5; ++k) th->t[k][l] = acc ? cand.t[k][l] : th->t[k][l];
    cost[l] = acc ? cnew[l] : cost[l];
  }
}

template <int kLoss>
void FitBatch(const KernelArgs& a, std::size_t batch) {
  const std::size_t v0 = batch * W;
  const int np = a.num_photos;
  const float s = a.loss_scale;
  float* sp = a.scratch;
  Batch bt{np, sp, sp + np * W, sp + 2 * np * W, sp + 3 * np * W, sp + 4 * np * W, sp + 5 * np * W, a.light_rgb};

  // Decode the batch's samples; the angle terms from N, L and E.
  float n[3][W], e[3][W], ne_dot[W];
  int32_t vfit[W];
  const float cos_cone = a.cos_specular_cone;
  for (int k = 0; k < 3; ++k)
    for (int l = 0; l < W; ++l) {
      n[k][l] = a.normal[k][v0 + l];
      e[k][l] = a.view[k][v0 + l];
    }
  for (int l = 0; l < W; ++l) {
    ne_dot[l] = n[0][l] * e[0][l] + n[1][l] * e[1][l] + n[2][l] * e[2][l];
    vfit[l] = a.fit_vertex[v0 + l] ? 1 : 0;
  }
  int32_t usable[W] = {}, specular[W] = {};
  for (int p = 0; p < np; ++p) {
    const SampleBlock& blk = a.photos[p][batch];
    const float l0 = a.light_dir[3 * p], l1 = a.light_dir[3 * p + 1], l2 = a.light_dir[3 * p + 2];
    uint32_t hr[W], hg[W], hb[W], fl[W];
    for (int l = 0; l < W; ++l) {
      hr[l] = blk.r[l];
      hg[l] = blk.g[l];
      hb[l] = blk.b[l];
      fl[l] = blk.flags[l];
    }
    float *r = bt.r + p * W, *g = bt.g + p * W, *b = bt.b + p * W;
    float *nl = bt.nl + p * W, *lg = bt.log_re + p * W, *u = bt.usable + p * W;
    for (int l = 0; l < W; ++l) {
      r[l] = HalfToFloat(hr[l]);
      g[l] = HalfToFloat(hg[l]);
      b[l] = HalfToFloat(hb[l]);
    }
    for (int l = 0; l < W; ++l) {
      const int32_t flag_ok = (fl[l] & kUnusableBits) == 0 ? 1 : 0;
      const int32_t ok = flag_ok & vfit[l];
      const float d = n[0][l] * l0 + n[1][l] * l1 + n[2][l] * l2;
      const float le = e[0][l] * l0 + e[1][l] * l1 + e[2][l] * l2;
      const float re = 2.0f * d * ne_dot[l] - le;
      const int32_t lit = ok & (d > 0.f ? 1 : 0);
      const int32_t has_lobe = lit & (re > 1e-30f ? 1 : 0);
      const int32_t spec = ok & (re > cos_cone ? 1 : 0);
      const float log_re = Log(Min(Max(re, 1e-30f), 1.0f));  // 0 for re >= 1
      const float rv = r[l], gv = g[l], bv = b[l];
      r[l] = ok ? rv : 0.f;
      g[l] = ok ? gv : 0.f;
      b[l] = ok ? bv : 0.f;
      nl[l] = lit ? d : 0.f;
      lg[l] = has_lobe ? log_re : kNoLobe;
      u[l] = ok ? 1.f : 0.f;
      usable[l] += lit;
      specular[l] += spec;
    }
  }

  Theta th;
  for (int k = 0; k < 5; ++k)
    for (int l = 0; l < W; ++l) th.t[k][l] = a.state.theta[k][v0 + l];
  uint8_t status_in[W];
  for (int l = 0; l < W; ++l) status_in[l] = a.state.status[v0 + l];
  float cost[W], lambda[W];
  float ne[kNe][W];
  int32_t solved[W], accepted[W];
  float drop[W];

  if (a.fixed_cycles > 0) {
    // Benchmark mode (as RunFixedCycles and the shader): one normal-equation pass
    // and one cost pass per cycle, no early exit.
    CostPass<kLoss>(bt, th, s, cost);
    for (int l = 0; l < W; ++l) lambda[l] = 1e-3f;
    for (int it = 0; it < a.fixed_cycles; ++it) {
      NormalPass<kLoss>(bt, th, s, ne);
      Trial<kLoss>(bt, s, ne, lambda, &th, cost, accepted, solved, drop);
      for (int l = 0; l < W; ++l)
        lambda[l] = accepted[l] ? Max(lambda[l] * 0.3f, 1e-9f) : Min(lambda[l] * 10.f, 1e10f);
    }
    for (int k = 0; k < 5; ++k)
      for (int l = 0; l < W; ++l) a.state.theta[k][v0 + l] = th.t[k][l];
    for (int l = 0; l < W; ++l) a.state.cost[v0 + l] = cost[l];
    return;
  }

  // Classes: none (no usable lit sample), diffuse (no specular sample), full.
  int32_t cls_diffuse[W], cls_full[W], need_init[W], warm[W];
  for (int l = 0; l < W; ++l) {
    const int32_t lit = usable[l] > 0 ? 1 : 0, spec = specular[l] > 0 ? 1 : 0, only = a.minimize_only ? 1 : 0;
    cls_diffuse[l] = lit & !spec & !only;
    cls_full[l] = lit & (spec | only);
    warm[l] = cls_full[l] & ((a.warm || a.minimize_only) && (status_in[l] & 2) ? 1 : 0);
  }
  Theta start = th;
  Project(&start);
  for (int l = 0; l < W; ++l)
    need_init[l] = cls_full[l] & !a.minimize_only & ((!warm[l]) | (start.t[3][l] == 0.f ? 1 : 0));
  float diffuse[3][W] = {};
  if (Any(cls_diffuse) || Any(need_init)) DiffuseAlbedo<kLoss>(bt, s, diffuse);
  for (int l = 0; l < W; ++l) {
    for (int k = 0; k < 5; ++k) {
      const float dk = k < 3 ? diffuse[k][l] : 0.f;
      const float v = warm[l] ? start.t[k][l] : cls_diffuse[l] ? dk : 0.f;
      th.t[k][l] = v;
    }
  }
  CostPass<kLoss>(bt, th, s, cost);
  if (Any(need_init)) {
    Theta init;
    float init_cost[W];
    LinearInit<kLoss>(bt, s, a.init_shininess, diffuse, &init, init_cost);
    for (int l = 0; l < W; ++l) {
      const bool take = need_init[l] && (!warm[l] || init_cost[l] < cost[l]);
      for (int k = 0; k < 5; ++k) th.t[k][l] = take ? init.t[k][l] : th.t[k][l];
      cost[l] = take ? init_cost[l] : cost[l];
    }
  }

  // Projected Levenberg-Marquardt, each lane its own state machine (MinimizeRobust).
  int32_t active[W], need_ne[W], converged[W], iters[W];
  for (int l = 0; l < W; ++l) {
    active[l] = cls_full[l] && a.max_iterations > 0 ? 1 : 0;
    need_ne[l] = active[l];
    converged[l] = 0;
    iters[l] = 0;
    lambda[l] = 1e-3f;
  }
  float held[kNe][W] = {};
  while (Any(active)) {
    int32_t want[W];
    for (int l = 0; l < W; ++l) want[l] = active[l] & need_ne[l];
    if (Any(want)) {
      NormalPass<kLoss>(bt, th, s, ne);
      for (int k = 0; k < kNe; ++k)
        for (int l = 0; l < W; ++l) held[k][l] = want[l] ? ne[k][l] : held[k][l];
      for (int l = 0; l < W; ++l) {
        float gn = 0.f;
        for (int k = 12; k < kNe; ++k) gn += held[k][l] * held[k][l];
        iters[l] += want[l];
        const bool flat = (want[l] != 0) & !(gn > 1e-30f);
        converged[l] |= flat ? 1 : 0;
        active[l] &= flat ? 0 : 1;
        need_ne[l] = 0;
      }
      if (!Any(active)) break;
    }
    float prev[W];
    for (int l = 0; l < W; ++l) prev[l] = cost[l];
    Theta before = th;
    Trial<kLoss>(bt, s, held, lambda, &th, cost, accepted, solved, drop);
    // Inactive lanes keep what they had.
    for (int k = 0; k < 5; ++k)
      for (int l = 0; l < W; ++l) th.t[k][l] = active[l] ? th.t[k][l] : before.t[k][l];
    for (int l = 0; l < W; ++l) {
      const bool act = active[l] != 0;
      const bool acc = act & (accepted[l] != 0);
      cost[l] = act ? cost[l] : prev[l];
      const bool small = acc & (drop[l] <= a.tolerance * prev[l]);
      const float lam_acc = Max(lambda[l] * 0.3f, 1e-9f), lam_rej = lambda[l] * 10.f;
      const float lam_new = acc ? lam_acc : lam_rej;
      lambda[l] = act ? lam_new : lambda[l];
      const bool gave_up = act & !acc & (lam_rej > 1e10f);  // no step lowers the cost: a bounded minimum
      const bool out_of_steps = acc & !small & (iters[l] >= a.max_iterations);
      converged[l] |= (small | gave_up) ? 1 : 0;
      active[l] &= (small | gave_up | out_of_steps) ? 0 : 1;
      need_ne[l] = acc ? 1 : 0;
    }
  }

  for (int k = 0; k < 5; ++k)
    for (int l = 0; l < W; ++l) a.state.theta[k][v0 + l] = th.t[k][l];
  for (int l = 0; l < W; ++l) {
    const bool none = !cls_full[l] && !cls_diffuse[l];
    a.state.cost[v0 + l] = none ? 0.f : cost[l];  // as FitVertexRobust: no usable lit sample, no cost
    a.state.iterations[v0 + l] = iters[l];
    a.state.status[v0 + l] = static_cast<uint8_t>(cls_full[l] ? ((converged[l] ? 1 : 0) | 2) : 1);
  }
}

template <int kLoss>
void FitRange(const KernelArgs& a, std::size_t begin, std::size_t end) {
  for (std::size_t b = begin; b < end; ++b) FitBatch<kLoss>(a, b);
}

}  // namespace

void FitBatches(const KernelArgs& a, std::size_t begin, std::size_t end) {
  if (a.loss == 2) FitRange<2>(a, begin, end);
  else if (a.loss == 1) FitRange<1>(a, begin, end);
  else FitRange<0>(a, begin, end);
}
