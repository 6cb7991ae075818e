// Explicit Runge-Kutta integration through SUNDIALS ARKODE (ERKStep, SUNDIALS 6.4; Reynolds et
// al., "ARKODE: a flexible IVP solver infrastructure", ACM TOMS 49 (2023)). The PD equation of
// motion is integrated as the first-order system
//   y = [u, v],   y' = f(t, y) = [v, a(t, u)],   a from System::acceleration,
// with any of the 15 explicit Butcher tables SUNDIALS 6.4 ships (the ARKODE_ERKTableID enum).
//
// [time.arkode]
//   method               the table's name, e.g. ARKODE_BOGACKI_SHAMPINE_4_2_3 (6.4 has no
//                        ARKODE_FORWARD_EULER_1_1; ARKODE_KNOTH_WOLKE_3_3 has no embedding and so
//                        runs only with a fixed step).
//   adaptive = false     fixed step h = [time] dt (ERKStepSetFixedStep: no error test at all);
//   adaptive = true      embedded error control, [time] dt is only the first step.
//   rtol, atol           the error test, on the weighted RMS norm of the local error estimate:
//                        || e_i / (rtol |y_i| + atol_i) || <= 1, with vector tolerances
//                          atol_i = atol         for the displacements u [m],
//                          atol_i = atol / t_c   for the velocities v [m/s],
//                        t_c = velocity_scale_time (0: the [time] step, dt or safety x stable dt).
//                        Why t_c = dt: a velocity error dv displaces points by dv dt within one
//                        step, so weighting v by atol/dt makes both halves of the state hold the
//                        same displacement error per step, and one atol (in m) means the same
//                        thing for u and v.
//
// State and hooks. ARKODE's output vector wraps System::state (N_VMake_Serial, no copy per step).
// ERKStep evolves that vector in place: during a step it holds stage values, and when the
// post-process hook (ERKStepSetPostprocessStepFn) runs after each accepted step it holds the
// accepted [u, v]. The hook breaks bonds (System::break_bonds) and then calls System::after_step,
// as velocity Verlet does. C++ exceptions never cross SUNDIALS' C frames: the hook and the
// right-hand side catch everything, store it, return -1 (ARKODE stops), and advance_to rethrows.
//
// Bond breaking changes f. FSAL tables (Bogacki-Shampine, Dormand-Prince) could reuse the last
// stage of a step, evaluated before the hook broke bonds, as the first stage of the next step.
// ERKStep 6.4 does not: it evaluates f(t_n, y_n) afresh at the start of every step, after the
// hook (exactly `stages` evaluations per step, counted at each hook in tests/test_arkode.cpp), so
// no ERKStepReset is needed. A SUNDIALS that reuses the stage would need one when bonds broke.
//
// Adaptive steps: ARKODE keeps h unchanged while its controller's growth factor lies in [1, 1.5]
// (the default ERKStepSetFixedStepBounds), so a run can sit at its first step for long stretches.
// Nothing caps h at the stable estimate: the error test is what rejects unstable steps.
//
// Stop times. advance_to sets ERKStepSetStopTime(t_stop) and evolves in ARK_NORMAL mode; ARKODE
// shortens the last step to land on t_stop (in fixed-step mode too; the next interval restarts
// with the full dt) and returns the state there through its dense output evaluated at the step's
// end node. The interpolant is set to degree 1, which reproduces the accepted state exactly at
// that node and costs no right-hand sides (the default degree for 5th-order tables costs an extra
// evaluation per stop). The post-process hook reports ERKStepGetLastStep one step late in 6.4, so
// the step sizes in stats() are the differences of the hook's times.
//
// Over MPI ranks (docs/scaling.md). ARKODE's vector is SUNDIALS' parallel vector
// (nvector_parallel) over the owned points, [u_owned, v_owned] on each rank in a buffer of its
// own; its global length is one process's, 4 N. The right-hand side puts a stage's owned u into
// a copy of the held displacements, whose ghosts System::acceleration fills from their owners,
// and returns [v_owned, a_owned]. The post-process hook copies the accepted owned state into
// System::state, fills its ghosts, breaks bonds and runs the observers, then copies the owned
// state back (prescribed motions set it). Every vector operation ERKStep takes is one per entry,
// the same arithmetic as the serial vector's, except the weighted RMS norm of the error test: the
// parallel vector's sums each rank's part and adds the parts in MPI_Allreduce's order, which is
// not one process's sequential sum. It is replaced by a sum that continues from rank to rank in rank order
// (comm::ordered_sum), the u half and then the v half as one process's vector lays them out, so
// that adaptive steps too are bit for bit one process's on any number of ranks. The price: two
// passes of size() - 1 hops per norm, one norm per step attempt.
#include <arkode/arkode_erkstep.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#ifdef PDLAB_MPI
#define OMPI_SKIP_MPICXX 1  // the C API only (comm.cpp)
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#include <nvector/nvector_parallel.h>
#endif

