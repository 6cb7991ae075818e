// The mixed-precision bond loops: one per instruction set, the same arithmetic and order in each
// (bond_kernels.hpp). The default build targets any x86-64; the AVX2 and AVX-512 loops carry
// their own target attributes and run only where the CPU reports them (__builtin_cpu_supports).
// This file is compiled with -ffp-contract=off (CMakeLists.txt): no multiply-add is fused unless
// written, so every instruction set rounds the same way.
#include "bond_kernels.hpp"

// GCC 12's intrinsic headers seed results with _mm*_undefined_*(), which -Wmaybe-uninitialized
// reports at the header's lines once inlined here: a known false positive.
#pragma GCC diagnostic push
#if !defined(__clang__)  // clang (the fuzz build) has no such warning and would warn about the name
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <immintrin.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace pdlab::bondk {
namespace {

// Bond k (CSR) of row i, stored at p (unit order), broke in this pass.
inline void record_break(const Rows& R, uint32_t i, uint32_t k, uint32_t p, size_t& count, int* tip) {
  R.kf[p] = 0.0f;
  R.thr[p] = std::numeric_limits<float>::infinity();
  R.broken[k] = 1;
  R.kf_double[k] = 0.0;
  ++count;
  *tip |= R.near_tip[i];
}

// The fixed reduction of a single row's kLanes lane sums: s[l] += s[l + h] for h = 8, 4, 2, 1.
inline double reduce16(double* s) {
  for (int h = 8; h >= 1; h /= 2)
    for (int l = 0; l < h; ++l) s[l] = s[l] + s[l + h];
  return s[0];
}

// Points of a bond that come (nearly) together, which happens once fragments fly (no contact
// model): |e|^2 = |xi|^2 + d loses every digit in float and may round below 0, and at e = 0 the
// force's denominator |xi| |e| + |e|^2 is 0; 0 * NaN or 0 * inf then poisons even a broken bond
// (kf = 0). So |e|^2 is clamped at 0 and the denominator at |xi|^2 2^-40: f stays finite (f e -> 0
// as e -> 0) and broken bonds give exactly 0. Both clamps are exact no-ops for any bond whose
// length has not shrunk by a factor of about 1e12. (In double the same points rarely coincide.)
inline constexpr float kDenomFloor = 0x1p-40f;

// ------------------------------------------------------------------ scalar (any x86-64)
// One bond: d, and with Force its force f e into (sx, sy); returns whether it broke.
template <bool Force, bool Break, bool Energy = false>
inline void bond_scalar(const Rows& R, uint32_t i, uint32_t j, uint32_t p, uint32_t k, uint32_t pk, float uix,
                        float uiy, double& sx, double& sy, size_t& count, int* tip) {
  const float xx = R.xx[p], xy = R.xy[p];
  const float etx = R.ux[j] - uix, ety = R.uy[j] - uiy;
  const float ex = xx + etx, ey = xy + ety;
  const float d = std::fma(etx, ex + xx, ety * (ey + xy));
  float kf = Force ? R.kf[pk] : 0.0f;
  if (Break && d > R.thr[pk]) [[unlikely]] {
    record_break(R, i, k, pk, count, tip);
    kf = 0.0f;
  }
  if (Force && Energy) {  // w = c s^2 |xi| beta V_j / 4 = kf |xi|^2 s^2 / 4, s = d / (|xi| r + |xi|^2)
    const float r = std::sqrt(std::max(R.len2[p] + d, 0.0f));
    const float q = d / std::fma(R.len[p], r, R.len2[p]);
    sx += static_cast<double>(0.25f * kf * R.len2[p] * q * q);
  } else if (Force) {
    const float r2 = std::max(R.len2[p] + d, 0.0f), r = std::sqrt(r2);
    const float f = kf * (d / std::max(std::fma(R.len[p], r, r2), R.len2[p] * kDenomFloor));
    sx += static_cast<double>(f * ex);
    sy += static_cast<double>(f * ey);
  }
}

template <bool Force, bool Break, bool Energy = false>
size_t units_scalar(const Rows& R, uint32_t u0, uint32_t u1, double* a, int* tip) {
  size_t count = 0;
  for (uint32_t q = u0; q < u1; ++q) {
    const Unit U = R.units[q];
    if (U.nrows > 0) {  // a group: each row in bond order
      for (uint32_t l = 0; l < U.nrows; ++l) {
        const uint32_t i = U.row0 + l, k0 = R.off[i];
        double sx = 0, sy = 0;
        for (uint32_t t = 0; t < U.nb; ++t)
          bond_scalar<Force, Break, Energy>(R, i, i + R.dj[U.tpl + t], U.tpl + t, k0 + t, U.pbase + kLanes * t + l, R.ux[i],
                                    R.uy[i], sx, sy, count, tip);
        if (Energy) a[i] = sx;
        else if (Force) a[2 * i] = sx * R.inv_rho[i], a[2 * i + 1] = sy * R.inv_rho[i];
      }
    } else {  // a single row: lanes
      const uint32_t i = U.row0, k0 = R.off[i];
      double sx[kLanes] = {}, sy[kLanes] = {};
      for (uint32_t b = 0; b < U.nb; ++b)
        bond_scalar<Force, Break, Energy>(R, i, i + R.dj[U.tpl + b], U.tpl + b, k0 + b, U.pbase + b, R.ux[i], R.uy[i],
                                  sx[b % kLanes], sy[b % kLanes], count, tip);
      if (Energy) a[i] = reduce16(sx);
      else if (Force) a[2 * i] = reduce16(sx) * R.inv_rho[i], a[2 * i + 1] = reduce16(sy) * R.inv_rho[i];
    }
  }
  return count;
}

// ------------------------------------------------------------------ AVX2 + FMA (8 lanes)
#define PDLAB_AVX2 __attribute__((target("avx2,fma")))

// d, and the deformed bond (ex, ey), from the relative displacement and xi.
PDLAB_AVX2 inline __m256 stretch_avx2(__m256 etx, __m256 ety, __m256 xx, __m256 xy, __m256& ex, __m256& ey) {
  ex = _mm256_add_ps(xx, etx), ey = _mm256_add_ps(xy, ety);
  return _mm256_fmadd_ps(etx, _mm256_add_ps(ex, xx), _mm256_mul_ps(ety, _mm256_add_ps(ey, xy)));
}
PDLAB_AVX2 inline __m256 force_avx2(__m256 kf, __m256 d, __m256 len, __m256 len2) {
  const __m256 r2 = _mm256_max_ps(_mm256_add_ps(len2, d), _mm256_setzero_ps()), r = _mm256_sqrt_ps(r2);
  const __m256 den = _mm256_max_ps(_mm256_fmadd_ps(len, r, r2), _mm256_mul_ps(len2, _mm256_set1_ps(kDenomFloor)));
  return _mm256_mul_ps(kf, _mm256_div_ps(d, den));
}
PDLAB_AVX2 inline __m256 energy_avx2(__m256 kf, __m256 d, __m256 len, __m256 len2) {
  const __m256 r = _mm256_sqrt_ps(_mm256_max_ps(_mm256_add_ps(len2, d), _mm256_setzero_ps()));
  const __m256 q = _mm256_div_ps(d, _mm256_fmadd_ps(len, r, len2));
  return _mm256_mul_ps(_mm256_mul_ps(_mm256_mul_ps(_mm256_mul_ps(_mm256_set1_ps(0.25f), kf), len2), q), q);
}
// s[0] += lanes 0-3 of v, s[1] += lanes 4-7, in double.
PDLAB_AVX2 inline void accumulate_avx2(__m256d* s, __m256 v) {
  s[0] = _mm256_add_pd(s[0], _mm256_cvtps_pd(_mm256_castps256_ps128(v)));
  s[1] = _mm256_add_pd(s[1], _mm256_cvtps_pd(_mm256_extractf128_ps(v, 1)));
}
PDLAB_AVX2 inline __m256 clear_lanes_avx2(__m256 v, int bits) {
  const __m256i bit = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
  const __m256i hit = _mm256_and_si256(_mm256_set1_epi32(bits), bit);
  return _mm256_and_ps(v, _mm256_castsi256_ps(_mm256_cmpeq_epi32(hit, _mm256_setzero_si256())));
}

template <bool Force, bool Break, bool Energy = false>
PDLAB_AVX2 void group_avx2(const Rows& R, const Unit& U, double* a, int* tip, size_t& count) {
  for (uint32_t h = 0; h < 2 && 8 * h < U.nrows; ++h) {  // rows row0 + 8h ... + 7
    const uint32_t i0 = U.row0 + 8 * h;
    const __m256 uix = _mm256_loadu_ps(R.ux + i0), uiy = _mm256_loadu_ps(R.uy + i0);
    __m256d sx[2] = {_mm256_setzero_pd(), _mm256_setzero_pd()}, sy[2] = {sx[0], sx[0]};
    for (uint32_t t = 0; t < U.nb; ++t) {
      const uint32_t p = U.tpl + t, pk = U.pbase + kLanes * t + 8 * h;
      const long j0 = static_cast<long>(i0) + R.dj[p];
      __m256 ex, ey;
      const __m256 d = stretch_avx2(_mm256_sub_ps(_mm256_loadu_ps(R.ux + j0), uix),
                                    _mm256_sub_ps(_mm256_loadu_ps(R.uy + j0), uiy), _mm256_set1_ps(R.xx[p]),
                                    _mm256_set1_ps(R.xy[p]), ex, ey);
      __m256 kf = Force ? _mm256_load_ps(R.kf + pk) : _mm256_setzero_ps();
      if (Break) {
        const int brk = _mm256_movemask_ps(_mm256_cmp_ps(d, _mm256_load_ps(R.thr + pk), _CMP_GT_OQ));
        if (brk) [[unlikely]] {
          for (uint32_t l = 0; l < 8; ++l)
            if (brk >> l & 1) record_break(R, i0 + l, R.off[i0 + l] + t, pk + l, count, tip);
          kf = clear_lanes_avx2(kf, brk);
        }
      }
      if (Energy) {
        accumulate_avx2(sx, energy_avx2(kf, d, _mm256_set1_ps(R.len[p]), _mm256_set1_ps(R.len2[p])));
      } else if (Force) {
        const __m256 f = force_avx2(kf, d, _mm256_set1_ps(R.len[p]), _mm256_set1_ps(R.len2[p]));
        accumulate_avx2(sx, _mm256_mul_ps(f, ex));
        accumulate_avx2(sy, _mm256_mul_ps(f, ey));
      }
    }
    if (Force) {
      alignas(32) double tx[8], ty[8];
      _mm256_store_pd(tx, sx[0]), _mm256_store_pd(tx + 4, sx[1]);
      _mm256_store_pd(ty, sy[0]), _mm256_store_pd(ty + 4, sy[1]);
      for (uint32_t l = 0; l < 8 && 8 * h + l < U.nrows; ++l)
        if (Energy) a[i0 + l] = tx[l];
        else a[2 * (i0 + l)] = tx[l] * R.inv_rho[i0 + l], a[2 * (i0 + l) + 1] = ty[l] * R.inv_rho[i0 + l];
    }
  }
}

PDLAB_AVX2 inline double hsum_avx2(__m256d a0, __m256d a1, __m256d a2, __m256d a3) {
  // a0: lanes 0-3, a1: 4-7, a2: 8-11, a3: 12-15. h = 8: (a0 + a2, a1 + a3); h = 4: their sum.
  const __m256d t4 = _mm256_add_pd(_mm256_add_pd(a0, a2), _mm256_add_pd(a1, a3));
  const __m128d t2 = _mm_add_pd(_mm256_castpd256_pd128(t4), _mm256_extractf128_pd(t4, 1));
  return _mm_cvtsd_f64(_mm_add_sd(t2, _mm_unpackhi_pd(t2, t2)));
}

template <bool Force, bool Break, bool Energy = false>
PDLAB_AVX2 void single_avx2(const Rows& R, const Unit& U, double* a, int* tip, size_t& count) {
  const uint32_t i = U.row0, k0 = R.off[i];
  const __m256 uix = _mm256_set1_ps(R.ux[i]), uiy = _mm256_set1_ps(R.uy[i]);
  const __m256i vi = _mm256_set1_epi32(static_cast<int>(i));
  const __m256i iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  __m256d s[8];  // x: lanes 0-3, 4-7, 8-11, 12-15; then y
  for (auto& v : s) v = _mm256_setzero_pd();
  for (uint32_t b = 0; b < U.nb; b += 8) {
    const uint32_t p = U.tpl + b, pk = U.pbase + b, h = b / 8 % 2;
    // Gathers merge into zero under the live mask: the plain form merges into whatever register
    // the compiler picks, a false dependency that serialises the loop.
    const __m256 live = _mm256_castsi256_ps(_mm256_cmpgt_epi32(_mm256_set1_epi32(static_cast<int>(U.nb - b)), iota));
    const __m256i j = _mm256_add_epi32(vi, _mm256_load_si256(reinterpret_cast<const __m256i*>(R.dj + p)));
    __m256 ex, ey;
    const __m256 d =
        stretch_avx2(_mm256_sub_ps(_mm256_mask_i32gather_ps(_mm256_setzero_ps(), R.ux, j, live, 4), uix),
                     _mm256_sub_ps(_mm256_mask_i32gather_ps(_mm256_setzero_ps(), R.uy, j, live, 4), uiy),
                     _mm256_load_ps(R.xx + p), _mm256_load_ps(R.xy + p), ex, ey);
    __m256 kf = Force ? _mm256_load_ps(R.kf + pk) : _mm256_setzero_ps();
    if (Break) {
      const int brk = _mm256_movemask_ps(_mm256_cmp_ps(d, _mm256_load_ps(R.thr + pk), _CMP_GT_OQ));
      if (brk) [[unlikely]] {
        for (uint32_t l = 0; l < 8; ++l)
          if (brk >> l & 1) record_break(R, i, k0 + b + l, pk + l, count, tip);
        kf = clear_lanes_avx2(kf, brk);
      }
    }
    if (Energy) {
      accumulate_avx2(s + 2 * h, energy_avx2(kf, d, _mm256_load_ps(R.len + p), _mm256_load_ps(R.len2 + p)));
    } else if (Force) {
      const __m256 f = force_avx2(kf, d, _mm256_load_ps(R.len + p), _mm256_load_ps(R.len2 + p));
      accumulate_avx2(s + 2 * h, _mm256_mul_ps(f, ex));
      accumulate_avx2(s + 4 + 2 * h, _mm256_mul_ps(f, ey));
    }
  }
  if (Energy) {
    a[i] = hsum_avx2(s[0], s[1], s[2], s[3]);
  } else if (Force) {
    a[2 * i] = hsum_avx2(s[0], s[1], s[2], s[3]) * R.inv_rho[i];
    a[2 * i + 1] = hsum_avx2(s[4], s[5], s[6], s[7]) * R.inv_rho[i];
  }
}

template <bool Force, bool Break, bool Energy = false>
PDLAB_AVX2 size_t units_avx2(const Rows& R, uint32_t u0, uint32_t u1, double* a, int* tip) {
  size_t count = 0;
  for (uint32_t q = u0; q < u1; ++q) {
    if (R.units[q].nrows > 0)
      group_avx2<Force, Break, Energy>(R, R.units[q], a, tip, count);
    else
      single_avx2<Force, Break, Energy>(R, R.units[q], a, tip, count);
  }
  return count;
}

// ------------------------------------------------------------------ AVX-512F (16 lanes)
#define PDLAB_AVX512 __attribute__((target("avx2,fma,avx512f")))

PDLAB_AVX512 inline __m512 stretch_avx512(__m512 etx, __m512 ety, __m512 xx, __m512 xy, __m512& ex, __m512& ey) {
  ex = _mm512_add_ps(xx, etx), ey = _mm512_add_ps(xy, ety);
  return _mm512_fmadd_ps(etx, _mm512_add_ps(ex, xx), _mm512_mul_ps(ety, _mm512_add_ps(ey, xy)));
}
PDLAB_AVX512 inline __m512 force_avx512(__m512 kf, __m512 d, __m512 len, __m512 len2) {
  const __m512 r2 = _mm512_max_ps(_mm512_add_ps(len2, d), _mm512_setzero_ps()), r = _mm512_sqrt_ps(r2);
  const __m512 den = _mm512_max_ps(_mm512_fmadd_ps(len, r, r2), _mm512_mul_ps(len2, _mm512_set1_ps(kDenomFloor)));
  return _mm512_mul_ps(kf, _mm512_div_ps(d, den));
}
PDLAB_AVX512 inline __m512 energy_avx512(__m512 kf, __m512 d, __m512 len, __m512 len2) {
  const __m512 r = _mm512_sqrt_ps(_mm512_max_ps(_mm512_add_ps(len2, d), _mm512_setzero_ps()));
  const __m512 q = _mm512_div_ps(d, _mm512_fmadd_ps(len, r, len2));
  return _mm512_mul_ps(_mm512_mul_ps(_mm512_mul_ps(_mm512_mul_ps(_mm512_set1_ps(0.25f), kf), len2), q), q);
}
// s[0] += lanes 0-7 of v, s[1] += lanes 8-15, in double.
PDLAB_AVX512 inline void accumulate_avx512(__m512d* s, __m512 v) {
  s[0] = _mm512_add_pd(s[0], _mm512_cvtps_pd(_mm512_castps512_ps256(v)));
  s[1] = _mm512_add_pd(s[1], _mm512_cvtps_pd(_mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd(v), 1))));
}

