// pdlab's vector operations for ARKODE (models/integrator/arkode.cpp): SUNDIALS' serial vector
// (one process) or parallel vector (MPI ranks) keeps its data layout, and the operations ERKStep
// takes on it each stage -- the linear combinations of the stages, sums, scalings, copies, the
// error weights' operations -- are replaced by threaded loops over pdlab's OpenMP threads, the
// linear combination fused into one pass over the entries. Each entry is computed by the same
// arithmetic, in the same order, as SUNDIALS 6.4's serial operations compute it, so the results
// are bit for bit those of the serial vector on any number of threads. The one reduction ERKStep
// takes, the weighted RMS norm, is summed in one process's order where it is the error test's:
// sequentially over the entries, and over MPI ranks continued from rank to rank
// (comm::ordered_sum).
#pragma once
#include <cstddef>

#include <sundials/sundials_nvector.h>

namespace pdlab::arkode_ops {

// Puts pdlab's operations into v's operation table (clones copy the table). `decomposed`: v is
// SUNDIALS' parallel vector over the owned points of an MPI rank, laid out [u_owned, v_owned].
// `error_test`: ERKStep runs an error test (adaptive steps). Without one (a fixed step) the only
// norm ERKStep takes is its check of the tolerances, uround ||y_n||_WRMS > 1 with weights of
// DBL_MIN there (arkEwtSetSmallReal), a test no state passes and a value that reaches nothing:
// on one process that norm is summed in blocks on the threads (one fixed order, not the serial
// one), over MPI ranks as the error test's.
void install(N_Vector v, bool decomposed, bool error_test);

// dst[0, n) = src[0, n), on pdlab's threads.
void copy(const double* src, size_t n, double* dst);

// dst1[0, n) = src1[0, n) and dst2[0, n) = src2[0, n), in one parallel region.
void copy2(const double* src1, double* dst1, const double* src2, double* dst2, size_t n);

// The stage copy. f = [v, a(u)]: each right-hand side ERKStep asks for, f(t_i, y_i) into the
// stage's F_i, starts by copying the second half of y_i into the first half of F_i. ERKStep
// computes y_i just before, as the linear combination y_n + h sum_j a_ij F_j into its output
// vector. While a StageCopy is active on the calling thread, that combination (stage i: i + 1
// vectors in) also writes y_i's second half into F_i's first half, block by block while the block
// is in L1, and the right-hand side then asks `take` whether it may skip its own copy: one pass
// over half a vector and one parallel region less per stage, the same values (a copy). F_i's
// address is learned from the right-hand side's calls (ERKStep keeps its stage vectors for the
// life of the instance); until it is known, and whenever another operation has written y or F_i
// since, `take` answers false and the right-hand side copies as before.
//
// The same pass checks the solution: the combination into y of all the stages (stages + 1 vectors
// in) also tests each entry for NaN and Inf, and `take_check` gives what it found -- unless an
// operation wrote y since -- so that the step's fault check need not scan the state again.
struct StageCopy {
  static constexpr int kMaxStages = 32;
  const double* y = nullptr;  // ERKStep's output vector (the stages and the solution go there)
  sunindextype length = 0;    // its (local) length; v starts at length / 2
  int stages = 0;
  double* dst[kMaxStages] = {};  // F_i's data, learned from the right-hand sides
  int last = -1;                 // the stage of the last combination into y, -1: not a stage's
  double* filled = nullptr;      // the F whose first half that combination filled
  int checked = -1;              // the solution's scan of y: -1 none since, 0 finite, 1 NaN or Inf
  // From the right-hand side f(t, Y, F): true if F's first half already holds Y's second half.
  bool take(const double* Y, double* F);
  // After an accepted step: what the last solution's combination found in y (as `checked`), once.
  int take_check() { const int c = checked; checked = -1; return c; }
};

// Makes `c` the calling thread's active stage copy for the scope's life (ERKStepEvolve).
class StageCopyScope {
public:
  explicit StageCopyScope(StageCopy& c);
  ~StageCopyScope();
  StageCopyScope(const StageCopyScope&) = delete;
  StageCopyScope& operator=(const StageCopyScope&) = delete;

private:
  StageCopy* prev_;
};

// The error weights w_i = 1 / (rtol |y_i| + atol_i) of n entries, computed as SUNDIALS' own
// weight function with vector tolerances computes them (arkEwtSetSV: |y|, then rtol |y| + atol,
// then the inverse), in one pass on pdlab's threads.
void error_weights(const double* y, const double* atol, double rtol, size_t n, double* w);

}  // namespace pdlab::arkode_ops