#include <algorithm>
#include <cmath>
#include <exception>
#include <iterator>
#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/core.h>

#include "pdlab/comm.hpp"
#include "pdlab/error.hpp"
#include "pdlab/integrator.hpp"

namespace pdlab {
namespace {

struct ErkTable {
  const char* name;
  ARKODE_ERKTableID id;
};
// Every explicit table of SUNDIALS 6.4 (arkode/arkode_butcher_erk.h), by its enum name.
constexpr ErkTable kTables[] = {
    {"ARKODE_HEUN_EULER_2_1_2", ARKODE_HEUN_EULER_2_1_2},
    {"ARKODE_BOGACKI_SHAMPINE_4_2_3", ARKODE_BOGACKI_SHAMPINE_4_2_3},
    {"ARKODE_ARK324L2SA_ERK_4_2_3", ARKODE_ARK324L2SA_ERK_4_2_3},
    {"ARKODE_ZONNEVELD_5_3_4", ARKODE_ZONNEVELD_5_3_4},
    {"ARKODE_ARK436L2SA_ERK_6_3_4", ARKODE_ARK436L2SA_ERK_6_3_4},
    {"ARKODE_SAYFY_ABURUB_6_3_4", ARKODE_SAYFY_ABURUB_6_3_4},
    {"ARKODE_CASH_KARP_6_4_5", ARKODE_CASH_KARP_6_4_5},
    {"ARKODE_FEHLBERG_6_4_5", ARKODE_FEHLBERG_6_4_5},
    {"ARKODE_DORMAND_PRINCE_7_4_5", ARKODE_DORMAND_PRINCE_7_4_5},
    {"ARKODE_ARK548L2SA_ERK_8_4_5", ARKODE_ARK548L2SA_ERK_8_4_5},
    {"ARKODE_VERNER_8_5_6", ARKODE_VERNER_8_5_6},
    {"ARKODE_FEHLBERG_13_7_8", ARKODE_FEHLBERG_13_7_8},
    {"ARKODE_KNOTH_WOLKE_3_3", ARKODE_KNOTH_WOLKE_3_3},
    {"ARKODE_ARK437L2SA_ERK_7_3_4", ARKODE_ARK437L2SA_ERK_7_3_4},
    {"ARKODE_ARK548L2SAb_ERK_8_4_5", ARKODE_ARK548L2SAb_ERK_8_4_5},
};
static_assert(std::size(kTables) == ARKODE_MAX_ERK_NUM - ARKODE_MIN_ERK_NUM + 1,
              "kTables must list every ARKODE_ERKTableID of this SUNDIALS");

std::vector<std::string> table_names() {
  std::vector<std::string> out;
  for (const auto& t : kTables) out.emplace_back(t.name);
  return out;
}

struct TableInfo {
  int order = 0, embedded_order = 0, stages = 0;
  bool embedded = false;
};

TableInfo table_info(ARKODE_ERKTableID id) {
  ARKodeButcherTable B = ARKodeButcherTable_LoadERK(id);
  if (!B) throw std::runtime_error(fmt::format("arkode: SUNDIALS could not load ERK table {}", static_cast<int>(id)));
  TableInfo info{B->q, B->p, B->stages, B->d != nullptr};
  ARKodeButcherTable_Free(B);
  return info;
}

class ArkodeErk final : public Integrator {
public:
  ArkodeErk(std::string method, ARKODE_ERKTableID id, bool adaptive, double rtol, double atol, double t_char)
      : method_(std::move(method)), id_(id), table_(table_info(id)), adaptive_(adaptive), rtol_(rtol), atol_(atol),
        t_char_(t_char) {}
  ArkodeErk(const ArkodeErk&) = delete;
  ArkodeErk& operator=(const ArkodeErk&) = delete;
  ~ArkodeErk() override { release(); }