template <bool Force, bool Break, bool Energy = false>
PDLAB_AVX512 void group_avx512(const Rows& R, const Unit& U, double* a, int* tip, size_t& count) {
  const uint32_t i0 = U.row0;
  const __m512 uix = _mm512_loadu_ps(R.ux + i0), uiy = _mm512_loadu_ps(R.uy + i0);
  __m512d sx[2] = {_mm512_setzero_pd(), _mm512_setzero_pd()}, sy[2] = {sx[0], sx[0]};
  for (uint32_t t = 0; t < U.nb; ++t) {
    const uint32_t p = U.tpl + t, pk = U.pbase + kLanes * t;
    const long j0 = static_cast<long>(i0) + R.dj[p];
    __m512 ex, ey;
    const __m512 d = stretch_avx512(_mm512_sub_ps(_mm512_loadu_ps(R.ux + j0), uix),
                                    _mm512_sub_ps(_mm512_loadu_ps(R.uy + j0), uiy), _mm512_set1_ps(R.xx[p]),
                                    _mm512_set1_ps(R.xy[p]), ex, ey);
    __m512 kf = Force ? _mm512_load_ps(R.kf + pk) : _mm512_setzero_ps();
    if (Break) {
      const __mmask16 brk = _mm512_cmp_ps_mask(d, _mm512_load_ps(R.thr + pk), _CMP_GT_OQ);
      if (brk) [[unlikely]] {
        for (uint32_t l = 0; l < kLanes; ++l)
          if (brk >> l & 1) record_break(R, i0 + l, R.off[i0 + l] + t, pk + l, count, tip);
        kf = _mm512_maskz_mov_ps(static_cast<__mmask16>(~brk), kf);
      }
    }
    if (Energy) {
      accumulate_avx512(sx, energy_avx512(kf, d, _mm512_set1_ps(R.len[p]), _mm512_set1_ps(R.len2[p])));
    } else if (Force) {
      const __m512 f = force_avx512(kf, d, _mm512_set1_ps(R.len[p]), _mm512_set1_ps(R.len2[p]));
      accumulate_avx512(sx, _mm512_mul_ps(f, ex));
      accumulate_avx512(sy, _mm512_mul_ps(f, ey));
    }
  }
  if (Force) {
    alignas(64) double tx[16], ty[16];
    _mm512_store_pd(tx, sx[0]), _mm512_store_pd(tx + 8, sx[1]);
    _mm512_store_pd(ty, sy[0]), _mm512_store_pd(ty + 8, sy[1]);
    for (uint32_t l = 0; l < U.nrows; ++l)
      if (Energy) a[i0 + l] = tx[l];
      else a[2 * (i0 + l)] = tx[l] * R.inv_rho[i0 + l], a[2 * (i0 + l) + 1] = ty[l] * R.inv_rho[i0 + l];
  }
}

