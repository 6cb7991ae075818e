// pdlab's vector operations for ARKODE (arkode_vector.hpp). Every operation below computes each
// entry as SUNDIALS 6.4's serial vector does (src/nvector/serial/nvector_serial.c: the same
// special cases of the coefficients, the same operand order), and its linear combination as
// SUNDIALS' generic N_VLinearCombination does without fused operations (a scale, then one axpy per
// further vector): the serial answers, on any number of threads. Built with -ffp-contract=off,
// as the library's own loops are compiled (no fused multiply-adds on the baseline x86-64 ISA).
//
// The linear combination runs over blocks of kBlock entries: within a block, the scale and the
// axpys in turn, so that the block of z stays in L1 while each further vector streams through
// once -- one pass over memory for nvec vectors instead of nvec passes, with the arithmetic of
// the passes (an entry depends only on itself, so a z that is also one of the X reads the updated
// block, as the passes would).
//
// Over MPI ranks the same loops run on the rank's local part; the weighted RMS norm is summed in
// one process's order (the u entries of rank 0, 1, ..., then the v entries likewise), so that the
// error test, and with it every adaptive step, is bit for bit one process's.
#include "arkode_vector.hpp"

#include <nvector/nvector_serial.h>
#ifdef PDLAB_MPI
#define OMPI_SKIP_MPICXX 1  // the C API only (comm.cpp)
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#include <nvector/nvector_parallel.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include <omp.h>

#include "pdlab/comm.hpp"
#include "pdlab/finite.hpp"