  void init(System& sys, double t0, double dt) override {
    release();
    sys_ = &sys;
    t_ = t0;
    dt_ = dt;
    steps_ = 0;
    failed_ = false;
    pending_ = nullptr;
    accepted_h_.clear();
    if (SUNContext_Create(nullptr, &ctx_) != 0) throw std::runtime_error("arkode: SUNContext_Create failed");
    make_vector(sys);
    const sunindextype len = static_cast<sunindextype>(split_ ? 4 * owned_ : 4 * sys.n());  // this rank's entries
    mem_ = ERKStepCreate(&ArkodeErk::rhs, t0, y_, ctx_);
    if (!mem_) throw std::runtime_error("arkode: ERKStepCreate failed");
    check(ERKStepSetErrHandlerFn(mem_, &ArkodeErk::error_handler, this), "ERKStepSetErrHandlerFn");
    check(ERKStepSetUserData(mem_, this), "ERKStepSetUserData");
    check(ERKStepSetTableNum(mem_, id_), "ERKStepSetTableNum");
    check(ERKStepSetMaxNumSteps(mem_, 2000000000L), "ERKStepSetMaxNumSteps");  // per call; 500 by default
    check(ERKStepSetInterpolantDegree(mem_, 1), "ERKStepSetInterpolantDegree");
    check(ERKStepSetPostprocessStepFn(mem_, &ArkodeErk::post_step), "ERKStepSetPostprocessStepFn");
    if (adaptive_) {
      const double tc = t_char_ > 0 ? t_char_ : dt;
      N_Vector atol = N_VClone(y_);
      double* a = N_VGetArrayPointer(atol);
      const sunindextype half = len / 2;
      std::fill(a, a + half, atol_);
      std::fill(a + half, a + len, atol_ / tc);
      const int flag = ERKStepSVtolerances(mem_, rtol_, atol);  // ARKODE keeps its own copy
      N_VDestroy(atol);
      check(flag, "ERKStepSVtolerances");
      check(ERKStepSetInitStep(mem_, dt), "ERKStepSetInitStep");
    } else {
      check(ERKStepSetFixedStep(mem_, dt), "ERKStepSetFixedStep");
    }
  }

