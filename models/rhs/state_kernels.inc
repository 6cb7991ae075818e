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
PDLAB_SK_INLINE vd16 to_double(vf16 v) { return __builtin_convertvector(v, vd16); }
PDLAB_SK_INLINE vd16 to_double(vd16 v) { return v; }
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
  vd16 S = {}, Rs = {};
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
    S += to_double(kd * e);
    Rs += to_double(km * e);
  }
  for (uint32_t l = 0; l < U.nrows; ++l) finish_row(R, i0 + l, S[l], Rs[l], lost[l] != 0);
}

// A single row: bond by bond, in bond order.
template <class Real, bool Break>
PDLAB_SK_INLINE void dil_single(const Rows<Real>& R, const Unit& U, Tally& t) {
  const uint32_t i = U.row0, k0 = R.off[i];
  double S = 0, Rs = 0;
  bool lost = false;
  const Real uix = R.ux[i], uiy = R.uy[i];
  for (uint32_t b = 0; b < U.nb; ++b) {
    const uint32_t p = U.tpl + b, pk = U.pbase + b;
    const long j = static_cast<long>(i) + R.dj[p];
    const Real etx = R.ux[j] - uix, ety = R.uy[j] - uiy;
    const Real ex = R.xx[p] + etx, ey = R.xy[p] + ety;
    const Real d = etx * (ex + R.xx[p]) + ety * (ey + R.xy[p]);
    if (Break && d > R.thr[pk]) [[unlikely]] {
      record_break(R, i, k0 + b, pk, t);
      lost = true;
    }
    const Real kd = R.kd[pk], km = R.kmu[pk];
    const Real r2 = len2_plus(R.len2[p], d);
    const Real e = d / (std::sqrt(r2) + R.len[p]);
    S += static_cast<double>(kd * e);
    Rs += static_cast<double>(km * e);
  }
  finish_row(R, i, S, Rs, lost);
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
  vd16 sx = {}, sy = {};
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
    sx += to_double(f * ex);
    sy += to_double(f * ey);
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
  double sx = 0, sy = 0;
  const Real uix = R.ux[i], uiy = R.uy[i], Xi = R.X[i], Zi = R.Z[i], imi = R.im[i];
  for (uint32_t b = 0; b < U.nb; ++b) {
    const uint32_t p = U.tpl + b, pk = U.pbase + b;
    const long j = static_cast<long>(i) + R.dj[p];
    const Real etx = R.ux[j] - uix, ety = R.uy[j] - uiy;
    const Real ex = R.xx[p] + etx, ey = R.xy[p] + ety;
    const Real d = etx * (ex + R.xx[p]) + ety * (ey + R.xy[p]);
    const Real len = R.len[p], len2 = R.len2[p];
    const Real r2 = len2_plus(len2, d), r = std::sqrt(r2);
    const Real lr = len * r + r2, floor = len2 * kDenomFloor<Real>;
    const Real den = lr < floor ? floor : lr;
    const Real kd = R.kd[pk], km = R.kmu[pk];
    const Real kb = km * R.c8[p] * (imi + R.im[j]);
    const Real f = (kb * d + (kd * (Xi + R.X[j]) + km * (Zi + R.Z[j])) * (r + len)) / den;
    sx += static_cast<double>(f * ex);
    sy += static_cast<double>(f * ey);
  }
  R.a[2 * i] = sx * R.inv_rho[i];
  R.a[2 * i + 1] = sy * R.inv_rho[i];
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
