// The state-based model's two bond loops (state_kernels.hpp), written once as loops over the
// kLanes lanes of a work unit and compiled three times: for any x86-64 (SSE2), AVX2 and AVX-512,
// by inlining into functions with target attributes (picked once at run time, where the CPU has
// them). This file is compiled with -ffp-contract=off (no multiply-add fused) and -fno-math-errno
// (so that sqrt vectorises; its argument is clamped at 0, so errno never mattered): every
// instruction set performs the same IEEE operations on every lane.
#include "state_kernels.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#define PDLAB_SK_INLINE inline __attribute__((always_inline))

namespace pdlab::statek {
namespace {

// Points of a bond that come together (fragments, no contact model): the force's denominator is
// clamped as in the bond-based loops (bond_kernels.cpp, kDenomFloor), an exact no-op otherwise.
template <class Real>
inline constexpr Real kDenomFloor = Real(0x1p-40);

template <class Real>
PDLAB_SK_INLINE void record_break(const Rows<Real>& R, uint32_t i, uint32_t k, uint32_t p, Tally& t) {
  R.kd[p] = R.kmu[p] = R.kb[p] = Real(0);
  R.thr[p] = std::numeric_limits<Real>::infinity();
  R.broken[k] = 1;
  R.row_broke[i] = 1;
  ++t.broken;
  t.tip |= R.near_tip[i];
}

// A row's dilatation and force factors from its sums (double), N recounted where it lost a bond.
template <class Real>
PDLAB_SK_INLINE void finish_row(const Rows<Real>& R, uint32_t i, double S, double Rs, bool lost) {
  if (lost) {
    double n = 0;
    for (uint32_t k = R.off[i]; k < R.off[i + 1]; ++k)
      if (!R.broken[k]) n += R.kmu_len[k];
    R.N[i] = n;
  }
  const double im = R.inv_m[i];
  const double th = 2.0 * S * im;
  const double D = Rs - 0.5 * th * R.N[i];
  R.theta[i] = th;
  R.X[i] = static_cast<Real>(2.0 * im * (R.kp[i] * th - 4.0 * im * D));
  R.Z[i] = static_cast<Real>(-4.0 * th * im);
}

// The fixed reduction of a single row's lane sums: s[l] += s[l + h] for h = 8, 4, 2, 1.
PDLAB_SK_INLINE double reduce16(double* s) {
  for (uint32_t h = kLanes / 2; h >= 1; h /= 2)
    for (uint32_t l = 0; l < h; ++l) s[l] = s[l] + s[l + h];
  return s[0];
}

// One bond's extension terms: d, and e = d / (|y| + |xi|).
template <class Real>
PDLAB_SK_INLINE Real stretch_d(Real etx, Real ety, Real xx, Real xy) {
  const Real ex = xx + etx, ey = xy + ety;
  return etx * (ex + xx) + ety * (ey + xy);
}

// ------------------------------------------------------------------ dilatation pass
template <class Real, bool Break>
PDLAB_SK_INLINE void dil_group(const Rows<Real>& R, const Unit& U, Tally& t) {
  const uint32_t i0 = U.row0;
  double S[kLanes] = {}, Rs[kLanes] = {};
  int32_t lost[kLanes] = {};
  for (uint32_t b = 0; b < U.nb; ++b) {
    const uint32_t p = U.tpl + b, pk = U.pbase + kLanes * b;
    const long j0 = static_cast<long>(i0) + R.dj[p];
    const Real xx = R.xx[p], xy = R.xy[p], len = R.len[p], len2 = R.len2[p];
    int32_t brk[kLanes];
#pragma omp simd
    for (uint32_t l = 0; l < kLanes; ++l) {
      const Real etx = R.ux[j0 + l] - R.ux[i0 + l], ety = R.uy[j0 + l] - R.uy[i0 + l];
      const Real d = stretch_d(etx, ety, xx, xy);
      Real kd = R.kd[pk + l], km = R.kmu[pk + l];
      if (Break) {
        const bool bb = d > R.thr[pk + l];
        brk[l] = bb;
        kd = bb ? Real(0) : kd;
        km = bb ? Real(0) : km;
      }
      const Real e = d / (std::sqrt(std::max(len2 + d, Real(0))) + len);
      S[l] += static_cast<double>(kd * e);
      Rs[l] += static_cast<double>(km * e);
    }
    if (Break) {
      int32_t any = 0;
      for (uint32_t l = 0; l < kLanes; ++l) any |= brk[l];
      if (any) [[unlikely]]
        for (uint32_t l = 0; l < U.nrows; ++l)
          if (brk[l]) {
            record_break(R, i0 + l, R.off[i0 + l] + b, pk + l, t);
            lost[l] = 1;
          }
    }
  }
  for (uint32_t l = 0; l < U.nrows; ++l) finish_row(R, i0 + l, S[l], Rs[l], lost[l] != 0);
}

template <class Real, bool Break>
PDLAB_SK_INLINE void dil_single(const Rows<Real>& R, const Unit& U, Tally& t) {
  const uint32_t i = U.row0, k0 = R.off[i];
  double S[kLanes] = {}, Rs[kLanes] = {};
  bool lost = false;
  const Real uix = R.ux[i], uiy = R.uy[i];
  for (uint32_t b0 = 0; b0 < U.nb; b0 += kLanes) {
    int32_t brk[kLanes];
#pragma omp simd
    for (uint32_t l = 0; l < kLanes; ++l) {
      const uint32_t p = U.tpl + b0 + l, pk = U.pbase + b0 + l;
      const long j = static_cast<long>(i) + R.dj[p];
      const Real d = stretch_d(R.ux[j] - uix, R.uy[j] - uiy, R.xx[p], R.xy[p]);
      Real kd = R.kd[pk], km = R.kmu[pk];
      if (Break) {
        const bool bb = d > R.thr[pk];
        brk[l] = bb;
        kd = bb ? Real(0) : kd;
        km = bb ? Real(0) : km;
      }
      const Real e = d / (std::sqrt(std::max(R.len2[p] + d, Real(0))) + R.len[p]);
      S[l] += static_cast<double>(kd * e);
      Rs[l] += static_cast<double>(km * e);
    }
    if (Break) {
      int32_t any = 0;
      for (uint32_t l = 0; l < kLanes; ++l) any |= brk[l];
      if (any) [[unlikely]]
        for (uint32_t l = 0; l < kLanes && b0 + l < U.nb; ++l)
          if (brk[l]) {
            record_break(R, i, k0 + b0 + l, U.pbase + b0 + l, t);
            lost = true;
          }
    }
  }
  finish_row(R, i, reduce16(S), reduce16(Rs), lost);
}

template <class Real, bool Break>
PDLAB_SK_INLINE void dil_units(const Rows<Real>& R, uint32_t u0, uint32_t u1, Tally& t) {
  for (uint32_t q = u0; q < u1; ++q) {
    if (R.units[q].nrows > 0)
      dil_group<Real, Break>(R, R.units[q], t);
    else
      dil_single<Real, Break>(R, R.units[q], t);
  }
}

// ------------------------------------------------------------------ force pass
template <class Real>
PDLAB_SK_INLINE Real force_factor(Real d, Real len, Real len2, Real kd, Real km, Real kb, Real Xs, Real Zs) {
  const Real r2 = std::max(len2 + d, Real(0)), r = std::sqrt(r2);
  const Real den = std::max(len * r + r2, len2 * kDenomFloor<Real>);
  return (kb * d + (kd * Xs + km * Zs) * (r + len)) / den;
}

template <class Real>
PDLAB_SK_INLINE void force_group(const Rows<Real>& R, const Unit& U) {
  const uint32_t i0 = U.row0;
  double sx[kLanes] = {}, sy[kLanes] = {};
  for (uint32_t b = 0; b < U.nb; ++b) {
    const uint32_t p = U.tpl + b, pk = U.pbase + kLanes * b;
    const long j0 = static_cast<long>(i0) + R.dj[p];
    const Real xx = R.xx[p], xy = R.xy[p], len = R.len[p], len2 = R.len2[p];
#pragma omp simd
    for (uint32_t l = 0; l < kLanes; ++l) {
      const Real etx = R.ux[j0 + l] - R.ux[i0 + l], ety = R.uy[j0 + l] - R.uy[i0 + l];
      const Real ex = xx + etx, ey = xy + ety;
      const Real d = etx * (ex + xx) + ety * (ey + xy);
      const Real f = force_factor(d, len, len2, R.kd[pk + l], R.kmu[pk + l], R.kb[pk + l], R.X[i0 + l] + R.X[j0 + l],
                                  R.Z[i0 + l] + R.Z[j0 + l]);
      sx[l] += static_cast<double>(f * ex);
      sy[l] += static_cast<double>(f * ey);
    }
  }
  for (uint32_t l = 0; l < U.nrows; ++l) {
    const uint32_t i = i0 + l;
    R.a[2 * i] = sx[l] * R.inv_rho[i];
    R.a[2 * i + 1] = sy[l] * R.inv_rho[i];
  }
}

template <class Real>
PDLAB_SK_INLINE void force_single(const Rows<Real>& R, const Unit& U) {
  const uint32_t i = U.row0;
  double sx[kLanes] = {}, sy[kLanes] = {};
  const Real uix = R.ux[i], uiy = R.uy[i], Xi = R.X[i], Zi = R.Z[i];
  for (uint32_t b0 = 0; b0 < U.nb; b0 += kLanes) {
#pragma omp simd
    for (uint32_t l = 0; l < kLanes; ++l) {
      const uint32_t p = U.tpl + b0 + l, pk = U.pbase + b0 + l;
      const long j = static_cast<long>(i) + R.dj[p];
      const Real etx = R.ux[j] - uix, ety = R.uy[j] - uiy;
      const Real ex = R.xx[p] + etx, ey = R.xy[p] + ety;
      const Real d = etx * (ex + R.xx[p]) + ety * (ey + R.xy[p]);
      const Real f = force_factor(d, R.len[p], R.len2[p], R.kd[pk], R.kmu[pk], R.kb[pk], Xi + R.X[j], Zi + R.Z[j]);
      sx[l] += static_cast<double>(f * ex);
      sy[l] += static_cast<double>(f * ey);
    }
  }
  R.a[2 * i] = reduce16(sx) * R.inv_rho[i];
  R.a[2 * i + 1] = reduce16(sy) * R.inv_rho[i];
}

template <class Real>
PDLAB_SK_INLINE void force_units(const Rows<Real>& R, uint32_t u0, uint32_t u1) {
  for (uint32_t q = u0; q < u1; ++q) {
    if (R.units[q].nrows > 0)
      force_group(R, R.units[q]);
    else
      force_single(R, R.units[q]);
  }
}

// ------------------------------------------------------------------ one set per instruction set
#define PDLAB_SK_SET(SUFFIX, ATTR)                                                                  \
  template <class Real, bool Break>                                                                 \
  ATTR void dil_##SUFFIX(const Rows<Real>& R, uint32_t u0, uint32_t u1, Tally& t) {                \
    dil_units<Real, Break>(R, u0, u1, t);                                                           \
  }                                                                                                 \
  template <class Real>                                                                             \
  ATTR void force_##SUFFIX(const Rows<Real>& R, uint32_t u0, uint32_t u1) { force_units(R, u0, u1); } \
  template <class Real>                                                                             \
  Kernels<Real> set_##SUFFIX() {                                                                    \
    return {dil_##SUFFIX<Real, false>, dil_##SUFFIX<Real, true>, force_##SUFFIX<Real>};             \
  }

PDLAB_SK_SET(scalar, )
PDLAB_SK_SET(avx2, __attribute__((target("avx2,fma"))))
PDLAB_SK_SET(avx512, __attribute__((target("avx2,fma,avx512f"))))

}  // namespace

template <class Real>
Kernels<Real> kernels(Isa isa) {
  switch (isa) {
    case Isa::Avx512: return set_avx512<Real>();
    case Isa::Avx2: return set_avx2<Real>();
    default: return set_scalar<Real>();
  }
}
template Kernels<float> kernels<float>(Isa);
template Kernels<double> kernels<double>(Isa);

}  // namespace pdlab::statek