  void advance_to(double t_stop) override {
    if (!mem_) throw std::logic_error("arkode: advance_to before init");
    if (failed_) throw std::logic_error("arkode: advance_to after a failed step");
    if (!(t_stop > t_)) return;
    check(ERKStepSetStopTime(mem_, t_stop), "ERKStepSetStopTime");  // cleared by ARKODE once reached
    double tret = t_;
    last_error_.clear();
    const int flag = ERKStepEvolve(mem_, t_stop, y_, &tret, ARK_NORMAL);
    if (split_ && flag >= 0 && !pending_) scatter(N_VGetArrayPointer(y_), *sys_);  // y_ is System::state where not split
    if (pending_) {
      failed_ = true;
      std::exception_ptr e = pending_;
      pending_ = nullptr;
      std::rethrow_exception(e);
    }
    if (flag < 0) {
      failed_ = true;
      const std::string what = fmt::format("arkode ({}): ERKStepEvolve to t = {:.6g} s failed with {}{}{}", method_,
                                           t_stop, ERKStepGetReturnFlagName(flag), last_error_.empty() ? "" : ": ",
                                           last_error_);
      // Numerical failures (the error test cannot be met, or the step collapsed) mean the state
      // left the physical range; the driver reports those as an unstable run.
      if (flag == ARK_ERR_FAILURE || flag == ARK_TOO_MUCH_ACC || flag == ARK_TOO_MUCH_WORK)
        throw UnstableError(what, steps_, t_);
      throw std::runtime_error(what);
    }
    t_ = t_stop;  // tret == t_stop (ARK_TSTOP_RETURN)
  }

  bool can_decompose() const override { return true; }
  double time() const override { return t_; }
  long steps() const override { return steps_; }

  nlohmann::json stats() const override {
    nlohmann::json j = {{"method", method_},
                        {"order", table_.order},
                        {"stages", table_.stages},
                        {"adaptive", adaptive_},
                        {"steps", steps_},
                        {"rejected_steps", 0},
                        {"rhs_evaluations", sys_ ? sys_->rhs_evaluations : 0}};
    if (!adaptive_) j["dt"] = dt_;
    if (mem_) {
      long attempts = 0, nst = 0, nfe = 0, etf = 0;
      ERKStepGetNumStepAttempts(mem_, &attempts);
      ERKStepGetNumSteps(mem_, &nst);
      ERKStepGetNumRhsEvals(mem_, &nfe);
      ERKStepGetNumErrTestFails(mem_, &etf);
      j["rejected_steps"] = attempts - nst;
      j["error_test_fails"] = etf;
      j["rhs_evaluations_arkode"] = nfe;
      if (steps_ > 0) j["rhs_per_step"] = static_cast<double>(nfe) / static_cast<double>(steps_);
    }
    if (adaptive_) {
      j["rtol"] = rtol_;
      j["atol"] = atol_;
      j["velocity_scale_time"] = t_char_ > 0 ? t_char_ : dt_;
      if (!accepted_h_.empty()) {
        std::vector<double> h = accepted_h_;
        auto mid = h.begin() + static_cast<long>(h.size() / 2);
        std::nth_element(h.begin(), mid, h.end());
        j["median_step"] = *mid;
        j["min_step"] = *std::min_element(h.begin(), h.end());
        j["max_step"] = *std::max_element(h.begin(), h.end());
      }
    }
    return j;
  }

private:
  // f(t, [u, v]) = [v, a(t, u)].
  static int rhs(double t, N_Vector y, N_Vector ydot, void* self_ptr) {
    auto* self = static_cast<ArkodeErk*>(self_ptr);
    try {
      const double* Y = N_VGetArrayPointer(y);
      double* F = N_VGetArrayPointer(ydot);
      if (self->split_) {
        self->split_rhs(t, Y, F);
        return 0;
      }
      const size_t m = 2 * self->sys_->n();
      std::copy(Y + m, Y + 2 * m, F);
      self->sys_->acceleration(t, Y, F + m);
      return 0;
    } catch (...) {
      self->pending_ = std::current_exception();
      return -1;  // unrecoverable: ARKODE stops instead of retrying a smaller step
    }
  }

