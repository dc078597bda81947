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

constexpr int W = kLanes;  // set by the including file
constexpr int kBlockLanes = kSimdLanes;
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
__attribute__((always_inline)) inline float HalfToFloat(uint32_t h) {
  const uint32_t sign = (h & 0x8000u) << 16;
  const float mag = BitsToFloat((h & 0x7fffu) << 13) * 0x1p112f;
  return BitsToFloat(FloatToBits(mag) | sign);
}

// exp(x) (Cephes' expf polynomial, ~1 ulp); 0 below -87 as the GLSL SpecularLobe.
__attribute__((always_inline)) inline float Exp(float x) {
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
__attribute__((always_inline)) inline float Log(float x) {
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

// out = ln(clamp(x, 1e-30, 1)) per lane (0 for x >= 1). Its own function: inside
// FitBatch's decode loop GCC does not if-convert (vectorise) the log.
__attribute__((noinline)) void LogLanes(const float* __restrict x, float* __restrict out) {
  for (int l = 0; l < W; ++l) out[l] = Log(Min(Max(x[l], 1e-30f), 1.0f));
}

// The loss of one sample's three channel residuals and their IRLS weights, shared by
// every pass (so the fused pass and the cost-only pass give bit-identical costs).
// *term is the sample's cost divided by LossScale<kLoss>(s) (applied once per pass).
// Cauchy: 0.5 s^2 sum_c ln(1 + z_c^2) = 0.5 s^2 ln(P), P = prod_c (1 + z_c^2): one
// log and one division a sample: inv = 1/P gives every weight,
// w_c = 1/(1 + z_c^2) = (product of the other two) * inv, and the correction that
// makes ln(fl(P)) a log1p: ln(1 + d) = ln(u) + (d - (u - 1)) / u + O(ulp^2), u = fl(1 + d).
// z^2 is clamped at 1e12 (|r| > 1e6 s: weight < 1e-12 either way).
template <int kLoss>
inline void SampleLoss(float r0, float r1, float r2, float s, float inv_s, float* term, float* w0, float* w1,
                       float* w2) {
  if (kLoss == 2) {
    const float z0 = r0 * inv_s, z1 = r1 * inv_s, z2 = r2 * inv_s;
    const float a = Min(z0 * z0, 1e12f), b = Min(z1 * z1, 1e12f), c = Min(z2 * z2, 1e12f);
    const float d = a + b + c + (a * b + a * c + b * c) + a * b * c;
    const float u = 1.0f + d;
    const float inv = 1.0f / u;
    const float pa = 1.0f + a, pb = 1.0f + b, pc = 1.0f + c;
    *w0 = pb * pc * inv;
    *w1 = pa * pc * inv;
    *w2 = pa * pb * inv;
    *term = Log(u) + (d - (u - 1.0f)) * inv;
  } else if (kLoss == 1) {
    const float rr[3] = {r0, r1, r2};
    float ww[3], out = 0.f;
    for (int k = 0; k < 3; ++k) {
      const float x = Abs(rr[k]);
      const float quad = 0.5f * x * x, lin = s * x - 0.5f * s * s;
      out += x <= s ? quad : lin;
      ww[k] = x <= s ? 1.0f : s / (x > s ? x : s);
    }
    *term = out;
    *w0 = ww[0];
    *w1 = ww[1];
    *w2 = ww[2];
  } else {
    *term = r0 * r0 + r1 * r1 + r2 * r2;
    *w0 = *w1 = *w2 = 1.0f;
  }
}

// The factor SampleLoss's terms are summed with.
template <int kLoss>
inline float LossScale(float s) {
  return kLoss == 2 ? 0.5f * s * s : kLoss == 1 ? 1.0f : 0.5f;
}

// One batch's samples, decoded from the 8-byte store into the scratch: per photo,
// W lanes of r, g, b (0 where unusable), n_dot_l (0 where unusable or unlit; a near
// lamp's falloff included), ln(R.E) (kNoLobe where there is no lobe), the usable mask
// (1 or 0) and the falloff that scales the lobe term (1 for a distant light).
struct Batch {
  int num_photos;
  float *r, *g, *b, *nl, *log_re, *usable, *fall;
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

// Robust cost of every lane at its theta. Unusable samples need no mask: their
// colour, N.L and lobe are 0 (see FitBatch's decode), so their residual is 0.
template <int kLoss>
void CostPass(const Batch& bt, const Theta& th, float s, float* cost) {
  const float inv_s = 1.0f / s;
  float alpha[W];
  for (int l = 0; l < W; ++l) alpha[l] = Exp(th.t[4][l]);
  float acc[W] = {};
  for (int p = 0; p < bt.num_photos; ++p) {
    const float sc[3] = {bt.light_rgb[3 * p], bt.light_rgb[3 * p + 1], bt.light_rgb[3 * p + 2]};
    const float* rgb[3] = {bt.r + p * W, bt.g + p * W, bt.b + p * W};
    const float *nl = bt.nl + p * W, *lg = bt.log_re + p * W, *fa = bt.fall + p * W;
    for (int l = 0; l < W; ++l) {
      const float lobe = Exp(alpha[l] * lg[l]) * fa[l];
      float res[3];
      for (int c = 0; c < 3; ++c) {
        const float ja = sc[c] * nl[l], jk = sc[c] * lobe;
        res[c] = rgb[c][l] - (th.t[c][l] * ja + th.t[3][l] * jk);
      }
      float term, w0, w1, w2;
      SampleLoss<kLoss>(res[0], res[1], res[2], s, inv_s, &term, &w0, &w1, &w2);
      acc[l] += term;
    }
  }
  const float scale = LossScale<kLoss>(s);
  for (int l = 0; l < W; ++l) cost[l] = acc[l] * scale;
}

// Gauss-Newton normal equations J^T W J and J^T W r of every lane at its theta.
// Layout of `out`: 0-2 h_cc, 3-5 h_c3, 6-8 h_c4, 9 h_33, 10 h_34, 11 h_44, 12-16 g.
// kWithCost: also the robust cost (the fused pass: one sweep over the samples per LM
// trial, one Exp and, for Cauchy, one division a sample). Without it, the
// normal-equation pass of the two-pass cycle (kept for the test that holds the two
// equal); both compute every shared quantity with the same expressions.
constexpr int kNe = 17;
template <int kLoss, bool kWithCost>
void NormalPass(const Batch& bt, const Theta& th, float s, float (*out)[W], float* cost) {
  const float inv_s = 1.0f / s;
  float alpha[W], ksal[W];
  for (int l = 0; l < W; ++l) {
    alpha[l] = Exp(th.t[4][l]);
    ksal[l] = th.t[3][l] * alpha[l];
  }
  float acc[kNe][W];
  for (int k = 0; k < kNe; ++k)
    for (int l = 0; l < W; ++l) acc[k][l] = 0.f;
  float cacc[W] = {};
  for (int p = 0; p < bt.num_photos; ++p) {
    const float sc[3] = {bt.light_rgb[3 * p], bt.light_rgb[3 * p + 1], bt.light_rgb[3 * p + 2]};
    const float* rgb[3] = {bt.r + p * W, bt.g + p * W, bt.b + p * W};
    const float *nl = bt.nl + p * W, *lg = bt.log_re + p * W, *fa = bt.fall + p * W;
    for (int l = 0; l < W; ++l) {
      const float lobe = Exp(alpha[l] * lg[l]) * fa[l];
      const float lgj = lobe > 0.0f ? lg[l] : 0.0f;
      const float q = ksal[l] * lgj;  // d lobe-term / d ln alpha = jk * q
      float ja[3], jk[3], res[3], w[3];
      for (int c = 0; c < 3; ++c) {
        ja[c] = sc[c] * nl[l];
        jk[c] = sc[c] * lobe;
        res[c] = rgb[c][l] - (th.t[c][l] * ja[c] + th.t[3][l] * jk[c]);
      }
      float term;
      SampleLoss<kLoss>(res[0], res[1], res[2], s, inv_s, &term, &w[0], &w[1], &w[2]);
      if (kWithCost) cacc[l] += term;
      float t33 = 0.f, tg3 = 0.f;
      for (int c = 0; c < 3; ++c) {
        const float a = w[c] * ja[c], bb = w[c] * jk[c];
        acc[c][l] += a * ja[c];
        acc[3 + c][l] += a * jk[c];
        acc[6 + c][l] += a * jk[c] * q;
        acc[12 + c][l] += a * res[c];
        t33 += bb * jk[c];
        tg3 += bb * res[c];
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
  if (kWithCost) {
    const float scale = LossScale<kLoss>(s);
    for (int l = 0; l < W; ++l) cost[l] = cacc[l] * scale;
  }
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
      if (iter == 0) {  // unweighted start
        for (int c = 0; c < 3; ++c)
          for (int l = 0; l < W; ++l) {
            const float j = sc[c] * nl[l];  // 0 where unusable or unlit
            num[c][l] += j * rgb[c][l];
            den[c][l] += j * j;
          }
        continue;
      }
      for (int l = 0; l < W; ++l) {
        float j[3], res[3], w[3], term;
        for (int c = 0; c < 3; ++c) {
          j[c] = sc[c] * nl[l];
          res[c] = rgb[c][l] - a[c][l] * j[c];
        }
        // The three weights with one division (SampleLoss; its cost term is unused).
        SampleLoss<kLoss>(res[0], res[1], res[2], s, inv_s, &term, &w[0], &w[1], &w[2]);
        for (int c = 0; c < 3; ++c) {
          num[c][l] += w[c] * j[c] * rgb[c][l];
          den[c][l] += w[c] * j[c] * j[c];
        }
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
      const float *nl = bt.nl + p * W, *lg = bt.log_re + p * W, *fa = bt.fall + p * W;
      for (int l = 0; l < W; ++l) {
        const float lobe = Exp(alpha * lg[l]) * fa[l];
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

// The finishing sums (FinishArrays) of every lane at its theta; abs_r: scratch for
// 3 * num_photos lanes of |r| (+inf bits where unusable, so they sort last).
// median == nullptr: the sums only (the linearised update keeps the verified median).
template <int kLoss>
void FinishPass(const Batch& bt, const Theta& th, float s, const int32_t* num_usable, float* abs_r,
                float (*h)[W], float* psi2, float* dpsi, float* sse, float* median) {
  const float inv_s = 1.0f / s;
  float alpha[W], ksal[W];
  for (int l = 0; l < W; ++l) {
    alpha[l] = Exp(th.t[4][l]);
    ksal[l] = th.t[3][l] * alpha[l];
  }
  float acc[12][W], apsi2[W] = {}, adpsi[W] = {}, asse[W] = {};
  for (int k = 0; k < 12; ++k)
    for (int l = 0; l < W; ++l) acc[k][l] = 0.f;
  const uint32_t kInfBits = 0x7f800000u;
  for (int p = 0; p < bt.num_photos; ++p) {
    const float sc[3] = {bt.light_rgb[3 * p], bt.light_rgb[3 * p + 1], bt.light_rgb[3 * p + 2]};
    const float* rgb[3] = {bt.r + p * W, bt.g + p * W, bt.b + p * W};
    const float *nl = bt.nl + p * W, *lg = bt.log_re + p * W, *u = bt.usable + p * W, *fa = bt.fall + p * W;
    float* ar = abs_r + 3 * p * W;
    for (int l = 0; l < W; ++l) {
      const float lobe = Exp(alpha[l] * lg[l]) * fa[l];
      const float lgj = lobe > 0.0f ? lg[l] : 0.0f;
      const float q = ksal[l] * lgj;
      float ja[3], jk[3], res[3], w[3];
      for (int c = 0; c < 3; ++c) {
        ja[c] = sc[c] * nl[l];
        jk[c] = sc[c] * lobe;
        res[c] = rgb[c][l] - (th.t[c][l] * ja[c] + th.t[3][l] * jk[c]);
      }
      float term;
      SampleLoss<kLoss>(res[0], res[1], res[2], s, inv_s, &term, &w[0], &w[1], &w[2]);
      float t33 = 0.f;
      for (int c = 0; c < 3; ++c) {
        acc[c][l] += ja[c] * ja[c];
        acc[3 + c][l] += ja[c] * jk[c];
        acc[6 + c][l] += ja[c] * jk[c] * q;
        t33 += jk[c] * jk[c];
        const float psi = w[c] * res[c];
        const float z = res[c] * inv_s;
        const float z2 = Min(z * z, 1e12f);
        const float dp = kLoss == 2 ? (1.0f - z2) * w[c] * w[c] : kLoss == 1 ? (Abs(res[c]) <= s ? 1.0f : 0.0f) : 1.0f;
        apsi2[l] += psi * psi;
        adpsi[l] += u[l] * dp;
        asse[l] += res[c] * res[c];
        ar[c * W + l] = BitsToFloat(u[l] > 0.f ? FloatToBits(Abs(res[c])) : kInfBits);
      }
      acc[9][l] += t33;
      acc[10][l] += t33 * q;
      acc[11][l] += t33 * q * q;
    }
  }
  for (int k = 0; k < 12; ++k)
    for (int l = 0; l < W; ++l) h[k][l] = acc[k][l];
  for (int l = 0; l < W; ++l) {
    psi2[l] = apsi2[l];
    dpsi[l] = adpsi[l];
    sse[l] = asse[l];
  }
  if (!median) return;
  // The median |r| (rank k = 3 num_usable / 2, as FinishVertexModel's nth_element)
  // only matters where the MAD floor binds: 1.4826 median > sigma_M, the M-estimator's
  // sigma from the sums above (RobustNoiseVariance). One counting sweep settles that
  // per lane (median <= t = sigma_M / 1.4826 iff more than k residuals are <= t); only
  // where it binds, bisection on the bits (non-negative floats order as integers).
  const int m = 3 * bt.num_photos;
  const uint32_t* bits = reinterpret_cast<const uint32_t*>(abs_r);
  int32_t rank[W], need[W];
  uint32_t ans[W], tbits[W];
  for (int l = 0; l < W; ++l) {
    const int nres = 3 * num_usable[l];
    rank[l] = nres / 2;
    const float mean_dpsi = adpsi[l] / static_cast<float>(nres > 0 ? nres : 1);
    const float dof = static_cast<float>(nres - 5 > 1 ? nres - 5 : 1);
    const float s2 = Max(apsi2[l] / dof / (mean_dpsi * mean_dpsi), 1e-12f);
    const float t = mean_dpsi > 1e-6f ? __builtin_sqrtf(s2) * (1.0f / 1.4826f) : 3.0e38f;
    tbits[l] = FloatToBits(t);
    ans[l] = 0;
  }
  {
    int32_t at_most[W] = {};
    for (int e = 0; e < m; ++e)
      for (int l = 0; l < W; ++l) at_most[l] += bits[e * W + l] <= tbits[l] ? 1 : 0;
    for (int l = 0; l < W; ++l) need[l] = at_most[l] > rank[l] ? 0 : 1;
  }
  if (Any(need)) {
    for (int bit = 30; bit >= 15; --bit) {
      uint32_t cand[W];
      int32_t below[W];
      for (int l = 0; l < W; ++l) {
        cand[l] = ans[l] | (1u << bit);
        below[l] = 0;
      }
      for (int e = 0; e < m; ++e)
        for (int l = 0; l < W; ++l) below[l] += bits[e * W + l] < cand[l] ? 1 : 0;
      for (int l = 0; l < W; ++l) ans[l] = below[l] <= rank[l] ? cand[l] : ans[l];
    }
  }
  for (int l = 0; l < W; ++l) median[l] = need[l] ? BitsToFloat(ans[l] | (1u << 14)) : 0.0f;
}

// One LM trial per lane from the held normal equations; accepted candidates replace
// theta. With `cand_ne` (the fused cycle) the candidate's normal equations come out
// of the same pass as its cost (the caller keeps them where the step is accepted);
// without, the cost alone (the two-pass cycle).
template <int kLoss>
void Trial(const Batch& bt, float s, const float (*ne)[W], float* lambda, Theta* th, float* cost, int32_t* accepted,
           int32_t* solved, float* drop, float (*cand_ne)[W]) {
  float step[5][W];
  DampedSolve(ne, lambda, step, solved);
  Theta cand;
  for (int k = 0; k < 5; ++k)
    for (int l = 0; l < W; ++l) cand.t[k][l] = th->t[k][l] + (solved[l] ? step[k][l] : 0.f);
  Project(&cand);
  float cnew[W];
  if (cand_ne) NormalPass<kLoss, true>(bt, cand, s, cand_ne, cnew);
  else CostPass<kLoss>(bt, cand, s, cnew);
  for (int l = 0; l < W; ++l) {
    const bool acc = solved[l] && cnew[l] < cost[l];
    accepted[l] = acc ? 1 : 0;
    drop[l] = acc ? cost[l] - cnew[l] : 0.f;
    for (int k = 0; k < 5; ++k) th->t[k][l] = acc ? cand.t[k][l] : th->t[k][l];
    cost[l] = acc ? cnew[l] : cost[l];
  }
}

// held = cand where mask (lanes whose step was accepted).
inline void KeepWhere(const int32_t* mask, const float (*cand)[W], float (*held)[W]) {
  for (int k = 0; k < kNe; ++k)
    for (int l = 0; l < W; ++l) held[k][l] = mask[l] ? cand[k][l] : held[k][l];
}

// A near lamp (lamp: position xyz, reference distance) at the lanes' vertex positions:
// the unit direction towards it (l*, unchanged where the vertex is at the lamp, as
// LightAt) and the falloff (reference / d)^2.
__attribute__((noinline)) void NearLampLanes(const float* lamp, const float* px, const float* py, const float* pz,
                                             float* lx, float* ly, float* lz, float* fall) {
  const float ref2 = lamp[3] * lamp[3];
  for (int l = 0; l < W; ++l) {
    const float dx = lamp[0] - px[l], dy = lamp[1] - py[l], dz = lamp[2] - pz[l];
    const float d2 = dx * dx + dy * dy + dz * dz;
    const bool away = d2 > 1e-30f;
    const float inv = 1.0f / __builtin_sqrtf(away ? d2 : 1.0f);
    lx[l] = away ? dx * inv : lx[l];
    ly[l] = away ? dy * inv : ly[l];
    lz[l] = away ? dz * inv : lz[l];
    fall[l] = away ? ref2 / d2 : 1.0f;
  }
}

// Decodes photos [p_begin, p_end) of one batch into bt's arrays (bt->num_photos and
// bt->light_rgb are set here): the angle terms from N, L and E. A photo in which no
// lane has a usable sample contributes exactly 0 to every sum: it is left out. A
// lane's samples count where vfit[l] (and p >= first_photo[l] when given); the
// counts are added to usable (lit), specular and ok_total. Returns the photos kept.
// (1-D lane arrays throughout: GCC does not vectorise the loop over a 2-D local.)
inline int DecodePhotos(const KernelArgs& a, std::size_t batch, int p_begin, int p_end, const int32_t* vfit,
                        const int32_t* first_photo, Batch* bt, float* light_rgb, int32_t* usable, int32_t* specular,
                        int32_t* ok_total) {
  const std::size_t v0 = batch * W;
  constexpr int kBlocks = W / kBlockLanes;  // store blocks per batch
  float nx[W], ny[W], nz[W], ex[W], ey[W], ez[W], ne_dot[W], px[W], py[W], pz[W];
  const float cos_cone = a.cos_specular_cone;
  if (a.lamp)
    for (int l = 0; l < W; ++l) {
      px[l] = a.position[0][v0 + l];
      py[l] = a.position[1][v0 + l];
      pz[l] = a.position[2][v0 + l];
    }
  for (int l = 0; l < W; ++l) {
    nx[l] = a.normal[0][v0 + l];
    ny[l] = a.normal[1][v0 + l];
    nz[l] = a.normal[2][v0 + l];
    ex[l] = a.view[0][v0 + l];
    ey[l] = a.view[1][v0 + l];
    ez[l] = a.view[2][v0 + l];
  }
  for (int l = 0; l < W; ++l) ne_dot[l] = nx[l] * ex[l] + ny[l] * ey[l] + nz[l] * ez[l];
  int np = 0;
  for (int p = p_begin; p < p_end; ++p) {
    const SampleBlock* blocks = a.photos[p] + batch * kBlocks;
    // The light at each lane: the photo's direction, or a near lamp's per vertex.
    float lx[W], ly[W], lz[W], fall[W];
    for (int l = 0; l < W; ++l) {
      lx[l] = a.light_dir[3 * p];
      ly[l] = a.light_dir[3 * p + 1];
      lz[l] = a.light_dir[3 * p + 2];
      fall[l] = 1.0f;
    }
    if (a.lamp && a.lamp[4 * p + 3] > 0.f) NearLampLanes(a.lamp + 4 * p, px, py, pz, lx, ly, lz, fall);
    uint32_t hr[W], hg[W], hb[W], fl[W];
    for (int j = 0; j < kBlocks; ++j)
      for (int i = 0; i < kBlockLanes; ++i) {
        hr[j * kBlockLanes + i] = blocks[j].r[i];
        hg[j * kBlockLanes + i] = blocks[j].g[i];
        hb[j * kBlockLanes + i] = blocks[j].b[i];
        fl[j * kBlockLanes + i] = blocks[j].flags[i];
      }
    float *r = bt->r + np * W, *g = bt->g + np * W, *b = bt->b + np * W;
    float *nl = bt->nl + np * W, *lg = bt->log_re + np * W, *u = bt->usable + np * W, *fa = bt->fall + np * W;
    int32_t ok[W], lit[W];
    float d[W], re[W];
    for (int l = 0; l < W; ++l) {
      ok[l] = ((fl[l] & kUnusableBits) == 0 ? 1 : 0) & vfit[l] & (first_photo ? (p >= first_photo[l] ? 1 : 0) : 1);
      d[l] = nx[l] * lx[l] + ny[l] * ly[l] + nz[l] * lz[l];
      const float le = ex[l] * lx[l] + ey[l] * ly[l] + ez[l] * lz[l];
      re[l] = 2.0f * d[l] * ne_dot[l] - le;
      lit[l] = ok[l] & (d[l] > 0.f ? 1 : 0);
    }
    for (int l = 0; l < W; ++l) {
      const float okf = ok[l] ? 1.f : 0.f;
      r[l] = okf * HalfToFloat(hr[l]);  // halves are finite: 0 where unusable
      g[l] = okf * HalfToFloat(hg[l]);
      b[l] = okf * HalfToFloat(hb[l]);
      u[l] = okf;
    }
    float log_re[W];
    LogLanes(re, log_re);
    for (int l = 0; l < W; ++l) {
      const int32_t has_lobe = lit[l] & (re[l] > 1e-30f ? 1 : 0);
      nl[l] = lit[l] ? d[l] * fall[l] : 0.f;
      lg[l] = has_lobe ? log_re[l] : kNoLobe;
      fa[l] = fall[l];
    }
    for (int l = 0; l < W; ++l) {
      usable[l] += lit[l];
      ok_total[l] += ok[l];
      specular[l] += ok[l] & (re[l] > cos_cone ? 1 : 0);
    }
    for (int c = 0; c < 3; ++c) light_rgb[3 * np + c] = a.light_rgb[3 * p + c];
    np += Any(ok) ? 1 : 0;
  }
  bt->num_photos = np;
  bt->light_rgb = light_rgb;
  return np;
}

template <int kLoss>
void FitBatch(const KernelArgs& a, std::size_t batch) {
  const std::size_t v0 = batch * W;
  const bool fused = !a.two_pass;
  // Lanes refitted: every fitted vertex, or those of a.refine. The others keep their
  // state bit for bit; a batch with none is not even decoded.
  int32_t vfit[W], run[W];
  for (int l = 0; l < W; ++l) {
    vfit[l] = a.fit_vertex[v0 + l] ? 1 : 0;
    run[l] = a.refine ? (a.refine[v0 + l] ? 1 : 0) : 1;
  }
  if (!Any(run)) return;
  const int np_all = a.num_photos;
  const float s = a.loss_scale;
  float* sp = a.scratch;
  // Per kept photo: W lanes each of r, g, b, n_dot_l, ln(R.E), usable, falloff; then its S.
  Batch bt{0, sp, sp + np_all * W, sp + 2 * np_all * W, sp + 3 * np_all * W, sp + 4 * np_all * W,
           sp + 5 * np_all * W, sp + 6 * np_all * W, sp + 7 * np_all * W};
  float* light_rgb = sp + 7 * np_all * W;

  int32_t usable[W] = {}, specular[W] = {}, ok_total[W] = {};
  DecodePhotos(a, batch, 0, np_all, vfit, nullptr, &bt, light_rgb, usable, specular, ok_total);

  Theta th;
  for (int k = 0; k < 5; ++k)
    for (int l = 0; l < W; ++l) th.t[k][l] = a.state.theta[k][v0 + l];
  uint8_t status_in[W];
  for (int l = 0; l < W; ++l) status_in[l] = a.state.status[v0 + l];
  float cost[W], lambda[W];
  float ne[kNe][W], cand_ne[kNe][W];
  int32_t solved[W], accepted[W];
  float drop[W];

  if (a.fixed_cycles > 0) {
    // Benchmark mode (as RunFixedCycles and the shader), no early exit. Fused: one
    // pass at the start for the cost and the normal equations, then one pass per
    // cycle (the candidate's cost and normal equations). Two-pass: a normal-equation
    // pass and a cost pass per cycle.
    if (fused) NormalPass<kLoss, true>(bt, th, s, ne, cost);
    else CostPass<kLoss>(bt, th, s, cost);
    for (int l = 0; l < W; ++l) lambda[l] = 1e-3f;
    for (int it = 0; it < a.fixed_cycles; ++it) {
      if (!fused) NormalPass<kLoss, false>(bt, th, s, ne, nullptr);
      Trial<kLoss>(bt, s, ne, lambda, &th, cost, accepted, solved, drop, fused ? cand_ne : nullptr);
      if (fused) KeepWhere(accepted, cand_ne, ne);
      for (int l = 0; l < W; ++l)
        lambda[l] = accepted[l] ? Max(lambda[l] * 0.3f, 1e-9f) : Min(lambda[l] * 10.f, 1e10f);
    }
    for (int k = 0; k < 5; ++k)
      for (int l = 0; l < W; ++l) a.state.theta[k][v0 + l] = run[l] ? th.t[k][l] : a.state.theta[k][v0 + l];
    for (int l = 0; l < W; ++l) a.state.cost[v0 + l] = run[l] ? cost[l] : a.state.cost[v0 + l];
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
  int32_t active[W], need_ne[W], converged[W], iters[W];
  for (int l = 0; l < W; ++l) {
    active[l] = cls_full[l] & run[l] & (a.max_iterations > 0 ? 1 : 0);
    need_ne[l] = active[l];
    converged[l] = 0;
    iters[l] = 0;
    lambda[l] = 1e-3f;
  }
  // The cost at the start. Fused, where no lane needs the linear start: it comes out
  // of the first normal-equation pass instead (the same function of theta).
  bool cost_known = false;
  if (!fused || Any(need_init) || !Any(active)) {
    CostPass<kLoss>(bt, th, s, cost);
    cost_known = true;
  }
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
  float held[kNe][W] = {};
  bool first = true;
  while (Any(active)) {
    int32_t want[W];
    for (int l = 0; l < W; ++l) want[l] = active[l] & need_ne[l];
    if (Any(want)) {
      // Fused, the normal equations after an accepted step are already held.
      if (!fused || first) {
        if (!cost_known) NormalPass<kLoss, true>(bt, th, s, ne, cost);
        else NormalPass<kLoss, false>(bt, th, s, ne, nullptr);
        cost_known = true;
        KeepWhere(want, ne, held);
      }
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
    first = false;
    float prev[W];
    for (int l = 0; l < W; ++l) prev[l] = cost[l];
    Theta before = th;
    Trial<kLoss>(bt, s, held, lambda, &th, cost, accepted, solved, drop, fused ? cand_ne : nullptr);
    // Inactive lanes keep what they had.
    for (int k = 0; k < 5; ++k)
      for (int l = 0; l < W; ++l) th.t[k][l] = active[l] ? th.t[k][l] : before.t[k][l];
    int32_t keep[W];
    for (int l = 0; l < W; ++l) {
      const bool act = active[l] != 0;
      const bool acc = act & (accepted[l] != 0);
      keep[l] = acc ? 1 : 0;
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
    if (fused) KeepWhere(keep, cand_ne, held);
  }

  if (a.finish) {
    float h[12][W], psi2[W], dpsi[W], sse[W], median[W];
    int32_t ok_count[W];
    for (int l = 0; l < W; ++l) ok_count[l] = ok_total[l];
    FinishPass<kLoss>(bt, th, s, ok_count, light_rgb + 3 * np_all, h, psi2, dpsi, sse, median);
    const FinishArrays& f = *a.finish;
    for (int l = 0; l < W; ++l) {
      if (!run[l]) continue;
      for (int k = 0; k < 12; ++k) f.h[k][v0 + l] = h[k][l];
      f.sum_psi2[v0 + l] = psi2[l];
      f.sum_dpsi[v0 + l] = dpsi[l];
      f.sse[v0 + l] = sse[l];
      f.median_abs_r[v0 + l] = median[l];
      f.num_usable[v0 + l] = ok_total[l];
      f.num_specular[v0 + l] = specular[l];
    }
  }
  // The linearisation at the final theta (fused: `held` is always the normal equations
  // at th), where LM ran: what the linearised update starts from.
  // Diffuse lanes (no LM) get theirs from one more normal-equation pass.
  const bool keep_lin = a.lin && fused && !a.minimize_only;
  int32_t has_lin[W];
  for (int l = 0; l < W; ++l) has_lin[l] = keep_lin && run[l] && ((cls_full[l] && iters[l] > 0) || cls_diffuse[l]) ? 4 : 0;
  if (keep_lin) {
    const LinearisedArrays& lin = *a.lin;
    int32_t diffuse_lin[W];
    for (int l = 0; l < W; ++l) diffuse_lin[l] = has_lin[l] && cls_diffuse[l] ? 1 : 0;
    if (Any(diffuse_lin)) {
      NormalPass<kLoss, false>(bt, th, s, ne, nullptr);
      KeepWhere(diffuse_lin, ne, held);
    }
    for (int l = 0; l < W; ++l) {
      if (!has_lin[l]) continue;
      for (int k = 0; k < kNe; ++k) lin.ne[k][v0 + l] = held[k][l];
      for (int k = 0; k < 5; ++k) lin.theta[k][v0 + l] = th.t[k][l];
      lin.cost[v0 + l] = cost[l];
      lin.covered[v0 + l] = np_all;
      lin.absorbed[v0 + l] = 0;
    }
  }
  for (int k = 0; k < 5; ++k)
    for (int l = 0; l < W; ++l) a.state.theta[k][v0 + l] = run[l] ? th.t[k][l] : a.state.theta[k][v0 + l];
  for (int l = 0; l < W; ++l) {
    if (!run[l]) continue;
    const bool none = !cls_full[l] && !cls_diffuse[l];
    a.state.cost[v0 + l] = none ? 0.f : cost[l];  // as FitVertexRobust: no usable lit sample, no cost
    a.state.iterations[v0 + l] = iters[l];
    a.state.status[v0 + l] = static_cast<uint8_t>(cls_full[l] ? ((converged[l] ? 1 : 0) | 2 | has_lin[l]) : 1 | has_lin[l]);
  }
}

// The linearised update of one batch (simd_kernel.h, LinearisedArrays): the lanes of
// a.refine whose linearisation is valid take one damped Gauss-Newton step on it plus
// the new photos' normal equations at theta_lin (diffuse lanes: the albedo's IRLS
// step, ks staying 0, unless a new photo brings their first specular sample); the
// rest are marked in a.verify (with a.provisional, a full lane whose step goes past
// the bounds is updated but for its theta, its step scaled back onto them written to
// a.provisional_theta, and marked there instead). Status bits: 1 converged, 2 full
// (warm) state, 4 a linearisation is held.
template <int kLoss>
void UpdateBatch(const KernelArgs& a, std::size_t batch) {
  const std::size_t v0 = batch * W;
  const LinearisedArrays& lin = *a.lin;
  const int np_all = a.num_photos;
  int32_t run[W], elig[W], first[W], diffuse[W];
  int p_begin = np_all;
  for (int l = 0; l < W; ++l) {
    const std::size_t v = v0 + l;
    run[l] = a.refine[v] ? 1 : 0;
    const uint8_t st = a.state.status[v];
    const int32_t has = (st & 4) ? 1 : 0, full = (st & 2) ? 1 : 0;
    const int32_t covered = has ? lin.covered[v] : 0;
    const int absorbed = lin.absorbed[v] + (np_all - covered);
    diffuse[l] = !full;
    elig[l] = run[l] & (a.fit_vertex[v] ? 1 : 0) & has & (covered <= np_all ? 1 : 0) &
              (absorbed <= a.lin_max_photos ? 1 : 0);
    first[l] = covered;
    if (elig[l] && covered < p_begin) p_begin = covered;
  }
  for (int l = 0; l < W; ++l) a.verify[v0 + l] = static_cast<uint8_t>(run[l] & !elig[l]);
  if (a.provisional)
    for (int l = 0; l < W; ++l) a.provisional[v0 + l] = 0;
  if (!Any(elig)) return;
  const float s = a.loss_scale;
  float* sp = a.scratch;
  Batch bt{0, sp, sp + np_all * W, sp + 2 * np_all * W, sp + 3 * np_all * W, sp + 4 * np_all * W,
           sp + 5 * np_all * W, sp + 6 * np_all * W, sp + 7 * np_all * W};
  float* light_rgb = sp + 7 * np_all * W;
  int32_t usable[W] = {}, specular[W] = {}, ok_new[W] = {};
  DecodePhotos(a, batch, p_begin, np_all, elig, first, &bt, light_rgb, usable, specular, ok_new);
  Theta th_lin;
  for (int k = 0; k < 5; ++k)
    for (int l = 0; l < W; ++l) th_lin.t[k][l] = lin.theta[k][v0 + l];
  float ne[kNe][W], cost_new[W], h[12][W], psi2[W], dpsi[W], sse[W];
  NormalPass<kLoss, true>(bt, th_lin, s, ne, cost_new);
  FinishPass<kLoss>(bt, th_lin, s, ok_new, light_rgb + 3 * np_all, h, psi2, dpsi, sse, nullptr);
  for (int k = 0; k < kNe; ++k)
    for (int l = 0; l < W; ++l) ne[k][l] += lin.ne[k][v0 + l];
  float lambda[W], step[5][W];
  int32_t solved[W];
  for (int l = 0; l < W; ++l) lambda[l] = 1e-3f;  // the LM start's damping
  DampedSolve(ne, lambda, step, solved);
  Theta cand;
  for (int k = 0; k < 5; ++k)
    for (int l = 0; l < W; ++l) cand.t[k][l] = th_lin.t[k][l] + (solved[l] ? step[k][l] : 0.f);
  // Diffuse lanes: per channel a += g_c / h_cc (SolveDiffuseAlbedo's IRLS step), ks 0.
  for (int c = 0; c < 3; ++c)
    for (int l = 0; l < W; ++l) {
      const float hcc = ne[c][l];
      const float q = th_lin.t[c][l] + ne[12 + c][l] / (hcc > 0.f ? hcc : 1.f);
      cand.t[c][l] = diffuse[l] ? (hcc > 0.f ? q : th_lin.t[c][l]) : cand.t[c][l];
    }
  for (int k = 3; k < 5; ++k)
    for (int l = 0; l < W; ++l) cand.t[k][l] = diffuse[l] ? th_lin.t[k][l] : cand.t[k][l];
  Project(&cand);
  int32_t upd[W], prov[W];
  for (int l = 0; l < W; ++l) {
    float big = 0.f;
    for (int k = 0; k < 4; ++k) big = Max(big, Abs(cand.t[k][l] - th_lin.t[k][l]) - a.lin_max_step);
    big = Max(big, Abs(cand.t[4][l] - th_lin.t[4][l]) - a.lin_max_log_shininess_step);
    const int32_t ok = diffuse[l] ? (specular[l] == 0 ? 1 : 0) : solved[l];
    const int32_t within = big <= 0.f ? 1 : 0;
    // Past the bounds, where the caller takes it, a full lane is updated provisionally:
    // its sums and linearisation take the photo, its state stays (the warm start of
    // the verified fits: a step scaled back onto the bounds can leave ks stranded near
    // 0, where LM neither moves it nor restarts the lobe), and the step scaled back
    // onto the bounds, direction kept, goes to provisional_theta (a point between two
    // feasible ones, so feasible).
    prov[l] = a.provisional && elig[l] && ok && !diffuse[l] && !within ? 1 : 0;
    upd[l] = elig[l] & ok & (within | prov[l]);
  }
  // (Most batches have none: the steady state reads and writes nothing more.)
  if (Any(prov)) {
    for (int l = 0; l < W; ++l) {
      a.provisional[v0 + l] = static_cast<uint8_t>(prov[l]);
      if (!prov[l]) continue;
      float share = 1.f;
      for (int k = 0; k < 5; ++k) {
        const float d = Abs(cand.t[k][l] - th_lin.t[k][l]), bound = k < 4 ? a.lin_max_step : a.lin_max_log_shininess_step;
        share = d > bound ? Min(share, bound / d) : share;
      }
      for (int k = 0; k < 5; ++k) a.provisional_theta[k][v0 + l] = th_lin.t[k][l] + share * (cand.t[k][l] - th_lin.t[k][l]);
    }
  }
  // Written with selects (no per-lane branches): the updated lanes take the new values.
  const FinishArrays& f = *a.finish;
  for (int l = 0; l < W; ++l) a.verify[v0 + l] = static_cast<uint8_t>(a.verify[v0 + l] | (elig[l] & !upd[l]));
  for (int k = 0; k < kNe; ++k)
    for (int l = 0; l < W; ++l) lin.ne[k][v0 + l] = upd[l] ? ne[k][l] : lin.ne[k][v0 + l];
  for (int l = 0; l < W; ++l) {
    const std::size_t v = v0 + l;
    const float cost_lin = lin.cost[v] + cost_new[l];
    lin.cost[v] = upd[l] ? cost_lin : lin.cost[v];
    a.state.cost[v] = upd[l] ? cost_lin : a.state.cost[v];  // the cost at theta_lin until a verified fit
    const int absorbed = lin.absorbed[v] + (np_all - lin.covered[v]);
    lin.absorbed[v] = static_cast<uint8_t>(upd[l] ? absorbed : lin.absorbed[v]);
    lin.covered[v] = upd[l] ? np_all : lin.covered[v];
    a.state.iterations[v] = upd[l] ? 1 : a.state.iterations[v];
    // Not converged: a background refit verifies it.
    a.state.status[v] = static_cast<uint8_t>(upd[l] ? ((diffuse[l] ? 0 : 2) | 4) : a.state.status[v]);
    f.sum_psi2[v] += upd[l] ? psi2[l] : 0.f;
    f.sum_dpsi[v] += upd[l] ? dpsi[l] : 0.f;
    f.sse[v] += upd[l] ? sse[l] : 0.f;
    f.num_usable[v] += upd[l] ? ok_new[l] : 0;
    f.num_specular[v] += upd[l] ? specular[l] : 0;
  }
  for (int k = 0; k < 5; ++k)
    for (int l = 0; l < W; ++l)
      a.state.theta[k][v0 + l] = (upd[l] & !prov[l]) ? cand.t[k][l] : a.state.theta[k][v0 + l];
  for (int k = 0; k < 12; ++k)
    for (int l = 0; l < W; ++l) f.h[k][v0 + l] += upd[l] ? h[k][l] : 0.f;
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

void UpdateBatches(const KernelArgs& a, std::size_t begin, std::size_t end) {
  for (std::size_t b = begin; b < end; ++b) {
    if (a.loss == 2) UpdateBatch<2>(a, b);
    else if (a.loss == 1) UpdateBatch<1>(a, b);
    else UpdateBatch<0>(a, b);
  }
}