PDLAB_AVX512 inline double hsum_avx512(__m512d lo, __m512d hi) {
  // lo: lanes 0-7, hi: 8-15. h = 8: lo + hi; h = 4: its halves; h = 2, 1 as in reduce16.
  const __m512d t8 = _mm512_add_pd(lo, hi);
  const __m256d t4 = _mm256_add_pd(_mm512_castpd512_pd256(t8), _mm512_extractf64x4_pd(t8, 1));
  const __m128d t2 = _mm_add_pd(_mm256_castpd256_pd128(t4), _mm256_extractf128_pd(t4, 1));
  return _mm_cvtsd_f64(_mm_add_sd(t2, _mm_unpackhi_pd(t2, t2)));
}

template <bool Force, bool Break, bool Energy = false>
PDLAB_AVX512 void single_avx512(const Rows& R, const Unit& U, double* a, int* tip, size_t& count) {
  const uint32_t i = U.row0, k0 = R.off[i];
  const __m512 uix = _mm512_set1_ps(R.ux[i]), uiy = _mm512_set1_ps(R.uy[i]);
  const __m512i vi = _mm512_set1_epi32(static_cast<int>(i));
  __m512d sx[2] = {_mm512_setzero_pd(), _mm512_setzero_pd()}, sy[2] = {sx[0], sx[0]};
  for (uint32_t b = 0; b < U.nb; b += kLanes) {
    const uint32_t p = U.tpl + b, pk = U.pbase + b, rest = U.nb - b;
    const __mmask16 live = rest >= kLanes ? __mmask16(0xFFFF) : __mmask16((1u << rest) - 1);
    const __m512i j = _mm512_add_epi32(vi, _mm512_load_si512(R.dj + p));
    // Gathers merge into zero under the live mask (see single_avx2).
    __m512 ex, ey;
    const __m512 d = stretch_avx512(_mm512_sub_ps(_mm512_mask_i32gather_ps(_mm512_setzero_ps(), live, j, R.ux, 4), uix),
                                    _mm512_sub_ps(_mm512_mask_i32gather_ps(_mm512_setzero_ps(), live, j, R.uy, 4), uiy),
                                    _mm512_load_ps(R.xx + p), _mm512_load_ps(R.xy + p), ex, ey);
    __m512 kf = Force ? _mm512_load_ps(R.kf + pk) : _mm512_setzero_ps();
    if (Break) {
      const __mmask16 brk = _mm512_cmp_ps_mask(d, _mm512_load_ps(R.thr + pk), _CMP_GT_OQ);
      if (brk) [[unlikely]] {
        for (uint32_t l = 0; l < kLanes; ++l)
          if (brk >> l & 1) record_break(R, i, k0 + b + l, pk + l, count, tip);
        kf = _mm512_maskz_mov_ps(static_cast<__mmask16>(~brk), kf);
      }
    }
    if (Energy) {
      accumulate_avx512(sx, energy_avx512(kf, d, _mm512_load_ps(R.len + p), _mm512_load_ps(R.len2 + p)));
    } else if (Force) {
      const __m512 f = force_avx512(kf, d, _mm512_load_ps(R.len + p), _mm512_load_ps(R.len2 + p));
      accumulate_avx512(sx, _mm512_mul_ps(f, ex));
      accumulate_avx512(sy, _mm512_mul_ps(f, ey));
    }
  }
  if (Energy) {
    a[i] = hsum_avx512(sx[0], sx[1]);
  } else if (Force) {
    a[2 * i] = hsum_avx512(sx[0], sx[1]) * R.inv_rho[i];
    a[2 * i + 1] = hsum_avx512(sy[0], sy[1]) * R.inv_rho[i];
  }
}