  // After each accepted step: break bonds on the accepted displacements, then the observers.
  static int post_step(double t, N_Vector y, void* self_ptr) {
    auto* self = static_cast<ArkodeErk*>(self_ptr);
    try {
      System& S = *self->sys_;
      double* Y = N_VGetArrayPointer(y);
      if (self->split_) {
        self->scatter(Y, S);
        if (!S.config().model.fracture) S.exchange_halo(S.u());  // break_bonds fills the ghosts where it runs
      } else if (Y != S.state.data()) {
        std::copy(Y, Y + S.state.size(), S.state.begin());  // not in 6.4: y is the state
      }
      if (self->adaptive_) self->accepted_h_.push_back(t - self->t_);
      self->t_ = t;
      ++self->steps_;
      S.break_bonds(t, S.u());
      S.step_accepted(self->steps_, t);
      if (self->split_) self->gather(S, Y);  // the prescribed motions step_accepted set
      return 0;
    } catch (...) {
      self->pending_ = std::current_exception();
      return -1;
    }
  }

  // SUNDIALS' messages: errors go into the exception advance_to throws, warnings to stderr.
  static void error_handler(int code, const char*, const char* function, char* msg, void* self_ptr) {
    auto* self = static_cast<ArkodeErk*>(self_ptr);
    try {
      if (code == ARK_WARNING) {
        if (self->warnings_++ < 10) fmt::print(stderr, "pdlab: arkode warning in {}: {}\n", function, msg);
      } else {
        self->last_error_ = fmt::format("{}: {}", function, msg);
      }
    } catch (...) {
    }
  }

  void check(int flag, const char* call) const {
    if (flag < 0)
      throw std::runtime_error(fmt::format("arkode: {} failed with {}{}{}", call, ERKStepGetReturnFlagName(flag),
                                           last_error_.empty() ? "" : ": ", last_error_));
  }

  // The serial vector over System::state on one process; over MPI ranks the parallel vector over
  // the owned points (header comment).
  void make_vector(System& sys) {
    split_ = sys.decomp.has_value();
    if (!split_) {
      y_ = N_VMake_Serial(static_cast<sunindextype>(4 * sys.n()), sys.state.data(), ctx_);
      if (!y_) throw std::runtime_error("arkode: N_VMake_Serial failed");
      return;
    }
#ifdef PDLAB_MPI
    begin_ = sys.owned_begin();
    owned_ = sys.owned_end() - begin_;
    own_.assign(4 * owned_, 0.0);
    gather(sys, own_.data());
    work_u_.assign(sys.u(), sys.u() + 2 * sys.n());
    work_a_.assign(2 * sys.n(), 0.0);
    const sunindextype global = static_cast<sunindextype>(4 * sys.total_points());
    y_ = N_VMake_Parallel(*static_cast<const MPI_Comm*>(comm::native()), static_cast<sunindextype>(own_.size()), global,
                          own_.data(), ctx_);
    if (!y_) throw std::runtime_error("arkode: N_VMake_Parallel failed");
    y_->ops->nvwrmsnorm = &ArkodeErk::ordered_wrms_norm;  // clones copy the operations
#else
    throw std::logic_error("arkode: a decomposed System in a build without MPI");
#endif
  }

  // The owned points' [u, v] of System::state to and from the split vector's layout.
  void gather(const System& S, double* Y) const {
    const size_t m = 2 * owned_;
    std::copy_n(S.u() + 2 * begin_, m, Y);
    std::copy_n(S.v() + 2 * begin_, m, Y + m);
  }
  void scatter(const double* Y, System& S) const {
    const size_t m = 2 * owned_;
    std::copy_n(Y, m, S.u() + 2 * begin_);
    std::copy_n(Y + m, m, S.v() + 2 * begin_);
  }