namespace pdlab::arkode_ops {
namespace {

using Index = sunindextype;
// Below this many entries a loop runs on the calling thread (fork and join cost more).
constexpr Index kThreadMin = 8192;
constexpr Index kBlock = 512;  // entries per block of the linear combination: 4 KiB per vector

// The calling thread's active stage copy (arkode_vector.hpp), or none.
thread_local StageCopy* tl_copy = nullptr;

// An operation writes z: a first half the stage copy filled no longer matches its y, nor the
// solution's check y.
inline void wrote(const double* z) {
  StageCopy* c = tl_copy;
  if (!c) return;
  if (z == c->y) c->filled = nullptr, c->checked = -1;
  if (z == c->filled) c->filled = nullptr;
}

struct Serial {
  static double* data(N_Vector v) { return NV_DATA_S(v); }
  static Index len(N_Vector v) { return NV_LENGTH_S(v); }
};
#ifdef PDLAB_MPI
struct Parallel {
  static double* data(N_Vector v) { return NV_DATA_P(v); }
  static Index len(N_Vector v) { return NV_LOCLENGTH_P(v); }
};
#endif

// z_i = f(i) for every entry, on the team's threads (static schedule: each thread keeps the same
// range of entries in every operation, and with it in its own caches).
template <class F>
inline void each(Index n, F&& f) {
#pragma omp parallel for simd schedule(static) if (parallel : n >= kThreadMin)
  for (Index i = 0; i < n; ++i) f(i);
}

// The serial vector's kernels on raw arrays.
inline void axpy(double a, const double* x, double* y, Index n) {  // Vaxpy_Serial
  if (a == 1.0) {
#pragma omp simd
    for (Index i = 0; i < n; ++i) y[i] += x[i];
  } else if (a == -1.0) {
#pragma omp simd
    for (Index i = 0; i < n; ++i) y[i] -= x[i];
  } else {
#pragma omp simd
    for (Index i = 0; i < n; ++i) y[i] += a * x[i];
  }
}
inline void scale(double c, const double* x, double* z, Index n) {  // N_VScale_Serial
  if (z == x) {
#pragma omp simd
    for (Index i = 0; i < n; ++i) z[i] *= c;
  } else if (c == 1.0) {
    std::memcpy(z, x, static_cast<size_t>(n) * sizeof(double));
  } else if (c == -1.0) {
#pragma omp simd
    for (Index i = 0; i < n; ++i) z[i] = -x[i];
  } else {
#pragma omp simd
    for (Index i = 0; i < n; ++i) z[i] = c * x[i];
  }
}

// The team's share [b, e) of n entries, as schedule(static) would split them.
inline void share(Index n, Index& b, Index& e) {
  const Index t = omp_get_num_threads(), r = omp_get_thread_num();
  const Index q = n / t, m = n % t;
  b = r * q + std::min(r, m);
  e = b + q + (r < m ? 1 : 0);
}

template <class L>
struct Ops {
  // N_VLinearSum_Serial: the same branches in the same order (each computes its entries its own
  // way, e.g. c (x + y) where a == b).
  static void linear_sum(double a, N_Vector x, double b, N_Vector y, N_Vector z) {
    const Index n = L::len(x);
    double* xd = L::data(x);
    double* yd = L::data(y);
    double* zd = L::data(z);
    wrote(zd);
    if (b == 1.0 && z == y) return axpy_all(a, xd, yd, n);
    if (a == 1.0 && z == x) return axpy_all(b, yd, xd, n);
    if (a == 1.0 && b == 1.0) return each(n, [=](Index i) { zd[i] = xd[i] + yd[i]; });
    bool test = false;
    if ((test = (a == 1.0 && b == -1.0)) || (a == -1.0 && b == 1.0)) {
      const double* v1 = test ? yd : xd;
      const double* v2 = test ? xd : yd;
      return each(n, [=](Index i) { zd[i] = v2[i] - v1[i]; });
    }
    if ((test = (a == 1.0)) || b == 1.0) {
      const double c = test ? b : a;
      const double* v1 = test ? yd : xd;
      const double* v2 = test ? xd : yd;
      return each(n, [=](Index i) { zd[i] = (c * v1[i]) + v2[i]; });
    }
    if ((test = (a == -1.0)) || b == -1.0) {
      const double c = test ? b : a;
      const double* v1 = test ? yd : xd;
      const double* v2 = test ? xd : yd;
      return each(n, [=](Index i) { zd[i] = (c * v1[i]) - v2[i]; });
    }
    if (a == b) return each(n, [=](Index i) { zd[i] = a * (xd[i] + yd[i]); });
    if (a == -b) return each(n, [=](Index i) { zd[i] = a * (xd[i] - yd[i]); });
    each(n, [=](Index i) { zd[i] = (a * xd[i]) + (b * yd[i]); });
  }
  static void axpy_all(double a, const double* x, double* y, Index n) {
#pragma omp parallel if (n >= kThreadMin)
    {
      Index b0, e0;
      share(n, b0, e0);
      axpy(a, x + b0, y + b0, e0 - b0);
    }
  }
  static void constant(double c, N_Vector z) {
    double* zd = L::data(z);
    wrote(zd);
    each(L::len(z), [=](Index i) { zd[i] = c; });
  }
  static void prod(N_Vector x, N_Vector y, N_Vector z) {
    const double *xd = L::data(x), *yd = L::data(y);
    double* zd = L::data(z);
    wrote(zd);
    each(L::len(x), [=](Index i) { zd[i] = xd[i] * yd[i]; });
  }
  static void div(N_Vector x, N_Vector y, N_Vector z) {
    const double *xd = L::data(x), *yd = L::data(y);
    double* zd = L::data(z);
    wrote(zd);
    each(L::len(x), [=](Index i) { zd[i] = xd[i] / yd[i]; });
  }
  static void scale_vec(double c, N_Vector x, N_Vector z) {
    const Index n = L::len(x);
    const double* xd = L::data(x);
    double* zd = L::data(z);
    wrote(zd);
#pragma omp parallel if (n >= kThreadMin)
    {
      Index b0, e0;
      share(n, b0, e0);
      scale(c, xd + b0, zd + b0, e0 - b0);
    }
  }
  static void abs(N_Vector x, N_Vector z) {
    const double* xd = L::data(x);
    double* zd = L::data(z);
    wrote(zd);
    each(L::len(x), [=](Index i) { zd[i] = std::fabs(xd[i]); });
  }
  static void inv(N_Vector x, N_Vector z) {
    const double* xd = L::data(x);
    double* zd = L::data(z);
    wrote(zd);
    each(L::len(x), [=](Index i) { zd[i] = 1.0 / xd[i]; });
  }
  static void add_const(N_Vector x, double b, N_Vector z) {
    const double* xd = L::data(x);
    double* zd = L::data(z);
    wrote(zd);
    each(L::len(x), [=](Index i) { zd[i] = xd[i] + b; });
  }
  // z = c_0 X_0 + c_1 X_1 + ...: the scale and the axpys of the generic operation, block by block;
  // into the stage copy's y, also z's second half into the stage's F (arkode_vector.hpp).
  static int linear_combination(int nvec, double* c, N_Vector* X, N_Vector z) {
    if (nvec < 1) return -1;
    constexpr int kMaxVec = StageCopy::kMaxStages;  // ERKStep's tables have at most 13 stages
    double* zd = L::data(z);
    wrote(zd);
    if (nvec > kMaxVec) {
      scale_vec(c[0], X[0], z);
      for (int k = 1; k < nvec; ++k) linear_sum(c[k], X[k], 1.0, z, z);
      return 0;
    }
    const Index n = L::len(z), half = n / 2;
    const double* xd[kMaxVec];
    for (int k = 0; k < nvec; ++k) xd[k] = L::data(X[k]);
    double* d = stage_target(nvec, xd, zd, n);
    const bool check = tl_copy && zd == tl_copy->y && n == tl_copy->length && nvec == tl_copy->stages + 1;
    const Index blocks = (n + kBlock - 1) / kBlock;
    uint32_t bad = 0;
#pragma omp parallel for schedule(static) reduction(| : bad) if (n >= kThreadMin)
    for (Index q = 0; q < blocks; ++q) {
      const Index j = q * kBlock, m = std::min(kBlock, n - j);
      scale(c[0], xd[0] + j, zd + j, m);
      for (int k = 1; k < nvec; ++k) axpy(c[k], xd[k] + j, zd + j, m);
      if (d && j + m > half) {
        const Index lo = std::max(j, half);
        std::memcpy(d + (lo - half), zd + lo, static_cast<size_t>(j + m - lo) * sizeof(double));
      }
      if (check) {
        uint32_t b = 0;
#pragma omp simd reduction(| : b)
        for (Index i = j; i < j + m; ++i) b |= nonfinite_bit(zd[i]);
        bad |= b;
      }
    }
    if (d) tl_copy->filled = d;
    if (check) tl_copy->checked = bad != 0 ? 1 : 0;
    return 0;
  }
  // Where the combination into z also copies z's second half: stage i's F_i (i = nvec - 1) when z
  // is the active stage copy's y, i is a stage past the first, F_i is known and none of the inputs.
  static double* stage_target(int nvec, const double* const* xd, const double* zd, Index n) {
    StageCopy* sc = tl_copy;
    if (!sc || zd != sc->y || n != sc->length) return nullptr;
    const int is = nvec - 1;
    sc->last = is >= 1 && is < sc->stages && is < StageCopy::kMaxStages ? is : -1;
    double* d = sc->last > 0 ? sc->dst[is] : nullptr;
    for (int k = 0; d && k < nvec; ++k)
      if (xd[k] == d) d = nullptr;
    return d;
  }
  // N_VWrmsNorm_Serial: sqrt(sum_i (x_i w_i)^2 / N), the sum in entry order.
  static double wrms_norm(N_Vector x, N_Vector w) {
    const double* xd = L::data(x);
    const double* wd = L::data(w);
    const Index n = L::len(x);
    double sum = 0.0;
    for (Index i = 0; i < n; ++i) {
      const double p = xd[i] * wd[i];
      sum += p * p;
    }
    const double s = sum / static_cast<double>(n);
    return s <= 0.0 ? 0.0 : std::sqrt(s);
  }
  // The same norm summed in a fixed blocked order (each block of kBlock entries in 8 lanes, the
  // blocks' sums in block order), on the threads: the same value for any thread count, not the
  // serial vector's rounding. For the norms whose value never reaches the state (install).
  static double blocked_wrms_norm(N_Vector x, N_Vector w) {
    const double* xd = L::data(x);
    const double* wd = L::data(w);
    const Index n = L::len(x), blocks = (n + kBlock - 1) / kBlock;
    thread_local std::vector<double> part;
    part.resize(static_cast<size_t>(blocks));
    double* pd = part.data();
#pragma omp parallel for schedule(static) if (n >= kThreadMin)
    for (Index q = 0; q < blocks; ++q) {
      const Index j = q * kBlock, m = std::min(kBlock, n - j);
      double lane[8] = {};
      Index i = 0;
      for (; i + 8 <= m; i += 8)
#pragma omp simd
        for (int l = 0; l < 8; ++l) {
          const double p = xd[j + i + l] * wd[j + i + l];
          lane[l] += p * p;
        }
      for (; i < m; ++i) {
        const double p = xd[j + i] * wd[j + i];
        lane[0] += p * p;
      }
      pd[q] = ((lane[0] + lane[1]) + (lane[2] + lane[3])) + ((lane[4] + lane[5]) + (lane[6] + lane[7]));
    }
    double sum = 0.0;
    for (Index q = 0; q < blocks; ++q) sum += pd[q];
    const double s = sum / static_cast<double>(n);
    return s <= 0.0 ? 0.0 : std::sqrt(s);
  }
  static void install(N_Vector v) {
    N_Vector_Ops o = v->ops;
    o->nvlinearsum = &linear_sum;
    o->nvconst = &constant;
    o->nvprod = &prod;
    o->nvdiv = &div;
    o->nvscale = &scale_vec;
    o->nvabs = &abs;
    o->nvinv = &inv;
    o->nvaddconst = &add_const;
    o->nvlinearcombination = &linear_combination;
    o->nvwrmsnorm = &wrms_norm;
  }
};

#ifdef PDLAB_MPI
// sqrt(sum_i (x_i w_i)^2 / N) over the whole plate's vector, summed in one process's order.
double ordered_wrms_norm(N_Vector x, N_Vector w) {
  const double* xd = NV_DATA_P(x);
  const double* wd = NV_DATA_P(w);
  const Index n = NV_LOCLENGTH_P(x), half = n / 2;
  const auto add = [&](Index a, Index b, double acc) {
    for (Index i = a; i < b; ++i) {
      const double p = xd[i] * wd[i];
      acc += p * p;
    }
    return acc;
  };
  const double su = comm::ordered_sum([&](double acc) { return add(0, half, acc); });
  const double s = comm::ordered_sum([&](double acc) { return add(half, n, comm::root() ? su : acc); });
  return s <= 0 ? 0.0 : std::sqrt(s / static_cast<double>(NV_GLOBLENGTH_P(x)));
}
#endif

}  // namespace

void install(N_Vector v, bool decomposed, bool error_test) {
  if (!decomposed) {
    Ops<Serial>::install(v);
    if (!error_test) v->ops->nvwrmsnorm = &Ops<Serial>::blocked_wrms_norm;
    return;
  }
#ifdef PDLAB_MPI
  Ops<Parallel>::install(v);
  v->ops->nvwrmsnorm = &ordered_wrms_norm;
#endif
}

void copy(const double* src, size_t n, double* dst) {
  wrote(dst);
  const Index m = static_cast<Index>(n);
#pragma omp parallel if (m >= kThreadMin)
  {
    Index b, e;
    share(m, b, e);
    if (e > b) std::memcpy(dst + b, src + b, static_cast<size_t>(e - b) * sizeof(double));
  }
}

void copy2(const double* src1, double* dst1, const double* src2, double* dst2, size_t n) {
  wrote(dst1), wrote(dst2);
  const Index m = static_cast<Index>(n);
#pragma omp parallel if (m >= kThreadMin)
  {
    Index b, e;
    share(m, b, e);
    if (e > b) {
      std::memcpy(dst1 + b, src1 + b, static_cast<size_t>(e - b) * sizeof(double));
      std::memcpy(dst2 + b, src2 + b, static_cast<size_t>(e - b) * sizeof(double));
    }
  }
}

bool StageCopy::take(const double* Y, double* F) {
  const bool ok = filled && filled == F && Y == y;
  if (Y == y && last > 0) dst[last] = F;  // stage `last`'s F, for the next step
  filled = nullptr;
  last = -1;
  return ok;
}

StageCopyScope::StageCopyScope(StageCopy& c) : prev_(tl_copy) {
  c.filled = nullptr, c.last = -1, c.checked = -1;
  tl_copy = &c;
}
StageCopyScope::~StageCopyScope() {
  tl_copy->filled = nullptr, tl_copy->last = -1, tl_copy->checked = -1;
  tl_copy = prev_;
}

void error_weights(const double* y, const double* atol, double rtol, size_t n, double* w) {
  // With rtol == 1, N_VLinearSum takes its axpy branch: |y| + atol, the same value as 1 |y| + atol.
  each(static_cast<Index>(n), [=](Index i) { w[i] = 1.0 / ((rtol * std::fabs(y[i])) + atol[i]); });
}

}  // namespace pdlab::arkode_ops
