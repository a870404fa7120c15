/* The kernel Nyström elementwise maps (host/nystrom/map_ops.c; thesis eq. 5.6).
 *
 * forward: the sampled columns of one channel, de-interleaved, clamped at 0, divided by the
 *          channel's scale and mapped by f(x) = x^gamma: the left operand of the GEMMs.
 * inverse: T = scale * f^-1(K) on a GEMM output block, written into the interleaved result while
 *          the block is still in cache. f^-1(v) = max(v, 0)^(1/gamma): a negative reconstructed
 *          kernel value (outside the range of f) becomes 0. Identity mode skips the clamp.
 * One work item per element; the global size may be rounded up past count. */

/* x^y for x >= 0, y > 0, as 2^(y log2 x): OpenCL's powr is 30-50x slower on PoCL (measured
 * 120-300 ns an element on a 2-core EPYC against 3-5 ns for this). log2 x = e + log2(m) with the
 * exponent e split off exactly, m in [sqrt(1/2), sqrt(2)), log2(m) by the atanh series; the
 * products y e and y log2(m) keep their rounding errors (fma) and the integer part of the sum
 * scales 2^f, |f| <= 1/2, a degree-7 Taylor polynomial. Error about 2 + |y|/2 ulp (6.9 ulp at y =
 * 16). Subnormal x is scaled by 2^64 first; results below FLT_MIN flush to 0. */
static float coh_nystrom_powr(float x, float y) {
  const int sub = x < 1.17549435e-38f;
  const float xs = sub ? x * 18446744073709551616.0f : x;
  const int bits = as_int(xs);
  int e = ((bits >> 23) & 0xff) - (sub ? 191 : 127);
  float m = as_float((bits & 0x007fffff) | 0x3f800000); /* [1, 2) */
  const int high = m > 1.41421356f;
  m = high ? 0.5f * m : m;
  e = high ? e + 1 : e;
  const float t = (m - 1.0f) / (m + 1.0f);
  const float t2 = t * t;
  const float series =
      t2 *
      (0.333333333f + t2 * (0.2f + t2 * (0.142857143f + t2 * (0.111111111f + t2 * 0.0909090909f))));
  const float l = 2.88539008f * (t + t * series); /* log2(m) = 2 atanh(t) / ln 2 */
  const float ef = (float)e;
  const float p = y * ef, pe = fma(y, ef, -p);
  const float q = y * l, qe = fma(y, l, -q);
  const float hi = p + q, bv = hi - p;
  const float lo = (p - (hi - bv)) + (q - bv); /* two-sum: hi + lo = p + q exactly */
  const float n = rint(hi);
  const float z = 0.693147181f * ((hi - n) + (lo + pe + qe));
  const float ex =
      1.0f + z * (1.0f + z * (0.5f + z * (0.166666667f +
                                          z * (0.0416666667f +
                                               z * (0.00833333333f +
                                                    z * (0.00138888889f + z * 0.000198412698f))))));
  const float r = ex * as_float(((int)clamp(n, -126.0f, 127.0f) + 127) << 23);
  return x == 0.0f || n < -126.0f ? 0.0f : n > 127.0f ? INFINITY : r;
}

__kernel void coh_nystrom_forward(__global const float *src, __global float *dst, int count,
                                  int channels, int channel, int mode, float gamma,
                                  float inv_scale) {
  const int e = (int)get_global_id(0);
  if (e >= count) return;
  const float x = fmax(src[(size_t)e * (size_t)channels + (size_t)channel], 0.0f) * inv_scale;
  dst[e] = mode ? coh_nystrom_powr(x, gamma) : x;
}

__kernel void coh_nystrom_inverse(__global const float *src, __global float *dst, int count,
                                  int channels, int channel, int mode, float inv_gamma,
                                  float scale) {
  const int e = (int)get_global_id(0);
  if (e >= count) return;
  const float v = src[e];
  dst[(size_t)e * (size_t)channels + (size_t)channel] =
      mode ? scale * coh_nystrom_powr(fmax(v, 0.0f), inv_gamma) : scale * v;
}