  // f = [v_owned, a_owned] for the owned [u, v] in Y; the ghosts of u come from their owners.
  void split_rhs(double t, const double* Y, double* F) {
    const size_t m = 2 * owned_;
    std::copy_n(Y, m, work_u_.data() + 2 * begin_);
    sys_->acceleration(t, work_u_.data(), work_a_.data());
    std::copy_n(Y + m, m, F);
    std::copy_n(work_a_.data() + 2 * begin_, m, F + m);
  }

#ifdef PDLAB_MPI
  // sqrt(sum_i (x_i w_i)^2 / N) over the whole plate's vector, summed in one process's order:
  // the u entries of rank 0, 1, ..., then the v entries likewise (header comment).
  static realtype ordered_wrms_norm(N_Vector x, N_Vector w) {
    const double* xd = NV_DATA_P(x);
    const double* wd = NV_DATA_P(w);
    const sunindextype n = NV_LOCLENGTH_P(x), half = n / 2;
    const auto add = [&](sunindextype a, sunindextype b, double acc) {
      for (sunindextype i = a; i < b; ++i) {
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

  void release() {
    if (mem_) ERKStepFree(&mem_);
    if (y_) N_VDestroy(y_);
    if (ctx_) SUNContext_Free(&ctx_);
    mem_ = nullptr;
    y_ = nullptr;
    ctx_ = nullptr;
  }

  std::string method_;
  ARKODE_ERKTableID id_;
  TableInfo table_;
  bool adaptive_;
  double rtol_, atol_, t_char_;

  System* sys_ = nullptr;
  // Over MPI ranks: the owned points [begin_, begin_ + owned_), their [u, v] (ARKODE's vector),
  // and the held displacements and accelerations the right-hand side evaluates on.
  bool split_ = false;
  size_t begin_ = 0, owned_ = 0;
  std::vector<double> own_, work_u_, work_a_;
  SUNContext ctx_ = nullptr;
  N_Vector y_ = nullptr;
  void* mem_ = nullptr;
  double t_ = 0, dt_ = 0;
  long steps_ = 0;
  bool failed_ = false;
  std::exception_ptr pending_;
  std::string last_error_;
  int warnings_ = 0;
  std::vector<double> accepted_h_;
};

std::unique_ptr<Integrator> make_arkode(const ParamValues& p) {
  const std::string& method = p.string("method");
  const auto it = std::find_if(std::begin(kTables), std::end(kTables),
                               [&](const ErkTable& t) { return method == t.name; });
  if (it == std::end(kTables))  // the config reader checks the choices; this guards direct callers
    throw InputError("", 0, "time.arkode.method", fmt::format("unknown ERK table \"{}\"", method));
  const bool adaptive = p.boolean("adaptive");
  if (adaptive && !table_info(it->id).embedded)
    throw InputError("", 0, "time.arkode.adaptive",
                     fmt::format("{} has no embedded error estimate: use adaptive = false or a table with one", method));
  return std::make_unique<ArkodeErk>(method, it->id, adaptive, p.real("rtol"), p.real("atol"),
                                     p.real("velocity_scale_time"));
}

}  // namespace

void register_arkode() {
  using K = ParamSpec::Kind;
  std::vector<ParamSpec> params = {
      {"method", K::String, "ARKODE_BOGACKI_SHAMPINE_4_2_3", "",
       "explicit Butcher table of SUNDIALS 6.4 by ARKODE_ERKTableID name (a wrong name lists all 15)", std::nullopt, std::nullopt,
       table_names()},
      {"adaptive", K::Bool, "false", "", "false: fixed step [time] dt; true: embedded error control from dt",
       std::nullopt, std::nullopt, {}},
      {"rtol", K::Real, "1e-6", "1", "relative tolerance (adaptive only)", 1e-15, 1.0, {}},
      {"atol", K::Real, "1e-12", "m", "absolute tolerance on u; v gets atol / velocity_scale_time (adaptive only)",
       1e-30, std::nullopt, {}},
      {"velocity_scale_time", K::Real, "0", "s", "t_c weighting v in the error test; 0 = the [time] step",
       0.0, std::nullopt, {}},
  };
  Registry<Integrator>::instance().add({"arkode", "SUNDIALS ARKODE explicit Runge-Kutta (ERKStep), fixed or adaptive step",
                                        "Reynolds et al. 2023, ACM TOMS 49; SUNDIALS 6.4 ERK tables",
                                        std::move(params), make_arkode});
}
}  // namespace pdlab
