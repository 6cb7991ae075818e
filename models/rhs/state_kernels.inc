// The state-based loops (state_kernels.hpp), included once per instruction set by
// state_kernels.cpp inside a block that sets the target and defines vsqrt() for it. A group's
// kLanes rows are one generic vector (GCC vector extensions: the compiler splits it into the
// target's registers); the operations are the same IEEE operations on every target.

template <class V>
PDLAB_SK_INLINE V vload(const void* p) {
  V v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
// Sums in double, kept as two halves of kLanes / 2 lanes (one AVX-512 register each: a vector of
// all 16 doubles would live in memory): acc.lo += lanes 0-7 of v, acc.hi += lanes 8-15.
struct Acc {
  vd8 lo = {}, hi = {};
  double operator[](uint32_t l) const { return l < 8 ? lo[l] : hi[l - 8]; }
};
PDLAB_SK_INLINE void accumulate(Acc& a, vf16 v) {
  vd8 lo, hi;
  widen(v, lo, hi);
  a.lo += lo;
  a.hi += hi;
}
PDLAB_SK_INLINE void accumulate(Acc& a, vd16 v) {
  vd8 h[2];
  std::memcpy(h, &v, sizeof v);
  a.lo += h[0];
  a.hi += h[1];
}
template <class V>
PDLAB_SK_INLINE V vmax(V a, V b) {
  return a < b ? b : a;
}
// Lanes where the mask is set, cleared.
template <class V, class M>
PDLAB_SK_INLINE V clear_lanes(V v, M m) {
  return reinterpret_cast<V>(reinterpret_cast<M>(v) & ~m);
}

template <class Real, bool Break>
PDLAB_SK_INLINE void dil_group(const Rows<Real>& R, const Unit& U, Tally& t) {
  using V = typename VT<Real>::V;
  using M = typename VT<Real>::M;
  const uint32_t i0 = U.row0;
  Acc S, Rs;
  M lost = {};
  const V uxi = vload<V>(R.ux + i0), uyi = vload<V>(R.uy + i0), zero = {};
  for (uint32_t b = 0; b < U.nb; ++b) {
    const uint32_t p = U.tpl + b, pk = U.pbase + kLanes * b;
    const long j0 = static_cast<long>(i0) + R.dj[p];
    const Real xx = R.xx[p], xy = R.xy[p], len = R.len[p], len2 = R.len2[p];
    const V etx = vload<V>(R.ux + j0) - uxi, ety = vload<V>(R.uy + j0) - uyi;
    const V ex = xx + etx, ey = xy + ety;
    const V d = etx * (ex + xx) + ety * (ey + xy);
    V kd = vload<V>(R.kd + pk), km = vload<V>(R.kmu + pk);
    if (Break) {
      const M bb = d > vload<V>(R.thr + pk);
      if (any_lane(bb)) [[unlikely]] {
        for (uint32_t l = 0; l < U.nrows; ++l)
          if (bb[l]) record_break(R, i0 + l, R.off[i0 + l] + b, pk + l, t);
        kd = clear_lanes(kd, bb), km = clear_lanes(km, bb);
        lost |= bb;
      }
    }
    const V e = d / (vsqrt(vmax(len2 + d, zero)) + len);
    accumulate(S, kd * e);
    accumulate(Rs, km * e);
  }
  for (uint32_t l = 0; l < U.nrows; ++l) finish_row(R, i0 + l, S[l], Rs[l], lost[l] != 0);
}

// The fixed reduction of a single row's 16 lane sums: the halves, then s[l] += s[l + h] for
// h = 4, 2, 1.
PDLAB_SK_INLINE double reduce(const Acc& a) {
  vd8 t = a.lo + a.hi;
  for (uint32_t h = 4; h >= 1; h /= 2)
    for (uint32_t l = 0; l < h; ++l) t[l] = t[l] + t[l + h];
  return t[0];
}
// Per-point values of a single row's 16 neighbours (lane l: bond b0 + l; padding lanes: the row itself).
template <class V, class Real>
PDLAB_SK_INLINE V gather(const Real* a, uint32_t i, const int32_t* dj) {
  V v;
  for (uint32_t l = 0; l < kLanes; ++l) v[l] = a[static_cast<long>(i) + dj[l]];
  return v;
}

// A single row: lane l holds bonds l, l + 16, ... (the template is padded to a multiple of 16).
template <class Real, bool Break>
PDLAB_SK_INLINE void dil_single(const Rows<Real>& R, const Unit& U, Tally& t) {
  using V = typename VT<Real>::V;
  using M = typename VT<Real>::M;
  const uint32_t i = U.row0, k0 = R.off[i];
  Acc S, Rs;
  bool lost = false;
  const V zero = {}, uix = zero + R.ux[i], uiy = zero + R.uy[i];
  for (uint32_t b0 = 0; b0 < U.nb; b0 += kLanes) {
    const uint32_t p = U.tpl + b0, pk = U.pbase + b0;
    const int32_t* dj = R.dj + p;
    const V etx = gather<V>(R.ux, i, dj) - uix, ety = gather<V>(R.uy, i, dj) - uiy;
    const V xx = vload<V>(R.xx + p), xy = vload<V>(R.xy + p), len = vload<V>(R.len + p), len2 = vload<V>(R.len2 + p);
    const V ex = xx + etx, ey = xy + ety;
    const V d = etx * (ex + xx) + ety * (ey + xy);
    V kd = vload<V>(R.kd + pk), km = vload<V>(R.kmu + pk);
    if (Break) {
      const M bb = d > vload<V>(R.thr + pk);
      if (any_lane(bb)) [[unlikely]] {
        for (uint32_t l = 0; l < kLanes && b0 + l < U.nb; ++l)
          if (bb[l]) record_break(R, i, k0 + b0 + l, pk + l, t);
        kd = clear_lanes(kd, bb), km = clear_lanes(km, bb);
        lost = true;
      }
    }
    const V e = d / (vsqrt(vmax(len2 + d, zero)) + len);
    accumulate(S, kd * e);
    accumulate(Rs, km * e);
  }
  finish_row(R, i, reduce(S), reduce(Rs), lost);
}

template <class Real, bool Break>
void dil_units(const Rows<Real>& R, uint32_t u0, uint32_t u1, Tally& t) {
  for (uint32_t q = u0; q < u1; ++q) {
    if (R.units[q].nrows > 0)
      dil_group<Real, Break>(R, R.units[q], t);
    else
      dil_single<Real, Break>(R, R.units[q], t);
  }
}

template <class Real>
PDLAB_SK_INLINE void force_group(const Rows<Real>& R, const Unit& U) {
  using V = typename VT<Real>::V;
  const uint32_t i0 = U.row0;
  Acc sx, sy;
  const V uxi = vload<V>(R.ux + i0), uyi = vload<V>(R.uy + i0), Xi = vload<V>(R.X + i0), Zi = vload<V>(R.Z + i0);
  const V imi = vload<V>(R.im + i0), zero = {};
  for (uint32_t b = 0; b < U.nb; ++b) {
    const uint32_t p = U.tpl + b, pk = U.pbase + kLanes * b;
    const long j0 = static_cast<long>(i0) + R.dj[p];
    const Real xx = R.xx[p], xy = R.xy[p], len = R.len[p], len2 = R.len2[p];
    const V etx = vload<V>(R.ux + j0) - uxi, ety = vload<V>(R.uy + j0) - uyi;
    const V ex = xx + etx, ey = xy + ety;
    const V d = etx * (ex + xx) + ety * (ey + xy);
    const V Xs = Xi + vload<V>(R.X + j0), Zs = Zi + vload<V>(R.Z + j0);
    const V r2 = vmax(len2 + d, zero), r = vsqrt(r2);
    const V den = vmax(len * r + r2, zero + len2 * kDenomFloor<Real>);
    const V kd = vload<V>(R.kd + pk), km = vload<V>(R.kmu + pk);
    const V kb = km * R.c8[p] * (imi + vload<V>(R.im + j0));
    const V f = (kb * d + (kd * Xs + km * Zs) * (r + len)) / den;
    accumulate(sx, f * ex);
    accumulate(sy, f * ey);
  }
  for (uint32_t l = 0; l < U.nrows; ++l) {
    const uint32_t i = i0 + l;
    R.a[2 * i] = sx[l] * R.inv_rho[i];
    R.a[2 * i + 1] = sy[l] * R.inv_rho[i];
  }
}

template <class Real>
PDLAB_SK_INLINE void force_single(const Rows<Real>& R, const Unit& U) {
  using V = typename VT<Real>::V;
  const uint32_t i = U.row0;
  Acc sx, sy;
  const V zero = {}, uix = zero + R.ux[i], uiy = zero + R.uy[i], Xi = zero + R.X[i], Zi = zero + R.Z[i];
  const V imi = zero + R.im[i];
  for (uint32_t b0 = 0; b0 < U.nb; b0 += kLanes) {
    const uint32_t p = U.tpl + b0, pk = U.pbase + b0;
    const int32_t* dj = R.dj + p;
    const V etx = gather<V>(R.ux, i, dj) - uix, ety = gather<V>(R.uy, i, dj) - uiy;
    const V xx = vload<V>(R.xx + p), xy = vload<V>(R.xy + p), len = vload<V>(R.len + p), len2 = vload<V>(R.len2 + p);
    const V ex = xx + etx, ey = xy + ety;
    const V d = etx * (ex + xx) + ety * (ey + xy);
    const V Xs = Xi + gather<V>(R.X, i, dj), Zs = Zi + gather<V>(R.Z, i, dj);
    const V r2 = vmax(len2 + d, zero), r = vsqrt(r2);
    const V den = vmax(len * r + r2, len2 * kDenomFloor<Real>);
    const V kd = vload<V>(R.kd + pk), km = vload<V>(R.kmu + pk);
    const V kb = km * vload<V>(R.c8 + p) * (imi + gather<V>(R.im, i, dj));
    const V f = (kb * d + (kd * Xs + km * Zs) * (r + len)) / den;
    accumulate(sx, f * ex);
    accumulate(sy, f * ey);
  }
  R.a[2 * i] = reduce(sx) * R.inv_rho[i];
  R.a[2 * i + 1] = reduce(sy) * R.inv_rho[i];
}

template <class Real>
void force_units(const Rows<Real>& R, uint32_t u0, uint32_t u1) {
  for (uint32_t q = u0; q < u1; ++q) {
    if (R.units[q].nrows > 0)
      force_group(R, R.units[q]);
    else
      force_single(R, R.units[q]);
  }
}

template <class Real>
Kernels<Real> make() {
  return {dil_units<Real, false>, dil_units<Real, true>, force_units<Real>};
}