template <bool Force, bool Break, bool Energy = false>
PDLAB_AVX512 size_t units_avx512(const Rows& R, uint32_t u0, uint32_t u1, double* a, int* tip) {
  size_t count = 0;
  for (uint32_t q = u0; q < u1; ++q) {
    if (R.units[q].nrows > 0)
      group_avx512<Force, Break, Energy>(R, R.units[q], a, tip, count);
    else
      single_avx512<Force, Break, Energy>(R, R.units[q], a, tip, count);
  }
  return count;
}

}  // namespace

bool isa_supported(Isa isa) {
  __builtin_cpu_init();
  switch (isa) {
    case Isa::Scalar: return true;
    case Isa::Avx2: return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    case Isa::Avx512:
      return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") && __builtin_cpu_supports("avx512f");
  }
  return false;
}

Isa best_isa() {
  if (isa_supported(Isa::Avx512)) return Isa::Avx512;
  if (isa_supported(Isa::Avx2)) return Isa::Avx2;
  return Isa::Scalar;
}

const char* isa_name(Isa isa) {
  switch (isa) {
    case Isa::Scalar: return "scalar";
    case Isa::Avx2: return "avx2";
    case Isa::Avx512: return "avx512";
  }
  return "?";
}

Kernels kernels(Isa isa) {
  switch (isa) {
    case Isa::Avx512: return {units_avx512<true, false>, units_avx512<false, true>, units_avx512<true, true>, units_avx512<true, false, true>};
    case Isa::Avx2: return {units_avx2<true, false>, units_avx2<false, true>, units_avx2<true, true>, units_avx2<true, false, true>};
    case Isa::Scalar: break;
  }
  return {units_scalar<true, false>, units_scalar<false, true>, units_scalar<true, true>, units_scalar<true, false, true>};
}

}  // namespace pdlab::bondk

#pragma GCC diagnostic pop
